//! Water to body: buoyancy and drag from each submerged column, pushed as forces for rapier's
//! coming step.

use rapier3d::dynamics::RigidBodyHandle;

use super::{FrameCoupling, ShallowWater, ShallowWaterParameters};
use crate::math::{Real, Vector};
use crate::world::{EffectId, StepContext};

/// The water's hydrostatic push on one body in the last frame ([`ShallowWater::buoyancy`]):
/// the sum of its columns' buoyancy (drag not included).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BodyBuoyancy {
    /// The rapier body, or `None` for a pliant body's published surface.
    pub body: Option<RigidBodyHandle>,
    /// The pliant effect whose published surface this is, or `None` for a rapier body.
    pub effect: Option<EffectId>,
    /// The total force (N): `rho_w g V` up, plus the surface slope's horizontal part.
    pub force: Vector,
    /// The total torque about [`BodyBuoyancy::reference`] (N m).
    pub torque: Vector,
    /// The point the torque is taken about: the rapier body's centre of mass, or the mean of
    /// a surface's vertices (m, world).
    pub reference: Vector,
    /// The submerged volume `V` (m³).
    pub volume: f64,
}

impl BodyBuoyancy {
    /// Adds a force at a point, from a wet volume.
    pub(super) fn add(&mut self, point: Vector, force: Vector, volume: f64) {
        self.force += force;
        self.torque += (point - self.reference).cross(force);
        self.volume += volume;
    }
}

/// A force on a body from one submerged column, before the drag's implicit factor.
#[derive(Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct ColumnForce {
    body: RigidBodyHandle,
    point: Vector,
    buoyancy: Vector,
    drag: Vector,
    volume: f64,
}

impl ShallowWater {
    /// Step 3: buoyancy and drag on the dynamic bodies, from the surface at the start of the
    /// frame.
    pub(super) fn push_forces(&mut self, ctx: &mut StepContext<'_>) {
        self.column_forces(ctx);
        let p = self.params;
        let forces = &self.scratch.forces;
        let mut lift = 0.0;
        self.buoyancy.retain(|b| b.effect.is_some());
        let bodies = ctx.colliders.bodies();
        for f in forces {
            let b = match self.buoyancy.iter().position(|b| b.body == Some(f.body)) {
                Some(b) => b,
                None => {
                    self.buoyancy.push(BodyBuoyancy {
                        body: Some(f.body),
                        reference: bodies
                            .get(f.body)
                            .map_or(f.point, |rb| rb.mass_properties().world_com),
                        ..Default::default()
                    });
                    self.buoyancy.len() - 1
                }
            };
            self.buoyancy[b].add(f.point, f.buoyancy, f.volume);
        }
        if p.frame_coupling == FrameCoupling::Predicted {
            for f in forces {
                lift += f.buoyancy.y as f64;
                ctx.add_force_at_point(f.body, f.buoyancy, f.point);
            }
            // The drag as a force and a torque per body, then what rapier's step will give each
            // body, for the bottoms' motion over the wave steps (`predict_bottoms`).
            let kicks = exact_drag(forces, ctx, &p);
            for d in &kicks {
                ctx.add_force(d.body, d.force);
                ctx.add_torque(d.body, d.torque);
            }
            let bodies = ctx.colliders.bodies();
            self.scratch.kicks.clear();
            for d in kicks {
                let Some(rb) = bodies.get(d.body) else {
                    continue;
                };
                let mp = rb.mass_properties();
                let dt = ctx.dt;
                let im = mp.effective_inv_mass;
                let free = Vector::new(
                    (im.x > 0.0) as u8 as Real,
                    (im.y > 0.0) as u8 as Real,
                    (im.z > 0.0) as u8 as Real,
                );
                let dv =
                    (im * (d.force + d.buoyancy.0) + ctx.gravity * rb.gravity_scale() * free) * dt;
                let dw = (mp.effective_world_inv_inertia * (d.torque + d.buoyancy.1)) * dt;
                self.scratch.kicks.push((d.body, dv, dw, mp.world_com));
            }
        } else {
            let k = p.density as f64 * (p.drag.vertical as f64).max(p.drag.horizontal as f64);
            let factors = drag_factors(forces, ctx, k);
            for f in forces {
                let factor = factors
                    .iter()
                    .find(|(b, _)| *b == f.body)
                    .map_or(1.0, |&(_, s)| s);
                lift += f.buoyancy.y as f64;
                ctx.add_force_at_point(f.body, f.buoyancy + f.drag * factor as Real, f.point);
            }
        }
        self.report.buoyancy = lift;
    }

