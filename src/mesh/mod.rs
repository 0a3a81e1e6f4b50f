//! Triangle meshes: validation, closedness, exact mass properties, generators, OBJ files and
//! conversion to rapier colliders.
//!
//! A [`TriMesh`] is an indexed triangle list whose triangles wind counter-clockwise when seen
//! from outside (right-hand rule: the normal `(b - a) x (c - a)` points outward). Every
//! constructor validates its input and returns a [`PliantError`] that names the offending vertex
//! or triangle; a `TriMesh` that exists has finite vertices, in-range indices and no degenerate
//! triangle (unless it was edited afterwards through [`TriMesh::positions_mut`]; call
//! [`TriMesh::validate`] to check again).
//!
//! Volume, centre of mass and inertia ([`TriMesh::mass_properties`]) are exact for the
//! polyhedron: they are sums over signed tetrahedra, one per triangle, spanned with a reference
//! point (divergence theorem), accumulated in `f64`.

mod frame_mesh;
mod generators;
mod mass;
mod normals;
mod obj;
mod render;
mod vertex_mass;

pub use frame_mesh::{FrameMesh, MeshKind};
pub use generators::{MAX_CUBOID_SUBDIVISIONS, MAX_GRID_VERTICES, MAX_ICOSPHERE_SUBDIVISIONS};
pub use mass::MeshMassProperties;
pub use normals::vertex_normals_into;
pub use render::RenderMesh;
pub use vertex_mass::Mass;

use rapier3d::geometry::{ColliderBuilder, TriMeshBuilderError, TriMeshFlags};
use rapier3d::parry::shape::TopologyError;

use crate::error::{PliantError, Result};
use crate::math::{is_finite, Pose, Real, Vector};

/// Relative area below which a triangle counts as degenerate: a triangle is rejected when its
/// area is at most `DEGENERATE_AREA_RATIO * d^2`, with `d` the diagonal of the mesh's bounding
/// box.
pub const DEGENERATE_AREA_RATIO: f64 = 1.0e-12;

/// An indexed triangle mesh, counter-clockwise = outward.
///
/// Positions are in metres (or whatever length unit the caller uses consistently); triangles are
/// indices into the position list. The fields are private so that the validation done by
/// [`TriMesh::new`] holds; [`TriMesh::positions_mut`] is the one way to move vertices afterwards.
#[derive(Clone, Debug, PartialEq)]
pub struct TriMesh {
    positions: Vec<Vector>,
    triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Builds a mesh from vertex positions and counter-clockwise (outward) triangles, and
    /// validates it.
    ///
    /// - `positions`: vertex positions (m). Vertices no triangle refers to are allowed.
    /// - `triangles`: three vertex indices per triangle, counter-clockwise seen from outside.
    ///
    /// # Errors
    /// - [`PliantError::Empty`] when there are no vertices or no triangles;
    /// - [`PliantError::NonFinite`] (`what: "vertex"`) for a NaN or infinite coordinate;
    /// - [`PliantError::BadIndex`] (`element: "triangle"`) for an index `>= positions.len()`;
    /// - [`PliantError::Degenerate`] (`element: "triangle"`) for a triangle that repeats a
    ///   vertex or whose area is at most [`DEGENERATE_AREA_RATIO`] times the squared bounding-box
    ///   diagonal.
    ///
    /// The first offending element (lowest index) is reported. Closedness is not required here;
    /// see [`TriMesh::is_closed`].
    pub fn new(positions: Vec<Vector>, triangles: Vec<[u32; 3]>) -> Result<Self> {
        validate(&positions, &triangles)?;
        Ok(Self {
            positions,
            triangles,
        })
    }

    /// Runs the checks of [`TriMesh::new`] again, for example after editing vertices through
    /// [`TriMesh::positions_mut`].
    ///
    /// # Errors
    /// The same as [`TriMesh::new`].
    pub fn validate(&self) -> Result<()> {
        validate(&self.positions, &self.triangles)
    }

    /// The vertex positions (m).
    #[inline]
    pub fn positions(&self) -> &[Vector] {
        &self.positions
    }

    /// The triangles: three vertex indices each, counter-clockwise seen from outside.
    #[inline]
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Mutable access to the vertex positions (the topology stays fixed).
    ///
    /// Nothing is re-checked: moving vertices can make triangles degenerate or coordinates
    /// non-finite. Call [`TriMesh::validate`] if that matters.
    #[inline]
    pub fn positions_mut(&mut self) -> &mut [Vector] {
        &mut self.positions
    }

    /// Splits the mesh into its position and triangle lists.
    #[inline]
    pub fn into_parts(self) -> (Vec<Vector>, Vec<[u32; 3]>) {
        (self.positions, self.triangles)
    }

