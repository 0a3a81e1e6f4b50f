//! The knobs of a [`ShapeMatchBody`](super::ShapeMatchBody).

use rapier3d::geometry::InteractionGroups;

use crate::collision::ContactMaterial;
use crate::error::{check_param, Result};
use crate::math::Real;
use crate::validate::{check_iterations, check_substeps};
use crate::world::Sleep;

/// The knobs of a [`ShapeMatchBody`](super::ShapeMatchBody).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ShapeMatchParameters {
    /// Deformation blend `beta` in `[0, 1]`: the goal shape is `beta A + (1 - beta) R`, with `A`
    /// the best linear fit scaled to unit determinant (volume preserving) and `R` its rotation.
    /// Default `0.0`: rigid.
    pub beta: Real,
    /// Stiffness `alpha` in `(0, 1]`: the fraction of the way to the goal each substep. Also the
    /// share of a contact impulse that acts through the matched (rigid) motion rather than on the
    /// particle alone. Default `1.0`.
    pub stiffness: Real,
    /// Restitution and friction, combined with each collider's by rapier's rules.
    /// Default: rapier's collider defaults (restitution `0.0`, friction `0.5`, both `Average`);
    /// [`ShapeMatchParameters::classic`] has the classic `0.5` and `0.2`.
    pub material: ContactMaterial,
    /// Linear damping of particle velocities (1/s), `v *= 1 / (1 + dt c)` per substep.
    /// Default `0.0` (rapier's default); classic `0.0667` (the decay 0.999 per 0.015 s step).
    /// It slows free and sliding motion too.
    pub linear_damping: Real,
    /// Resting-contact threshold (m/s), as [`ImpulseParameters::resting_speed`](crate::rigid::ImpulseParameters::resting_speed).
    /// `None` (default): `3 |g| dt_sub`.
    pub resting_speed: Option<Real>,
    /// Substeps per frame, in `1..=`[`MAX_SUBSTEPS`](crate::validate::MAX_SUBSTEPS). Default
    /// `4`. Cost: linear.
    pub substeps: u32,
    /// Gauss-Seidel passes over the contacts per substep, for velocities and for positions,
    /// warm-started from the last substep's impulses. Default `10`. Cost: linear in contacts, and
    /// the passes stop once the impulses stop changing (a resting body takes one or two);
    /// accuracy: with several contacts (a face landing flat, a body resting on a ramp) fewer
    /// passes under-resolve the bounce and the static friction. In
    /// `1..=`[`MAX_ITERATIONS`](crate::validate::MAX_ITERATIONS).
    pub contact_iterations: u32,
    /// Penetration depth (m) left uncorrected by the position pass, as
    /// [`ImpulseParameters::penetration_slop`](crate::rigid::ImpulseParameters::penetration_slop).
    /// Default `0.001`, capped at 1 % of the body's size
    /// ([`SLOP_FRACTION`](crate::validate::SLOP_FRACTION)).
    pub penetration_slop: Real,
    /// Distance (m) within which a body point not yet touching a collider already has a
    /// contact (a speculative one): the solve lets the point approach by the gap within the
    /// substep and no more, with no push-out and no friction unless it pushes. A point hovering
    /// at the surface (a corner of a body tilted by a hair on a box) then keeps its contact and
    /// its warm-started impulse from substep to substep, instead of dropping in and out of
    /// contact and having the stage-1 support it was given refunded at once, a kick to the body
    /// it rests on (a shape-matching cube five times the mass of the two boxes it rests on was
    /// walked off them that way). Default `0.002`; `0.0` finds only penetrating points, as the
    /// classic presets do. Cost: the points within it are solved as contacts.
    pub contact_margin: Real,
    /// Whether a dynamic rapier body this body touches is held, in this body's contact solve,
    /// by its own contacts of rapier's last step (its solver contacts with fixed bodies, or
    /// with dynamic bodies resting on fixed ones, those not opening: along their normals, and
    /// along the surface where they stick): a box resting on a stack then gives way, in the
    /// solve, only where its contacts let it, as rapier's solver will have it, rather than as a
    /// free body of its own small mass; the share of the reactions its contacts carry on to
    /// what it rests on is not sent to it (rapier would pass it down to the fixed bodies; along
    /// the surface, up to what friction under it can take), and its stage-1 support load is
    /// blended from frame to frame (see
    /// [the coupling layer](crate::coupling#rigid-bodies-impulsebody-and-shapematchbody)).
    /// Without it a body many times heavier than the box it rests on shares its slip and tilt
    /// with the light box every frame, and rapier then stops the box and not the body: a cube
    /// ten times a box's mass walked 66 mm off the axis of a stack of two in 5 s (0.95 mm held).
    /// Default `true`; the classic presets have `false` (the rapier body free in the solve, as
    /// before). Cost: per touched rapier body and frame, a read of its solver contacts and of
    /// those of the bodies under it (at most four deep), and per substep a basis of at most
    /// six directions.
    pub held_supports: bool,
    /// Multiplier on rapier's gravity. Default `1.0`.
    pub gravity_scale: Real,
    /// Which colliders this body collides with, as rapier's collision groups. Default: all.
    pub groups: InteractionGroups,
    /// When the body falls asleep (no substeps, no contact search: one query of rapier's
    /// broad phase per frame; see [`crate::world::Sleep`]): its farthest point and the dynamic
    /// bodies touching it slower than `0.05` m/s for `0.5` s. Default [`Sleep::ON`];
    /// [`ShapeMatchParameters::classic`] has [`Sleep::OFF`].
    pub sleep: Sleep,
}

