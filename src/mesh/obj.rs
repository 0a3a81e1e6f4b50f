//! Wavefront OBJ input (through `tobj`) and output.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use super::TriMesh;
use crate::error::{contain_parser_panic, PliantError, Result};
use crate::math::{Real, Vector};

impl TriMesh {
    /// Loads a triangle mesh from a Wavefront OBJ file: [`TriMesh::parse_obj`] on the file's
    /// text.
    ///
    /// # Errors
    /// [`PliantError::Load`] when the file cannot be read or is not UTF-8 text, then the errors
    /// of [`TriMesh::parse_obj`], with the file's path in the messages.
    pub fn load_obj(path: impl AsRef<Path>) -> Result<TriMesh> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| load_err(path, e.to_string()))?;
        let text = std::str::from_utf8(&bytes)
            .map_err(|e| load_err(path, format!("not UTF-8 text (byte {})", e.valid_up_to())))?;
        parse_obj_at(text, path)
    }

    /// Parses the text of a Wavefront OBJ file into a triangle mesh.
    ///
    /// Polygons are triangulated as fans (convex polygons only, which is what exporters write);
    /// points and lines are ignored; all objects and groups are merged into one mesh. Faces
    /// index the position list directly, so vertices are *not* split where normals or texture
    /// coordinates differ, and vertices with bit-identical coordinates are welded into one
    /// (so objects sharing vertices, or files that repeat `v` lines, give a connected mesh):
    /// a closed model stays closed. Vertices no face uses are dropped, and the vertex order is
    /// the order of first use by the faces. Materials are not read (`mtllib` files are not
    /// opened).
    ///
    /// The text is checked line by line before the `tobj` parser sees it: every `v`, `vt` and
    /// `vn` line must hold its numbers, and every face index (1-based, or negative: relative
    /// to the entries defined so far) must name an entry the file defines, so that errors name
    /// the line and the index as written. A panic inside `tobj` all the same is caught and
    /// reported as [`PliantError::Load`].
    ///
    /// # Errors
    /// [`PliantError::Load`] for a malformed line or a face index out of range (the message
    /// names the line), or what `tobj` rejects; then the errors of [`TriMesh::new`] for the
    /// merged mesh (for example [`PliantError::Empty`] for a text without faces).
    pub fn parse_obj(text: &str) -> Result<TriMesh> {
        parse_obj_at(text, Path::new("<obj>"))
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

fn load_err(path: &Path, reason: impl Into<String>) -> PliantError {
    PliantError::Load {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// The checks of [`TriMesh::parse_obj`] made before `tobj` parses the text: the numbers of
/// `v`/`vt`/`vn` lines, and face indices in range. `tobj` resolves a negative index against
/// the entries defined before its line, a positive one against the whole file, and checks a
/// texture-coordinate or normal index only when the file has any; so does this. (Without it,
/// an index far out of range overflows in `tobj`'s bounds arithmetic.)
fn obj_prescan(text: &str, path: &Path) -> Result<()> {
    const KINDS: [(&str, usize, &str); 3] = [
        ("v", 3, "vertex position"),
        ("vt", 2, "texture coordinate"),
        ("vn", 3, "normal"),
    ];
    let mut totals = [0usize; 3];
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        if let Some(k) = KINDS.iter().position(|(tag, ..)| *tag == key) {
            let (_, n, what) = KINDS[k];
            let ok = words
                .by_ref()
                .take(n)
                .filter(|w| w.parse::<f64>().is_ok())
                .count()
                == n;
            if !ok {
                return Err(load_err(
                    path,
                    format!(
                        "line {}: cannot read a {what} ({n} numbers) from `{line}`",
                        i + 1
                    ),
                ));
            }
            totals[k] += 1;
        }
    }
    let mut so_far = [0usize; 3];
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        if let Some(k) = KINDS.iter().position(|(tag, ..)| *tag == key) {
            so_far[k] += 1;
            continue;
        }
        if key != "f" {
            continue;
        }
        let corners: Vec<&str> = words.collect();
        // tobj ignores faces of one or two corners (points and lines).
        if corners.len() < 3 {
            continue;
        }
        for corner in corners {
            let parts: Vec<&str> = corner.split('/').collect();
            if parts.len() > 3 {
                return Err(load_err(
                    path,
                    format!(
                        "line {}: face corner `{corner}` has more than 3 indices",
                        i + 1
                    ),
                ));
            }
            for (k, part) in parts.iter().enumerate() {
                if part.is_empty() || (k > 0 && totals[k] == 0) {
                    continue;
                }
                let what = KINDS[k].2;
                let Ok(x) = part.parse::<isize>() else {
                    return Err(load_err(
                        path,
                        format!(
                            "line {}: cannot read a {what} index from face corner `{corner}`",
                            i + 1
                        ),
                    ));
                };
                let ok = if x > 0 {
                    x as usize <= totals[k]
                } else {
                    x < 0 && x.unsigned_abs() <= so_far[k]
                };
                if !ok {
                    let defined = if x > 0 {
                        format!("the file defines {}", totals[k])
                    } else if x == 0 {
                        "indices start at 1 (or are negative, relative)".to_string()
                    } else {
                        format!("{} are defined before this line", so_far[k])
                    };
                    return Err(load_err(
                        path,
                        format!("line {}: face refers to {what} {x}, but {defined}", i + 1),
                    ));
                }
            }
        }
    }
    Ok(())
}

pub(super) fn parse_obj_at(text: &str, path: &Path) -> Result<TriMesh> {
    obj_prescan(text, path)?;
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
    let (models, _materials) = contain_parser_panic(path, "OBJ parser (tobj)", || {
        let mut reader = text.as_bytes();
        // Materials are not read: no `mtllib` file is opened.
        tobj::load_obj_buf(&mut reader, &options, |_| {
            Ok((Vec::new(), Default::default()))
        })
    })?
    .map_err(|e| load_err(path, e.to_string()))?;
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
            let next = u32::try_from(positions.len())
                .map_err(|_| load_err(path, "more than 2^32 vertices"))?;
            let id = *welded.entry(key).or_insert_with(|| {
                positions.push(v);
                next
            });
            local.push(id);
        }
        for t in mesh.indices.chunks_exact(3) {
            let corner = |i: u32| {
                local.get(i as usize).copied().ok_or_else(|| {
                    load_err(path, format!("face refers to missing vertex {}", i + 1))
                })
            };
            triangles.push([corner(t[0])?, corner(t[1])?, corner(t[2])?]);
        }
    }
    TriMesh::new(positions, triangles)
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
