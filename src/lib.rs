//! pliant: deformables and water for rapier3d.

pub mod collision;
pub mod error;
pub mod math;
pub mod mesh;
pub mod rigid;
#[cfg(feature = "water")]
pub mod water;
pub mod world;

pub use error::{PliantError, Result};
pub use world::{
    Diagnostics, Effect, EffectHandle, EffectId, EffectSet, EffectTiming, Health, Measure,
    RapierView, Stage, StepContext, StepTimings, World,
};

/// The names most scenes need: pliant's pipeline and rapier's builders and math.
pub mod prelude {
    pub use crate::collision::{ColliderView, ContactMaterial, PointContact};
    #[cfg(feature = "water")]
    pub use crate::water::{ShallowWater, ShallowWaterParameters};
    pub use crate::world::{
        Diagnostics, Effect, EffectHandle, EffectSet, Health, RapierView, StepContext, World,
    };
    pub use rapier3d::math::{Pose, Real, Rotation, Vector};
    pub use rapier3d::prelude::{
        ColliderBuilder, ColliderHandle, InteractionGroups, RigidBodyBuilder, RigidBodyHandle,
    };
}