impl Default for ShapeMatchParameters {
    fn default() -> Self {
        Self {
            beta: 0.0,
            stiffness: 1.0,
            material: ContactMaterial::default(),
            linear_damping: 0.0,
            resting_speed: None,
            substeps: 4,
            contact_iterations: 10,
            penetration_slop: 1.0e-3,
            contact_margin: 2.0e-3,
            held_supports: true,
            gravity_scale: 1.0,
            groups: InteractionGroups::all(),
            sleep: Sleep::ON,
        }
    }
}

impl ShapeMatchParameters {
    /// The classic exercise's settings (the defaults before issue 11): restitution `0.5`,
    /// friction `0.2`, linear damping `0.0667`; the rest as [`ShapeMatchParameters::default`].
    pub fn classic() -> Self {
        Self {
            material: ContactMaterial {
                restitution: 0.5,
                friction: 0.2,
                ..ContactMaterial::default()
            },
            linear_damping: 0.0667,
            sleep: Sleep::OFF,
            contact_margin: 0.0,
            held_supports: false,
            ..Self::default()
        }
    }

    /// Checks every knob (also done before every step: a bad value set between steps stops
    /// the body with the reason).
    ///
    /// # Errors
    /// [`PliantError::BadParameter`](crate::PliantError::BadParameter) naming the knob.
    pub fn validate(&self) -> Result<()> {
        check_param("beta", self.beta, "in [0, 1]", |x| (0.0..=1.0).contains(&x))?;
        check_param("stiffness", self.stiffness, "in (0, 1]", |x| {
            x > 0.0 && x <= 1.0
        })?;
        self.material.validate()?;
        check_param("linear_damping", self.linear_damping, ">= 0", |x| x >= 0.0)?;
        if let Some(r) = self.resting_speed {
            check_param("resting_speed", r, ">= 0", |x| x >= 0.0)?;
        }
        check_substeps("substeps", self.substeps)?;
        check_iterations("contact_iterations", self.contact_iterations)?;
        check_param("penetration_slop", self.penetration_slop, ">= 0", |x| {
            x >= 0.0
        })?;
        check_param("contact_margin", self.contact_margin, ">= 0", |x| x >= 0.0)?;
        check_param("gravity_scale", self.gravity_scale, "finite", |_| true)?;
        self.sleep.validate()
    }
}
