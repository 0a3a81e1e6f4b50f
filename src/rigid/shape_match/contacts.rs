//! Contacts of a shape-matching body's particles with rapier's colliders: the persistent,
//! warm-started contacts of [`crate::coupling::rigid`], solved on velocities and then on
//! positions, with the reactions on dynamic rapier bodies.

use super::{centroid, inertia_inverse_about, ShapeMatchBody};
use crate::coupling::rigid::{Contact, Responder, SolveParams};
use crate::math::{cross_matrix, Matrix, Real, Vector};
use crate::world::StepContext;

#[derive(Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Scratch {
    dv_local: Vec<Vector>,
    pub(super) dx_local: Vec<Vector>,
}

/// How the particles respond to a contact impulse: share `alpha` through the matched (rigid)
/// motion with the whole body's mass and inertia, share `1 - alpha` on the particle alone.
struct Response<'a> {
    alpha: Real,
    inv_mass: Real,
    inv_inertia: Matrix,
    masses: &'a [Real],
    dv_c: Vector,
    dw: Vector,
    dv_local: &'a mut [Vector],
    dx_c: Vector,
    dth: Vector,
    dx_local: &'a mut [Vector],
}

impl Responder for Response<'_> {
    fn k(&self, c: &Contact) -> Matrix {
        let rx = cross_matrix(c.offset);
        (Matrix::IDENTITY * self.inv_mass - rx * self.inv_inertia * rx) * self.alpha
            + Matrix::IDENTITY * ((1.0 - self.alpha) / self.masses[c.index])
    }

    fn dv(&self, c: &Contact) -> Vector {
        (self.dv_c + self.dw.cross(c.offset)) * self.alpha
            + self.dv_local[c.index] * (1.0 - self.alpha)
    }

    fn apply(&mut self, c: &Contact, j: Vector) {
        self.dv_c += j * self.inv_mass;
        self.dw += self.inv_inertia * c.offset.cross(j);
        self.dv_local[c.index] += j / self.masses[c.index];
    }

    fn dx(&self, c: &Contact) -> Vector {
        (self.dx_c + self.dth.cross(c.offset)) * self.alpha
            + self.dx_local[c.index] * (1.0 - self.alpha)
    }

    fn push(&mut self, c: &Contact, p: Vector) {
        self.dx_c += p * self.inv_mass;
        self.dth += self.inv_inertia * c.offset.cross(p);
        self.dx_local[c.index] += p / self.masses[c.index];
    }
}

impl ShapeMatchBody {
    pub(super) fn solve_contacts(
        &mut self,
        ctx: &mut StepContext<'_>,
        dt: Real,
        resting: Real,
        lag: Real,
    ) {
        let view = ctx.colliders;
        let contacts = &mut self.contacts;
        contacts.begin_substep();
        let c = centroid(&self.state.positions, &self.masses, self.total_mass);
        if !self.candidates.is_empty() {
            for (i, &x) in self.state.positions.iter().enumerate() {
                let margin = self.params.contact_margin;
                let Some(pc) = view.deepest_contact_at(&self.candidates, x, margin, lag) else {
                    continue;
                };
                // Penetrating, or within the margin (speculative).
                if pc.distance >= margin {
                    continue;
                }
                let collider = &view.colliders()[pc.collider];
                let (e, mu) = self.params.material.combined_with(collider);
                let v = self.state.velocities[i];
                contacts.add(ctx, i, x - c, v, &pc, e, mu, resting);
            }
        }
        if contacts.contacts.is_empty() {
            contacts.solve(ctx, &mut NoBody, SolveParams::idle(dt));
            return;
        }
        self.report.contacts += contacts.contacts.len();
        let n = self.state.positions.len();
        let sc = &mut self.scratch;
        sc.dv_local.clear();
        sc.dv_local.resize(n, Vector::ZERO);
        sc.dx_local.clear();
        sc.dx_local.resize(n, Vector::ZERO);
        let mut body = Response {
            alpha: self.params.stiffness,
            inv_mass: 1.0 / self.total_mass,
            inv_inertia: inertia_inverse_about(&self.state.positions, &self.masses, c),
            masses: &self.masses,
            dv_c: Vector::ZERO,
            dw: Vector::ZERO,
            dv_local: &mut sc.dv_local,
            dx_c: Vector::ZERO,
            dth: Vector::ZERO,
            dx_local: &mut sc.dx_local,
        };
        let depth = contacts.solve(
            ctx,
            &mut body,
            SolveParams {
                iterations: self.params.contact_iterations,
                dt,
                slop: crate::validate::scaled_slop(self.params.penetration_slop, self.size),
                correction: 1.0,
            },
        );
        self.report.max_penetration = self.report.max_penetration.max(depth);
        let alpha = self.params.stiffness;
        let (dv_c, dw, dx_c, dth) = (body.dv_c, body.dw, body.dx_c, body.dth);
        for (i, (x, v)) in self
            .state
            .positions
            .iter_mut()
            .zip(self.state.velocities.iter_mut())
            .enumerate()
        {
            let r = *x - c;
            *v += (dv_c + dw.cross(r)) * alpha + sc.dv_local[i] * (1.0 - alpha);
            *x += (dx_c + dth.cross(r)) * alpha + sc.dx_local[i] * (1.0 - alpha);
        }
    }
}

/// A responder for a solve without contacts.
struct NoBody;

impl Responder for NoBody {
    fn k(&self, _: &Contact) -> Matrix {
        Matrix::ZERO
    }
    fn dv(&self, _: &Contact) -> Vector {
        Vector::ZERO
    }
    fn apply(&mut self, _: &Contact, _: Vector) {}
    fn dx(&self, _: &Contact) -> Vector {
        Vector::ZERO
    }
    fn push(&mut self, _: &Contact, _: Vector) {}
}
