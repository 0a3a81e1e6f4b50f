//! [`RenderMesh`]: what a renderer draws of a simulated triangle mesh: its vertices split where
//! texture coordinates differ (UV seams), each following one simulated vertex.
//!
//! A cloth or a shape-matching body simulates one vertex per point of the surface; an artist's
//! mesh has one vertex per (position, texture coordinate) pair. The render mesh keeps the
//! artist's triangles and texture coordinates and, for every render vertex, the simulated vertex
//! it follows, so each frame a renderer copies positions and normals through the map
//! ([`RenderMesh::positions_into`], [`RenderMesh::normals_into`]) into buffers it reuses.

use std::collections::HashMap;
use std::path::Path;

use super::{vertex_normals_into, TriMesh};
use crate::error::{PliantError, Result};
use crate::math::{Real, Vector};

/// A textured triangle mesh whose vertices follow the vertices of a simulated [`TriMesh`].
#[derive(Clone, Debug, PartialEq)]
pub struct RenderMesh {
    /// Texture coordinates `(u, v)` per render vertex (`(0, 0)` where the file gave none).
    pub uvs: Vec<[Real; 2]>,
    /// Triangles over the render vertices, wound as the file (or the grid) winds them.
    pub triangles: Vec<[u32; 3]>,
    /// For every render vertex, the simulated vertex it follows.
    pub simulated: Vec<u32>,
    /// For every vertex of the source (the OBJ file's `v` lines in order, or the grid's
    /// vertices), the simulated vertex it became, or `None` for a file vertex no face uses.
    pub from_source: Vec<Option<u32>>,
}

impl RenderMesh {
    /// The render mesh of [`TriMesh::grid`]`(.., nu, nv)`: the same vertices and triangles,
    /// with `u = c / (nu - 1)` along the first side and `v = r / (nv - 1)` along the second
    /// (vertex `r * nu + c`).
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] (`name: "grid size"`) for fewer than 2 vertices along
    /// either side, as [`TriMesh::grid`].
    pub fn grid(nu: u32, nv: u32) -> Result<RenderMesh> {
        // The same topology as the simulated grid (any valid layout gives it).
        let sim = TriMesh::grid(Vector::ZERO, Vector::X, Vector::Z, nu, nv)?;
        let n = (nu * nv) as usize;
        let uvs = (0..nv)
            .flat_map(|r| {
                (0..nu).map(move |c| [c as Real / (nu - 1) as Real, r as Real / (nv - 1) as Real])
            })
            .collect();
        Ok(RenderMesh {
            uvs,
            triangles: sim.triangles().to_vec(),
            simulated: (0..n as u32).collect(),
            from_source: (0..n as u32).map(Some).collect(),
        })
    }

    /// Number of render vertices.
    pub fn num_vertices(&self) -> usize {
        self.simulated.len()
    }

    /// The render vertices' positions, copied from the simulated ones, into `out` (its buffer
    /// reused).
    ///
    /// # Panics
    /// If `simulated` has fewer vertices than the mesh this render mesh was made for.
    pub fn positions_into(&self, simulated: &[Vector], out: &mut Vec<Vector>) {
        out.clear();
        out.extend(self.simulated.iter().map(|&i| simulated[i as usize]));
    }

    /// The render vertices' normals: area-weighted normals of the *simulated* mesh (so they are
    /// continuous across UV seams) copied through the map. `scratch` holds the simulated
    /// normals between calls; both buffers are reused.
    ///
    /// # Panics
    /// If `simulated` has fewer vertices than the mesh this render mesh was made for.
    pub fn normals_into(
        &self,
        simulated: &[Vector],
        simulated_triangles: &[[u32; 3]],
        scratch: &mut Vec<Vector>,
        out: &mut Vec<Vector>,
    ) {
        vertex_normals_into(simulated, simulated_triangles, scratch);
        self.positions_into(scratch, out);
    }
}

impl TriMesh {
    /// Loads an OBJ file as [`TriMesh::load_obj`] does (the simulated mesh, welded), and beside
    /// it the render mesh with the file's texture coordinates and its map from the file's
    /// vertices to the simulated ones.
    ///
    /// # Errors
    /// As [`TriMesh::load_obj`].
    pub fn load_obj_textured(path: impl AsRef<Path>) -> Result<(TriMesh, RenderMesh)> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| PliantError::Load {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let mesh = super::obj::parse_obj_at(&text, path)?;
        let render = render_mesh_of_obj(&text, &mesh, path)?;
        Ok((mesh, render))
    }

    /// [`TriMesh::load_obj_textured`] on the text of an OBJ file.
    ///
    /// # Errors
    /// As [`TriMesh::parse_obj`].
    pub fn parse_obj_textured(text: &str) -> Result<(TriMesh, RenderMesh)> {
        let path = Path::new("<obj>");
        let mesh = super::obj::parse_obj_at(text, path)?;
        let render = render_mesh_of_obj(text, &mesh, path)?;
        Ok((mesh, render))
    }
}

