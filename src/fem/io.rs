//! Tet-mesh files: TetGen `.node`/`.ele` (0- or 1-based ids) and Gmsh `.msh` version 4.1
//! (ASCII or binary, parsed by the `mshio` crate).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::tet_mesh::TetMesh;
use crate::error::{PliantError, Result};
use crate::math::{Real, Vector};

fn load_err(path: &Path, reason: impl Into<String>) -> PliantError {
    PliantError::Load {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| load_err(path, e.to_string()))
}

/// The non-empty lines of a TetGen file with `#` comments removed, with their 1-based line
/// numbers.
fn tetgen_lines(text: &str) -> impl Iterator<Item = (usize, Vec<&str>)> {
    text.lines().enumerate().filter_map(|(i, l)| {
        let l = l.split('#').next().unwrap_or("");
        let words: Vec<&str> = l.split_whitespace().collect();
        (!words.is_empty()).then_some((i + 1, words))
    })
}

fn parse_num<T: std::str::FromStr>(path: &Path, line: usize, word: &str, what: &str) -> Result<T> {
    word.parse().map_err(|_| {
        load_err(
            path,
            format!("line {line}: cannot read {what} from `{word}`"),
        )
    })
}

impl TetMesh {
    /// Loads a TetGen mesh from `stem.node` and `stem.ele` (give the path without extension, or
    /// either file).
    ///
    /// # Errors
    /// [`PliantError::Load`] for a missing or malformed file, then [`TetMesh::new`]'s errors.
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
    /// `.node`: a header `<points> <dim = 3> <attributes> <boundary marker 0|1>`, then one line
    /// per point `<id> <x> <y> <z> [attributes] [marker]`. `.ele`: a header
    /// `<tets> <nodes per tet, 4 or 10> <attributes>`, then `<id> <n1> <n2> <n3> <n4> ...` (for
    /// 10-node tets the first four, the corners, are used). Ids start at 0 or 1: the first
    /// point's id decides, and the points must be numbered consecutively from it. `#` starts a
    /// comment. Coordinates are taken as they are (the classic house file is z-up; map it with
    /// [`TetMesh::map_positions`]).
    ///
    /// # Errors
    /// [`PliantError::Load`] for a malformed line or a point id out of sequence,
    /// [`PliantError::BadIndex`] for a tet that names a missing point, then [`TetMesh::new`]'s.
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
        let count: usize = parse_num(node_path, hl, header[0], "the point count")?;
        if let Some(dim) = header.get(1) {
            let dim: usize = parse_num(node_path, hl, dim, "the dimension")?;
            if dim != 3 {
                return Err(load_err(node_path, format!("dimension {dim}, expected 3")));
            }
        }
        let mut positions = Vec::with_capacity(count);
        let mut base: i64 = 0;
        for (k, (line, words)) in lines.by_ref().take(count).enumerate() {
            if words.len() < 4 {
                return Err(load_err(
                    node_path,
                    format!("line {line}: expected `id x y z`"),
                ));
            }
            let id: i64 = parse_num(node_path, line, words[0], "a point id")?;
            if k == 0 {
                if id != 0 && id != 1 {
                    return Err(load_err(
                        node_path,
                        format!("line {line}: the first point id is {id}, expected 0 or 1"),
                    ));
                }
                base = id;
            } else if id != base + k as i64 {
                return Err(load_err(
                    node_path,
                    format!("line {line}: point id {id}, expected {}", base + k as i64),
                ));
            }
            let mut c: [Real; 3] = [0.0; 3];
            for (a, w) in c.iter_mut().zip(&words[1..4]) {
                *a = parse_num(node_path, line, w, "a coordinate")?;
            }
            positions.push(Vector::from_array(c));
        }
        if positions.len() != count {
            return Err(load_err(
                node_path,
                format!("header announces {count} points, found {}", positions.len()),
            ));
        }

