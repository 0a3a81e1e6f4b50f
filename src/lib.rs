//! pliant: deformables and water for rapier3d.

pub mod collision;
pub mod error;
#[cfg(feature = "fem")]
pub mod fem;
pub mod math;
pub mod mesh;
pub mod rigid;
pub mod world;

pub use error::{PliantError, Result};
pub use world::{
    Diagnostics, Effect, EffectHandle, EffectId, EffectSet, EffectTiming, Health, Measure,
    RapierView, Stage, StepContext, StepTimings, World,
};

/// The names most scenes need: pliant's pipeline and rapier's builders and math.
pub mod prelude {
    pub use crate::collision::{ColliderView, ContactMaterial, PointContact};
    #[cfg(feature = "fem")]
    pub use crate::fem::{FemBody, FemParameters, Material, Model, TetMesh};
    pub use crate::world::{
        Diagnostics, Effect, EffectHandle, EffectSet, Health, RapierView, StepContext, World,
    };
    pub use rapier3d::math::{Pose, Real, Rotation, Vector};
    pub use rapier3d::prelude::{
        ColliderBuilder, ColliderHandle, InteractionGroups, RigidBodyBuilder, RigidBodyHandle,
    };
}