    /// The buoyancy and drag of every submerged column of a dynamic body, into
    /// `scratch.forces`, and their count into the report.
    fn column_forces(&mut self, ctx: &StepContext<'_>) {
        let g = self.grid;
        let p = self.params;
        let rho = p.density as f64;
        let gy = (-ctx.gravity.y).max(0.0) as f64;
        let dx = g.spacing() as f64;
        let (kv, kh) = (p.drag.vertical as f64, p.drag.horizontal as f64);
        let s = &mut self.scratch;
        let h = &self.state.heights;
        s.forces.clear();
        let mut submerged = 0;
        for region in s.regions.iter().filter(|r| r.reactive) {
            let rect = region.rect;
            // The surface: the solved level under bodies, the heights elsewhere.
            let surface = |i: usize, j: usize| -> f64 {
                let k = g.index(i, j);
                if rect.contains(i, j) && region.hit[rect.local(i, j)] {
                    s.level[k]
                } else {
                    h[k]
                }
            };
            let slope = |i: usize, j: usize, along_x: bool| -> f64 {
                let (n, c) = if along_x { (g.nx(), i) } else { (g.nz(), j) };
                let at = |c2: usize| {
                    if along_x {
                        surface(c2, j)
                    } else {
                        surface(i, c2)
                    }
                };
                let (a, b) = (c.saturating_sub(1), (c + 1).min(n - 1));
                (at(b) - at(a)) / ((b - a) as f64 * dx)
            };
            for &m in &region.members {
                let fp = &s.footprints[m];
                let Some(body) = fp.body.filter(|_| fp.reactive) else {
                    continue;
                };
                for (l, (i, j)) in fp.rect.cells().enumerate() {
                    // The column's submerged volume and its centroid, exact for the mesh.
                    let (volume, moment) = fp.wet[l];
                    if volume <= 0.0 || volume.is_nan() {
                        continue;
                    }
                    let centroid = [moment[0], moment[1], moment[2]];
                    submerged += 1;
                    let point = Vector::new(
                        (centroid[0] / volume) as Real,
                        g.floor() + (centroid[1] / volume) as Real,
                        (centroid[2] / volume) as Real,
                    );
                    let (sx, sz) = (slope(i, j, true), slope(i, j, false));
                    let lift = rho * gy * volume;
                    // The samples' velocities are affine in their positions, so the drag of the
                    // column is the drag at the centroid.
                    let v = ctx.body_velocity_at(Some(body), point);
                    let buoyancy =
                        Vector::new((-lift * sx) as Real, lift as Real, (-lift * sz) as Real);
                    let drag = Vector::new(
                        (-rho * volume * kh * v.x as f64) as Real,
                        (-rho * volume * kv * v.y as f64) as Real,
                        (-rho * volume * kh * v.z as f64) as Real,
                    );
                    s.forces.push(ColumnForce {
                        body,
                        point,
                        buoyancy,
                        drag,
                        volume,
                    });
                }
            }
        }
        self.report.submerged_columns = submerged;
    }
}

/// [`FrameCoupling::Held`]: the drag's implicit factor, per body: `1 / (1 + dt c)`, with `c`
/// an upper bound of the rate at which the drag slows the body (linear and angular); `k` is
/// `rho_w` times the larger drag rate.
fn drag_factors(
    forces: &[ColumnForce],
    ctx: &StepContext<'_>,
    k: f64,
) -> Vec<(RigidBodyHandle, f64)> {
    let mut factors: Vec<(RigidBodyHandle, f64)> = Vec::new();
    let bodies = ctx.colliders.bodies();
    let mut start = 0;
    while start < forces.len() {
        let body = forces[start].body;
        if factors.iter().all(|&(b, _)| b != body) {
            let Some(rb) = bodies.get(body) else {
                start += 1;
                continue;
            };
            let mp = rb.mass_properties();
            let com = mp.world_com;
            let (mut lin, mut ang) = (0.0, 0.0);
            for f in forces[start..].iter().filter(|f| f.body == body) {
                lin += k * f.volume;
                ang += k * f.volume * (f.point - com).length_squared() as f64;
            }
            let inv_m = mp.effective_inv_mass.max_element() as f64;
            let i = &mp.effective_world_inv_inertia;
            let inv_i = (i.m11.abs() + i.m12.abs() + i.m13.abs())
                .max(i.m12.abs() + i.m22.abs() + i.m23.abs())
                .max(i.m13.abs() + i.m23.abs() + i.m33.abs()) as f64;
            let rate = lin * inv_m + ang * inv_i;
            factors.push((body, 1.0 / (1.0 + ctx.dt as f64 * rate)));
        }
        start += 1;
    }
    factors
}

