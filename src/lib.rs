//! pliant: deformables and water for rapier3d.

pub mod error;
pub mod export;
pub mod math;
pub mod mesh;

pub use error::{PliantError, Result};
