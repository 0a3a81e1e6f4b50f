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
    /// A file could not be written.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The writer's message.
        reason: String,
    },
}

/// `Result` with [`PliantError`].
pub type Result<T, E = PliantError> = std::result::Result<T, E>;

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
