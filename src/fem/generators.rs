//! Tet-mesh generators: a box ([`TetMesh::cuboid`]) and the classic house
//! ([`TetMesh::house`]), both from triangular prisms split into conforming tets.

use super::tet_mesh::TetMesh;
#[cfg(doc)]
use crate::error::PliantError;
use crate::error::{check_param, Result};
use crate::math::{Real, Vector};

impl TetMesh {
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
            push_box_layer(&mut prisms, nx, ny, k);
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
            push_box_layer(&mut prisms, nx, ny, k);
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

/// Pushes the prisms of layer `k` of a box grid of `nx x ny x nz` cells whose vertex
/// `i + (nx + 1)(j + (ny + 1) k)` sits at grid point `(i, j, k)`: each cell's xz square split
/// along its (i, k)-(i+1, k+1) diagonal, extruded in y.
fn push_box_layer(prisms: &mut Vec<[u32; 6]>, nx: usize, ny: usize, k: usize) {
    let idx = |i: usize, j: usize, k: usize| (i + (nx + 1) * (j + (ny + 1) * k)) as u32;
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
