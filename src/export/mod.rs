//! Output a person can look at: mesh sequences for Blender and headless preview images.
//!
//! The world converts its state into a neutral [`Frame`]: a time and a list of [`FrameMesh`]es
//! in world coordinates, each tagged with a [`MeshKind`] (simulated body, rapier collider or
//! water surface). From a frame:
//!
//! - [`MeshSequenceWriter`] writes one OBJ or PLY file per frame (`frame_00000.obj`, ...), which
//!   Blender imports as a mesh sequence;
//! - [`Preview`] renders it in software (perspective, z-buffer, Lambert shading, a ground grid)
//!   to an [`image::RgbImage`], with no GPU or window;
//! - [`PreviewRecorder`] collects rendered frames and saves a PNG or an animated GIF.
//!
//! [`collider_mesh`] triangulates any rapier collider shape for drawing.
//!
//! ```
//! use pliant::export::{collider_mesh, Camera, Frame, FrameMesh, MeshKind, Preview, PreviewSettings};
//! use pliant::math::{Pose, Vector};
//! use pliant::mesh::TriMesh;
//! use rapier3d::parry::shape::Cuboid;
//!
//! let ground = Cuboid::new(Vector::new(2.0, 0.1, 2.0));
//! let ground_pose = Pose::from_translation(Vector::new(0.0, -0.1, 0.0));
//! let body = TriMesh::icosphere(0.3, 3)?.translated(Vector::new(0.0, 0.3, 0.0));
//! let mut frame = Frame::new(0.0);
//! frame.meshes.extend(collider_mesh(&ground, &ground_pose, "ground", [150, 150, 150]));
//! frame.meshes.push(FrameMesh::from_trimesh("ball", &body, [220, 80, 60], MeshKind::Body));
//!
//! let settings = PreviewSettings { camera: Camera::looking_at_frame(&frame), ..Default::default() };
//! let image = Preview::new(settings)?.render(&frame);
//! assert_eq!(image.dimensions(), (640, 400));
//! # Ok::<(), pliant::PliantError>(())
//! ```

mod frame;
mod preview;
mod recorder;
mod scene;
mod sequence;
mod shapes;

pub use preview::{Camera, Preview, PreviewSettings};
pub use recorder::{save_png, PreviewRecorder};
pub use scene::{SceneOutputs, SceneRecorder, SceneRecorderOptions};
pub use sequence::{MeshFormat, MeshSequenceWriter};
pub use shapes::{collider_mesh, collider_triangles, DEFAULT_SUBDIVISIONS, HALF_SPACE_SIZE};

pub use crate::mesh::{FrameMesh, MeshKind};
pub use frame::palette;

use crate::math::{Real, Vector};

/// Everything to draw or export at one instant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    /// Simulation time of the frame (s).
    pub time: Real,
    /// The meshes, in world coordinates.
    pub meshes: Vec<FrameMesh>,
}

impl Frame {
    /// An empty frame at `time` (s).
    pub fn new(time: Real) -> Self {
        Self {
            time,
            meshes: Vec::new(),
        }
    }

    /// Adds a mesh and returns `self`, for chaining.
    pub fn with(mut self, mesh: FrameMesh) -> Self {
        self.meshes.push(mesh);
        self
    }

    /// Total number of triangles over all meshes.
    pub fn num_triangles(&self) -> usize {
        self.meshes.iter().map(|m| m.triangles.len()).sum()
    }

    /// Bounding box `(min, max)` of the meshes whose kind passes `filter` (m), or `None` when
    /// none has a finite bounding box.
    pub fn aabb_of_kinds(&self, filter: impl Fn(MeshKind) -> bool) -> Option<(Vector, Vector)> {
        self.meshes
            .iter()
            .filter(|m| filter(m.kind))
            .filter_map(FrameMesh::aabb)
            .reduce(|(a0, a1), (b0, b1)| (a0.min(b0), a1.max(b1)))
    }

    /// Bounding box `(min, max)` of all meshes (m), or `None` for an empty frame.
    pub fn aabb(&self) -> Option<(Vector, Vector)> {
        self.aabb_of_kinds(|_| true)
    }
}

#[cfg(test)]
mod tests;
