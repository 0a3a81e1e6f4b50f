//! The knobs of a [`FemBody`]: [`FemParameters`] and its [`Smoothing`].

use rapier3d::geometry::InteractionGroups;

use super::material::Material;
use super::surface::SurfaceCoupling;
#[cfg(doc)]
use super::FemBody;
use crate::collision::ContactMaterial;
use crate::coupling::ContactParameters;
use crate::error::{check_param, PliantError, Result};
use crate::math::Real;
use crate::validate::check_substeps;
use crate::world::Sleep;

/// Laplacian velocity smoothing: each substep every vertex's velocity is blended with the mean
/// velocity of its tets' corners, `v_i <- b v_i + (1 - b) (sum over incident tets of the sum of
/// their 4 corner velocities) / (4 x number of incident tets)`.
///
/// It removes the high-frequency oscillation explicit integration cannot damp (the classic scene
/// explodes without it). The blend per substep is `b = beta^(dt_sub / interval)`, so the amount
/// of smoothing per second does not depend on the number of substeps and results converge as
/// the substep shrinks. It keeps uniform translation exactly; it damps rotation and deformation.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Smoothing {
    /// Fraction of its own velocity a vertex keeps per `interval` (dimensionless, `[0, 1]`).
    /// Default `0.9` (the classic scene). `1.0` switches smoothing off.
    pub beta: Real,
    /// The time over which `beta` applies (s). Default `0.003` (the classic substep).
    pub interval: Real,
}

impl Smoothing {
    /// No smoothing.
    pub const OFF: Smoothing = Smoothing {
        beta: 1.0,
        interval: 0.003,
    };

    /// The blend `b` for a substep of `dt` seconds.
    pub fn blend(&self, dt: Real) -> Real {
        if self.beta >= 1.0 {
            1.0
        } else {
            self.beta.powf(dt / self.interval)
        }
    }
}

impl Default for Smoothing {
    fn default() -> Self {
        Smoothing {
            beta: 0.9,
            interval: 0.003,
        }
    }
}

