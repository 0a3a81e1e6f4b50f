//! Wavefront OBJ input (through `tobj`) and output.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use super::TriMesh;
use crate::error::{PliantError, Result};
use crate::math::{Real, Vector};

impl TriMesh {
    /// Loads a triangle mesh from a Wavefront OBJ file.
    ///
    /// Polygons are triangulated as fans (convex polygons only, which is what exporters write);
    /// points and lines are ignored; all objects and groups are merged into one mesh. Faces
    /// index the position list directly, so vertices are *not* split where normals or texture
    /// coordinates differ, and vertices with bit-identical coordinates are welded into one
    /// (so objects sharing vertices, or files that repeat `v` lines, give a connected mesh):
    /// a closed model stays closed. Vertices no face uses are dropped, and the vertex order is
    /// the order of first use by the faces. Materials are not read.
    ///
    /// # Errors
    /// [`PliantError::Load`] when the file cannot be read or parsed, then the errors of
    /// [`TriMesh::new`] for the merged mesh (for example [`PliantError::Empty`] for a file
    /// without faces).
    pub fn load_obj(path: impl AsRef<Path>) -> Result<TriMesh> {
        let path = path.as_ref();
        // tobj has more fields behind its cargo features; keep their defaults if some other crate
        // in the tree switches them on.
        #[allow(clippy::needless_update)]
        let options = tobj::LoadOptions {
            single_index: false,
            triangulate: true,
            ignore_points: true,
            ignore_lines: true,
            ..Default::default()
        };
        let (models, _materials) =
            tobj::load_obj(path, &options).map_err(|e| PliantError::Load {
                path: path.to_path_buf(),
                reason: e.to_string(),
            })?;
        // tobj gives every object its own vertex list (in order of first use), so a vertex
        // shared by two objects arrives twice; weld vertices with identical coordinates to get
        // the file's topology back.
        let mut positions: Vec<Vector> = Vec::new();
        let mut welded: HashMap<[u32; 3], u32> = HashMap::new();
        let mut triangles = Vec::new();
        for model in &models {
            let mesh = &model.mesh;
            let mut local = Vec::with_capacity(mesh.positions.len() / 3);
            for p in mesh.positions.chunks_exact(3) {
                // tobj's float is f64 under its `use_f64` feature, f32 otherwise.
                #[allow(clippy::unnecessary_cast)]
                let v = Vector::new(p[0] as Real, p[1] as Real, p[2] as Real);
                // +0.0 and -0.0 are the same point.
                let key = (v + Vector::ZERO).to_array().map(f32::to_bits);
                let next = u32::try_from(positions.len()).map_err(|_| PliantError::Load {
                    path: path.to_path_buf(),
                    reason: "more than 2^32 vertices".to_string(),
                })?;
                let id = *welded.entry(key).or_insert_with(|| {
                    positions.push(v);
                    next
                });
                local.push(id);
            }
            for t in mesh.indices.chunks_exact(3) {
                let corner = |i: u32| {
                    local
                        .get(i as usize)
                        .copied()
                        .ok_or_else(|| PliantError::Load {
                            path: path.to_path_buf(),
                            reason: format!("face refers to missing vertex {}", i + 1),
                        })
                };
                triangles.push([corner(t[0])?, corner(t[1])?, corner(t[2])?]);
            }
        }
        TriMesh::new(positions, triangles)
    }

    /// Writes the mesh as a Wavefront OBJ file: one object `o pliant_mesh`, `v x y z` lines
    /// with enough digits to read back the same `f32` values, and 1-based `f a b c` faces in
    /// the mesh's (counter-clockwise) winding.
    ///
    /// # Errors
    /// [`PliantError::Write`] when the file cannot be created or written.
    pub fn write_obj(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let to_err = |e: std::io::Error| PliantError::Write {
            path: path.to_path_buf(),
            reason: e.to_string(),
        };
        let file = File::create(path).map_err(to_err)?;
        let mut w = BufWriter::new(file);
        write_obj_body(&mut w, self).map_err(to_err)?;
        w.flush().map_err(to_err)
    }
}

fn write_obj_body(w: &mut impl Write, mesh: &TriMesh) -> std::io::Result<()> {
    writeln!(
        w,
        "# pliant TriMesh: {} vertices, {} triangles",
        mesh.num_vertices(),
        mesh.num_triangles()
    )?;
    writeln!(w, "o pliant_mesh")?;
    for p in mesh.positions() {
        // `{}` on f32 prints the shortest decimal that parses back to the same value.
        writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
    }
    for t in mesh.triangles() {
        writeln!(w, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
    }
    Ok(())
}
