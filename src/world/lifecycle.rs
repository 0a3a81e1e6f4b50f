//! The lifecycle every effect shares: health, the stop with its reason, the rollback to the last
//! finite state, and the step counter.
//!
//! An effect keeps the part of its state that can go non-finite (positions, velocities,
//! heights) in one type that implements [`Rollback`], and a [`Lifecycle`] beside it:
//!
//! ```
//! use pliant::world::{Lifecycle, Rollback};
//!
//! #[derive(Clone)]
//! struct Particles { x: Vec<f32>, v: Vec<f32> }
//!
//! impl Rollback for Particles {
//!     fn is_finite(&self) -> bool {
//!         self.x.iter().chain(&self.v).all(|a| a.is_finite())
//!     }
//!     fn copy_into(&self, out: &mut Self) {
//!         out.x.clone_from(&self.x);
//!         out.v.clone_from(&self.v);
//!     }
//!     fn come_to_rest(&mut self) {
//!         self.v.iter_mut().for_each(|v| *v = 0.0);
//!     }
//! }
//!
//! let mut state = Particles { x: vec![1.0], v: vec![2.0] };
//! let mut life = Lifecycle::new(&state);
//! assert!(life.begin(&mut state)); // a frame starts: the finite state is saved
//! state.x[0] = f32::NAN; // ... and the frame goes wrong
//! if !state.is_finite() {
//!     life.stop(&mut state, "positions turned non-finite");
//! }
//! life.end();
//! assert!(!life.is_active());
//! assert_eq!((state.x[0], state.v[0]), (1.0, 0.0)); // back where the frame began, at rest
//! assert!(!life.begin(&mut state)); // a stopped effect does not step again
//! ```

use super::Health;
use crate::math::{is_finite, Vector};

/// The part of an effect's state that a [`Lifecycle`] saves each frame and restores on a stop.
pub trait Rollback {
    /// Whether every value is finite.
    fn is_finite(&self) -> bool;

    /// Copies `self` into `out`, reusing `out`'s buffers (called once per frame: it should not
    /// allocate once the buffers have their size).
    fn copy_into(&self, out: &mut Self);

    /// Makes a restored state inert: velocities to zero. Called after a rollback.
    fn come_to_rest(&mut self);
}

/// Health, stop reason, last finite state and step count of one effect.
///
/// Cost: one copy of the rollback state per frame (see [`Rollback::copy_into`]).
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Lifecycle<S> {
    health: Health,
    steps: u64,
    last_finite: S,
}

impl<S: Rollback + Clone> Lifecycle<S> {
    /// A lifecycle for an effect that starts in `state` (which must be finite: builders check).
    pub fn new(state: &S) -> Self {
        Self {
            health: Health::Active,
            steps: 0,
            last_finite: state.clone(),
        }
    }
}

impl<S: Rollback> Lifecycle<S> {
    /// Active, or stopped with the reason.
    pub fn health(&self) -> &Health {
        &self.health
    }

    /// `true` unless stopped.
    pub fn is_active(&self) -> bool {
        self.health.is_active()
    }

    /// Frames stepped (counted by [`Lifecycle::end`]).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The state saved at the start of the last frame (the one a stop rolls back to): the
    /// frame-start positions the contact pass between effects needs.
    pub fn saved(&self) -> &S {
        &self.last_finite
    }

    /// The start of a frame. Returns `false` when the effect must not step: it is stopped, or
    /// `state` is not finite (set so between steps, for example through a `positions_mut`),
    /// which stops it here with the reason "state was set to a non-finite value". Otherwise
    /// saves `state` as the one to roll back to and returns `true`.
    pub fn begin(&mut self, state: &mut S) -> bool {
        if !self.health.is_active() {
            return false;
        }
        if !state.is_finite() {
            self.stop(state, "state was set to a non-finite value");
            return false;
        }
        state.copy_into(&mut self.last_finite);
        true
    }

    /// [`Lifecycle::begin`], then the effect's parameter check: a bad parameter (set between
    /// steps, the fields being public) stops the effect here, where it stands and at rest, with
    /// the reason "bad parameters: " and the error. Returns whether the frame may run.
    pub fn begin_checked(&mut self, state: &mut S, params: crate::Result<()>) -> bool {
        if !self.begin(state) {
            return false;
        }
        if let Err(e) = params {
            self.stop(state, format!("bad parameters: {e}"));
            return false;
        }
        true
    }

    /// Stops the effect: `state` goes back to the last finite state saved by
    /// [`Lifecycle::begin`] (or the initial one), at rest, and the health records `reason` and
    /// the step. A stopped effect stays stopped.
    pub fn stop(&mut self, state: &mut S, reason: impl Into<String>) {
        self.last_finite.copy_into(state);
        state.come_to_rest();
        self.health = Health::Stopped {
            reason: reason.into(),
            step: self.steps,
        };
    }

    /// The end of a frame that began: counts it.
    pub fn end(&mut self) {
        self.steps += 1;
    }
}

/// Positions (m) and velocities (m/s) of a set of particles: the rollback state of the effects
/// made of vertices (cloth, FEM bodies, shape-matching bodies).
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ParticleState {
    /// Positions, world frame (m).
    pub positions: Vec<Vector>,
    /// Velocities, world frame (m/s).
    pub velocities: Vec<Vector>,
}

impl ParticleState {
    /// A state from its parts (one velocity per position).
    pub fn new(positions: Vec<Vector>, velocities: Vec<Vector>) -> Self {
        Self {
            positions,
            velocities,
        }
    }
}

impl Rollback for ParticleState {
    fn is_finite(&self) -> bool {
        self.positions.iter().all(|&p| is_finite(p))
            && self.velocities.iter().all(|&v| is_finite(v))
    }

    fn copy_into(&self, out: &mut Self) {
        out.positions.clone_from(&self.positions);
        out.velocities.clone_from(&self.velocities);
    }

    fn come_to_rest(&mut self) {
        self.velocities.iter_mut().for_each(|v| *v = Vector::ZERO);
    }
}
