//! TetGen `.node`/`.ele` files.

use std::path::{Path, PathBuf};

use super::*;
use crate::error::{PliantError, Result};
use crate::fem::tet_mesh::TetMesh;
use crate::math::{Real, Vector};

impl TetMesh {
    /// Loads a TetGen mesh from `stem.node` and `stem.ele` (give the path without extension, or
    /// either file).
    ///
    /// # Errors
    /// As [`TetMesh::parse_tetgen`], with the files' paths in the messages, and
    /// [`PliantError::Load`] for a file that cannot be read.
    pub fn load_tetgen(path: impl AsRef<Path>) -> Result<TetMesh> {
        let path = path.as_ref();
        let stem: PathBuf = match path.extension().and_then(|e| e.to_str()) {
            Some("node") | Some("ele") => path.with_extension(""),
            _ => path.to_path_buf(),
        };
        let node_path = stem.with_extension("node");
        let ele_path = stem.with_extension("ele");
        let node = read_text(&node_path)?;
        let ele = read_text(&ele_path)?;
        Self::parse_tetgen_at(&node, &ele, &node_path, &ele_path)
    }

    /// Parses the text of a TetGen `.node` and `.ele` pair.
    ///
    /// `.node`: a header `<points> [<dim = 3> [<attributes> [<boundary marker 0|1>]]]`, then
    /// one line per point `<id> <x> <y> <z> [attributes] [marker]`. `.ele`: a header
    /// `<tets> [<nodes per tet, 4 or 10> [<attributes>]]`, then
    /// `<id> <n1> <n2> <n3> <n4> ... [attributes]` (for 10-node tets the first four, the
    /// corners, are used). Every record line has exactly the number of fields its header
    /// announces. Ids start at 0 or 1: the first record's id decides, and the records must be
    /// numbered consecutively from it. `#` starts a comment. Coordinates are taken as they are
    /// (the classic house file is z-up; map it with [`TetMesh::map_positions`]).
    ///
    /// A header's count is a claim, not an allocation: memory grows with the records actually
    /// present, and the count must match them.
    ///
    /// # Errors
    /// - [`PliantError::Load`] for a malformed line (the message names the line) or a record id
    ///   out of sequence;
    /// - [`PliantError::CountMismatch`] when the records do not match the header's count:
    ///   missing ones (the line where the file ends) or extra ones (the first extra line);
    /// - [`PliantError::UnknownId`] for a tet that names a point id the `.node` file does not
    ///   define (the ids as the files wrote them, and the `.ele` line);
    /// - then [`TetMesh::new`]'s errors.
    pub fn parse_tetgen(node: &str, ele: &str) -> Result<TetMesh> {
        Self::parse_tetgen_at(node, ele, Path::new("<node>"), Path::new("<ele>"))
    }

