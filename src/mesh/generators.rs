//! Procedural closed meshes: boxes, subdivided boxes, icospheres and an asymmetric test body.
//! And one open mesh: the rectangular grid of a cloth ([`TriMesh::grid`]).

use std::collections::HashMap;

use super::{MeshMassProperties, TriMesh};
use crate::error::{check_param, PliantError, Result};
use crate::math::{Matrix, Real, Vector};

/// Largest `n` accepted by [`TriMesh::cuboid_subdivided`] (12 n² triangles).
pub const MAX_CUBOID_SUBDIVISIONS: u32 = 1024;

/// Largest `subdivisions` accepted by [`TriMesh::icosphere`] (20 * 4^s triangles).
pub const MAX_ICOSPHERE_SUBDIVISIONS: u32 = 8;

/// The most vertices [`TriMesh::grid`] makes: `2^22` (4 194 304, a 2048 x 2048 grid, about
/// 48 MB of positions). Larger requests are a typed error, not an allocation failure.
pub const MAX_GRID_VERTICES: u64 = 1 << 22;

/// Grid lines of the asymmetric body along x, y and z (m), before centring.
const BODY_XS: [f64; 3] = [0.0, 0.2, 0.5];
const BODY_YS: [f64; 4] = [0.0, 0.15, 0.3, 0.4];
const BODY_ZS: [f64; 3] = [0.0, 0.3, 0.42];
/// Filled cells `(ix, iy, iz)` of that grid.
const BODY_CELLS: [[usize; 3]; 5] = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 2, 0], [0, 1, 1]];
/// The body is shifted by minus this (its bounding-box centre) so the box is centred at 0.
const BODY_CENTER: [f64; 3] = [0.25, 0.2, 0.21];

impl TriMesh {
    /// Builds a mesh the caller knows to be valid (generators), checking only in debug builds.
    fn from_valid_parts(positions: Vec<Vector>, triangles: Vec<[u32; 3]>) -> TriMesh {
        let mesh = TriMesh {
            positions,
            triangles,
        };
        debug_assert_eq!(mesh.validate(), Ok(()));
        mesh
    }

    /// A closed box centred at the origin: 8 vertices, 12 triangles.
    ///
    /// - `half_extents`: half the side lengths along x, y, z (m), each finite and `> 0`.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] (`name: "half_extents"`) for a non-positive or non-finite
    /// component.
    pub fn cuboid(half_extents: Vector) -> Result<TriMesh> {
        Self::cuboid_subdivided(half_extents, 1)
    }

