//! The knobs of a [`ShallowWater`](super::ShallowWater).

use rapier3d::geometry::InteractionGroups;

use crate::error::{check_param, Result};
use crate::math::Real;
use crate::validate::{check_count, check_iterations, MAX_FOOTPRINT_SAMPLES, MAX_WAVE_STEPS};
use crate::world::Sleep;

/// Conjugate-gradient settings of the virtual-height and surface-level solves.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CgParameters {
    /// Stop when the residual is below this fraction of the right-hand side, `|b - A x| <=
    /// tolerance |b|` (dimensionless; for the surface level, `b` holds the surface's deviation
    /// from rest, so it is relative to the waves). Default `1e-6`. Cost: iterations grow like
    /// `log(1 / tolerance)`, about 24 per solve at `1e-6` and 13 at `1e-4` on the classic
    /// pool. The accuracy-cost sweep (`cargo run --release --example accuracy_report`) measured
    /// the visible surface within `1e-6` m of a `1e-12` reference at `1e-6`, 2 mm off at
    /// `1e-4` and 1 to 7 cm off from `1e-3` up. `0.0` iterates to the cap. (The classic exercise
    /// stops at an absolute `r.r < 1e-10`, about `1e-8` relative for a 1 m cube.)
    pub tolerance: Real,
    /// Iteration cap per solve. Default `128` (the classic exercise). Cost: at most this many
    /// applications of the masked Laplacian per solve. In
    /// `1..=`[`MAX_ITERATIONS`](crate::validate::MAX_ITERATIONS).
    pub max_iterations: u32,
}

impl Default for CgParameters {
    fn default() -> Self {
        Self {
            tolerance: 1.0e-6,
            max_iterations: 128,
        }
    }
}

/// Linear drag of the water on submerged bodies, so they settle (see the
/// [module docs](super#water-to-body)).
///
/// Each submerged column of a body gets `F = -rho_w V_col (horizontal v_x, vertical v_y,
/// horizontal v_z)`, with `V_col` the column's submerged volume and `v` the body's velocity at
/// the column point. The coefficients are rates (1/s): a floating body, whose displaced water
/// weighs what it weighs, is slowed like `dv/dt = -rate v`. Integrated implicitly in the frame
/// (see [`ShallowWater`](super::ShallowWater)), so even a very light body cannot be thrown
/// backwards by it.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct WaterDrag {
    /// Drag rate on vertical motion (1/s). Default `3.0`. A floating body's heave is then
    /// damped with ratio `rate / (2 omega)`, `omega = sqrt(g / draft)` its heave frequency:
    /// 0.24 for a draft of 0.25 m. `0.0` switches it off.
    pub vertical: Real,
    /// Drag rate on horizontal motion (1/s). Default `1.0`. `0.0` switches it off.
    pub horizontal: Real,
}

impl Default for WaterDrag {
    fn default() -> Self {
        Self {
            vertical: 3.0,
            horizontal: 1.0,
        }
    }
}

/// The classic exercise's wave numbers, *per wave step*: what the wave kernel runs on each
/// frame ([`kernels::wave_step`](super::kernels::wave_step) and the virtual-height update; the
/// scheme is in the [module docs](super#the-height-field)).
///
/// [`ShallowWaterParameters`] derives them every frame from its physical values, the frame's
/// `dt` and the grid's spacing ([`ShallowWaterParameters::coefficients`]). Given as
/// [`ShallowWaterParameters::per_step`], they are used as they are, whatever the frame rate and
/// spacing: that is how the classic exercise states them ([`WaveCoefficients::classic`]), and
/// how its scenes reproduce it bit for bit. Then the waves' speed scales with `dx / dt`, their
/// damping time with `dt` (see the [module docs](super#units)).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct WaveCoefficients {
    /// The lumped wave rate `c^2 dt_w^2 / dx^2` (dimensionless), `dt_w` the wave step: the
    /// square of the Courant number. Classic `0.005`: with spacing 0.1 m and 8 wave steps at
    /// 60 Hz, waves of 3.39 m/s. Stable up to `0.5`.
    pub rate: Real,
    /// Factor on the surface velocity per wave step (dimensionless; `exp(-k dt_w)` for a decay
    /// rate `k`). Classic `0.996`: wave motion decays by `e` in about 0.52 s at 480 wave steps
    /// per second. `1.0` switches damping off.
    pub damping: Real,
    /// Fraction of the virtual heights applied per wave step, the classic "gamma diminish"
    /// (dimensionless, `0..=1`; `(push_rate dt_w)^2` for a
    /// [`ShallowWaterParameters::push_rate`]). Classic `0.004`. Larger values push water out
    /// from under a body faster (sharper waves from moving bodies); `1.0` brings the masked
    /// columns to the body's bottom in one wave step; `0.0` switches the body-to-water coupling
    /// off. Stable over the whole range: the tests sweep it from 0 to 1 (a floating box and a
    /// drop: no wave higher than the drop's, all decayed after 12 s). An early version without
    /// the covered fractions, with the level solved for the whole depth and the classic mask,
    /// piled water up around bodies from about `0.1` and diverged from about `0.7`.
    pub gamma: Real,
    /// Wave steps per frame. Classic `8`. Cost: linear (one pass over the grid and one
    /// virtual-height solve per touching body per wave step). `0` freezes the water (no waves,
    /// no body-to-water coupling; buoyancy still acts on the frozen surface). At most
    /// [`MAX_WAVE_STEPS`](crate::validate::MAX_WAVE_STEPS).
    pub wave_steps: u32,
}

