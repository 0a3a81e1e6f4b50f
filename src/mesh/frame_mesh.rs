//! [`FrameMesh`]: a triangle mesh in world coordinates tagged with what it stands for, the
//! form in which effects hand out their surfaces ([`Effect::frame_meshes`](crate::Effect::frame_meshes))
//! for mesh sequences and previews.

use super::TriMesh;
use crate::error::{PliantError, Result};
use crate::math::{is_finite, Vector};

/// What a [`FrameMesh`] stands for; the preview draws each kind in its own style.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MeshKind {
    /// A simulated pliant body (cloth, soft body, shape-matching or impulse body): drawn opaque
    /// in its own colour.
    Body,
    /// A rapier collider: drawn opaque in a muted version of its colour.
    Collider,
    /// A water height-field surface: drawn bluish and translucent.
    Water,
}

/// One triangle mesh of a frame, in world coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameMesh {
    /// Name of the object (used as the OBJ object name; whitespace becomes `_`).
    pub name: String,
    /// Vertex positions in world coordinates (m).
    pub positions: Vec<Vector>,
    /// Triangles as vertex indices, counter-clockwise seen from outside for closed meshes.
    /// Open meshes (cloth, water) may wind either way; the preview lights both sides.
    pub triangles: Vec<[u32; 3]>,
    /// Base colour, sRGB 0..=255.
    pub color: [u8; 3],
    /// What the mesh stands for.
    pub kind: MeshKind,
}

impl FrameMesh {
    /// A frame mesh with the given parts (see the field docs).
    pub fn new(
        name: impl Into<String>,
        positions: Vec<Vector>,
        triangles: Vec<[u32; 3]>,
        color: [u8; 3],
        kind: MeshKind,
    ) -> Self {
        Self {
            name: name.into(),
            positions,
            triangles,
            color,
            kind,
        }
    }

    /// A frame mesh copied from a [`TriMesh`] whose positions are already in world coordinates
    /// (use [`TriMesh::transformed`] first otherwise).
    pub fn from_trimesh(
        name: impl Into<String>,
        mesh: &TriMesh,
        color: [u8; 3],
        kind: MeshKind,
    ) -> Self {
        Self::new(
            name,
            mesh.positions().to_vec(),
            mesh.triangles().to_vec(),
            color,
            kind,
        )
    }

    /// Bounding box `(min, max)` of the vertices (m), or `None` when there are none or some are
    /// not finite.
    pub fn aabb(&self) -> Option<(Vector, Vector)> {
        if self.positions.is_empty() || !self.positions.iter().all(|&p| is_finite(p)) {
            return None;
        }
        Some(crate::mesh::aabb_of(&self.positions))
    }

    /// Checks that every vertex is finite and every index in range (what the file writers
    /// require).
    ///
    /// # Errors
    /// [`PliantError::NonFinite`] (`what: "vertex"`) or [`PliantError::BadIndex`]
    /// (`element: "triangle"`) for the first offending element.
    pub fn validate(&self) -> Result<()> {
        if let Some(index) = self.positions.iter().position(|&p| !is_finite(p)) {
            return Err(PliantError::NonFinite {
                what: "vertex",
                index,
            });
        }
        let count = self.positions.len();
        for (index, t) in self.triangles.iter().enumerate() {
            if let Some(&v) = t.iter().find(|&&v| v as usize >= count) {
                return Err(PliantError::BadIndex {
                    element: "triangle",
                    index,
                    vertex: v as usize,
                    count,
                });
            }
        }
        Ok(())
    }
}
