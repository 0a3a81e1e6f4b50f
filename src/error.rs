//! Typed errors for bad input.
//!
//! Every builder in pliant validates its input and returns a [`PliantError`] that names the
//! offending element (a vertex index, a triangle index, a parameter name), so a user can find the
//! problem in their data. Builders that panic instead (for examples and quick scripts) say so in a
//! `# Panics` section and forward to the fallible version.

use std::path::PathBuf;

use crate::math::Real;

/// Everything that can be wrong with the input to a pliant builder or a world step.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PliantError {
    /// A mesh, particle set or grid has no elements at all.
    #[error("{what} is empty")]
    Empty {
        /// What was empty (for example "triangle mesh" or "particle set").
        what: &'static str,
    },
    /// A coordinate, mass or parameter is NaN or infinite.
    #[error("{what} {index} is not finite")]
    NonFinite {
        /// What kind of value ("vertex", "velocity", "parameter `dt`", ...).
        what: &'static str,
        /// Index of the offending element (0 for scalars).
        index: usize,
    },
    /// An element refers to a vertex that does not exist.
    #[error("{element} {index} refers to vertex {vertex}, but there are only {count} vertices")]
    BadIndex {
        /// The kind of element ("triangle", "tetrahedron", "spring", "pin").
        element: &'static str,
        /// Index of the element.
        index: usize,
        /// The vertex index it refers to.
        vertex: usize,
        /// The number of vertices.
        count: usize,
    },
    /// An element is geometrically degenerate (repeated vertex, zero area, zero length, zero volume).
    #[error("{element} {index} is degenerate: {reason}")]
    Degenerate {
        /// The kind of element ("triangle", "tetrahedron", "spring").
        element: &'static str,
        /// Index of the element.
        index: usize,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A mass is zero or negative.
    #[error("mass of {what} is {value}, it must be positive")]
    NonPositiveMass {
        /// Whose mass ("body", "vertex 12", ...).
        what: String,
        /// The offending value.
        value: Real,
    },
    /// A mass (or another quantity) is finite as given but overflows `f32` once computed (a
    /// density of `f32::MAX` times a volume, a sum of vertex masses).
    #[error("{what} is {value}: too large for f32 ({hint})")]
    TooLarge {
        /// What overflowed ("mass of vertex 3", "mass of FEM body").
        what: String,
        /// The value computed (usually infinite).
        value: Real,
        /// What to change.
        hint: &'static str,
    },
    /// The inertia tensor is singular or not positive definite (for example a flat or
    /// collinear set of points).
    #[error(
        "inertia tensor is degenerate (smallest principal moment {smallest}, largest {largest})"
    )]
    DegenerateInertia {
        /// Smallest principal moment.
        smallest: Real,
        /// Largest principal moment.
        largest: Real,
    },
    /// A mesh that must be closed (for volume and inertia) has an open or non-manifold edge.
    #[error("mesh is not closed: edge ({0}, {1}) is not shared by exactly two opposite triangles")]
    NotClosed(u32, u32),
    /// A parameter is outside its valid range.
    #[error("parameter `{name}` = {value} is out of range: {expected}")]
    BadParameter {
        /// The parameter's name as in the API.
        name: &'static str,
        /// The value given.
        value: Real,
        /// The valid range, in words.
        expected: &'static str,
    },
    /// A file could not be read or parsed.
    #[error("cannot load {path}: {reason}")]
    Load {
        /// The file.
        path: PathBuf,
        /// The loader's message.
        reason: String,
    },
    /// A mesh file's header announces a number of records (points, tetrahedra, nodes,
    /// elements) that the file does not hold: records are missing, or there are more than
    /// announced. Loaders read counts as claims and check them against what follows.
    #[error("cannot load {path}: {}", count_mismatch_message(.what, *.announced, *.found, *.header_line, *.line))]
    CountMismatch {
        /// The file.
        path: PathBuf,
        /// What is counted, plural ("points", "tetrahedra", "nodes in the $Nodes section").
        what: &'static str,
        /// The count the header announces.
        announced: u64,
        /// The count found: fewer than `announced` when records are missing; `announced + 1`
        /// when the file goes on (the loader stops at the first extra record).
        found: u64,
        /// 1-based line of the header that announces the count, 0 when unknown (binary files).
        header_line: usize,
        /// 1-based line of the first extra record, or of the file's last line when records are
        /// missing; 0 when unknown (binary files).
        line: usize,
    },
    /// An element of a mesh file names a point id (TetGen) or node tag (Gmsh) that the file
    /// does not define. Ids are given as the file wrote them.
    #[error("cannot load {path}{}: {element} {element_id} refers to {target} {id}, but {valid}", line_suffix(*.line))]
    UnknownId {
        /// The file.
        path: PathBuf,
        /// 1-based line of the element, 0 when unknown (binary files).
        line: usize,
        /// The kind of element ("tetrahedron").
        element: &'static str,
        /// The element's id (TetGen, checked to be in sequence) or tag (Gmsh).
        element_id: u64,
        /// What the element refers to ("point", "node").
        target: &'static str,
        /// The referenced id or tag as written in the file.
        id: String,
        /// The ids the file does define, in words ("the points are numbered 1..=5").
        valid: String,
    },
    /// A file could not be written.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The writer's message.
        reason: String,
    },
    /// A snapshot could not be taken: an effect of the set cannot be copied (see
    /// [`EffectClone`](crate::world::EffectClone)) or, for a serialized snapshot, does not
    /// say how to save itself ([`Effect::to_saved`](crate::world::Effect)).
    #[error("cannot snapshot effect {effect}: {what}")]
    NotSnapshottable {
        /// The effect's name ([`Effect::name`](crate::world::Effect::name)).
        effect: &'static str,
        /// What it lacks.
        what: &'static str,
    },
    /// A serialized snapshot could not be read or written: the codec's message, or a user
    /// effect's tag with no loader registered.
    #[error("snapshot: {reason}")]
    Snapshot {
        /// What went wrong.
        reason: String,
    },
}