impl WaveCoefficients {
    /// The classic exercise's numbers: rate `0.005`, damping `0.996`, gamma `0.004`, 8 wave
    /// steps per frame.
    pub fn classic() -> Self {
        Self {
            rate: 0.005,
            damping: 0.996,
            gamma: 0.004,
            wave_steps: 8,
        }
    }

    /// These coefficients rescaled to `wave_steps` per frame so the waves stay physically the
    /// same at the same frame rate: the wave speed (`rate` scales with `(old / new)^2`), the
    /// damping time (`damping` to the power `old / new`) and the push of bodies on the water
    /// (`gamma` scales with `(old / new)^2` like `rate`: the virtual-height update is a term of
    /// the wave equation's acceleration, `gamma / dt_w^2` in physical units). `wave_steps = 0`
    /// is returned unchanged. `gamma` is capped at 1 (from 8 wave steps, at fewer than 1 per
    /// frame).
    pub fn with_wave_steps(&self, wave_steps: u32) -> Self {
        if wave_steps == 0 || self.wave_steps == 0 {
            return Self {
                wave_steps,
                ..*self
            };
        }
        let ratio = self.wave_steps as f64 / wave_steps as f64;
        Self {
            rate: (self.rate as f64 * ratio * ratio) as Real,
            damping: (self.damping as f64).powf(ratio) as Real,
            gamma: (self.gamma as f64 * ratio * ratio).min(1.0) as Real,
            wave_steps,
        }
    }

    /// Checks every value.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`](crate::PliantError::BadParameter) naming the first value
    /// out of range (`per_step.rate`, `per_step.damping`, `per_step.gamma` or
    /// `per_step.wave_steps`).
    pub fn validate(&self) -> Result<()> {
        check_param("per_step.rate", self.rate, "in (0, 0.5]", |r| {
            r > 0.0 && r <= 0.5
        })?;
        check_param("per_step.damping", self.damping, "in [0, 1]", |d| {
            (0.0..=1.0).contains(&d)
        })?;
        check_param("per_step.gamma", self.gamma, "in [0, 1]", |g| {
            (0.0..=1.0).contains(&g)
        })?;
        check_count(
            "per_step.wave_steps",
            self.wave_steps,
            0,
            MAX_WAVE_STEPS,
            "in [0, 1000] (MAX_WAVE_STEPS)",
        )
    }
}

/// The per-wave-step numbers one frame runs on, in `f64` (what the kernels take).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct FrameWaves {
    /// The Courant number `c dt_w / dx` (`sqrt(rate)` for the classic numbers).
    pub(super) courant: f64,
    pub(super) rate: f64,
    pub(super) damping: f64,
    pub(super) gamma: f64,
    pub(super) steps: u32,
}

/// Stability bound of the wave step's Courant number `c dt_w / dx` on the square grid,
/// `1 / sqrt 2` (`rate <= 0.5`, von Neumann).
pub const MAX_COURANT: Real = std::f32::consts::FRAC_1_SQRT_2;

