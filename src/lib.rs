//! pliant: deformables and water for rapier3d.

pub mod error;
pub mod math;
pub mod mesh;

pub use error::{PliantError, Result};