/// `Result` with [`PliantError`].
pub type Result<T, E = PliantError> = std::result::Result<T, E>;

fn line_suffix(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(", line {line}")
    }
}

fn count_mismatch_message(
    what: &str,
    announced: u64,
    found: u64,
    header_line: usize,
    line: usize,
) -> String {
    let header = if header_line == 0 {
        "the header".to_string()
    } else {
        format!("the header on line {header_line}")
    };
    match (found > announced, line) {
        (true, 0) => format!("{header} announces {announced} {what}, but there are more"),
        (true, _) => {
            format!("line {line}: one more than the {announced} {what} that {header} announces")
        }
        (false, 0) => format!("{header} announces {announced} {what}, but there are {found}"),
        (false, _) => format!(
            "{header} announces {announced} {what}, but the file ends on line {line} after {found}"
        ),
    }
}

/// Checks that a scalar parameter is finite and satisfies `ok`.
pub(crate) fn check_param(
    name: &'static str,
    value: Real,
    expected: &'static str,
    ok: impl FnOnce(Real) -> bool,
) -> Result<()> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(PliantError::BadParameter {
            name,
            value,
            expected,
        })
    }
}

/// Runs a dependency's parser, turning a panic inside it into [`PliantError::Load`] for `path`
/// ("malformed file: the `parser` panicked on it (message)"): input that a dependency does not
/// validate never aborts the process.
pub(crate) fn contain_parser_panic<T>(
    path: &std::path::Path,
    parser: &str,
    parse: impl FnOnce() -> T,
) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(parse)).map_err(|panic| {
        let what = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        PliantError::Load {
            path: path.to_path_buf(),
            reason: format!("malformed file: the {parser} panicked on it ({what})"),
        }
    })
}