/// The knobs of a [`ShallowWater`](super::ShallowWater).
///
/// The waves are set in physical units: their speed (m/s), their decay rate (1/s) and how fast
/// bodies push water aside (1/s). Each frame turns them into the per-wave-step numbers of the
/// classic scheme ([`ShallowWaterParameters::coefficients`], [`WaveCoefficients`]) for that
/// frame's `dt` and the grid's spacing `dx`, with as many wave steps as the Courant rule asks:
///
/// ```text
/// wave_steps     = max(min_wave_steps, ceil(c dt / (courant dx)), ceil(push_rate dt))
/// rate           = (c dt_w / dx)^2 sqrt(damping factor),       dt_w = dt / wave_steps
/// damping factor = exp(-damping dt_w)
/// gamma          = (push_rate dt_w)^2
/// ```
///
/// (the `sqrt(damping factor)` keeps the damped scheme's frequencies those of the damped wave
/// equation `h_tt = c^2 lap h - k h_t` to second order in `dt_w`; one wave step more while
/// `rate > (1 + damping factor) / 4`, the damped scheme's stability bound, which only a strong
/// damping on long frames reaches), so the same water behaves the
/// same at any frame rate and any spacing: tested on the pool scene, a dropped box's first wave
/// reaches a probe at the same time and with the same height at 30, 60 and 120 Hz and with
/// 0.1 m and 0.05 m columns, within 5 % (3.7 % at most, the first peak on 0.05 m columns at
/// 30 Hz; with [`FrameCoupling::Predicted`], the default).
///
/// The defaults are a game's: waves of 3 m/s (shallow water about 0.9 m deep) decaying by `e`
/// in 0.5 s, 1 wave step per frame at 60 Hz on 0.1 m columns (the classic runs 8).
/// [`ShallowWaterParameters::classic`] is the classic exercise, stated per wave step
/// ([`ShallowWaterParameters::per_step`]) as the exercise does.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ShallowWaterParameters {
    /// Speed of the waves, `c` (m/s), the same for every wave length (the linear wave
    /// equation). Default `3.0`. Shallow-water theory gives `sqrt(g depth)`
    /// ([`kernels::shallow_water_speed`](super::kernels::shallow_water_speed): 3.13 m/s for water
    /// 1 m deep), which holds for waves much longer than the depth; ripples on deeper water are
    /// slower, so the speed is set here rather than derived from the rest depth. Cost: the wave
    /// steps per frame grow linearly with it (the Courant rule). No off value (`> 0`; to freeze
    /// the water, [`WaveCoefficients::wave_steps`] `= 0` in [`ShallowWaterParameters::per_step`]).
    pub wave_speed: Real,
    /// Damping of the wave motion, `k` (1/s), the damped wave equation's
    /// `h_tt = c^2 lap h - k h_t`: a wave's height decays like `exp(-k t / 2)` (its energy like
    /// `exp(-k t)`), and a surface moving without slope loses its speed like `exp(-k t)`.
    /// Default `2.0`: waves lose a factor `e` of their height in 1 s. Free. `0.0` switches
    /// damping off (waves then ring until the bodies' drag takes them).
    pub damping: Real,
    /// How fast a body pushes the water out from under it (1/s): the water under a body moves
    /// to the body's bottom like an undamped spring of this angular frequency, a part of the way
    /// each wave step (the classic "gamma diminish", `gamma = (push_rate dt_w)^2`). Default
    /// `30.0` (the classic gamma 0.004 at 480 wave steps per second is 30.4 /s). Larger values
    /// push water aside sooner (sharper waves from moving bodies). Cost: at least
    /// `push_rate dt` wave steps per frame (so `gamma <= 1`), 1 at 60 Hz for the default. `0.0`
    /// switches the body-to-water coupling off (bodies still float on the surface). The forces
    /// on bodies do not depend on it (see the [module docs](super#units)).
    pub push_rate: Real,
    /// The largest Courant number `c dt_w / dx` of a wave step (dimensionless, in
    /// `(0, MAX_COURANT]`, [`MAX_COURANT`] `= 1 / sqrt 2` the stability bound). Default `0.5`
    /// (a safety factor of 0.71). Cost: the wave steps per frame are `c dt / (courant dx)`,
    /// rounded up: 1 at 60 Hz with 0.1 m columns and the default speed, 2 with 0.05 m columns
    /// or at 30 Hz.
    /// Smaller values run more wave steps; on this scheme they do not make the waves more
    /// accurate (the spatial error dominates, and the time error partly cancels it), they only
    /// resolve the push of bodies more finely. No off value (the rule always applies; raise
    /// [`min_wave_steps`](Self::min_wave_steps) to run more).
    pub courant: Real,
    /// The fewest wave steps per frame (an accuracy knob for the push of bodies). Default `1`.
    /// Cost: linear in the wave steps run. `0` and `1` are the same (the rule asks for at least
    /// one). At most [`MAX_WAVE_STEPS`](crate::validate::MAX_WAVE_STEPS); a frame whose Courant
    /// rule asks for more (a huge `wave_speed` on fine columns) stops the water with the
    /// reason.
    pub min_wave_steps: u32,
    /// The classic scheme's per-wave-step numbers, used as they are instead of the physical
    /// values above (which are then ignored), whatever the frame rate and spacing. Default
    /// `None`; [`ShallowWaterParameters::classic`] sets [`WaveCoefficients::classic`].
    pub per_step: Option<WaveCoefficients>,
    /// Conjugate-gradient settings for the virtual heights (every wave step) and the surface
    /// level under bodies (once per frame).
    pub cg: CgParameters,
    /// Vertical lines per axis and column for the shapes that have no closed boundary mesh
    /// (height fields, half spaces, polylines, round shapes; dimensionless, `>= 1`): each line
    /// that hits stands for a `dx / s` square from the shape's bottom to its top. Default `4`.
    /// Cost: `s^2` pairs of parry ray casts per column under such a shape per frame. Boxes,
    /// balls, capsules, cylinders, cones, convex polyhedra, triangle meshes and compounds of
    /// them do not use it: their boundary is clipped to the columns exactly. In
    /// `1..=`[`MAX_FOOTPRINT_SAMPLES`](crate::validate::MAX_FOOTPRINT_SAMPLES).
    pub footprint_samples: u32,
    /// Water density (kg/m³) for buoyancy and drag. Default `1000`. `0.0` switches the forces on
    /// bodies off (the water still feels the bodies).
    pub density: Real,
    /// Drag on submerged bodies. Default [`WaterDrag::default`].
    pub drag: WaterDrag,
    /// Which colliders the water interacts with, as rapier's collision groups. Default: all.
    pub groups: InteractionGroups,
    /// When the water falls asleep (no wave step, no footprint or level solve: one query of
    /// rapier's broad phase over the pool per frame; see [`crate::world::Sleep`]): its surface
    /// rises or falls nowhere faster than `0.05` m/s, and the dynamic bodies in it move slower
    /// than that, for `0.5` s; the bodies at rest in it sleep with it (their buoyancy is not
    /// needed while nothing moves). It stays awake while a pliant body floats in it, and a
    /// rapier body moving in or into it wakes it. Default [`Sleep::ON`];
    /// [`ShallowWaterParameters::classic`] has [`Sleep::OFF`].
    pub sleep: Sleep,
    /// How the forces on rapier bodies and the bodies' push on the water follow the body
    /// through the frame. Default [`FrameCoupling::Predicted`];
    /// [`ShallowWaterParameters::classic`] has [`FrameCoupling::Held`] (the classic scenes bit
    /// for bit).
    pub frame_coupling: FrameCoupling,
}

