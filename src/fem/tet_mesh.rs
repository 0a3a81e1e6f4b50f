//! Tetrahedral meshes: validation (reorientation of inverted tets, typed errors for bad ones),
//! the boundary surface, copies and measures. The generators are in `generators.rs`.

use super::kernel::TetRest;
use crate::error::{PliantError, Result};
use crate::math::{Pose, Real, Vector};
use crate::mesh::{check_indexed, TriMesh};

/// A tet is rejected as having zero volume when `|det(D_m)|` is at most this times the cube of
/// its longest edge (computed in `f64`). A regular tet has `det / L³ = 0.118`; a sliver of
/// thickness `t` times its edge has about `t`, so slivers down to `t ~ 1e-6` are accepted.
pub const DEGENERATE_VOLUME_RATIO: f64 = 1.0e-7;

/// The four outward faces of a positively oriented tet `[0, 1, 2, 3]`, counter-clockwise seen
/// from outside.
pub const TET_FACES: [[usize; 3]; 4] = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];

/// A validated tetrahedral mesh: vertex positions and positively oriented tets
/// (`det[x1 - x0, x2 - x0, x3 - x0] > 0`).
///
/// [`TetMesh::new`] checks the input and fixes orientation: a tet given with negative volume is
/// reoriented (two corners swapped) and counted in [`TetMesh::reoriented`].
#[derive(Clone, Debug, PartialEq)]
pub struct TetMesh {
    positions: Vec<Vector>,
    tets: Vec<[u32; 4]>,
    reoriented: usize,
}

impl TetMesh {
    /// Validates and builds a mesh.
    ///
    /// - `positions`: vertex positions (m). Vertices no tet uses are allowed here (a file may
    ///   have them); [`TetMesh::compacted`] drops them, and [`super::FemBody`] requires it.
    /// - `tets`: four vertex indices per tet, either orientation.
    ///
    /// # Errors
    /// - [`PliantError::Empty`] without vertices or tets;
    /// - [`PliantError::NonFinite`] (`what: "vertex"`) for a NaN or infinite coordinate;
    /// - [`PliantError::BadIndex`] (`element: "tetrahedron"`) for an index out of range;
    /// - [`PliantError::Degenerate`] (`element: "tetrahedron"`) for a repeated vertex or a zero
    ///   volume (see [`DEGENERATE_VOLUME_RATIO`]).
    ///
    /// The lowest offending index is reported.
    pub fn new(positions: Vec<Vector>, mut tets: Vec<[u32; 4]>) -> Result<TetMesh> {
        check_indexed(
            &positions,
            &tets,
            ["tet mesh vertex list", "tet mesh tet list"],
            "tetrahedron",
        )?;
        let mut reoriented = 0;
        for (index, t) in tets.iter_mut().enumerate() {
            for a in 0..4 {
                for b in a + 1..4 {
                    if t[a] == t[b] {
                        return Err(PliantError::Degenerate {
                            element: "tetrahedron",
                            index,
                            reason: "repeated vertex",
                        });
                    }
                }
            }
            let x = t.map(|v| positions[v as usize].as_dvec3());
            let (e1, e2, e3) = (x[1] - x[0], x[2] - x[0], x[3] - x[0]);
            let det = e1.dot(e2.cross(e3));
            let mut longest: f64 = 0.0;
            for a in 0..4 {
                for b in a + 1..4 {
                    longest = longest.max((x[a] - x[b]).length());
                }
            }
            if det.abs() <= DEGENERATE_VOLUME_RATIO * longest.powi(3) {
                return Err(PliantError::Degenerate {
                    element: "tetrahedron",
                    index,
                    reason: "zero volume",
                });
            }
            if det < 0.0 {
                t.swap(2, 3);
                reoriented += 1;
            }
        }
        Ok(TetMesh {
            positions,
            tets,
            reoriented,
        })
    }

    /// Vertex positions (m).
    pub fn positions(&self) -> &[Vector] {
        &self.positions
    }

    /// Tets, positively oriented.
    pub fn tets(&self) -> &[[u32; 4]] {
        &self.tets
    }

    /// Number of vertices.
    pub fn num_vertices(&self) -> usize {
        self.positions.len()
    }

    /// Number of tets.
    pub fn num_tets(&self) -> usize {
        self.tets.len()
    }

    /// How many tets [`TetMesh::new`] found with negative volume and reoriented.
    pub fn reoriented(&self) -> usize {
        self.reoriented
    }

    /// The corner positions of tet `i`.
    ///
    /// # Panics
    /// When `i >= self.num_tets()`.
    pub fn tet_positions(&self, i: usize) -> [Vector; 4] {
        self.tets[i].map(|v| self.positions[v as usize])
    }

    /// Rest data of every tet. Every tet of a validated mesh has a positive volume in `f64`;
    /// in `f32` a tet at the edge of [`DEGENERATE_VOLUME_RATIO`] could round to zero, which is
    /// reported as [`PliantError::Degenerate`].
    ///
    /// # Errors
    /// [`PliantError::Degenerate`] as described.
    pub fn rest_data(&self) -> Result<Vec<TetRest>> {
        (0..self.tets.len())
            .map(|i| {
                TetRest::new(self.tet_positions(i)).ok_or(PliantError::Degenerate {
                    element: "tetrahedron",
                    index: i,
                    reason: "zero volume in f32",
                })
            })
            .collect()
    }

    /// Total volume (m³), summed in `f64`.
    pub fn volume(&self) -> Real {
        volume_of(&self.positions, &self.tets)
    }