    /// A closed box centred at the origin whose every face is an `n` x `n` grid of quads (two
    /// triangles each), with the vertices on the box's edges shared by the adjacent faces so
    /// the mesh is closed: `6 n² + 2` vertices, `12 n²` triangles.
    ///
    /// - `half_extents`: half the side lengths (m), each finite and `> 0`.
    /// - `n`: quads per face edge, `1..=`[`MAX_CUBOID_SUBDIVISIONS`]; `1` is [`TriMesh::cuboid`].
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] for a bad half extent (`"half_extents"`) or `n`
    /// (`"n"`).
    pub fn cuboid_subdivided(half_extents: Vector, n: u32) -> Result<TriMesh> {
        for h in half_extents.to_array() {
            check_param("half_extents", h, "finite and > 0 (m)", |h| h > 0.0)?;
        }
        if n == 0 || n > MAX_CUBOID_SUBDIVISIONS {
            return Err(PliantError::BadParameter {
                name: "n",
                value: n as Real,
                expected: "1..=1024 quads per face edge",
            });
        }
        let h = half_extents.to_array();
        let nf = n as f64;
        let mut positions = Vec::with_capacity(6 * (n as usize).pow(2) + 2);
        let mut index: HashMap<[u32; 3], u32> = HashMap::new();
        let mut vertex = |l: [u32; 3], positions: &mut Vec<Vector>| -> u32 {
            *index.entry(l).or_insert_with(|| {
                let c = |k: usize| (h[k] as f64 * (2.0 * l[k] as f64 / nf - 1.0)) as Real;
                positions.push(Vector::new(c(0), c(1), c(2)));
                (positions.len() - 1) as u32
            })
        };
        let mut triangles = Vec::with_capacity(12 * (n as usize).pow(2));
        for axis in 0..3 {
            for side in [0, n] {
                // (e_u x e_v) = +e_axis for the cyclic pair; swap for the negative side.
                let (mut u, mut v) = ((axis + 1) % 3, (axis + 2) % 3);
                if side == 0 {
                    std::mem::swap(&mut u, &mut v);
                }
                let corner = |pu: u32, pv: u32| {
                    let mut l = [0u32; 3];
                    l[axis] = side;
                    l[u] = pu;
                    l[v] = pv;
                    l
                };
                for iu in 0..n {
                    for iv in 0..n {
                        let p00 = vertex(corner(iu, iv), &mut positions);
                        let p10 = vertex(corner(iu + 1, iv), &mut positions);
                        let p11 = vertex(corner(iu + 1, iv + 1), &mut positions);
                        let p01 = vertex(corner(iu, iv + 1), &mut positions);
                        triangles.push([p00, p10, p11]);
                        triangles.push([p00, p11, p01]);
                    }
                }
            }
        }
        Ok(Self::from_valid_parts(positions, triangles))
    }

    /// A closed sphere centred at the origin: an icosahedron whose triangles are split into four
    /// `subdivisions` times, every vertex projected onto the sphere. `10 * 4^s + 2` vertices,
    /// `20 * 4^s` triangles. The polyhedron is inscribed, so its volume is slightly below the
    /// sphere's: 0.9 % low at `s = 3`, 0.2 % at `s = 4`, each step dividing the error by
    /// about four (the inertia error is about 1.7 times the volume error).
    ///
    /// - `radius`: sphere radius (m), finite and `> 0`.
    /// - `subdivisions`: `0..=`[`MAX_ICOSPHERE_SUBDIVISIONS`]; 0 is the icosahedron, 3 (1280
    ///   triangles) is a good default for drawing and contact.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] for a bad `radius` or `subdivisions`.
    pub fn icosphere(radius: Real, subdivisions: u32) -> Result<TriMesh> {
        check_param("radius", radius, "finite and > 0 (m)", |r| r > 0.0)?;
        if subdivisions > MAX_ICOSPHERE_SUBDIVISIONS {
            return Err(PliantError::BadParameter {
                name: "subdivisions",
                value: subdivisions as Real,
                expected: "0..=8",
            });
        }
        let phi = (1.0 + 5.0f64.sqrt()) / 2.0;
        let mut unit: Vec<[f64; 3]> = [
            [-1.0, phi, 0.0],
            [1.0, phi, 0.0],
            [-1.0, -phi, 0.0],
            [1.0, -phi, 0.0],
            [0.0, -1.0, phi],
            [0.0, 1.0, phi],
            [0.0, -1.0, -phi],
            [0.0, 1.0, -phi],
            [phi, 0.0, -1.0],
            [phi, 0.0, 1.0],
            [-phi, 0.0, -1.0],
            [-phi, 0.0, 1.0],
        ]
        .iter()
        .map(|&p| normalize64(p))
        .collect();
        let mut triangles: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..subdivisions {
            let mut midpoint: HashMap<(u32, u32), u32> = HashMap::new();
            let mut mid = |a: u32, b: u32, unit: &mut Vec<[f64; 3]>| -> u32 {
                *midpoint.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    let (pa, pb) = (unit[a as usize], unit[b as usize]);
                    unit.push(normalize64([pa[0] + pb[0], pa[1] + pb[1], pa[2] + pb[2]]));
                    (unit.len() - 1) as u32
                })
            };
            let mut next = Vec::with_capacity(triangles.len() * 4);
            for &[a, b, c] in &triangles {
                let ab = mid(a, b, &mut unit);
                let bc = mid(b, c, &mut unit);
                let ca = mid(c, a, &mut unit);
                next.push([a, ab, ca]);
                next.push([b, bc, ab]);
                next.push([c, ca, bc]);
                next.push([ab, bc, ca]);
            }
            triangles = next;
        }
        let r = radius as f64;
        let positions = unit
            .iter()
            .map(|p| Vector::new((p[0] * r) as Real, (p[1] * r) as Real, (p[2] * r) as Real))
            .collect();
        Ok(Self::from_valid_parts(positions, triangles))
    }

    /// A clearly asymmetric closed body about 0.5 m across, a stand-in for the classic "bunny"
    /// in throwing scenes whose mass properties are known in closed form
    /// ([`TriMesh::asymmetric_body_analytic`]).
    ///
    /// It is the union of three boxes, built as one closed manifold surface without internal
    /// faces: a base slab 0.5 x 0.15 x 0.3 m, a tower 0.2 x 0.25 x 0.3 m standing on one end of
    /// it, and a 0.2 x 0.15 x 0.12 m nose sticking out of the tower along +z. Its bounding box
    /// (0.5 x 0.4 x 0.42 m) is centred at the origin; its centre of mass is not, and its
    /// principal axes are not the coordinate axes.
    pub fn asymmetric_body() -> TriMesh {
        let filled = |c: [usize; 3]| BODY_CELLS.contains(&c);
        let dims = [BODY_XS.len() - 1, BODY_YS.len() - 1, BODY_ZS.len() - 1];
        let coord = |l: [usize; 3]| {
            Vector::new(
                (BODY_XS[l[0]] - BODY_CENTER[0]) as Real,
                (BODY_YS[l[1]] - BODY_CENTER[1]) as Real,
                (BODY_ZS[l[2]] - BODY_CENTER[2]) as Real,
            )
        };
        let mut positions = Vec::new();
        let mut index: HashMap<[usize; 3], u32> = HashMap::new();
        let mut vertex = |l: [usize; 3], positions: &mut Vec<Vector>| -> u32 {
            *index.entry(l).or_insert_with(|| {
                positions.push(coord(l));
                (positions.len() - 1) as u32
            })
        };
        let mut triangles = Vec::new();
        for &cell in &BODY_CELLS {
            for axis in 0..3 {
                for positive in [false, true] {
                    // The neighbour across this face; a face exists where it is empty.
                    let neighbour = if positive {
                        (cell[axis] + 1 < dims[axis]).then(|| {
                            let mut n = cell;
                            n[axis] += 1;
                            n
                        })
                    } else {
                        cell[axis].checked_sub(1).map(|i| {
                            let mut n = cell;
                            n[axis] = i;
                            n
                        })
                    };
                    if neighbour.is_some_and(filled) {
                        continue;
                    }
                    let (mut u, mut v) = ((axis + 1) % 3, (axis + 2) % 3);
                    if !positive {
                        std::mem::swap(&mut u, &mut v);
                    }
                    let corner = |du: usize, dv: usize| {
                        let mut l = cell;
                        l[axis] += positive as usize;
                        l[u] += du;
                        l[v] += dv;
                        l
                    };
                    let p00 = vertex(corner(0, 0), &mut positions);
                    let p10 = vertex(corner(1, 0), &mut positions);
                    let p11 = vertex(corner(1, 1), &mut positions);
                    let p01 = vertex(corner(0, 1), &mut positions);
                    triangles.push([p00, p10, p11]);
                    triangles.push([p00, p11, p01]);
                }
            }
        }
        Self::from_valid_parts(positions, triangles)
    }

    /// The exact mass properties of [`TriMesh::asymmetric_body`] at density 1 kg/m³, computed
    /// by hand from its three boxes (box inertia `m/12 (b² + c²)` etc., then the parallel-axis
    /// theorem), independently of the mesh integrator. Multiply `mass` and `inertia` by the
    /// density for other materials.
    pub fn asymmetric_body_analytic() -> MeshMassProperties {
        // (min corner, max corner) of each box, before centring.
        let boxes: [([f64; 3], [f64; 3]); 3] = [
            ([0.0, 0.0, 0.0], [0.5, 0.15, 0.3]),  // base slab
            ([0.0, 0.15, 0.0], [0.2, 0.4, 0.3]),  // tower
            ([0.0, 0.15, 0.3], [0.2, 0.3, 0.42]), // nose
        ];
        let mut mass = 0.0;
        let mut moment = [0.0f64; 3];
        for (lo, hi) in &boxes {
            let m = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
            mass += m;
            for k in 0..3 {
                moment[k] += m * 0.5 * (lo[k] + hi[k]);
            }
        }
        let com = [moment[0] / mass, moment[1] / mass, moment[2] / mass];
        let mut inertia = [[0.0f64; 3]; 3];
        for (lo, hi) in &boxes {
            let e = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
            let m = e[0] * e[1] * e[2];
            let own = [
                m / 12.0 * (e[1] * e[1] + e[2] * e[2]),
                m / 12.0 * (e[0] * e[0] + e[2] * e[2]),
                m / 12.0 * (e[0] * e[0] + e[1] * e[1]),
            ];
            let d = [
                0.5 * (lo[0] + hi[0]) - com[0],
                0.5 * (lo[1] + hi[1]) - com[1],
                0.5 * (lo[2] + hi[2]) - com[2],
            ];
            let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            for i in 0..3 {
                for j in 0..3 {
                    let own_ij = if i == j { own[i] } else { 0.0 };
                    let shift = m * (if i == j { d2 } else { 0.0 } - d[i] * d[j]);
                    inertia[i][j] += own_ij + shift;
                }
            }
        }
        let col = |j: usize| {
            Vector::new(
                inertia[0][j] as Real,
                inertia[1][j] as Real,
                inertia[2][j] as Real,
            )
        };
        MeshMassProperties {
            volume: mass as Real,
            mass: mass as Real,
            center_of_mass: Vector::new(
                (com[0] - BODY_CENTER[0]) as Real,
                (com[1] - BODY_CENTER[1]) as Real,
                (com[2] - BODY_CENTER[2]) as Real,
            ),
            inertia: Matrix::from_cols(col(0), col(1), col(2)),
        }
    }
}

