//! pliant's stages around bevy_rapier's step, and the contract for bevy_rapier's timestep
//! modes.

use bevy::ecs::prelude::*;
use bevy::time::Time;
use bevy_rapier3d::prelude::{
    RapierConfiguration, RapierContextColliders, RapierContextSimulation, RapierRigidBodySet,
    SimulationMode, SimulationToRenderTime, TimestepMode,
};
use pliant::{EffectSet, RapierView};

use crate::spawn::PliantBody;
use crate::PliantDiagnostics;

/// pliant's effects of one rapier context, on the context's entity (the one with
/// `RapierContextSimulation`; inserted when that component is added).
#[derive(Component, Default)]
pub struct PliantEffects {
    /// The effects, stepped in insertion order. Read an effect with the typed handle of its
    /// [`PliantBody`] (`effects[body.cloth_handle().unwrap()]`).
    pub effects: EffectSet,
    last_steps: usize,
    last_dt: f32,
}

impl PliantEffects {
    /// rapier steps (substeps included) bevy_rapier ran in this context's last tick.
    pub fn last_rapier_steps(&self) -> usize {
        self.last_steps
    }

    /// The time step the effects advanced by in the last tick (s); 0 when no rapier step ran.
    pub fn last_dt(&self) -> f32 {
        self.last_dt
    }
}

pub(crate) fn add_effect_set(event: On<Add<RapierContextSimulation>>, mut commands: Commands) {
    commands
        .entity(event.event().entity)
        .insert(PliantEffects::default());
}

/// How pliant runs under a bevy_rapier timestep mode (see the README's contract).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimestepSupport {
    /// `Fixed { substeps: 1 }`, `Variable { substeps: 1 }`: one rapier step per tick, between
    /// pliant's stage 1 and stage 3, both with that step's `dt`: the coupling contract of
    /// `pliant::World::step` holds exactly.
    OneStepPerTick,
    /// `Fixed` or `Variable` with `substeps > 1`: rapier runs that many substeps per tick;
    /// pliant's stage-1 forces act on all of them (a force over the whole tick), and stage 3
    /// advances the effects once by the tick's `dt` against the poses after the last substep.
    Substeps(usize),
    /// `Interpolated`: rapier runs zero or more steps per tick. pliant runs stage 1 only when at
    /// least one step will run, and stage 3 once per rapier step that ran (each by the step's
    /// `dt`, against the poses after the last one); with none, stage 3 runs with `dt = 0`,
    /// which takes stage 1's forces off and advances nothing. pliant's meshes show the latest
    /// step; they are not interpolated.
    ZeroOrMoreSteps,
}

/// The contract for a timestep mode.
pub fn timestep_contract(mode: &TimestepMode) -> TimestepSupport {
    match *mode {
        TimestepMode::Fixed { substeps, .. } | TimestepMode::Variable { substeps, .. } => {
            if substeps <= 1 {
                TimestepSupport::OneStepPerTick
            } else {
                TimestepSupport::Substeps(substeps)
            }
        }
        TimestepMode::Interpolated { .. } => TimestepSupport::ZeroOrMoreSteps,
    }
}

pub(crate) fn check_timestep_mode(mode: &TimestepMode) {
    match timestep_contract(mode) {
        TimestepSupport::OneStepPerTick => {
            log::info!("bevy_pliant: timestep mode {mode:?}: one rapier step per tick (supported)")
        }
        TimestepSupport::Substeps(n) => log::warn!(
            "bevy_pliant: timestep mode {mode:?}: {n} rapier substeps per tick; pliant's forces \
             act on all of them and its effects advance once per tick, against the poses after \
             the last substep"
        ),
        TimestepSupport::ZeroOrMoreSteps => log::warn!(
            "bevy_pliant: timestep mode {mode:?}: rapier runs zero or more steps per tick; \
             pliant's effects advance once per rapier step that ran (against the last poses), \
             no forces stay on a tick without a step, and pliant's meshes are not interpolated. \
             Use TimestepMode::Fixed (in FixedUpdate for real time) for the exact coupling"
        ),
    }
}

