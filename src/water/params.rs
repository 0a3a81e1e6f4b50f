//! The knobs of a [`ShallowWater`](super::ShallowWater).

use rapier3d::geometry::InteractionGroups;

use crate::error::{check_param, Result};
use crate::math::Real;

/// Conjugate-gradient settings of the virtual-height and surface-level solves.
#[derive(Clone, Copy, Debug, PartialEq)]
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
    /// applications of the masked Laplacian per solve.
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

/// The knobs of a [`ShallowWater`](super::ShallowWater). Defaults are the classic exercise's
/// (its scheme is in the [module docs](super#the-height-field)). The first four are *per wave
/// step* (the classic method's units, see the [module docs](super#units));
/// [`ShallowWaterParameters::with_wave_steps`] rescales them to keep the same physical waves at
/// another number of wave steps per frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShallowWaterParameters {
    /// The lumped wave rate `c^2 dt_w^2 / dx^2` (dimensionless), `dt_w` the wave step. Default
    /// `0.005`: with spacing 0.1 m and 8 wave steps at 60 Hz, waves of 3.39 m/s, the speed of
    /// shallow water 1.17 m deep. Stable up to `0.5`.
    pub rate: Real,
    /// Factor on the surface velocity per wave step (dimensionless). Default `0.996`: wave
    /// motion decays by `e` in about 0.52 s at 480 wave steps per second. `1.0` switches
    /// damping off.
    pub damping: Real,
    /// Wave steps per frame. Default `8`. Cost: linear (one pass over the grid and one
    /// virtual-height solve per touching body per wave step). `0` freezes the water (no
    /// waves, no body-to-water coupling; buoyancy still acts on the frozen surface).
    pub wave_steps: u32,
    /// Fraction of the virtual heights applied per wave step, the classic "gamma diminish"
    /// (dimensionless, `0..=1`). Default `0.004`. Larger values push water out from under a
    /// body faster (sharper waves from moving bodies); `1.0` brings the masked columns to the
    /// body's bottom in one wave step; `0.0` switches the body-to-water coupling off. Stable
    /// over the whole range: the tests sweep it from 0 to 1 (a floating box and a drop: no wave
    /// higher than the drop's, all decayed after 12 s). An early version without the covered
    /// fractions, with the level solved for the whole depth and the classic mask, piled water up
    /// around bodies from about `0.1` and diverged from about `0.7`.
    ///
    /// The forces on bodies do not depend on it (see the [module docs](super#units)).
    pub gamma: Real,
    /// Conjugate-gradient settings for the virtual heights (every wave step) and the surface
    /// level under bodies (once per frame).
    pub cg: CgParameters,
    /// Sub-rays per axis for the columns at a body's edge, for the buoyancy and the covered
    /// fraction of the mask (dimensionless, `>= 1`). Default `4`: 16 sub-rays per edge column,
    /// so the buoyant area of a body moves smoothly as its edge crosses the columns (in steps of
    /// 1/16 of a column). Cost: `s^2` vertical lines (each a clip, or two ray casts) per edge
    /// column per frame: 1289 lines per frame for a 1.2 m box, against 170 at `1`. `1` is the
    /// classic point sampling: the buoyant area jumps by a whole row of columns (`dx / W` of a
    /// body `W` wide) as an edge crosses a column, and a 1.2 x 0.5 x 1.2 m box let go tilted by
    /// 25 degrees came to rest 5.0 degrees from upright (0.7 at `2` and `4`, 0.4 at `8`).
    pub footprint_samples: u32,
    /// Water density (kg/m³) for buoyancy and drag. Default `1000`. `0.0` switches the forces on
    /// bodies off (the water still feels the bodies).
    pub density: Real,
    /// Drag on submerged bodies. Default [`WaterDrag::default`].
    pub drag: WaterDrag,
    /// Which colliders the water interacts with, as rapier's collision groups. Default: all.
    pub groups: InteractionGroups,
}

impl Default for ShallowWaterParameters {
    fn default() -> Self {
        Self {
            rate: 0.005,
            damping: 0.996,
            wave_steps: 8,
            gamma: 0.004,
            cg: CgParameters::default(),
            footprint_samples: 4,
            density: 1000.0,
            drag: WaterDrag::default(),
            groups: InteractionGroups::all(),
        }
    }
}

impl ShallowWaterParameters {
    /// These parameters rescaled to `wave_steps` per frame so the waves stay physically the
    /// same: the wave speed (`rate` scales with `(old / new)^2`), the damping time (`damping`
    /// to the power `old / new`) and the push of bodies on the water (`gamma` scales with
    /// `(old / new)^2` like `rate`: the virtual-height update is a term of the wave equation's
    /// acceleration, `gamma / dt_w^2` in physical units). `wave_steps = 0` is returned
    /// unchanged. `gamma` is capped at 1 (from 8 wave steps, at fewer than 1 per frame).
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
            ..*self
        }
    }

    /// Checks every value.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`](crate::PliantError::BadParameter) naming the first value
    /// out of range.
    pub fn validate(&self) -> Result<()> {
        check_param("rate", self.rate, "in (0, 0.5]", |r| r > 0.0 && r <= 0.5)?;
        check_param("damping", self.damping, "in [0, 1]", |d| {
            (0.0..=1.0).contains(&d)
        })?;
        check_param("gamma", self.gamma, "in [0, 1]", |g| {
            (0.0..=1.0).contains(&g)
        })?;
        check_param("cg.tolerance", self.cg.tolerance, ">= 0", |t| t >= 0.0)?;
        check_param(
            "cg.max_iterations",
            self.cg.max_iterations as Real,
            ">= 1",
            |n| n >= 1.0,
        )?;
        check_param(
            "footprint_samples",
            self.footprint_samples as Real,
            ">= 1",
            |n| n >= 1.0,
        )?;
        check_param("density", self.density, ">= 0", |d| d >= 0.0)?;
        check_param("drag.vertical", self.drag.vertical, ">= 0", |d| d >= 0.0)?;
        check_param("drag.horizontal", self.drag.horizontal, ">= 0", |d| {
            d >= 0.0
        })
    }
}