/// How the water follows a rapier body through a frame (see the
/// [module docs](super#water-to-body)): the buoyancy is always computed once, from the poses
/// and the surface at the start of the frame, and held through rapier's step.
///
/// A 1.5 x 0.5 x 1.5 m box of density 800 dropped from 5 cm above the surface of the default
/// water on 0.1 m columns plunges to -0.297 / -0.250 / -0.227 m (its centre) at 30 / 60 /
/// 120 Hz with `Held`, -0.242 / -0.228 / -0.218 m with `Predicted`, and the first wave it
/// sends to a probe 4 m away is 26.14 / 27.76 / 28.69 mm high with `Held`, 27.34 / 27.89 /
/// 28.68 mm with `Predicted`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum FrameCoupling {
    /// The classic coupling. The drag is the one at the start of the frame, scaled by
    /// `1 / (1 + dt c)` with `c` one bound of the linear and angular rates at which it slows
    /// the body (backward Euler for a body moving straight), so the damping felt depends on the
    /// frame rate: the bound holds the angular rate too, and for the box above it is about
    /// 8.8 /s against the 3 /s of its heave, so its heave is damped 23 % less than the drag
    /// asks at 30 Hz, 7 % less at 120 Hz. The bodies' bottoms are held where the frame found
    /// them through all its wave steps.
    Held,
    /// The drag integrated exactly over the frame with the frame's buoyancy and gravity, and
    /// the bottoms moving with the bodies through the wave steps.
    ///
    /// Drag: per body, a force through the centre of mass and a torque such that rapier's
    /// step ends the frame with the velocity of `v' = a0 - c v` integrated exactly (per axis,
    /// `a0` the acceleration of the buoyancy and gravity, `c = rho_w k V / m` the drag's own
    /// rate on that axis): `D = F_drag phi(c dt) - m a0 (1 - phi(c dt))`,
    /// `phi(x) = (1 - e^-x) / x`, `F_drag` the drag at the start of the frame (its rotational
    /// part too); the same for the torque, with the angular rate's bound of `Held` and the
    /// buoyancy's torque. So the damping is the same at any frame rate, never reverses a
    /// velocity (a cube as dense as the water, launched under the surface, slows like
    /// `exp(-k t)` to 0.01 % at 30, 60 and 120 Hz; with `Held` it keeps 7.9 / 4.2 / 2.2 % more
    /// of its horizontal speed after 0.5 s), and a body at rest at its draft (no net force)
    /// feels none. A body resting on the floor, partly out of the water, is pushed up by
    /// `1 - phi(c dt)`, about `c dt / 2`, of its weight less its buoyancy: its contact with
    /// the floor holds that much less (0.6 % at 60 Hz for a body twice as dense as the water,
    /// half out of it).
    ///
    /// Bottoms: on frames of several wave steps, each wave step pushes the water to the
    /// bottoms where the body is when that wave step starts (moved by the body's velocity over
    /// the coming step, its velocity now plus what the water's forces and gravity add, at each
    /// column's centre; contacts and the user's forces are not foreseen), as if the footprints
    /// were found again each wave step. A frame of one wave step is the same as `Held`.
    ///
    /// Cost: one pass over each body's columns per frame for the drag (as `Held`), and on
    /// frames of several wave steps one over the region's columns for the bottoms' velocities
    /// and one multiply-add per masked column and wave step.
    #[default]
    Predicted,
}

