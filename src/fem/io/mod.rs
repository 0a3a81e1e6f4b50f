//! Tet-mesh files: TetGen `.node`/`.ele` (0- or 1-based ids, [`tetgen`]) and Gmsh `.msh`
//! version 4.1 (ASCII or binary, parsed by the `mshio` crate, [`gmsh`]). Counts in a file are
//! claims, never allocations: memory is reserved for what the file's size can hold, and the
//! counts are checked against what was read.

mod gmsh;
mod tetgen;

use std::path::Path;

use crate::error::{PliantError, Result};

pub(super) fn load_err(path: &Path, reason: impl Into<String>) -> PliantError {
    PliantError::Load {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

pub(super) fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| load_err(path, e.to_string()))
}

/// The non-empty lines of a TetGen file with `#` comments removed, with their 1-based line
/// numbers.
pub(super) fn tetgen_lines(text: &str) -> impl Iterator<Item = (usize, Vec<&str>)> {
    text.lines().enumerate().filter_map(|(i, l)| {
        let l = l.split('#').next().unwrap_or("");
        let words: Vec<&str> = l.split_whitespace().collect();
        (!words.is_empty()).then_some((i + 1, words))
    })
}

pub(super) fn parse_num<T: std::str::FromStr>(
    path: &Path,
    line: usize,
    word: &str,
    what: &str,
) -> Result<T> {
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
pub(super) const MIN_NODE_LINE: usize = 8;
pub(super) const MIN_ELE_LINE: usize = 10;

/// The capacity to reserve for `count` records that a header announces: at most what
/// `text_len` bytes of records of at least `min_record` bytes can hold. The vectors grow as
/// records arrive, and the count is checked against what was read.
pub(super) fn claimed_capacity(count: u64, text_len: usize, min_record: usize) -> usize {
    count.min((text_len / min_record) as u64) as usize
}

/// The optional header field `index` of a TetGen header (`default` when absent).
pub(super) fn header_field(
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
pub(super) fn check_record_id(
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
