//! The parameters of the FEM surface's contacts with rapier bodies.

use crate::error::{check_param, Result};
use crate::math::Real;

/// How the soft surface pushes on dynamic rapier bodies: every substep, contacts between the
/// body's boundary triangles and each dynamic collider are solved on velocities, the reaction
/// shared between the rapier body and the triangle's three vertices.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SurfaceCoupling {
    /// Whether triangle contacts with dynamic bodies are solved. Default `true`. Off, rapier
    /// bodies only feel the soft vertices inside them (through the shared particle routine).
    pub enabled: bool,
    /// Gauss–Seidel passes over the surface contacts per substep. Default `8`. Cost: linear in
    /// contacts; fewer passes under-resolve a body resting on many triangles (it sinks into
    /// the thickness layer and rocks). At most
    /// [`MAX_ITERATIONS`](crate::validate::MAX_ITERATIONS).
    pub iterations: u32,
    /// Co-integrated: the fraction of the penetration below the contact thickness the position
    /// pass removes per substep (dimensionless, `[0, 1]`); default `0.1`. Resting: lower lets
    /// bodies sink into the thickness layer; higher moves the soft vertices more without a
    /// force, which makes a heavy resting body walk (at `0.5` a box ten times the block's mass
    /// walks 100 mm and tips 0.06 rad in 5 s; at `0.1`, 2 to 6 mm). Catching is done by the
    /// velocity pass, not by this. Classic: the fraction turned into
    /// separating velocity per frame (`0.05`; above about `0.2` the bias feeds a bouncing of
    /// bodies resting on soft surfaces).
    pub push_out: Real,
    /// Classic only: cap on that separating velocity (m/s). Default `1.0`.
    pub max_push_speed: Real,
    /// Whether the rapier body's motion is integrated inside the soft body's substeps: an impulse given at one substep moves the body in the later ones,
    /// and the displacement it implies by the end of the frame is applied to the body with the
    /// impulses ([`StepContext::displace_body`](crate::world::StepContext::displace_body)). Default `true`. Off (the classic scenes), the
    /// body follows rapier's path through the frame whatever it is given and feels the
    /// reaction only from rapier's next step: heavy bodies sink and bounce on stiff or light
    /// soft bodies. With it on, dynamic bodies touch only the surface triangles (no vertex
    /// tests against them). Cost: nil.
    pub co_integrate: bool,
    /// Co-integrated: whether each dynamic body resting on the surface gets, before rapier's
    /// step (stage 1), the mean force and torque the contacts gave it over a frame (the weaker
    /// of the last two frames', which keeps a too strong support from swinging), and
    /// gives that support's share back at every substep (so it gets exactly what the contacts
    /// give it, and the support may fall as well as rise within the frame). rapier's own
    /// contacts between that body and the bodies stacked on it then see the support in the same
    /// step. Default `true` (classic: `false`). Off, a stack of two boxes resting on a 500 kPa
    /// block walks 128 mm and one of three topples in 5 s, and a box ten times the block's mass
    /// bounces 3.9 mm (1.45 mm on). Cost: nil.
    pub support: bool,
}

impl Default for SurfaceCoupling {
    fn default() -> Self {
        SurfaceCoupling {
            enabled: true,
            iterations: 8,
            push_out: 0.1,
            max_push_speed: 1.0,
            co_integrate: true,
            support: true,
        }
    }
}

impl SurfaceCoupling {
    /// The classic scenes' surface coupling (the defaults before the coupling work).
    pub fn classic() -> Self {
        SurfaceCoupling {
            enabled: true,
            iterations: 8,
            push_out: 0.05,
            max_push_speed: 1.0,
            co_integrate: false,
            support: false,
        }
    }

    pub(crate) fn validate(&self) -> Result<()> {
        crate::validate::check_count(
            "surface.iterations",
            self.iterations,
            0,
            crate::validate::MAX_ITERATIONS,
            "in [0, 100000] (MAX_ITERATIONS)",
        )?;
        check_param("surface.push_out", self.push_out, "in [0, 1]", |x| {
            (0.0..=1.0).contains(&x)
        })?;
        check_param(
            "surface.max_push_speed",
            self.max_push_speed,
            ">= 0 (m/s)",
            |x| x >= 0.0,
        )
    }
}
