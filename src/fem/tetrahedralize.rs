//! Tetrahedralisation of a closed triangle surface on a regular grid.
//!
//! 1. The surface's bounding box is covered by cubic cells of side `cell_size`.
//! 2. A cell is kept when its centre is inside the surface (parry's inside test on a triangle
//!    mesh with `TriMeshFlags::ORIENTED`: angle-weighted pseudo-normals, exact for a closed,
//!    outward mesh).
//! 3. Each kept cell becomes six tets, split exactly like [`TetMesh::cuboid`]'s, so neighbours
//!    share faces.
//! 4. The boundary vertices of the result are snapped towards the closest point of the surface
//!    (at most half a cell away), each move halved up to three times while it would shrink one
//!    of the vertex's tets below a fifth of its volume, and skipped if it still does.
//!
//! The result follows the surface to about half a cell (the staircase of step 2 smoothed by
//! step 4); features thinner than a cell are lost. Cost: one inside test per cell, one
//! projection per boundary vertex.

use std::collections::HashMap;

use rapier3d::geometry::TriMeshFlags;
use rapier3d::parry::query::PointQuery;
use rapier3d::parry::shape::TriMesh as ParryTriMesh;

use super::generators::prisms_to_tets;
use super::kernel::signed_volume;
use super::tet_mesh::TetMesh;
use crate::error::{check_param, PliantError, Result};
use crate::math::{Real, Vector};
use crate::mesh::TriMesh;

/// Largest number of grid cells [`TetMesh::from_closed_surface`] accepts.
pub const MAX_TETRAHEDRALIZE_CELLS: usize = 4_000_000;

