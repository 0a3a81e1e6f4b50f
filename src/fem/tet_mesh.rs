//! Tetrahedral meshes: validation (reorientation of inverted tets, typed errors for bad ones),
//! the boundary surface, and generators for a box and a house.

use super::kernel::TetRest;
use crate::error::{check_param, PliantError, Result};
use crate::math::{is_finite, Pose, Real, Vector};
use crate::mesh::TriMesh;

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
        if positions.is_empty() {
            return Err(PliantError::Empty {
                what: "tet mesh vertex list",
            });
        }
        if tets.is_empty() {
            return Err(PliantError::Empty {
                what: "tet mesh tet list",
            });
        }
        if let Some(index) = positions.iter().position(|&p| !is_finite(p)) {
            return Err(PliantError::NonFinite {
                what: "vertex",
                index,
            });
        }
        let count = positions.len();
        for (index, t) in tets.iter().enumerate() {
            if let Some(&v) = t.iter().find(|&&v| v as usize >= count) {
                return Err(PliantError::BadIndex {
                    element: "tetrahedron",
                    index,
                    vertex: v as usize,
                    count,
                });
            }
        }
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

    /// A box centred at the origin, `cells[0] x cells[1] x cells[2]` grid cells along x, y, z,
    /// six tets per cell (two triangular prisms, three tets each, split so that neighbouring
    /// cells share faces exactly).
    ///
    /// `(n_x + 1)(n_y + 1)(n_z + 1)` vertices, `6 n_x n_y n_z` tets; vertex
    /// `i + (n_x + 1)(j + (n_y + 1) k)` sits at grid point `(i, j, k)`.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] for a non-positive half extent or a zero cell count (or
    /// more than 256 per axis).
    pub fn cuboid(half_extents: Vector, cells: [u32; 3]) -> Result<TetMesh> {
        for h in half_extents.to_array() {
            check_param("half_extents", h, "finite and > 0 (m)", |h| h > 0.0)?;
        }
        for n in cells {
            check_param("cells", n as Real, "1..=256 per axis", |n| {
                (1.0..=256.0).contains(&n)
            })?;
        }
        let [nx, ny, nz] = cells.map(|n| n as usize);
        let idx = |i: usize, j: usize, k: usize| (i + (nx + 1) * (j + (ny + 1) * k)) as u32;
        let mut positions = Vec::with_capacity((nx + 1) * (ny + 1) * (nz + 1));
        for k in 0..=nz {
            for j in 0..=ny {
                for i in 0..=nx {
                    let t = Vector::new(
                        i as Real / nx as Real,
                        j as Real / ny as Real,
                        k as Real / nz as Real,
                    );
                    positions.push((t * 2.0 - Vector::ONE) * half_extents);
                }
            }
        }
        let mut prisms = Vec::with_capacity(2 * nx * ny * nz);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    // The xz square split along its (i, k)-(i+1, k+1) diagonal, extruded in y.
                    for [a, b, c] in [
                        [(i, k), (i + 1, k), (i + 1, k + 1)],
                        [(i, k), (i + 1, k + 1), (i, k + 1)],
                    ] {
                        prisms.push([
                            idx(a.0, j, a.1),
                            idx(b.0, j, b.1),
                            idx(c.0, j, c.1),
                            idx(a.0, j + 1, a.1),
                            idx(b.0, j + 1, b.1),
                            idx(c.0, j + 1, c.1),
                        ]);
                    }
                }
            }
        }
        TetMesh::new(positions, prisms_to_tets(&prisms))
    }

    /// The house of the classic "bouncy house" exercise, rebuilt procedurally: a box 3.6 m wide
    /// (x), 2.4 m tall (y) and 3.0 m deep (z) under a prism roof 1.8 m high whose ridge runs
    /// along z, bottom at `y = 0`, centred in x and z. 357 vertices, 1404 tets, volume
    /// 35.64 m³ (the classic file: 400 vertices, 1389 tets, about 35.0 m³).
    pub fn house() -> TetMesh {
        Self::house_with(Vector::new(3.6, 2.4, 3.0), 1.8, [6, 5, 6])
            .expect("the default house parameters are valid")
    }

    /// A house: a box `size` (m, width x height x depth) on the ground plane `y = 0`, centred in
    /// x and z, under a prism roof of height `roof` (m) with its ridge along z. `cells` are the
    /// grid cells of the box along x, y, z; `cells[0]` must be even (the ridge sits on a grid
    /// line) and the roof gets `cells[0] / 2` layers. Every face is shared exactly.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] for a non-positive size or roof, an odd or zero
    /// `cells[0]`, or a zero cell count.
    pub fn house_with(size: Vector, roof: Real, cells: [u32; 3]) -> Result<TetMesh> {
        for s in size.to_array() {
            check_param("size", s, "finite and > 0 (m)", |s| s > 0.0)?;
        }
        check_param("roof", roof, "finite and > 0 (m)", |r| r > 0.0)?;
        check_param("cells[0]", cells[0] as Real, "even, 2..=256", |n| {
            (2.0..=256.0).contains(&n) && (n as u32).is_multiple_of(2)
        })?;
        for n in &cells[1..] {
            check_param("cells", *n as Real, "1..=256 per axis", |n| {
                (1.0..=256.0).contains(&n)
            })?;
        }
        let [nx, ny, nz] = cells.map(|n| n as usize);
        let m = nx / 2;
        let (dx, dy, dz) = (
            size.x / nx as Real,
            size.y / ny as Real,
            size.z / nz as Real,
        );
        let x_of = |i: usize| -0.5 * size.x + i as Real * dx;
        let z_of = |k: usize| -0.5 * size.z + k as Real * dz;
        let idx = |i: usize, j: usize, k: usize| (i + (nx + 1) * (j + (ny + 1) * k)) as u32;
        let mut positions = Vec::new();
        for k in 0..=nz {
            for j in 0..=ny {
                for i in 0..=nx {
                    positions.push(Vector::new(x_of(i), j as Real * dy, z_of(k)));
                }
            }
        }
        let box_count = positions.len();
        // Roof rows r = 1..=m hold the grid columns r..=nx-r at height size.y + r * roof / m.
        let row_start = |r: usize| -> usize { (1..r).map(|q| nx + 1 - 2 * q).sum() };
        let per_plane: usize = (1..=m).map(|r| nx + 1 - 2 * r).sum();
        for k in 0..=nz {
            for r in 1..=m {
                for i in r..=nx - r {
                    positions.push(Vector::new(
                        x_of(i),
                        size.y + r as Real * roof / m as Real,
                        z_of(k),
                    ));
                }
            }
        }
        // Vertex at roof row r (0 = the box's top row), column i, plane k.
        let roof_idx = |r: usize, i: usize, k: usize| -> u32 {
            if r == 0 {
                idx(i, ny, k)
            } else {
                (box_count + k * per_plane + row_start(r) + (i - r)) as u32
            }
        };
        let mut prisms = Vec::new();
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    for [a, b, c] in [
                        [(i, k), (i + 1, k), (i + 1, k + 1)],
                        [(i, k), (i + 1, k + 1), (i, k + 1)],
                    ] {
                        prisms.push([
                            idx(a.0, j, a.1),
                            idx(b.0, j, b.1),
                            idx(c.0, j, c.1),
                            idx(a.0, j + 1, a.1),
                            idx(b.0, j + 1, b.1),
                            idx(c.0, j + 1, c.1),
                        ]);
                    }
                }
            }
            // The roof's cross-section triangles between rows r and r + 1, extruded in z.
            let mut section: Vec<[(usize, usize); 3]> = Vec::new();
            for r in 0..m {
                let (lo, hi) = (r, nx - r);
                section.push([(r, lo), (r, lo + 1), (r + 1, lo + 1)]);
                section.push([(r, hi - 1), (r, hi), (r + 1, hi - 1)]);
                for q in lo + 1..hi - 1 {
                    section.push([(r, q), (r, q + 1), (r + 1, q + 1)]);
                    section.push([(r, q), (r + 1, q + 1), (r + 1, q)]);
                }
            }
            for tri in section {
                let [a, b, c] = tri.map(|(r, i)| roof_idx(r, i, k));
                let [d, e, f] = tri.map(|(r, i)| roof_idx(r, i, k + 1));
                prisms.push([a, b, c, d, e, f]);
            }
        }
        TetMesh::new(positions, prisms_to_tets(&prisms))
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