impl Default for ShallowWaterParameters {
    fn default() -> Self {
        Self {
            wave_speed: 3.0,
            damping: 2.0,
            push_rate: 30.0,
            courant: 0.5,
            min_wave_steps: 1,
            per_step: None,
            cg: CgParameters::default(),
            footprint_samples: 4,
            density: 1000.0,
            drag: WaterDrag::default(),
            groups: InteractionGroups::all(),
            sleep: Sleep::ON,
            frame_coupling: FrameCoupling::Predicted,
        }
    }
}

impl ShallowWaterParameters {
    /// The classic exercise: its per-wave-step numbers ([`WaveCoefficients::classic`]: rate
    /// 0.005, damping 0.996, gamma 0.004, 8 wave steps per frame) in
    /// [`per_step`](Self::per_step), used as they are. The physical fields hold what those
    /// numbers are at 60 Hz on 0.1 m columns (waves of 3.394 m/s decaying at 1.924 /s, a push
    /// rate of 30.36 /s), so `ShallowWaterParameters { per_step: None, ..classic() }` is the
    /// classic water at any frame rate and spacing (with the Courant rule's wave steps).
    pub fn classic() -> Self {
        let c = WaveCoefficients::classic();
        // The classic wave step: (1 / 60 s) / 8, on 0.1 m columns.
        let (dtw, dx) = (1.0 / 480.0, 0.1);
        Self {
            wave_speed: ((c.rate as f64).sqrt() * dx / dtw) as Real,
            damping: (-(c.damping as f64).ln() / dtw) as Real,
            push_rate: ((c.gamma as f64).sqrt() / dtw) as Real,
            per_step: Some(c),
            sleep: Sleep::OFF,
            frame_coupling: FrameCoupling::Held,
            ..Self::default()
        }
    }