impl TetMesh {
    /// Tets filling the closed surface `surface`, on a grid of cubes of side `cell_size` (m).
    /// Any closed OBJ ([`TriMesh::load_obj`]) becomes a soft body this way.
    ///
    /// 1. The surface's bounding box is covered by cubic cells of side `cell_size`.
    /// 2. A cell is kept when its centre is inside the surface (parry's inside test on a
    ///    triangle mesh with `TriMeshFlags::ORIENTED`: angle-weighted pseudo-normals, exact for a
    ///    closed, outward mesh).
    /// 3. Each kept cell becomes six tets, split like [`TetMesh::cuboid`]'s, so neighbours share
    ///    faces exactly.
    /// 4. The boundary vertices are snapped towards the closest surface point (at most half a
    ///    cell away), each move halved up to three times while it would shrink one of the
    ///    vertex's tets below a fifth of its volume, and skipped if it still does.
    ///
    /// The result follows the surface to about half a cell; features thinner than a cell are
    /// lost. Cost: one inside test per cell, one projection per boundary vertex.
    ///
    /// # Errors
    /// - [`PliantError::BadParameter`] (`"cell_size"`) for a non-positive size or one giving
    ///   more than [`MAX_TETRAHEDRALIZE_CELLS`] cells;
    /// - [`PliantError::NotClosed`] when the surface is not closed and consistently wound;
    /// - [`PliantError::Degenerate`] (`"triangle mesh"`, "inside out: ...") when it is wound
    ///   inside out (negative enclosed volume), or encloses no volume;
    /// - [`PliantError::Empty`] when no cell centre is inside (the cell is too coarse).
    pub fn from_closed_surface(surface: &TriMesh, cell_size: Real) -> Result<TetMesh> {
        check_param("cell_size", cell_size, "finite and > 0 (m)", |h| h > 0.0)?;
        surface.is_closed()?;
        // An inside-out surface (closed, consistently wound the wrong way) contains no cell
        // centre: say so rather than "use smaller cells".
        surface.mass_properties(1.0)?;
        let (lo, hi) = surface.aabb();
        let dims = ((hi - lo) / cell_size).ceil().max(Vector::ONE);
        let n = [dims.x as usize, dims.y as usize, dims.z as usize];
        if (n[0] as f64) * (n[1] as f64) * (n[2] as f64) > MAX_TETRAHEDRALIZE_CELLS as f64 {
            return Err(PliantError::BadParameter {
                name: "cell_size",
                value: cell_size,
                expected: "large enough for at most 4e6 grid cells",
            });
        }
        // Centre the grid on the box.
        let origin = (lo + hi) * 0.5
            - Vector::new(n[0] as Real, n[1] as Real, n[2] as Real) * (0.5 * cell_size);
        let shape = ParryTriMesh::with_flags(
            surface.positions().to_vec(),
            surface.triangles().to_vec(),
            TriMeshFlags::ORIENTED,
        )
        .map_err(|_| PliantError::NotClosed(0, 0))?;
        let grid_point = |i: usize, j: usize, k: usize| {
            origin + Vector::new(i as Real, j as Real, k as Real) * cell_size
        };
        let mut index: HashMap<(usize, usize, usize), u32> = HashMap::new();
        let mut positions: Vec<Vector> = Vec::new();
        let mut vertex = |g: (usize, usize, usize), positions: &mut Vec<Vector>| -> u32 {
            *index.entry(g).or_insert_with(|| {
                positions.push(grid_point(g.0, g.1, g.2));
                (positions.len() - 1) as u32
            })
        };
        let mut prisms = Vec::new();
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    let c = grid_point(i, j, k) + Vector::splat(0.5 * cell_size);
                    if !shape.contains_local_point(c) {
                        continue;
                    }
                    for [a, b, cc] in [
                        [(i, k), (i + 1, k), (i + 1, k + 1)],
                        [(i, k), (i + 1, k + 1), (i, k + 1)],
                    ] {
                        prisms.push([
                            vertex((a.0, j, a.1), &mut positions),
                            vertex((b.0, j, b.1), &mut positions),
                            vertex((cc.0, j, cc.1), &mut positions),
                            vertex((a.0, j + 1, a.1), &mut positions),
                            vertex((b.0, j + 1, b.1), &mut positions),
                            vertex((cc.0, j + 1, cc.1), &mut positions),
                        ]);
                    }
                }
            }
        }
        if prisms.is_empty() {
            return Err(PliantError::Empty {
                what: "tetrahedralisation (no cell centre inside the surface; use smaller cells)",
            });
        }
        // Grid-index order is not the insertion order: the prism split's "smallest index" rule
        // only needs one global numbering, which `positions` is.
        let tets = prisms_to_tets(&prisms);
        let mesh = TetMesh::new(positions, tets)?;
        Ok(snap_to_surface(mesh, &shape, cell_size))
    }
}

fn snap_to_surface(mesh: TetMesh, shape: &ParryTriMesh, cell_size: Real) -> TetMesh {
    let mut positions = mesh.positions().to_vec();
    let tets = mesh.tets().to_vec();
    let mut incident: Vec<Vec<u32>> = vec![Vec::new(); positions.len()];
    for (t, tet) in tets.iter().enumerate() {
        for &v in tet {
            incident[v as usize].push(t as u32);
        }
    }
    let rest: Vec<Real> = tets
        .iter()
        .map(|t| signed_volume(t.map(|v| positions[v as usize])))
        .collect();
    let mut boundary: Vec<u32> = mesh.boundary_triangles().into_iter().flatten().collect();
    boundary.sort_unstable();
    boundary.dedup();
    for v in boundary {
        let p = positions[v as usize];
        let target = shape.project_local_point(p, false).point;
        let mut step = target - p;
        if step.length() > 0.5 * cell_size {
            continue;
        }
        for _ in 0..4 {
            positions[v as usize] = p + step;
            let ok = incident[v as usize].iter().all(|&t| {
                let x = tets[t as usize].map(|w| positions[w as usize]);
                signed_volume(x) > 0.2 * rest[t as usize]
            });
            if ok {
                break;
            }
            positions[v as usize] = p;
            step *= 0.5;
        }
    }
    TetMesh::new(positions, tets).expect("snapping keeps every tet above a fifth of its volume")
}