        let mut lines = tetgen_lines(ele);
        let (hl, header) = lines
            .next()
            .ok_or_else(|| load_err(ele_path, "no header line"))?;
        let tet_count: usize = parse_num(ele_path, hl, header[0], "the tet count")?;
        let per: usize = match header.get(1) {
            Some(w) => parse_num(ele_path, hl, w, "nodes per tet")?,
            None => 4,
        };
        if per != 4 && per != 10 {
            return Err(load_err(
                ele_path,
                format!("{per} nodes per tet, expected 4 or 10"),
            ));
        }
        let mut tets = Vec::with_capacity(tet_count);
        for (index, (line, words)) in lines.take(tet_count).enumerate() {
            if words.len() < 1 + per {
                return Err(load_err(
                    ele_path,
                    format!("line {line}: expected an id and {per} point ids"),
                ));
            }
            let mut t = [0u32; 4];
            for (a, w) in t.iter_mut().zip(&words[1..5]) {
                let id: i64 = parse_num(ele_path, line, w, "a point id")?;
                let v = id - base;
                if v < 0 || v as usize >= count {
                    return Err(PliantError::BadIndex {
                        element: "tetrahedron",
                        index,
                        vertex: v.max(0) as usize,
                        count,
                    });
                }
                *a = v as u32;
            }
            tets.push(t);
        }
        if tets.len() != tet_count {
            return Err(load_err(
                ele_path,
                format!("header announces {tet_count} tets, found {}", tets.len()),
            ));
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

    /// Loads the linear and quadratic tets (element types 4 and 11; for the latter the four
    /// corners) of a Gmsh `.msh` file, format version 4.1, ASCII or binary. Other elements
    /// (surface triangles, lines, points) are ignored. Node tags may be sparse.
    ///
    /// # Errors
    /// [`PliantError::Load`] for an unreadable or malformed file or one without tets,
    /// [`PliantError::BadIndex`] for a tet naming an unknown node tag, then
    /// [`TetMesh::new`]'s errors.
    pub fn load_gmsh(path: impl AsRef<Path>) -> Result<TetMesh> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| load_err(path, e.to_string()))?;
        Self::parse_gmsh_at(&bytes, path)
    }

    /// [`TetMesh::load_gmsh`] on the bytes of a file.
    ///
    /// # Errors
    /// As [`TetMesh::load_gmsh`].
    pub fn parse_gmsh(bytes: &[u8]) -> Result<TetMesh> {
        Self::parse_gmsh_at(bytes, Path::new("<msh>"))
    }

    fn parse_gmsh_at(bytes: &[u8], path: &Path) -> Result<TetMesh> {
        use mshio::mshfile::ElementType;
        let msh = mshio::parse_msh_bytes(bytes).map_err(|e| load_err(path, e.to_string()))?;
        let nodes = msh
            .data
            .nodes
            .as_ref()
            .ok_or_else(|| load_err(path, "no $Nodes section"))?;
        let mut positions = Vec::new();
        let mut by_tag: HashMap<u64, u32> = HashMap::new();
        let mut next_tag = nodes.min_node_tag;
        for block in &nodes.node_blocks {
            let mut tags: Vec<(u64, usize)> = match &block.node_tags {
                Some(map) => map.iter().map(|(&t, &i)| (t, i)).collect(),
                None => (0..block.nodes.len())
                    .map(|i| (next_tag + i as u64, i))
                    .collect(),
            };
            tags.sort_unstable_by_key(|&(_, i)| i);
            next_tag += block.nodes.len() as u64;
            for (tag, i) in tags {
                let n = &block.nodes[i];
                by_tag.insert(tag, positions.len() as u32);
                positions.push(Vector::new(n.x as Real, n.y as Real, n.z as Real));
            }
        }
        let elements = msh
            .data
            .elements
            .as_ref()
            .ok_or_else(|| load_err(path, "no $Elements section"))?;
        let mut tets = Vec::new();
        for block in &elements.element_blocks {
            if !matches!(block.element_type, ElementType::Tet4 | ElementType::Tet10) {
                continue;
            }
            for e in &block.elements {
                let index = tets.len();
                if e.nodes.len() < 4 {
                    return Err(load_err(
                        path,
                        format!("tet {} has fewer than 4 nodes", e.element_tag),
                    ));
                }
                let mut t = [0u32; 4];
                for (a, tag) in t.iter_mut().zip(&e.nodes[..4]) {
                    *a = *by_tag.get(tag).ok_or(PliantError::BadIndex {
                        element: "tetrahedron",
                        index,
                        vertex: *tag as usize,
                        count: positions.len(),
                    })?;
                }
                tets.push(t);
            }
        }
        if tets.is_empty() {
            return Err(load_err(path, "no tetrahedra (element type 4 or 11)"));
        }
        TetMesh::new(positions, tets)
    }
}