    /// Which vertices at least one tet uses.
    pub fn used_vertices(&self) -> Vec<bool> {
        let mut used = vec![false; self.positions.len()];
        for t in &self.tets {
            for &v in t {
                used[v as usize] = true;
            }
        }
        used
    }

    /// A copy without the vertices no tet uses, the others renumbered in increasing order.
    pub fn compacted(&self) -> TetMesh {
        let used = self.used_vertices();
        let mut map = vec![u32::MAX; self.positions.len()];
        let mut positions = Vec::new();
        for (i, &u) in used.iter().enumerate() {
            if u {
                map[i] = positions.len() as u32;
                positions.push(self.positions[i]);
            }
        }
        TetMesh {
            positions,
            tets: self
                .tets
                .iter()
                .map(|t| t.map(|v| map[v as usize]))
                .collect(),
            reoriented: self.reoriented,
        }
    }

    /// Axis-aligned bounding box `(min, max)` of the vertices (m).
    pub fn aabb(&self) -> (Vector, Vector) {
        crate::mesh::aabb_of(&self.positions)
    }

    /// The boundary: every tet face no other tet shares, counter-clockwise seen from outside,
    /// as indices into [`TetMesh::positions`]. Sorted by the faces' vertex indices, so the order
    /// depends only on the topology.
    pub fn boundary_triangles(&self) -> Vec<[u32; 3]> {
        boundary_of(&self.tets)
    }

    /// The boundary as a [`TriMesh`] of its own (only the boundary vertices, renumbered in
    /// increasing order of their index in this mesh), with the map from its vertices back to
    /// this mesh's.
    ///
    /// # Errors
    /// [`TriMesh::new`]'s errors (a degenerate boundary triangle).
    pub fn surface(&self) -> Result<(TriMesh, Vec<u32>)> {
        let (back, triangles) = compact_surface(&self.boundary_triangles(), self.positions.len());
        let positions = back.iter().map(|&v| self.positions[v as usize]).collect();
        Ok((TriMesh::new(positions, triangles)?, back))
    }

    /// A copy with every vertex mapped through `pose`.
    pub fn transformed(&self, pose: &Pose) -> TetMesh {
        TetMesh {
            positions: self
                .positions
                .iter()
                .map(|&p| pose.transform_point(p))
                .collect(),
            tets: self.tets.clone(),
            reoriented: self.reoriented,
        }
    }

    /// A copy moved by `offset` (m).
    pub fn translated(&self, offset: Vector) -> TetMesh {
        TetMesh {
            positions: self.positions.iter().map(|&p| p + offset).collect(),
            tets: self.tets.clone(),
            reoriented: self.reoriented,
        }
    }

    /// A copy with every vertex mapped through `f` and validated again; tets that `f` turns
    /// inside out (a mirror, or a swap of two axes as in the classic house file) are reoriented.
    ///
    /// # Errors
    /// [`TetMesh::new`]'s errors.
    pub fn map_positions(&self, f: impl Fn(Vector) -> Vector) -> Result<TetMesh> {
        TetMesh::new(
            self.positions.iter().map(|&p| f(p)).collect(),
            self.tets.clone(),
        )
    }

    /// The shortest edge of any tet (m).
    pub fn min_edge_length(&self) -> Real {
        let mut best = Real::INFINITY;
        for i in 0..self.tets.len() {
            let x = self.tet_positions(i);
            for a in 0..4 {
                for b in a + 1..4 {
                    best = best.min((x[a] - x[b]).length());
                }
            }
        }
        best
    }
}

/// Total volume of `tets` over `positions`, summed in `f64` (m³).
pub(crate) fn volume_of(positions: &[Vector], tets: &[[u32; 4]]) -> Real {
    let mut v = 0.0f64;
    for t in tets {
        let x = t.map(|i| positions[i as usize].as_dvec3());
        v += (x[1] - x[0]).dot((x[2] - x[0]).cross(x[3] - x[0])) / 6.0;
    }
    v as Real
}

/// The faces of `tets` (assumed positively oriented) that only one tet has, outward.
pub(crate) fn boundary_of(tets: &[[u32; 4]]) -> Vec<[u32; 3]> {
    let mut faces: Vec<([u32; 3], [u32; 3])> = Vec::with_capacity(tets.len() * 4);
    for t in tets {
        for f in TET_FACES {
            let face = [t[f[0]], t[f[1]], t[f[2]]];
            let mut key = face;
            key.sort_unstable();
            faces.push((key, face));
        }
    }
    faces.sort_unstable();
    let mut out = Vec::new();
    let mut i = 0;
    while i < faces.len() {
        let mut j = i + 1;
        while j < faces.len() && faces[j].0 == faces[i].0 {
            j += 1;
        }
        if j - i == 1 {
            out.push(faces[i].1);
        }
        i = j;
    }
    out
}

/// The vertices of `triangles` (indices below `n`) in increasing order, and the triangles
/// renumbered into that list.
pub(crate) fn compact_surface(triangles: &[[u32; 3]], n: usize) -> (Vec<u32>, Vec<[u32; 3]>) {
    let mut vertices: Vec<u32> = triangles.iter().flatten().copied().collect();
    vertices.sort_unstable();
    vertices.dedup();
    let mut map = vec![u32::MAX; n];
    for (k, &v) in vertices.iter().enumerate() {
        map[v as usize] = k as u32;
    }
    let renumbered = triangles
        .iter()
        .map(|t| t.map(|v| map[v as usize]))
        .collect();
    (vertices, renumbered)
}