/// The knobs of a [`FemBody`].
///
/// The defaults are safe for games: a Neo-Hookean material, as many substeps as the body's
/// stable-substep estimate asks for, damping that acts on deformation only (free flight and the
/// momentum of collisions are untouched), and a surface contact that holds rapier bodies resting
/// on the body at rapier's default step. [`FemParameters::classic`] is the classic "bouncy
/// house" scene's settings (StVK, 10 fixed substeps, absolute velocity drag), kept for the
/// classic scenes and the benchmarks so their numbers stay.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FemParameters {
    /// The elastic material. Default: `lambda = 20000`, `mu = 5000` Pa (E = 14000 Pa,
    /// nu = 0.4), [`super::Model::NeoHookean`] (it resists compression to any depth, so a heavy
    /// body resting on a soft block is held instead of crushing it flat), which
    /// [`Material::from_young_poisson`] and [`Material::from_lame`] also give.
    pub material: Material,
    /// The fewest explicit substeps per frame: the substep is `dt / n` with `n` this or what
    /// [`FemParameters::auto_substeps`] asks for, whichever is more. Default `4`. Cost: linear
    /// in `n`. Accuracy: first order in the substep; stability: the substep must stay below
    /// about [`FemBody::stable_dt_estimate`]. In
    /// `1..=`[`MAX_SUBSTEPS`](crate::validate::MAX_SUBSTEPS).
    pub substeps: u32,
    /// `Some(f)`: each frame takes at least `dt / (f x stable substep)` substeps, the stable
    /// substep being [`FemBody::stable_dt_estimate`] rescaled to the current material's
    /// stiffness, and at most [`FemParameters::max_substeps`]. Default `Some(0.25)`. `None`:
    /// exactly [`FemParameters::substeps`] (the classic scenes). Above `1.0` the estimate is
    /// exceeded and the integration may blow up (the body then stops, see
    /// [`FemParameters::instability_ratio`]). The estimate shrinks for the most compressed tet
    /// of the last frame (as `J^1.5 / sqrt(1 - ln J)`, at most tenfold), and tenfold as well
    /// when rapier bodies pressed on a surface triangle at the material's Young's modulus or
    /// more, on average over the last frame ([`super::FemReport::max_surface_pressure`]; the
    /// frame's mean, so the short peak of a catch does not count): such a body
    /// squeezes the tets under it to the inversion clamp, and at a coarser substep their
    /// collapse under its edges tilts it and keeps it bouncing (a 2560 kg box on a 256 kg,
    /// 50 kPa block: jitter 25.9 mm after 5 s at the few substeps the compression alone asked
    /// for, 0.70 mm with the rule). Resting and catching: a body stepped beyond its stable
    /// substep throws whatever rests on it; this keeps the default safe.
    pub auto_substeps: Option<Real>,
    /// Cap on the substeps [`FemParameters::auto_substeps`] may choose. Default `200`. A body
    /// stiffer than the cap allows (a 1 GPa block at a 1/60 s frame) runs at the cap, is found
    /// unstable and stops, and nothing of that frame reaches rapier. In
    /// `1..=`[`MAX_SUBSTEPS`](crate::validate::MAX_SUBSTEPS).
    pub max_substeps: u32,
    /// Material damping (1/s): every substep the vertex velocities *relative to the body's
    /// rigid motion* (the velocity field with its linear and angular momentum) decay as
    /// `u *= 1 / (1 + dt_sub c)` (when [`FemParameters::rigid_frame`] is on). It damps
    /// deformation and leaves free flight, spin and the momentum exchanged in collisions
    /// unchanged. Default `2.0`. `0.0` switches it off. Resting and catching: it sets how long
    /// the body rings after a catch. It barely damps a heavy body bouncing on the block (the
    /// block's mass is small beside the body's): that is
    /// [`FemParameters::strain_damping`]'s job. Cost: nil.
    pub damping: Real,
    /// Strain-rate damping (s): a viscous stress `beta (lambda tr(D) I + 2 mu D)` on the rate
    /// of deformation `D` (Kelvin–Voigt, stiffness-proportional: a vibration mode of angular
    /// frequency `w` gets the damping ratio about `beta w / 2`). Rigid motion has no rate of
    /// deformation, so free flight, spin and the momentum of collisions are untouched. Each
    /// vertex's viscous velocity change is limited by its own stiffness bound, which keeps it
    /// stable at any substep (it is the viscous force where the viscosity is weak, a
    /// relaxation toward the neighbours' velocities where it is strong). Needs
    /// [`FemParameters::rigid_frame`]. Default `0.02` s. `0.0` switches it off (the classic
    /// scenes). Resting and catching: this is what stops a heavy rapier body bouncing on the
    /// block (the block-and-body spring, 1.5–3 Hz for a box ten times the block's mass, is
    /// damped at about `beta w² / 2` per second); at `0.0` a 2560 kg box on a 256 kg, 500 kPa
    /// block still rocks ±4 cm a second after landing. The vertices a rapier body leans on
    /// (the last substep's pushing surface contacts) and the body are one node for the common
    /// part of those vertices' viscous force along the contacts' normal, limited with the
    /// body's mass, so the damping reaches a body much heavier than the vertices under it (a
    /// body lighter than the vertices' own limit keeps the per-vertex one): a 256 kg box dropped 1 m on a 256 kg, 500 kPa block lifts off
    /// again by 46 mm at `0.02` (285 mm when each vertex was limited by its own mass alone); a
    /// 5120 kg box on it rests within 4.6 mm (21 mm before). Higher values also damp every deformation more (a jelly wobbles less). Cost:
    /// one more parallel pass over the tets per substep and one per frame (the damping's
    /// geometry, taken at the frame's first substep), and a wider gather; while a body leans on
    /// the block, one more serial pass over the tets per substep (not measured); measured on the 1404-tet house of `fem_vs_rapier` at 15
    /// substeps, the body's step takes about 1.4 times as long as with `0.0` (1.38-1.52 against
    /// 1.0-1.2 ms per frame; 2 cores, loaded machine).
    pub strain_damping: Real,
    /// Air drag (1/s) on the absolute vertex velocities, `v *= 1 / (1 + dt_sub a)` every
    /// substep: it slows free flight and takes momentum out of the world. Default `0.0` (off).
    pub air_drag: Real,
    /// Whether [`FemParameters::damping`] and [`FemParameters::smoothing`] act on the velocities
    /// relative to the body's rigid motion (`true`, default: after them the body's linear and
    /// angular momentum are restored, so they damp deformation only), or on the absolute
    /// velocities (`false`: the classic scenes, where both are drag). Cost: two passes over the
    /// vertices per substep.
    pub rigid_frame: bool,
    /// Laplacian velocity smoothing. Default: beta `0.9` per `0.003` s. [`Smoothing::OFF`]
    /// switches it off. With [`FemParameters::rigid_frame`] it damps deformation only.
    pub smoothing: Smoothing,
    /// How vertices touch rapier's colliders (restitution, friction, thickness), through the
    /// shared [`crate::coupling::resolve_particle_contacts`] (each substep against the
    /// colliders rewound to that substep's time,
    /// [`crate::coupling::resolve_particle_contacts_at`]). Default: restitution `0.0`, friction
    /// `0.5`, thickness `0.01` m, resting speed `0.05` m/s (classic: restitution `0.5`). The
    /// thickness is the gap at which bodies rest on the surface. Validated by
    /// [`ContactParameters::validate`].
    pub contact: ContactParameters,
    /// How the soft surface pushes on dynamic rapier bodies lying on it (see
    /// [`SurfaceCoupling`]). Default on.
    pub surface: SurfaceCoupling,
    /// Multiplier on rapier's gravity. Default `1.0`.
    pub gravity_scale: Real,
    /// Which colliders the body touches, as rapier's collision groups. Default: all.
    pub groups: InteractionGroups,
    /// Instability detection. The body stops ([`crate::Health::Stopped`]) when, within a frame,
    /// its kinetic plus elastic energy exceeds this many times its value at the start of the frame
    /// plus an allowance `A` (the work gravity can do over the body's size, `M |g| L`, the
    /// elastic energy of a uniform 1 % strain, `(lambda + 2 mu) V 1e-4 / 2`, and the kinetic
    /// energy of the dynamic bodies near it); or when its total energy (with gravity's
    /// potential) rises above its value at the first step (or the last
    /// [`FemBody::reset_energy_budget`]) by more than `A` plus, summed over the frames, what the
    /// moving colliders near it could give (`M v²/2` for each, plus a dynamic body's own kinetic
    /// energy) and a quarter of its kinetic plus elastic energy at the reference (the
    /// integrator's energy oscillation). The first catches fast blow-ups, the second slow
    /// growth. Default `10`. `Real::INFINITY` switches both off (non-finite states still stop
    /// the body). Whatever the body pushed on rapier's bodies in the frame it stops is
    /// discarded. Cost: sums over tets and vertices per substep.
    pub instability_ratio: Real,
    /// When the body falls asleep (no substeps, no contact search: one query of rapier's
    /// broad phase per frame; see [`crate::world::Sleep`]): its fastest vertex and the dynamic
    /// bodies touching it slower than `0.05` m/s for `0.5` s. Default [`Sleep::ON`];
    /// [`FemParameters::classic`] has [`Sleep::OFF`].
    pub sleep: Sleep,
}