    /// Number of vertices.
    #[inline]
    pub fn num_vertices(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles.
    #[inline]
    pub fn num_triangles(&self) -> usize {
        self.triangles.len()
    }

    /// The three corner positions of triangle `i`.
    ///
    /// # Panics
    /// When `i >= self.num_triangles()`.
    #[inline]
    pub fn triangle_positions(&self, i: usize) -> [Vector; 3] {
        let [a, b, c] = self.triangles[i];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Checks that the mesh is closed and consistently oriented: every undirected edge is used
    /// by exactly two triangles, which traverse it in opposite directions.
    ///
    /// # Errors
    /// [`PliantError::NotClosed`] with the first offending edge `(a, b)` as it appears in the
    /// first triangle (in index order) that uses it: a boundary edge, an edge shared by more than
    /// two triangles, or two neighbours with inconsistent winding.
    pub fn is_closed(&self) -> Result<()> {
        let mut directed: Vec<(u32, u32)> = Vec::with_capacity(self.triangles.len() * 3);
        for t in &self.triangles {
            for k in 0..3 {
                directed.push((t[k], t[(k + 1) % 3]));
            }
        }
        directed.sort_unstable();
        let count = |e: (u32, u32)| -> usize {
            let lo = directed.partition_point(|&d| d < e);
            let hi = directed.partition_point(|&d| d <= e);
            hi - lo
        };
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if count((a, b)) != 1 || count((b, a)) != 1 {
                    return Err(PliantError::NotClosed(a, b));
                }
            }
        }
        Ok(())
    }

    /// A copy with every vertex mapped through `pose` (rotation then translation). The winding
    /// is unchanged, since a rigid motion keeps orientation.
    ///
    /// A non-finite pose gives non-finite positions, which [`TriMesh::validate`] reports.
    pub fn transformed(&self, pose: &Pose) -> TriMesh {
        TriMesh {
            positions: self
                .positions
                .iter()
                .map(|&p| pose.transform_point(p))
                .collect(),
            triangles: self.triangles.clone(),
        }
    }

    /// A copy moved by `offset` (m).
    ///
    /// A non-finite offset gives non-finite positions, which [`TriMesh::validate`] reports.
    pub fn translated(&self, offset: Vector) -> TriMesh {
        TriMesh {
            positions: self.positions.iter().map(|&p| p + offset).collect(),
            triangles: self.triangles.clone(),
        }
    }

    /// A copy scaled component-wise by `scale` about the origin (dimensionless factors per
    /// axis). A negative number of negative factors (a mirror) reverses the winding so that the
    /// triangles still face outward.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] (`name: "scale"`) when a factor is zero or not finite;
    /// [`PliantError::Degenerate`] if a triangle becomes degenerate (a very anisotropic scale of
    /// a thin triangle).
    pub fn scaled(&self, scale: Vector) -> Result<TriMesh> {
        for s in [scale.x, scale.y, scale.z] {
            crate::error::check_param("scale", s, "finite and non-zero per axis", |s| s != 0.0)?;
        }
        let mirror = scale.x * scale.y * scale.z < 0.0;
        let positions = self.positions.iter().map(|&p| p * scale).collect();
        let triangles = if mirror {
            self.triangles.iter().map(|&[a, b, c]| [a, c, b]).collect()
        } else {
            self.triangles.clone()
        };
        TriMesh::new(positions, triangles)
    }

    /// The axis-aligned bounding box `(min, max)` of all vertices (m).
    pub fn aabb(&self) -> (Vector, Vector) {
        aabb_of(&self.positions)
    }

    /// Area-weighted vertex normals (unit length; zero for a vertex no triangle uses).
    ///
    /// Each vertex sums the un-normalised normals `(b - a) x (c - a)` of its triangles, so large
    /// triangles weigh more, then the sum is normalised.
    pub fn vertex_normals(&self) -> Vec<Vector> {
        let mut normals = vec![Vector::ZERO; self.positions.len()];
        for t in &self.triangles {
            let [a, b, c] = [
                self.positions[t[0] as usize],
                self.positions[t[1] as usize],
                self.positions[t[2] as usize],
            ];
            let n = (b - a).cross(c - a);
            for &v in t {
                normals[v as usize] += n;
            }
        }
        for n in &mut normals {
            *n = n.normalize_or_zero();
        }
        normals
    }

    /// Total surface area (m²).
    pub fn surface_area(&self) -> Real {
        let mut area = 0.0f64;
        for t in &self.triangles {
            area += triangle_area64(
                self.positions[t[0] as usize],
                self.positions[t[1] as usize],
                self.positions[t[2] as usize],
            );
        }
        area as Real
    }