/// Builds the render mesh of an OBJ text whose simulated mesh (already parsed and validated,
/// so every index is in range) is `mesh`: render vertices are the distinct (position, texture
/// coordinate) pairs in order of first use; polygons are fans, as the simulated mesh's.
fn render_mesh_of_obj(text: &str, mesh: &TriMesh, path: &Path) -> Result<RenderMesh> {
    let err = |reason: String| PliantError::Load {
        path: path.to_path_buf(),
        reason,
    };
    // Simulated vertex of each coordinate (the loader welds bit-identical positions).
    let key = |v: Vector| (v + Vector::ZERO).to_array().map(f32::to_bits);
    let sim_of: HashMap<[u32; 3], u32> = mesh
        .positions()
        .iter()
        .enumerate()
        .map(|(i, &p)| (key(p), i as u32))
        .collect();
    let mut from_source: Vec<Option<u32>> = Vec::new();
    let mut uvs_file: Vec<[Real; 2]> = Vec::new();
    let mut pairs: HashMap<(u32, Option<u32>), u32> = HashMap::new();
    let mut render = RenderMesh {
        uvs: Vec::new(),
        triangles: Vec::new(),
        simulated: Vec::new(),
        from_source: Vec::new(),
    };
    for (line_no, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let c: Vec<Real> = words.take(3).filter_map(|w| w.parse().ok()).collect();
                let v = Vector::new(c[0], c[1], c[2]);
                from_source.push(sim_of.get(&key(v)).copied());
            }
            Some("vt") => {
                let c: Vec<Real> = words.take(2).filter_map(|w| w.parse().ok()).collect();
                uvs_file.push([c[0], c[1]]);
            }
            Some("f") => {
                let mut corners = Vec::new();
                for corner in words {
                    let mut parts = corner.split('/');
                    let index = |s: Option<&str>, count: usize| -> Option<usize> {
                        let x: isize = s.filter(|s| !s.is_empty())?.parse().ok()?;
                        Some(if x > 0 {
                            x as usize - 1
                        } else {
                            count - x.unsigned_abs()
                        })
                    };
                    let v = index(parts.next(), from_source.len()).ok_or_else(|| {
                        err(format!("line {}: bad face corner `{corner}`", line_no + 1))
                    })?;
                    let vt = index(parts.next(), uvs_file.len());
                    let sim = from_source[v].ok_or_else(|| {
                        err(format!(
                            "line {}: vertex {} is not in the simulated mesh",
                            line_no + 1,
                            v + 1
                        ))
                    })?;
                    let next = render.simulated.len() as u32;
                    let id = *pairs.entry((sim, vt.map(|t| t as u32))).or_insert_with(|| {
                        render.simulated.push(sim);
                        render.uvs.push(vt.map_or([0.0, 0.0], |t| uvs_file[t]));
                        next
                    });
                    corners.push(id);
                }
                if corners.len() < 3 {
                    continue; // points and lines, as the simulated mesh skips them
                }
                for k in 1..corners.len() - 1 {
                    render
                        .triangles
                        .push([corners[0], corners[k], corners[k + 1]]);
                }
            }
            _ => {}
        }
    }
    // The file vertices no face uses are not simulated.
    let used: std::collections::HashSet<u32> = render.simulated.iter().copied().collect();
    render.from_source = from_source
        .into_iter()
        .map(|s| s.filter(|i| used.contains(i)))
        .collect();
    Ok(render)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square of two triangles with a UV seam on its diagonal: four file positions, six
    /// texture coordinates, one unused vertex.
    const SEAM: &str = "\
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 5 5 5
vt 0 0
vt 1 0
vt 1 1
vt 0.5 0
vt 0.5 0.5
vt 0 0.5
f 1/1 2/2 3/3
f 1/4 3/5 4/6
";

    #[test]
    fn obj_render_mesh_splits_seams_and_maps_back() {
        let (mesh, render) = TriMesh::parse_obj_textured(SEAM).unwrap();
        assert_eq!(mesh.num_vertices(), 4);
        // Vertices 1 and 3 appear with two texture coordinates each.
        assert_eq!(render.num_vertices(), 6);
        assert_eq!(render.triangles.len(), 2);
        assert_eq!(render.from_source.len(), 5);
        assert_eq!(render.from_source[4], None);
        for (r, &s) in render.simulated.iter().enumerate() {
            assert!((s as usize) < mesh.num_vertices(), "render vertex {r}");
        }
        // Render positions follow the simulated ones through the map.
        let moved: Vec<Vector> = mesh
            .positions()
            .iter()
            .map(|p| *p + Vector::new(0.0, 0.0, 2.0))
            .collect();
        let mut out = Vec::new();
        render.positions_into(&moved, &mut out);
        for (t_r, t_s) in render.triangles.iter().zip(mesh.triangles()) {
            for k in 0..3 {
                assert_eq!(out[t_r[k] as usize], moved[t_s[k] as usize]);
            }
        }
        // Each file vertex maps to the simulated vertex at its position.
        for (f, s) in render.from_source.iter().enumerate().take(4) {
            let p = [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]][f];
            assert_eq!(mesh.positions()[s.unwrap() as usize], Vector::from_array(p));
        }
        // Normals are continuous across the seam: +z everywhere on the flat square.
        let (mut scratch, mut normals) = (Vec::new(), Vec::new());
        render.normals_into(
            mesh.positions(),
            mesh.triangles(),
            &mut scratch,
            &mut normals,
        );
        assert_eq!(normals.len(), 6);
        assert!(normals.iter().all(|n| (*n - Vector::Z).length() < 1e-6));
        assert_eq!(render.uvs[4], [0.5, 0.5]);
    }

    #[test]
    fn grid_uvs_span_the_unit_square() {
        let r = RenderMesh::grid(5, 3).unwrap();
        assert_eq!(r.num_vertices(), 15);
        assert_eq!(r.uvs[0], [0.0, 0.0]);
        assert_eq!(r.uvs[4], [1.0, 0.0]);
        assert_eq!(r.uvs[14], [1.0, 1.0]);
        assert_eq!(r.uvs[7], [0.5, 0.5]);
        assert_eq!(r.triangles.len(), 16);
        assert!(RenderMesh::grid(1, 3).is_err());
    }
}
