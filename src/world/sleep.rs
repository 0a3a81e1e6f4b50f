//! Sleeping effects: the [`Sleep`] parameters every effect carries and the [`SleepState`]
//! machine they share (the rule is in [`Sleep`]'s docs).

use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::geometry::InteractionGroups;
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};

use super::StepContext;
#[cfg(any(feature = "cloth", feature = "fem", feature = "shape-matching"))]
use super::{Lifecycle, ParticleState};
use crate::collision::points_aabb;
use crate::error::{PliantError, Result};
use crate::math::{Real, Vector};

/// When an effect falls asleep, and what wakes it.
///
/// Defaults are rapier's for its rigid bodies (`RigidBodyActivation`): 0.05 m/s for 0.5 s.
///
/// The rule follows rapier's (`RigidBodyActivation` and its island manager): an effect whose
/// motion stays below [`Sleep::threshold`] for [`Sleep::time_until_sleep`] falls asleep, and
/// the rapier bodies touching it fall asleep with it, as the bodies of one rapier island sleep
/// together. "Touching" is measured cheaply and conservatively: a dynamic body with a collider
/// whose bounds overlap the effect's bounds grown by a margin. The effect's motion is measured
/// as rapier measures its bodies', by displacement: the largest distance a vertex (or a rigid
/// body's farthest point, or a water column's surface) moved over the frame, divided by the
/// frame's `dt` (contact corrections that keep a resting vertex's velocity jittering while it
/// stays put do not count). The effect may sleep only when each of those bodies moves slower
/// than the threshold too (the fastest corner of its collider's bounds, at the velocity the
/// effect's queued impulses leave it); a box resting on a jelly then sleeps in rapier with the
/// jelly and does not sink, since neither moves.
///
/// Asleep, an effect's step is one query of rapier's broad phase over its bounds (no solver
/// iteration, no contact search): it wakes when an awake dynamic body (or a moving kinematic
/// one) is in them, when a body it is attached to moves, when its parameters change, when
/// another effect's contact moves its surface, or on `wake()`. Waking, it wakes the rapier
/// bodies that fell asleep with it.
///
/// Falling asleep, an effect drops what it queued this frame on the bodies that sleep with it
/// besides impulses (forces for the next step, and the displacements of
/// [`StepContext::displace_body`]): rapier wakes a body that is moved while asleep (its
/// contacts are recomputed). Such a body therefore stays where rapier's last step put it, at
/// most one frame of gravity's fall, `|g| dt²` (2.7 mm at 1/60 s), below where the
/// displacement would have put it (2.3 mm measured on the `jelly` scene's boxes), and stays
/// there while asleep.
///
/// Costs: awake with sleeping on, one query of rapier's broad phase and a pass over the
/// vertices per frame; asleep, one query (and the cloth's look at its pins). Sleeping off
/// ([`Sleep::OFF`]) costs nothing, and an effect that has not fallen asleep steps bitwise as
/// with sleeping off.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Sleep {
    /// Whether the effect may sleep at all. Default `true`; the classic presets set `false`
    /// so that their scenes' numbers stay those of the classic exercises. Cost while awake
    /// and `true`: one query of rapier's broad phase over the effect's bounds per frame.
    pub enabled: bool,
    /// Speed (m/s) below which the effect's motion counts as still: its fastest vertex (or
    /// the farthest point of a rigid body, or the water's fastest surface rise or column
    /// velocity) and the farthest point of every dynamic rapier body touching it. Default
    /// `0.05` (rapier's). Larger sleeps sooner, with more left-over motion frozen.
    pub threshold: Real,
    /// How long (s) the motion must stay below the threshold before the effect falls
    /// asleep. Default `0.5` (rapier's).
    pub time_until_sleep: Real,
}

impl Sleep {
    /// Sleeping on with rapier's thresholds (the default).
    pub const ON: Sleep = Sleep {
        enabled: true,
        threshold: 0.05,
        time_until_sleep: 0.5,
    };

    /// Sleeping off: the effect is stepped every frame (the classic presets').
    pub const OFF: Sleep = Sleep {
        enabled: false,
        ..Self::ON
    };

    /// Checks the thresholds: finite and `>= 0`.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] naming the bad field.
    pub fn validate(&self) -> Result<()> {
        for (name, value) in [
            ("sleep.threshold", self.threshold),
            ("sleep.time_until_sleep", self.time_until_sleep),
        ] {
            if !value.is_finite() || value < 0.0 {
                return Err(PliantError::BadParameter {
                    name,
                    value,
                    expected: "finite and >= 0",
                });
            }
        }
        Ok(())
    }
}

impl Default for Sleep {
    fn default() -> Self {
        Self::ON
    }
}