/// One body's drag for [`FrameCoupling::Predicted`] ([`exact_drag`]).
struct BodyDrag {
    body: RigidBodyHandle,
    /// Through the centre of mass (N).
    force: Vector,
    /// About the centre of mass (N m).
    torque: Vector,
    /// The buoyancy's total force and torque about the centre of mass.
    buoyancy: (Vector, Vector),
}

/// `phi(x) = (1 - exp(-x)) / x` and `1 - phi(x)`, accurate for small `x >= 0`.
fn phi(x: f64) -> (f64, f64) {
    if x < 1e-4 {
        (1.0 - x / 2.0 + x * x / 6.0, x / 2.0 - x * x / 6.0)
    } else {
        let p = -(-x).exp_m1() / x;
        (p, (x + (-x).exp_m1()) / x)
    }
}

/// [`FrameCoupling::Predicted`]: per body, the drag as a force through its centre of mass and a
/// torque, such that rapier's step gives the velocity that the drag, integrated exactly over
/// the frame together with the frame's constant buoyancy and gravity, would give. Per axis
/// `v' = a0 - c v` (`a0` the acceleration of gravity and buoyancy, `c = rho_w k V / m` the
/// drag's rate) ends the frame at `v0 + (a0 - c v0) dt phi(c dt)`, `phi(x) = (1 - e^-x) / x`;
/// rapier adds `dt (a0 + D / m)`, so `D = F_drag phi - m a0 (1 - phi)` with `F_drag = -m c v0`
/// the drag at the start of the frame (its rotational part too, at the columns' points). The
/// same for the torque about the centre of mass, with `c` the bound of the angular rate of
/// [`drag_factors`] and the buoyancy's torque for `I alpha0`. The drag never reverses a
/// velocity, and a body at rest at its draft (no net force) gets none.
fn exact_drag(
    forces: &[ColumnForce],
    ctx: &StepContext<'_>,
    p: &ShallowWaterParameters,
) -> Vec<BodyDrag> {
    let rho = p.density as f64;
    let (kv, kh) = (p.drag.vertical as f64, p.drag.horizontal as f64);
    let dt = ctx.dt as f64;
    let bodies = ctx.colliders.bodies();
    let mut out = Vec::new();
    let mut seen: Vec<RigidBodyHandle> = Vec::new();
    for (start, first) in forces.iter().enumerate() {
        let body = first.body;
        if seen.contains(&body) {
            continue;
        }
        seen.push(body);
        let Some(rb) = bodies.get(body) else {
            continue;
        };
        let mp = rb.mass_properties();
        let com = mp.world_com;
        let (mut fb, mut tb, mut fd, mut td) = ([0.0f64; 3], [0.0f64; 3], [0.0f64; 3], [0.0f64; 3]);
        let (mut volume, mut ang) = (0.0f64, 0.0f64);
        for f in forces[start..].iter().filter(|f| f.body == body) {
            let r = f.point - com;
            let (tbf, tdf) = (r.cross(f.buoyancy), r.cross(f.drag));
            for a in 0..3 {
                fb[a] += f.buoyancy[a] as f64;
                fd[a] += f.drag[a] as f64;
                tb[a] += tbf[a] as f64;
                td[a] += tdf[a] as f64;
            }
            volume += f.volume;
            ang += f.volume * r.length_squared() as f64;
        }
        let inv_m = mp.effective_inv_mass;
        let g = ctx.gravity * rb.gravity_scale();
        let mut force = Vector::ZERO;
        for (a, k) in [kh, kv, kh].into_iter().enumerate() {
            let im = inv_m[a] as f64;
            if im <= 0.0 || !im.is_finite() {
                continue;
            }
            let (ph, rest) = phi(dt * rho * k * volume * im);
            force[a] = (fd[a] * ph - rest * (fb[a] + g[a] as f64 / im)) as Real;
        }
        let i = &mp.effective_world_inv_inertia;
        let inv_i = (i.m11.abs() + i.m12.abs() + i.m13.abs())
            .max(i.m12.abs() + i.m22.abs() + i.m23.abs())
            .max(i.m13.abs() + i.m23.abs() + i.m33.abs()) as f64;
        let (ph, rest) = phi(dt * rho * kv.max(kh) * ang * inv_i);
        let torque = Vector::new(
            (td[0] * ph - rest * tb[0]) as Real,
            (td[1] * ph - rest * tb[1]) as Real,
            (td[2] * ph - rest * tb[2]) as Real,
        );
        let to = |v: [f64; 3]| Vector::new(v[0] as Real, v[1] as Real, v[2] as Real);
        out.push(BodyDrag {
            body,
            force,
            torque,
            buoyancy: (to(fb), to(tb)),
        });
    }
    out
}