/// The `dt` of the rapier step bevy_rapier is about to run in this tick (per outer step for
/// `Interpolated`), computed as bevy_rapier computes it; 0 when it will run none.
fn planned_dt(mode: &TimestepMode, config: &RapierConfiguration, delta: f32, diff: f32) -> f32 {
    if !config.physics_pipeline_active || config.simulation_mode != SimulationMode::Full {
        return 0.0;
    }
    let (dt, substeps) = match *mode {
        TimestepMode::Fixed { dt, substeps } => (dt, substeps),
        TimestepMode::Variable {
            max_dt,
            time_scale,
            substeps,
        } => ((delta * time_scale).min(max_dt), substeps),
        TimestepMode::Interpolated {
            dt,
            time_scale,
            substeps,
        } => {
            if diff + delta <= 0.0 {
                return 0.0;
            }
            (dt * time_scale, substeps)
        }
    };
    if dt / substeps as f32 > 0.0 {
        dt
    } else {
        0.0
    }
}

#[allow(clippy::type_complexity)]
pub(crate) fn before_rigid(
    mut contexts: Query<(
        &mut PliantEffects,
        &RapierContextSimulation,
        &RapierContextColliders,
        &mut RapierRigidBodySet,
        &RapierConfiguration,
        &SimulationToRenderTime,
    )>,
    mode: Res<TimestepMode>,
    time: Res<Time>,
) {
    if mode.is_changed() {
        check_timestep_mode(&mode);
    }
    for (mut effects, sim, colliders, mut rb, config, s2r) in &mut contexts {
        let dt = planned_dt(&mode, config, time.delta_secs(), s2r.diff);
        let effects = &mut effects.effects;
        if effects.is_empty() || dt <= 0.0 {
            continue;
        }
        let view = RapierView {
            gravity: config.gravity,
            dt,
            bodies: &mut rb.bodies,
            colliders: &colliders.colliders,
            broad_phase: &sim.broad_phase,
            narrow_phase: &sim.narrow_phase,
            scan: false,
        };
        if let Err(e) = effects.before_rigid(view) {
            log::error!("bevy_pliant: stage 1: {e}");
        }
    }
}

#[allow(clippy::type_complexity)]
pub(crate) fn after_rigid(
    mut contexts: Query<(
        &mut PliantEffects,
        &RapierContextSimulation,
        &RapierContextColliders,
        &mut RapierRigidBodySet,
        &RapierConfiguration,
    )>,
    mode: Res<TimestepMode>,
) {
    for (mut p, sim, colliders, mut rb, config) in &mut contexts {
        // bevy_rapier's step statistics are stale when its pipeline is paused (it does not
        // call its step then), and collision-only steps integrate no bodies.
        let steps =
            if config.physics_pipeline_active && config.simulation_mode == SimulationMode::Full {
                sim.step_stats().num_steps
            } else {
                0
            };
        let (dt, calls) = match *mode {
            _ if steps == 0 => (0.0, 1),
            TimestepMode::Fixed { .. } | TimestepMode::Variable { .. } => {
                (sim.integration_parameters.dt, 1)
            }
            TimestepMode::Interpolated {
                dt,
                time_scale,
                substeps,
            } => (dt * time_scale, (steps / substeps.max(1)).max(1)),
        };
        p.last_steps = steps;
        p.last_dt = dt * calls as f32;
        let effects = &mut p.effects;
        if effects.is_empty() {
            continue;
        }
        for _ in 0..calls {
            let view = RapierView {
                gravity: config.gravity,
                dt,
                bodies: &mut rb.bodies,
                colliders: &colliders.colliders,
                broad_phase: &sim.broad_phase,
                narrow_phase: &sim.narrow_phase,
                scan: false,
            };
            if let Err(e) = effects.after_rigid(view) {
                log::error!("bevy_pliant: stage 3: {e}");
            }
        }
    }
}

pub(crate) fn write_diagnostics(
    mut bodies: Query<(&PliantBody, &mut PliantDiagnostics)>,
    contexts: Query<&PliantEffects>,
) {
    for (body, mut diag) in &mut bodies {
        let Some(live) = body.live() else { continue };
        let Ok(p) = contexts.get(live.context) else {
            continue;
        };
        let id = live.handle.id();
        let Some((_, effect)) = p.effects.iter().find(|(i, _)| *i == id) else {
            continue;
        };
        diag.name = effect.name();
        diag.diagnostics = effect.diagnostics();
        diag.timing = p
            .effects
            .timings()
            .effects
            .iter()
            .find(|t| t.id == Some(id))
            .cloned()
            .unwrap_or_default();
        diag.rapier_steps = p.last_steps;
        diag.dt = p.last_dt;
        diag.error = None;
    }
}