    /// Every undirected edge once, as `[lo, hi]` with `lo < hi`, sorted lexicographically.
    ///
    /// The order depends only on the topology, so springs built from it are deterministic.
    pub fn unique_edges(&self) -> Vec<[u32; 2]> {
        let mut edges: Vec<[u32; 2]> = Vec::with_capacity(self.triangles.len() * 3);
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                edges.push([a.min(b), a.max(b)]);
            }
        }
        edges.sort_unstable();
        edges.dedup();
        edges
    }

    /// A rapier collider with this mesh as a triangle-mesh shape, with
    /// `TriMeshFlags::ORIENTED | TriMeshFlags::FIX_INTERNAL_EDGES`: pseudo-normals are computed,
    /// so signed distances and inside tests are right for a closed outward mesh, and contacts
    /// do not catch on internal edges. Vertices are in the collider's local frame.
    ///
    /// # Errors
    /// The mesh builder's errors, translated: [`PliantError::Empty`],
    /// [`PliantError::Degenerate`] for a triangle that repeats a vertex after duplicate
    /// vertices are merged, [`PliantError::NotClosed`] for two neighbours with opposite winding.
    pub fn to_rapier_trimesh_collider(&self) -> Result<ColliderBuilder> {
        ColliderBuilder::trimesh_with_flags(
            self.positions.clone(),
            self.triangles.clone(),
            TriMeshFlags::ORIENTED | TriMeshFlags::FIX_INTERNAL_EDGES,
        )
        .map_err(from_trimesh_builder_error)
    }

    /// A rapier collider with the convex hull of the vertices, or `None` when the hull cannot
    /// be computed (for example all vertices coplanar).
    pub fn to_convex_hull_collider(&self) -> Option<ColliderBuilder> {
        ColliderBuilder::convex_hull(&self.positions)
    }
}

/// Bounding box of a point list; `(ZERO, ZERO)` for an empty list.
pub(crate) fn aabb_of(points: &[Vector]) -> (Vector, Vector) {
    if points.is_empty() {
        return (Vector::ZERO, Vector::ZERO);
    }
    let mut lo = Vector::splat(Real::INFINITY);
    let mut hi = Vector::splat(Real::NEG_INFINITY);
    for &p in points {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    (lo, hi)
}

fn to64(v: Vector) -> [f64; 3] {
    [v.x as f64, v.y as f64, v.z as f64]
}

fn triangle_area64(a: Vector, b: Vector, c: Vector) -> f64 {
    let (a, b, c) = (to64(a), to64(b), to64(c));
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
}

/// The checks every indexed mesh starts with: a non-empty vertex list and element list (named
/// `lists` in the [`PliantError::Empty`] errors), finite vertices, and element indices in range
/// (`element` names the element in [`PliantError::BadIndex`]). The lowest offending index is
/// reported.
pub(crate) fn check_indexed<const N: usize>(
    positions: &[Vector],
    elements: &[[u32; N]],
    lists: [&'static str; 2],
    element: &'static str,
) -> Result<()> {
    if positions.is_empty() {
        return Err(PliantError::Empty { what: lists[0] });
    }
    if elements.is_empty() {
        return Err(PliantError::Empty { what: lists[1] });
    }
    if let Some(index) = positions.iter().position(|&p| !is_finite(p)) {
        return Err(PliantError::NonFinite {
            what: "vertex",
            index,
        });
    }
    let count = positions.len();
    for (index, t) in elements.iter().enumerate() {
        if let Some(&v) = t.iter().find(|&&v| v as usize >= count) {
            return Err(PliantError::BadIndex {
                element,
                index,
                vertex: v as usize,
                count,
            });
        }
    }
    Ok(())
}

fn validate(positions: &[Vector], triangles: &[[u32; 3]]) -> Result<()> {
    check_indexed(
        positions,
        triangles,
        ["triangle mesh vertex list", "triangle mesh triangle list"],
        "triangle",
    )?;
    let (lo, hi) = aabb_of(positions);
    // In f64: the extent of coordinates near f32::MAX overflows in f32.
    let diag = (hi.as_dvec3() - lo.as_dvec3()).length();
    let min_area = DEGENERATE_AREA_RATIO * diag * diag;
    for (index, t) in triangles.iter().enumerate() {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            return Err(PliantError::Degenerate {
                element: "triangle",
                index,
                reason: "repeated vertex",
            });
        }
        let area = triangle_area64(
            positions[t[0] as usize],
            positions[t[1] as usize],
            positions[t[2] as usize],
        );
        if area <= min_area {
            return Err(PliantError::Degenerate {
                element: "triangle",
                index,
                reason: "zero area",
            });
        }
    }
    Ok(())
}

fn from_trimesh_builder_error(e: TriMeshBuilderError) -> PliantError {
    match e {
        TriMeshBuilderError::EmptyIndices => PliantError::Empty {
            what: "triangle mesh triangle list",
        },
        TriMeshBuilderError::TopologyError(TopologyError::BadTriangle(i)) => {
            PliantError::Degenerate {
                element: "triangle",
                index: i as usize,
                reason: "repeated vertex after merging duplicate vertices",
            }
        }
        TriMeshBuilderError::TopologyError(TopologyError::BadAdjacentTrianglesOrientation {
            edge,
            ..
        }) => PliantError::NotClosed(edge.0, edge.1),
    }
}

#[cfg(test)]
mod tests;