/// Splits triangular prisms `[a, b, c, a', b', c']` (bottom triangle, then the top corners in
/// the same order) into three tets each. Every quadrilateral face is cut along the diagonal
/// through its smallest vertex index, so two prisms (or a prism and any other element split by
/// the same rule) sharing a quadrilateral cut it the same way and the mesh is conforming.
/// Orientation is left to [`TetMesh::new`].
pub(crate) fn prisms_to_tets(prisms: &[[u32; 6]]) -> Vec<[u32; 4]> {
    let mut out = Vec::with_capacity(prisms.len() * 3);
    for p in prisms {
        // Bring the smallest index to position 0 by a symmetry of the prism.
        let min_pos = (0..6).min_by_key(|&i| p[i]).expect("six corners");
        let flipped = if min_pos >= 3 {
            [p[3], p[4], p[5], p[0], p[1], p[2]]
        } else {
            *p
        };
        let r = min_pos % 3;
        let v = [
            flipped[r],
            flipped[(r + 1) % 3],
            flipped[(r + 2) % 3],
            flipped[3 + r],
            flipped[3 + (r + 1) % 3],
            flipped[3 + (r + 2) % 3],
        ];
        // Corner 0 is the smallest: the quads through it are cut at 0-4 and 0-5; the opposite
        // quad (1, 2, 5, 4) through its own smallest corner.
        out.push([v[0], v[3], v[4], v[5]]);
        let q_min = [v[1], v[2], v[4], v[5]].into_iter().min().expect("four");
        if q_min == v[1] || q_min == v[5] {
            out.push([v[0], v[1], v[2], v[5]]);
            out.push([v[0], v[1], v[5], v[4]]);
        } else {
            out.push([v[0], v[1], v[2], v[4]]);
            out.push([v[0], v[2], v[5], v[4]]);
        }
    }
    out
}
