//! What effects report after each step: [`Health`], [`Diagnostics`] and their [`Measure`]s,
//! and the pipeline's own [`StepTimings`].

use std::time::Duration;

use super::EffectId;

/// Whether an effect is still being simulated.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Health {
    /// Stepping normally.
    #[default]
    Active,
    /// Stopped after its state turned non-finite (or another unrecoverable failure); it no
    /// longer moves and no longer touches rapier. The world keeps stepping.
    Stopped {
        /// What went wrong, in words.
        reason: String,
        /// The effect's own step count when it stopped.
        step: u64,
    },
}

impl Health {
    /// `true` unless stopped.
    pub fn is_active(&self) -> bool {
        matches!(self, Health::Active)
    }
}

/// One named accuracy or cost measure of an effect's last step.
#[derive(Clone, Debug, PartialEq)]
pub struct Measure {
    /// Name, e.g. `"residual"`, `"max_strain"`, `"cg_iterations"`.
    pub name: &'static str,
    /// Value.
    pub value: f64,
    /// Unit, e.g. `"m"`, `"N"`, `""` for dimensionless.
    pub unit: &'static str,
}

impl Measure {
    /// A measure called `name` with `value` in `unit` (`""` for dimensionless).
    pub fn new(name: &'static str, value: f64, unit: &'static str) -> Self {
        Measure { name, value, unit }
    }
}

/// What an effect reports after each step (see [`Effect::diagnostics`](super::Effect::diagnostics)).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Diagnostics {
    /// Active or stopped.
    pub health: Health,
    /// Number of contacts handled in the last step.
    pub contacts: usize,
    /// The solver's accuracy and cost measures of the last step.
    pub measures: Vec<Measure>,
}

impl Diagnostics {
    /// The value of the measure called `name`, if reported.
    pub fn measure(&self, name: &str) -> Option<f64> {
        self.measures
            .iter()
            .find(|m| m.name == name)
            .map(|m| m.value)
    }
}

/// Time spent by one effect in the last step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EffectTiming {
    /// The effect.
    pub id: Option<EffectId>,
    /// Its [`Effect::name`](super::Effect::name).
    pub name: &'static str,
    /// Time in [`Effect::before_rigid`](super::Effect::before_rigid).
    pub before_rigid: Duration,
    /// Time in [`Effect::after_rigid`](super::Effect::after_rigid).
    pub after_rigid: Duration,
    /// Ledger entries it pushed that were refused as non-finite.
    pub rejected: usize,
    /// Ledger entries it pushed in the stage in which it stopped, discarded unapplied.
    pub discarded: usize,
}

/// Stage timings of the last step, readable after each step
/// ([`World::timings`](super::World::timings), [`EffectSet::timings`](super::EffectSet::timings)).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepTimings {
    /// All effects' `before_rigid`, plus applying their forces.
    pub before_rigid: Duration,
    /// rapier's `PhysicsPipeline::step`.
    pub rigid: Duration,
    /// All effects' `after_rigid`, plus applying their impulses.
    pub after_rigid: Duration,
    /// The whole step.
    pub total: Duration,
    /// Per effect, in stepping order.
    pub effects: Vec<EffectTiming>,
}