/// The sleeping state of one effect: how long it has been still, whether it is asleep, and
/// the rapier bodies that fell asleep with it. `P` is what the effect compares to notice that
/// its parameters changed while it slept (usually its parameters struct).
///
/// An effect calls [`SleepState::stays_asleep`] at the start of its frame (and skips the frame
/// when it answers `true`) and [`SleepState::observe`] at the end of an awake frame.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SleepState<P> {
    /// Time (s) the motion has stayed below the threshold.
    still: Real,
    /// The parameters when the effect fell asleep; `Some` while asleep.
    asleep: Option<P>,
    /// Dynamic rapier bodies put to sleep with the effect, woken when it wakes.
    held: Vec<RigidBodyHandle>,
    /// Woken since the last frame: the held bodies are woken at the next frame.
    woken: bool,
}

impl<P> Default for SleepState<P> {
    fn default() -> Self {
        Self {
            still: 0.0,
            asleep: None,
            held: Vec::new(),
            woken: false,
        }
    }
}

impl<P: Clone + PartialEq> SleepState<P> {
    /// Whether the effect is asleep.
    pub fn is_asleep(&self) -> bool {
        self.asleep.is_some()
    }

    /// How long (s) the effect's motion has stayed below the threshold.
    pub fn still_time(&self) -> Real {
        self.still
    }

    /// Wakes the effect (a no-op when awake, except that the still time restarts). The rapier
    /// bodies that fell asleep with it are woken at its next frame.
    pub fn wake(&mut self) {
        if self.asleep.take().is_some() {
            self.woken = true;
        }
        self.still = 0.0;
    }

    /// At the start of a frame: `true` if the effect stays asleep and skips the frame. It
    /// wakes (and answers `false`) when `disturbed` (the effect's own reasons: an attached
    /// body moved), when `params` differ from those it fell asleep with, or when an awake
    /// dynamic body or a moving kinematic one has a collider, of those `groups` accepts, in
    /// `bounds`. An awake effect answers `false` and wakes the bodies it held.
    pub fn stays_asleep(
        &mut self,
        ctx: &mut StepContext<'_>,
        params: &P,
        bounds: Option<Aabb>,
        groups: InteractionGroups,
        disturbed: bool,
    ) -> bool {
        if let Some(slept) = &self.asleep {
            let stirred = disturbed
                || slept != params
                || bounds.is_some_and(|b| moving_body_in(ctx, &b, groups));
            if !stirred {
                return true;
            }
            self.wake();
        }
        if std::mem::take(&mut self.woken) {
            for h in self.held.drain(..) {
                ctx.wake_body(h);
            }
        }
        false
    }

    /// At the end of an awake frame whose fastest motion was `speed` (m/s): counts the still
    /// time and answers `true` when the effect falls asleep now (it then zeroes its own
    /// velocities). The dynamic bodies in `bounds` count with their farthest point's speed and
    /// fall asleep with the effect. Does nothing when `sleep` is off.
    pub fn observe(
        &mut self,
        ctx: &mut StepContext<'_>,
        sleep: &Sleep,
        params: &P,
        speed: Real,
        bounds: Option<Aabb>,
        groups: InteractionGroups,
    ) -> bool {
        if !sleep.enabled {
            self.still = 0.0;
            return false;
        }
        let mut near = Vec::new();
        if let Some(b) = bounds {
            ctx.colliders.candidates(&b, groups, &mut near);
        }
        let bodies = ctx.colliders.bodies();
        let colliders = ctx.colliders.colliders();
        let mut fastest = speed;
        let mut held: Vec<RigidBodyHandle> = Vec::new();
        // The bodies touching the effect, and transitively the bodies touching those (bounds
        // grown by `ISLAND_MARGIN`): one rapier island, which sleeps whole or not at all (a
        // box left awake on top of one put to sleep would wake it in rapier while the effect
        // slept under it).
        let mut frontier = near;
        let mut more = Vec::new();
        let mut k = 0;
        while k < frontier.len() {
            let Some(co) = colliders.get(frontier[k]) else {
                k += 1;
                continue;
            };
            k += 1;
            let Some((h, b)) = co.parent().and_then(|h| bodies.get(h).map(|b| (h, b))) else {
                continue;
            };
            if b.is_kinematic() && (b.linvel().length() > 0.0 || b.angvel().length() > 0.0) {
                fastest = Real::INFINITY;
                break;
            }
            if !b.is_dynamic() || b.is_soft_frame() || held.contains(&h) {
                continue;
            }
            if held.len() >= MAX_ISLAND_BODIES {
                // Too large an island to check each frame: stay awake.
                fastest = Real::INFINITY;
                break;
            }
            // The corners of its bounds, at the velocity it will have once this effect's
            // queued impulses are applied.
            let aabb = co.compute_aabb();
            for corner in aabb.vertices() {
                let v = ctx.body_velocity_at(Some(h), corner);
                fastest = fastest.max(v.length());
            }
            held.push(h);
            for &c in b.colliders() {
                if let Some(c) = colliders.get(c) {
                    let grown = c.compute_aabb().loosened(ISLAND_MARGIN);
                    ctx.colliders
                        .candidates(&grown, InteractionGroups::all(), &mut more);
                    for &m in &more {
                        if !frontier.contains(&m) {
                            frontier.push(m);
                        }
                    }
                }
            }
        }
        // A NaN speed counts as motion.
        if fastest.is_nan() || fastest >= sleep.threshold {
            self.still = 0.0;
            return false;
        }
        self.still += ctx.dt;
        if self.still < sleep.time_until_sleep {
            return false;
        }
        held.sort_unstable_by_key(|h| h.into_raw_parts());
        held.dedup();
        for &h in &held {
            ctx.sleep_body(h);
        }
        self.held = held;
        self.asleep = Some(params.clone());
        self.woken = false;
        true
    }
}

