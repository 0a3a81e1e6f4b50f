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

/// The shortest possible record line of a TetGen `.node` file (`1 0 0 0` and a line break)
/// and of an `.ele` file (`1 1 2 3 4` and a line break): a header's count is a claim, and
/// never more records are reserved than the text could hold.
const MIN_NODE_LINE: usize = 8;
const MIN_ELE_LINE: usize = 10;

/// The capacity to reserve for `count` records that a header announces: at most what
/// `text_len` bytes of records of at least `min_record` bytes can hold. The vectors grow as
/// records arrive, and the count is checked against what was read.
fn claimed_capacity(count: u64, text_len: usize, min_record: usize) -> usize {
    count.min((text_len / min_record) as u64) as usize
}

/// The optional header field `index` of a TetGen header (`default` when absent).
fn header_field(
    path: &Path,
    line: usize,
    header: &[&str],
    index: usize,
    what: &str,
    default: u64,
) -> Result<u64> {
    match header.get(index) {
        Some(w) => parse_num(path, line, w, what),
        None => Ok(default),
    }
}

/// Checks the id of the `k`-th record (0-based): the first one sets the base (0 or 1), the
/// others must follow it consecutively.
fn check_record_id(
    path: &Path,
    line: usize,
    word: &str,
    what: &str,
    k: usize,
    base: &mut i64,
) -> Result<()> {
    let id: i64 = parse_num(path, line, word, &format!("a {what} id"))?;
    if k == 0 {
        if id != 0 && id != 1 {
            return Err(load_err(
                path,
                format!("line {line}: the first {what} id is {id}, expected 0 or 1"),
            ));
        }
        *base = id;
    } else if Some(id) != base.checked_add(k as i64) {
        return Err(load_err(
            path,
            format!("line {line}: {what} id {id}, expected {}", *base + k as i64),
        ));
    }
    Ok(())
}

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

    /// Loads the linear and quadratic tets (element types 4 and 11; for the latter the four
    /// corners) of a Gmsh `.msh` file, format version 4.1, ASCII or binary. Other elements
    /// (surface triangles, lines, points) are ignored. Node tags may be sparse.
    ///
    /// The file is checked before and after the `mshio` parser sees it: the `$MeshFormat`
    /// header (version, file type, a data size of 4 or 8) and the totals of the `$Nodes` and
    /// `$Elements` headers are validated first, so that the parser is never handed what makes
    /// it panic; a panic inside it all the same is caught and reported as
    /// [`PliantError::Load`]. After parsing, the section totals must match the blocks, and node
    /// tags must be distinct and within the header's range. (For a dense `$Nodes` section,
    /// `mshio` does not keep the tags: the nodes are taken to be tagged consecutively from the
    /// smallest tag, in block order, which is how Gmsh writes them.)
    ///
    /// # Errors
    /// - [`PliantError::Load`] for an unreadable or malformed file or one without tets (the
    ///   message names the byte offset, and the line in an ASCII file, where parsing failed),
    ///   a repeated node or element tag or a tag outside the header's range;
    /// - [`PliantError::CountMismatch`] when a section's total does not match its blocks;
    /// - [`PliantError::UnknownId`] for a tet naming an unknown node tag (the tags as written);
    /// - then [`TetMesh::new`]'s errors.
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
        let binary = gmsh_prescan(bytes, path)?;
        let parsed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            mshio::parse_msh_bytes(bytes).map_err(|e| msh_error_message(bytes, &e, binary))
        }));
        let msh = match parsed {
            Ok(Ok(msh)) => msh,
            Ok(Err(reason)) => return Err(load_err(path, reason)),
            Err(panic) => {
                let what = panic
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                return Err(load_err(
                    path,
                    format!("malformed file: the Gmsh parser (mshio) panicked on it ({what})"),
                ));
            }
        };
        let nodes = msh
            .data
            .nodes
            .as_ref()
            .ok_or_else(|| load_err(path, "no $Nodes section"))?;
        let in_blocks: u64 = nodes.node_blocks.iter().map(|b| b.nodes.len() as u64).sum();
        if in_blocks != nodes.num_nodes {
            return Err(PliantError::CountMismatch {
                path: path.to_path_buf(),
                what: "nodes in the $Nodes section",
                announced: nodes.num_nodes,
                found: in_blocks,
                header_line: 0,
                line: 0,
            });
        }
        let (min_tag, max_tag) = (nodes.min_node_tag, nodes.max_node_tag);
        if max_tag - min_tag < nodes.num_nodes.saturating_sub(1) {
            return Err(load_err(
                path,
                format!(
                    "the $Nodes section announces {} nodes with tags {min_tag}..={max_tag}: \
                     they cannot all have distinct tags",
                    nodes.num_nodes
                ),
            ));
        }
        let mut positions = Vec::with_capacity(in_blocks as usize);
        let mut by_tag: HashMap<u64, u32> = HashMap::with_capacity(in_blocks as usize);
        let mut next_tag = min_tag;
        for (b, block) in nodes.node_blocks.iter().enumerate() {
            let mut tags: Vec<(u64, usize)> = match &block.node_tags {
                Some(map) => {
                    if map.len() != block.nodes.len() {
                        return Err(load_err(
                            path,
                            format!(
                                "node block {} of the $Nodes section lists {} nodes but only {} \
                                 distinct tags: a node tag is repeated",
                                b + 1,
                                block.nodes.len(),
                                map.len()
                            ),
                        ));
                    }
                    map.iter().map(|(&t, &i)| (t, i)).collect()
                }
                None => (0..block.nodes.len())
                    .map(|i| (next_tag + i as u64, i))
                    .collect(),
            };
            tags.sort_unstable_by_key(|&(_, i)| i);
            next_tag += block.nodes.len() as u64;
            for (tag, i) in tags {
                if !(min_tag..=max_tag).contains(&tag) {
                    return Err(load_err(
                        path,
                        format!(
                            "node tag {tag} (block {}) is outside the range {min_tag}..={max_tag} \
                             that the $Nodes section announces",
                            b + 1
                        ),
                    ));
                }
                let n = &block.nodes[i];
                if by_tag.insert(tag, positions.len() as u32).is_some() {
                    return Err(load_err(
                        path,
                        format!("node tag {tag} appears twice in the $Nodes section"),
                    ));
                }
                positions.push(Vector::new(n.x as Real, n.y as Real, n.z as Real));
            }
        }
        let elements = msh
            .data
            .elements
            .as_ref()
            .ok_or_else(|| load_err(path, "no $Elements section"))?;
        let in_blocks: u64 = elements
            .element_blocks
            .iter()
            .map(|b| b.elements.len() as u64)
            .sum();
        if in_blocks != elements.num_elements {
            return Err(PliantError::CountMismatch {
                path: path.to_path_buf(),
                what: "elements in the $Elements section",
                announced: elements.num_elements,
                found: in_blocks,
                header_line: 0,
                line: 0,
            });
        }
        let mut element_tags = std::collections::HashSet::with_capacity(in_blocks as usize);
        let mut tets = Vec::new();
        for block in &elements.element_blocks {
            let is_tet = matches!(block.element_type, ElementType::Tet4 | ElementType::Tet10);
            for e in &block.elements {
                if !element_tags.insert(e.element_tag) {
                    return Err(load_err(
                        path,
                        format!(
                            "element tag {} appears twice in the $Elements section",
                            e.element_tag
                        ),
                    ));
                }
                if !is_tet {
                    continue;
                }
                if e.nodes.len() < 4 {
                    return Err(load_err(
                        path,
                        format!("tet {} has fewer than 4 nodes", e.element_tag),
                    ));
                }
                let mut t = [0u32; 4];
                for (k, tag) in e.nodes.iter().enumerate() {
                    let Some(&v) = by_tag.get(tag) else {
                        return Err(PliantError::UnknownId {
                            path: path.to_path_buf(),
                            line: 0,
                            element: "tetrahedron",
                            element_id: e.element_tag,
                            target: "node",
                            id: tag.to_string(),
                            valid: format!(
                                "no node has that tag (the $Nodes section defines {} nodes with \
                                 tags in {min_tag}..={max_tag})",
                                positions.len()
                            ),
                        });
                    };
                    if k < 4 {
                        t[k] = v;
                    }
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

/// The line break `mshio` accepts after a tag: `\n` or `\r\n`; returns what follows.
fn strip_br(b: &[u8]) -> Option<&[u8]> {
    b.strip_prefix(b"\n").or_else(|| b.strip_prefix(b"\r\n"))
}

/// One separator as `mshio`'s header parser takes it: a space, tab or line break.
fn strip_sp(b: &[u8]) -> Option<&[u8]> {
    b.strip_prefix(b" ")
        .or_else(|| b.strip_prefix(b"\t"))
        .or_else(|| strip_br(b))
}

/// Splits a leading run of ASCII digits off `b`.
fn take_digits(b: &[u8]) -> (&[u8], &[u8]) {
    let n = b.iter().take_while(|c| c.is_ascii_digit()).count();
    b.split_at(n)
}

/// Validates what `mshio` trusts, and returns whether the file is binary.
///
/// - The `$MeshFormat` header `<version> <file type> <data size>`: `mshio` unwraps the parse
///   of the data size (a number past `usize` panics) and has no binary reader for most sizes
///   (it panics). The header is read here as `mshio` reads it (one separator between fields,
///   line breaks included), and the data size must be 4 or 8, the size of `size_t`.
/// - The totals of the `$Nodes` and `$Elements` section headers: `mshio` computes
///   `total - 1` unchecked (a total of 0 underflows). Every `$Nodes` or `$Elements` tag
///   followed by a line break is checked, wherever it is (a section may start right after
///   the previous one's end tag); a section announcing 0 nodes or elements is rejected, as
///   such a file cannot hold a tet anyway.
///
/// A file that does not start with a header `mshio` would accept is left to `mshio`, which
/// rejects it.
fn gmsh_prescan(bytes: &[u8], path: &Path) -> Result<bool> {
    let Some(rest) = bytes.strip_prefix(b"$MeshFormat").and_then(strip_br) else {
        return Ok(false);
    };
    // The version: mshio needs a separator right after it.
    let v_end = rest
        .iter()
        .position(|c| b" \t\r\n".contains(c))
        .unwrap_or(rest.len());
    let Some(r) = strip_sp(&rest[v_end..]) else {
        return Ok(false);
    };
    let (file_type, r) = take_digits(r);
    let Some(r) = strip_sp(r).filter(|_| !file_type.is_empty()) else {
        return Ok(false);
    };
    let (size, r) = take_digits(r);
    if size.is_empty() {
        return Ok(false);
    }
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    let binary = match text(file_type).parse::<u64>() {
        Ok(0) => false,
        Ok(1) => true,
        _ => {
            return Err(load_err(
                path,
                format!(
                    "$MeshFormat header: file type `{}`, expected 0 (ASCII) or 1 (binary)",
                    text(file_type)
                ),
            ))
        }
    };
    let size_t = match text(size).parse::<u64>() {
        Ok(4) => 4,
        Ok(8) => 8,
        _ => {
            return Err(load_err(
                path,
                format!(
                    "$MeshFormat header: data size `{}`, expected 4 or 8 (the size of size_t \
                     in bytes)",
                    text(size)
                ),
            ))
        }
    };
    // mshio reads the binary endianness test value (int 1) right after the header line.
    let big_endian = binary && strip_br(r).is_some_and(|a| a.starts_with(&1i32.to_be_bytes()));
    for (tag, what) in [(&b"$Nodes"[..], "nodes"), (&b"$Elements"[..], "elements")] {
        let mut from = 0;
        while let Some(at) = find(&bytes[from..], tag).map(|i| i + from) {
            from = at + tag.len();
            let Some(body) = strip_br(&bytes[from..]) else {
                continue;
            };
            // The section header: blocks, total, min tag, max tag; the total is the second.
            let total = if binary {
                body.get(size_t..2 * size_t).map(|b| {
                    let mut v = 0u64;
                    for k in 0..size_t {
                        let byte = if big_endian { b[k] } else { b[size_t - 1 - k] };
                        v = (v << 8) | byte as u64;
                    }
                    v
                })
            } else {
                body.split(|c| c.is_ascii_whitespace())
                    .filter(|w| !w.is_empty())
                    .nth(1)
                    .filter(|w| w.iter().all(u8::is_ascii_digit))
                    .and_then(|w| text(w).parse::<u64>().ok())
            };
            if total == Some(0) {
                let place = if binary {
                    format!("byte {at}")
                } else {
                    let line = bytes[..at].iter().filter(|&&c| c == b'\n').count() + 1;
                    format!("line {line}")
                };
                return Err(load_err(
                    path,
                    format!("{place}: the {} section announces 0 {what}", text(tag)),
                ));
            }
        }
    }
    Ok(binary)
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

/// A readable message for a `mshio` error: the innermost MSH error, the contexts it happened
/// in, and where (byte offset; line for an ASCII file). `mshio`'s own `Display` appends a hex
/// dump of the whole rest of the file.
fn msh_error_message(bytes: &[u8], e: &mshio::MshParserError<&[u8]>, binary: bool) -> String {
    let trace = e.filtered_backtrace();
    let Some((at, kind)) = trace.first() else {
        return "malformed file (the Gmsh parser gives no details)".to_string();
    };
    let mut msg = match kind.context() {
        Some(what) => format!("cannot read the {what}"),
        None => kind.to_string(),
    };
    let contexts: Vec<&str> = trace[1..].iter().filter_map(|(_, k)| k.context()).collect();
    if !contexts.is_empty() {
        msg.push_str(" (in ");
        msg.push_str(&contexts[..contexts.len().min(8)].join(", in "));
        msg.push(')');
    }
    let offset = (at.as_ptr() as usize).wrapping_sub(bytes.as_ptr() as usize);
    if offset <= bytes.len() {
        let line = bytes[..offset].iter().filter(|&&c| c == b'\n').count() + 1;
        if binary {
            msg = format!("byte {offset}: {msg}");
        } else {
            msg = format!("line {line} (byte {offset}): {msg}");
        }
    }
    msg
}