impl Default for FemParameters {
    fn default() -> Self {
        FemParameters {
            material: Material::from_lame(20000.0, 5000.0)
                .expect("valid")
                .with_model(super::Model::NeoHookean),
            substeps: 4,
            auto_substeps: Some(0.25),
            max_substeps: 200,
            damping: 2.0,
            strain_damping: 0.02,
            air_drag: 0.0,
            rigid_frame: true,
            smoothing: Smoothing::default(),
            contact: ContactParameters {
                material: ContactMaterial {
                    restitution: 0.0,
                    friction: 0.5,
                    ..ContactMaterial::default()
                },
                thickness: 0.01,
                resting_speed: 0.05,
            },
            surface: SurfaceCoupling::default(),
            gravity_scale: 1.0,
            groups: InteractionGroups::all(),
            instability_ratio: 10.0,
            sleep: Sleep::ON,
        }
    }
}

impl FemParameters {
    /// The classic "bouncy house" scene's settings, used by the classic scenes
    /// (`bouncy_house`, `fem_vs_rapier`, the accuracy report): StVK in the Green-strain form
    /// ([`super::Model::StVkGreen`], set explicitly: the material constructors give
    /// Neo-Hookean),
    /// 10 fixed substeps (0.003 s at a 0.03 s frame), velocity drag `0.3337` /s on absolute
    /// velocities (the classic factor 0.999 per substep), smoothing on absolute velocities,
    /// restitution `0.5`, and the surface coupling of before (see
    /// [`SurfaceCoupling::classic`]). Not safe at rapier's default step for stiff materials or
    /// heavy bodies resting on the body.
    pub fn classic() -> Self {
        let mut p = FemParameters {
            material: Material::from_lame(20000.0, 5000.0)
                .expect("valid")
                .with_model(super::Model::StVkGreen),
            substeps: 10,
            auto_substeps: None,
            damping: 0.3337,
            strain_damping: 0.0,
            air_drag: 0.0,
            rigid_frame: false,
            surface: SurfaceCoupling::classic(),
            sleep: Sleep::OFF,
            ..FemParameters::default()
        };
        p.contact.material.restitution = 0.5;
        p
    }