    /// The per-wave-step numbers of a frame of `dt` seconds on columns `spacing` metres apart
    /// (the rule in the [type docs](Self)); [`per_step`](Self::per_step) as it is when set. A
    /// `dt` that is not finite and positive runs no wave step.
    pub fn coefficients(&self, dt: Real, spacing: Real) -> WaveCoefficients {
        let w = self.frame_waves(dt, spacing);
        WaveCoefficients {
            rate: w.rate as Real,
            damping: w.damping as Real,
            gamma: w.gamma as Real,
            wave_steps: w.steps,
        }
    }

    /// [`coefficients`](Self::coefficients) in `f64`, as the kernels take them (the classic
    /// numbers exactly as given).
    pub(super) fn frame_waves(&self, dt: Real, spacing: Real) -> FrameWaves {
        if let Some(p) = self.per_step {
            return FrameWaves {
                courant: (p.rate as f64).sqrt(),
                rate: p.rate as f64,
                damping: p.damping as f64,
                gamma: p.gamma as f64,
                steps: p.wave_steps,
            };
        }
        let (dt, dx) = (dt as f64, spacing as f64);
        let (c, push) = (self.wave_speed as f64, self.push_rate as f64);
        if !(dt.is_finite() && dt > 0.0 && dx > 0.0) {
            return FrameWaves {
                courant: 0.0,
                rate: 0.0,
                damping: 1.0,
                gamma: 0.0,
                steps: 0,
            };
        }
        // Rounded up, forgiving the rounding of the `f32` inputs (a frame that asks for 2.0
        // wave steps gets 2, not 3).
        // Past the cap the frame is refused (see `ShallowWater`'s step), so counting stops there.
        let cap = MAX_WAVE_STEPS as f64 + 1.0;
        let up = |x: f64| (x * (1.0 - 1e-6)).ceil().clamp(0.0, cap) as u32;
        let mut steps = up(c * dt / (self.courant as f64 * dx))
            .max(up(push * dt))
            .max(self.min_wave_steps)
            .max(1);
        loop {
            let dtw = dt / steps as f64;
            let courant = c * dtw / dx;
            let gamma = push * dtw;
            let damping = (-(self.damping as f64) * dtw).exp();
            let w = FrameWaves {
                courant,
                // `sqrt(damping)` takes out the damped scheme's first-order error in the wave
                // frequency (`omega^2 (1 + k dt_w / 2)`, 0.8 % at 2 /s and 60 Hz).
                rate: courant * courant * damping.sqrt(),
                damping,
                gamma: (gamma * gamma).min(1.0),
                steps,
            };
            // The damped scheme is stable for `rate <= (1 + damping) / 4` (von Neumann), a
            // little below the undamped 0.5 that `courant <= MAX_COURANT` keeps.
            if w.rate <= 0.25 * (1.0 + w.damping) || steps > MAX_WAVE_STEPS {
                return w;
            }
            steps += 1;
        }
    }

    /// Checks every value.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`](crate::PliantError::BadParameter) naming the first value
    /// out of range.
    pub fn validate(&self) -> Result<()> {
        check_param("wave_speed", self.wave_speed, "finite and > 0", |c| c > 0.0)?;
        check_param("damping", self.damping, "finite and >= 0", |d| d >= 0.0)?;
        check_param("push_rate", self.push_rate, "finite and >= 0", |r| r >= 0.0)?;
        check_param("courant", self.courant, "in (0, 1/sqrt(2)]", |c| {
            c > 0.0 && c <= MAX_COURANT
        })?;
        if let Some(p) = &self.per_step {
            p.validate()?;
        }
        check_param("cg.tolerance", self.cg.tolerance, ">= 0", |t| t >= 0.0)?;
        check_iterations("cg.max_iterations", self.cg.max_iterations)?;
        check_count(
            "min_wave_steps",
            self.min_wave_steps,
            0,
            MAX_WAVE_STEPS,
            "in [0, 1000] (MAX_WAVE_STEPS)",
        )?;
        check_count(
            "footprint_samples",
            self.footprint_samples,
            1,
            MAX_FOOTPRINT_SAMPLES,
            "in [1, 64] (MAX_FOOTPRINT_SAMPLES)",
        )?;
        check_param("density", self.density, ">= 0", |d| d >= 0.0)?;
        check_param("drag.vertical", self.drag.vertical, ">= 0", |d| d >= 0.0)?;
        check_param("drag.horizontal", self.drag.horizontal, ">= 0", |d| {
            d >= 0.0
        })?;
        self.sleep.validate()
    }
}
