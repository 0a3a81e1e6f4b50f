//! Gmsh `.msh` 4.1 files, through `mshio`, validated before it sees them.

use std::collections::HashMap;
use std::path::Path;

use super::*;
use crate::error::{contain_parser_panic, PliantError, Result};
use crate::fem::tet_mesh::TetMesh;
use crate::math::{Real, Vector};

impl TetMesh {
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
        let msh = contain_parser_panic(path, "Gmsh parser (mshio)", || {
            mshio::parse_msh_bytes(bytes).map_err(|e| msh_error_message(bytes, &e, binary))
        })?
        .map_err(|reason| load_err(path, reason))?;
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