fn normalize64(p: [f64; 3]) -> [f64; 3] {
    let l = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    [p[0] / l, p[1] / l, p[2] / l]
}

impl TriMesh {
    /// An open rectangular grid of `nu x nv` vertices: vertex `r * nu + c` at
    /// `origin + c * du + r * dv` (m), two triangles per quad (diagonal from `(c, r)` to
    /// `(c + 1, r + 1)`), facing `dv x du`; `(nu - 1)(nv - 1) * 2` triangles.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] (`name: "grid size"`) for fewer than 2 vertices along
    /// either side or more than [`MAX_GRID_VERTICES`] in all; [`PliantError::NonFinite`] for a
    /// layout whose far corner is not finite; [`TriMesh::new`]'s errors (a degenerate layout).
    pub fn grid(origin: Vector, du: Vector, dv: Vector, nu: u32, nv: u32) -> Result<TriMesh> {
        if nu < 2 || nv < 2 {
            return Err(PliantError::BadParameter {
                name: "grid size",
                value: nu.min(nv) as Real,
                expected: "at least 2 x 2 vertices",
            });
        }
        let count = nu as u64 * nv as u64;
        if count > MAX_GRID_VERTICES {
            return Err(PliantError::BadParameter {
                name: "grid size",
                value: count as Real,
                expected: "at most MAX_GRID_VERTICES (2^22) vertices",
            });
        }
        let far = origin + du * (nu - 1) as Real + dv * (nv - 1) as Real;
        if !(origin.is_finite() && du.is_finite() && dv.is_finite() && far.is_finite()) {
            return Err(PliantError::NonFinite {
                what: "grid corner",
                index: 0,
            });
        }
        let mut positions = Vec::with_capacity((nu * nv) as usize);
        for r in 0..nv {
            for c in 0..nu {
                positions.push(origin + du * c as Real + dv * r as Real);
            }
        }
        let mut triangles = Vec::with_capacity(2 * ((nu - 1) * (nv - 1)) as usize);
        let id = |c: u32, r: u32| r * nu + c;
        for r in 0..nv - 1 {
            for c in 0..nu - 1 {
                let (p00, p10, p01, p11) = (id(c, r), id(c + 1, r), id(c, r + 1), id(c + 1, r + 1));
                // Normal (p01 - p00) x (p10 - p00) = dv x du.
                triangles.push([p00, p01, p11]);
                triangles.push([p00, p11, p10]);
            }
        }
        TriMesh::new(positions, triangles)
    }
}
