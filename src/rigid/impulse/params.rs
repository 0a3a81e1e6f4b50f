//! The knobs of an [`ImpulseBody`](super::ImpulseBody)(super::ImpulseBody): where its mass comes from and how it
//! meets colliders.

use rapier3d::geometry::InteractionGroups;

use crate::collision::ContactMaterial;
use crate::error::{check_param, Result};
use crate::math::{Matrix, Real, Vector};
use crate::validate::{check_iterations, check_substeps};
use crate::world::Sleep;

/// Where an [`ImpulseBody`](super::ImpulseBody)'s mass and inertia come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MassModel {
    /// A solid of uniform `density` (kg/m³) bounded by the (closed) mesh, by exact volume
    /// integrals: the same mass and inertia rapier gives a collider of that shape and density.
    Solid {
        /// Density in kg/m³.
        density: Real,
    },
    /// The classic exercise's model: equal point masses at the mesh vertices, `total_mass` kg in
    /// all, `I = sum m (|r|^2 Id - r r^T)`. The mesh need not be closed.
    Vertices {
        /// Total mass in kg.
        total_mass: Real,
    },
    /// Given directly.
    Explicit {
        /// Mass in kg.
        mass: Real,
        /// Centre of mass in mesh coordinates (m).
        center_of_mass: Vector,
        /// Inertia tensor about the centre of mass, mesh axes (kg m²).
        inertia: Matrix,
    },
}

impl Default for MassModel {
    fn default() -> Self {
        MassModel::Solid { density: 1000.0 }
    }
}

/// The accuracy and contact knobs of an [`ImpulseBody`](super::ImpulseBody).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ImpulseParameters {
    /// Restitution and friction, combined with each collider's by rapier's rules.
    /// Default: rapier's collider defaults (restitution `0.0`, friction `0.5`, both `Average`),
    /// so a pliant body behaves like a rapier body of the same shape;
    /// [`ImpulseParameters::classic`] has the classic exercise's `0.5` and `0.2`.
    pub material: ContactMaterial,
    /// Linear damping (1/s), applied as rapier does: `v *= 1 / (1 + dt c)` per substep.
    /// Default `0.0` (rapier's default); the classic exercise's `0.0667` (per-step decay 0.999 at
    /// dt = 0.015) is in [`ImpulseParameters::classic`]. Damping acts on the body's motion: it
    /// slows a sliding or falling body too (`0.0667` takes 7 % off a 3 m/s² slide at 3 m/s).
    pub linear_damping: Real,
    /// Angular damping (1/s), as `linear_damping`. Default `0.0` (rapier's); classic `1.36`,
    /// the per-step decay 0.98 at dt = 0.015.
    pub angular_damping: Real,
    /// Resting-contact threshold (m/s): below this approach speed a contact gets no restitution,
    /// which stops the jitter of a body at rest. `None` (default) uses `3 |g| dt_sub`, three
    /// substeps' worth of gravity; `Some(0.0)` switches it off.
    pub resting_speed: Option<Real>,
    /// Gauss-Seidel passes over the substep's contacts, for velocities and for positions.
    /// Default `10`. Cost: linear in the contacts, and the passes stop once the impulses stop
    /// changing (a warm-started resting body takes one or two); accuracy: with several contacts
    /// (a face landing or resting flat, a body on a ramp) fewer passes under-resolve the bounce
    /// and the friction (4 passes: the flat-drop apex 5 % high, the tumbling launch on another
    /// face). At most [`MAX_ITERATIONS`](crate::validate::MAX_ITERATIONS).
    pub contact_iterations: u32,
    /// Substeps per frame (each: gravity, damping, contacts, integration). Default `4`, as
    /// rapier's default `num_solver_iterations`. Cost: linear; accuracy: the penetration depth at
    /// an impact and the bounce height error shrink with the substep. In
    /// `1..=`[`MAX_SUBSTEPS`](crate::validate::MAX_SUBSTEPS).
    pub substeps: u32,
    /// Fraction (0..=1) of the penetration depth removed by moving the body out along the contact
    /// normal after each contact. Default `1.0`; `0.0` is the classic method without projection
    /// (vertices then rest a little inside the collider).
    pub position_correction: Real,
    /// Penetration depth (m) left uncorrected, as rapier's allowed linear error: correcting the
    /// tiny penetrations of a resting or sliding body would turn its rocking into lift (and
    /// extra friction). Default `0.001`. Capped at
    /// [`SLOP_FRACTION`](crate::validate::SLOP_FRACTION) (1 %) of the body's size (its
    /// bounding-box diagonal), so a 1 mm body rests on the ground, not inside it.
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
    /// [`ImpulseParameters::classic`] has [`Sleep::OFF`].
    pub sleep: Sleep,
}

impl Default for ImpulseParameters {
    fn default() -> Self {
        Self {
            material: ContactMaterial::default(),
            linear_damping: 0.0,
            angular_damping: 0.0,
            resting_speed: None,
            contact_iterations: 10,
            substeps: 4,
            position_correction: 1.0,
            penetration_slop: 1.0e-3,
            contact_margin: 2.0e-3,
            held_supports: true,
            gravity_scale: 1.0,
            groups: InteractionGroups::all(),
            sleep: Sleep::ON,
        }
    }
}

impl ImpulseParameters {
    /// The classic "angry bunny" exercise's settings (the defaults before the coupling work of
    /// issue 11): restitution `0.5`, friction `0.2`, linear damping `0.0667`, angular damping
    /// `1.36`; the rest as [`ImpulseParameters::default`].
    pub fn classic() -> Self {
        Self {
            material: ContactMaterial {
                restitution: 0.5,
                friction: 0.2,
                ..ContactMaterial::default()
            },
            linear_damping: 0.0667,
            angular_damping: 1.36,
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
        self.material.validate()?;
        check_param("linear_damping", self.linear_damping, ">= 0", |x| x >= 0.0)?;
        check_param("angular_damping", self.angular_damping, ">= 0", |x| {
            x >= 0.0
        })?;
        if let Some(r) = self.resting_speed {
            check_param("resting_speed", r, ">= 0", |x| x >= 0.0)?;
        }
        check_substeps("substeps", self.substeps)?;
        check_iterations("contact_iterations", self.contact_iterations)?;
        check_param(
            "position_correction",
            self.position_correction,
            "in [0, 1]",
            |x| (0.0..=1.0).contains(&x),
        )?;
        check_param("penetration_slop", self.penetration_slop, ">= 0", |x| {
            x >= 0.0
        })?;
        check_param("contact_margin", self.contact_margin, ">= 0", |x| x >= 0.0)?;
        check_param("gravity_scale", self.gravity_scale, "finite", |_| true)?;
        self.sleep.validate()
    }
}