    fn parse_tetgen_at(
        node: &str,
        ele: &str,
        node_path: &Path,
        ele_path: &Path,
    ) -> Result<TetMesh> {
        let mut lines = tetgen_lines(node);
        let (hl, header) = lines
            .next()
            .ok_or_else(|| load_err(node_path, "no header line"))?;
        let count: u64 = parse_num(node_path, hl, header[0], "the point count")?;
        let dim = header_field(node_path, hl, &header, 1, "the dimension", 3)?;
        if dim != 3 {
            return Err(load_err(
                node_path,
                format!("line {hl}: dimension {dim}, expected 3"),
            ));
        }
        let attributes = header_field(node_path, hl, &header, 2, "the attribute count", 0)?;
        let markers = header_field(node_path, hl, &header, 3, "the boundary marker flag", 0)?;
        if markers > 1 {
            return Err(load_err(
                node_path,
                format!("line {hl}: boundary marker flag {markers}, expected 0 or 1"),
            ));
        }
        let fields = 4u64.saturating_add(attributes).saturating_add(markers);
        let mut positions = Vec::with_capacity(claimed_capacity(count, node.len(), MIN_NODE_LINE));
        let mut base: i64 = 0;
        let mut last = hl;
        for (line, words) in lines {
            if positions.len() as u64 == count {
                return Err(PliantError::CountMismatch {
                    path: node_path.to_path_buf(),
                    what: "points",
                    announced: count,
                    found: count + 1,
                    header_line: hl,
                    line,
                });
            }
            if words.len() as u64 != fields {
                return Err(load_err(
                    node_path,
                    format!(
                        "line {line}: expected {fields} fields (id x y z, {attributes} \
                         attributes, {markers} boundary marker), found {}",
                        words.len()
                    ),
                ));
            }
            check_record_id(
                node_path,
                line,
                words[0],
                "point",
                positions.len(),
                &mut base,
            )?;
            if positions.len() > u32::MAX as usize {
                return Err(load_err(
                    node_path,
                    format!("line {line}: more than 2^32 points"),
                ));
            }
            let mut c: [Real; 3] = [0.0; 3];
            for (a, w) in c.iter_mut().zip(&words[1..4]) {
                *a = parse_num(node_path, line, w, "a coordinate")?;
            }
            positions.push(Vector::from_array(c));
            last = line;
        }
        if (positions.len() as u64) < count {
            return Err(PliantError::CountMismatch {
                path: node_path.to_path_buf(),
                what: "points",
                announced: count,
                found: positions.len() as u64,
                header_line: hl,
                line: last,
            });
        }
        let n = positions.len();
        let valid = || {
            if n == 0 {
                format!("{} defines no points", node_path.display())
            } else {
                format!(
                    "the points of {} are numbered {base}..={}",
                    node_path.display(),
                    base + n as i64 - 1
                )
            }
        };

        let mut lines = tetgen_lines(ele);
        let (hl, header) = lines
            .next()
            .ok_or_else(|| load_err(ele_path, "no header line"))?;
        let tet_count: u64 = parse_num(ele_path, hl, header[0], "the tet count")?;
        let per = header_field(ele_path, hl, &header, 1, "nodes per tet", 4)?;
        if per != 4 && per != 10 {
            return Err(load_err(
                ele_path,
                format!("line {hl}: {per} nodes per tet, expected 4 or 10"),
            ));
        }
        let per = per as usize;
        let attributes = header_field(ele_path, hl, &header, 2, "the attribute count", 0)?;
        let fields = (1 + per as u64).saturating_add(attributes);
        let mut tets = Vec::with_capacity(claimed_capacity(tet_count, ele.len(), MIN_ELE_LINE));
        let mut tet_base: i64 = 0;
        let mut last = hl;
        for (line, words) in lines {
            if tets.len() as u64 == tet_count {
                return Err(PliantError::CountMismatch {
                    path: ele_path.to_path_buf(),
                    what: "tetrahedra",
                    announced: tet_count,
                    found: tet_count + 1,
                    header_line: hl,
                    line,
                });
            }
            if words.len() as u64 != fields {
                return Err(load_err(
                    ele_path,
                    format!(
                        "line {line}: expected {fields} fields (id, {per} point ids, \
                         {attributes} attributes), found {}",
                        words.len()
                    ),
                ));
            }
            check_record_id(ele_path, line, words[0], "tet", tets.len(), &mut tet_base)?;
            let mut corners = [0u32; 4];
            for (k, w) in words[1..1 + per].iter().enumerate() {
                let id: i64 = parse_num(ele_path, line, w, "a point id")?;
                if id < base || id - base >= n as i64 {
                    return Err(PliantError::UnknownId {
                        path: ele_path.to_path_buf(),
                        line,
                        element: "tetrahedron",
                        element_id: (tet_base + tets.len() as i64) as u64,
                        target: "point",
                        id: w.to_string(),
                        valid: valid(),
                    });
                }
                if k < 4 {
                    corners[k] = (id - base) as u32;
                }
            }
            tets.push(corners);
            last = line;
        }
        if (tets.len() as u64) < tet_count {
            return Err(PliantError::CountMismatch {
                path: ele_path.to_path_buf(),
                what: "tetrahedra",
                announced: tet_count,
                found: tets.len() as u64,
                header_line: hl,
                line: last,
            });
        }
        TetMesh::new(positions, tets)
    }

    /// Writes `stem.node` and `stem.ele` in TetGen's format with 1-based ids.
    ///
    /// # Errors
    /// [`PliantError::Write`] if a file cannot be written.
    pub fn write_tetgen(&self, stem: impl AsRef<Path>) -> Result<()> {
        use std::fmt::Write as _;
        let stem = stem.as_ref();
        let mut node = format!("{} 3 0 0\n", self.num_vertices());
        for (i, p) in self.positions().iter().enumerate() {
            let _ = writeln!(node, "{} {} {} {}", i + 1, p.x, p.y, p.z);
        }
        let mut ele = format!("{} 4 0\n", self.num_tets());
        for (i, t) in self.tets().iter().enumerate() {
            let _ = writeln!(
                ele,
                "{} {} {} {} {}",
                i + 1,
                t[0] + 1,
                t[1] + 1,
                t[2] + 1,
                t[3] + 1
            );
        }
        for (ext, text) in [("node", node), ("ele", ele)] {
            let p = stem.with_extension(ext);
            std::fs::write(&p, text).map_err(|e| PliantError::Write {
                path: p.clone(),
                reason: e.to_string(),
            })?;
        }
        Ok(())
    }
}