    /// Checks every range documented on the fields. Called by [`super::FemBuilder::build`] and
    /// at the start of every step (a bad value set between steps stops the body with the reason
    /// "bad parameters: ...").
    ///
    /// # Errors
    /// [`PliantError::BadParameter`] naming the field (the contact fields through
    /// [`ContactParameters::validate`], which names them without the `contact.` prefix, e.g.
    /// `"thickness"`).
    pub fn validate(&self) -> Result<()> {
        self.material.validate()?;
        check_substeps("substeps", self.substeps)?;
        check_substeps("max_substeps", self.max_substeps)?;
        if let Some(f) = self.auto_substeps {
            check_param("auto_substeps", f, "> 0", |x| x > 0.0)?;
        }
        check_param("damping", self.damping, ">= 0 (1/s)", |x| x >= 0.0)?;
        check_param("strain_damping", self.strain_damping, ">= 0 (s)", |x| {
            x >= 0.0
        })?;
        check_param("air_drag", self.air_drag, ">= 0 (1/s)", |x| x >= 0.0)?;
        check_param("smoothing.beta", self.smoothing.beta, "in [0, 1]", |x| {
            (0.0..=1.0).contains(&x)
        })?;
        check_param(
            "smoothing.interval",
            self.smoothing.interval,
            "> 0 (s)",
            |x| x > 0.0,
        )?;
        self.contact.validate()?;
        self.surface.validate()?;
        self.sleep.validate()?;
        check_param("gravity_scale", self.gravity_scale, "finite", |_| true)?;
        if self.instability_ratio.is_nan() || self.instability_ratio <= 1.0 {
            return Err(PliantError::BadParameter {
                name: "instability_ratio",
                value: self.instability_ratio,
                expected: "> 1 (or infinity to switch off)",
            });
        }
        Ok(())
    }
}