/// The fastest motion (m/s) of vertices that were at `start` a frame of `dt` seconds ago and
/// are at `now`: the largest displacement over the frame divided by `dt` (rapier measures its
/// bodies' motion the same way, by their displacement over the step: contact corrections that
/// keep a resting vertex's velocity jittering while it stays put do not count as motion).
#[cfg(any(feature = "cloth", feature = "fem", feature = "shape-matching"))]
pub(crate) fn displacement_rate(now: &[Vector], start: &[Vector], dt: Real) -> Real {
    let d2 = now
        .iter()
        .zip(start)
        .map(|(a, b)| (*a - *b).length_squared())
        .fold(0.0, Real::max);
    if dt > 0.0 {
        d2.sqrt() / dt
    } else {
        0.0
    }
}

/// The fastest of `velocities` (m/s); `0` for none.
#[cfg(any(feature = "cloth", feature = "fem", feature = "shape-matching"))]
pub(crate) fn fastest(velocities: &[Vector]) -> Real {
    velocities.iter().map(|v| v.length()).fold(0.0, Real::max)
}

/// The box in which a moving rapier body wakes a sleeping effect made of `points`: their
/// bounds grown by one frame of the effect's fall, `|g gravity_scale| dt²`, and `margin` (m).
pub(crate) fn resting_bounds(
    points: &[Vector],
    ctx: &StepContext<'_>,
    gravity_scale: Real,
    margin: Real,
) -> Option<Aabb> {
    let fall = (ctx.gravity * gravity_scale).length() * ctx.dt * ctx.dt;
    points_aabb(points, fall + margin)
}

#[cfg(any(feature = "cloth", feature = "fem", feature = "shape-matching"))]
impl<P: Clone + PartialEq> SleepState<P> {
    /// [`SleepState::observe`] for an effect made of particles (cloth, FEM body,
    /// shape-matching body), its motion the largest displacement over the frame (from the
    /// frame-start state its `life` saved). Falling asleep zeroes the velocities and makes the
    /// resting state the frame-start one, so the published surface's motion over the frame
    /// (positions against it) is nil while asleep.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn observe_particles(
        &mut self,
        ctx: &mut StepContext<'_>,
        sleep: &Sleep,
        params: &P,
        groups: InteractionGroups,
        bounds: Option<Aabb>,
        state: &mut ParticleState,
        life: &mut Lifecycle<ParticleState>,
    ) {
        if !sleep.enabled || !life.is_active() {
            return;
        }
        let speed = displacement_rate(&state.positions, &life.saved().positions, ctx.dt);
        if self.observe(ctx, sleep, params, speed, bounds, groups) {
            state.velocities.fill(Vector::ZERO);
            life.begin(state);
        }
    }
}

/// `fn is_asleep` and `fn wake` of an [`Effect`](super::Effect) impl, for an effect whose
/// [`SleepState`] is its field `sleep`.
macro_rules! sleep_methods {
    () => {
        fn is_asleep(&self) -> bool {
            self.sleep.is_asleep()
        }

        fn wake(&mut self) {
            self.sleep.wake();
        }
    };
}
pub(crate) use sleep_methods;

/// Bounds margin (m) within which two bodies count as touching for sleeping together.
const ISLAND_MARGIN: Real = 0.01;

/// The most rapier bodies an effect falls asleep with; a larger island keeps it awake.
const MAX_ISLAND_BODIES: usize = 256;

/// Whether an awake dynamic body or a moving kinematic one has a collider in `bounds`.
fn moving_body_in(ctx: &StepContext<'_>, bounds: &Aabb, groups: InteractionGroups) -> bool {
    let mut near = Vec::new();
    ctx.colliders.candidates(bounds, groups, &mut near);
    let bodies = ctx.colliders.bodies();
    let colliders = ctx.colliders.colliders();
    near.iter()
        .filter_map(|&h| colliders.get(h)?.parent())
        .filter_map(|h| bodies.get(h))
        .any(|b| {
            let moving = b.linvel().length() > 0.0 || b.angvel().length() > 0.0;
            // A body rapier flags asleep has zero velocities (`RigidBody::sleep`): one that
            // moves all the same is simulated (its island is awake), so it counts as awake.
            (b.is_dynamic() && !b.is_soft_frame() && (!b.is_sleeping() || moving))
                || (b.is_kinematic() && moving)
        })
}
