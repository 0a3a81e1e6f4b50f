//! The Jacobi PBD loop with strain limiting, and the impulse a pin gives through it.
//!
//! One gather pass per iteration, over fixed chunks (see [`super::solve`]): each vertex moves
//! to the blend of its position and its edges' targets, written into its own slot.

use super::kernels::{pbd_edge_target, strain_limit_target};
use super::params::StrainLimits;
use super::rest::ClothRest;
use super::solve::CHUNK;
use super::workspace::Workspace;
use crate::math::{Real, Vector};
use crate::par::{self, Grain};

/// One Jacobi PBD iteration over all free vertices, from `x` into `next`, projecting clamped
/// vertices onto their contact planes (and adding that push to `ws.clamp_push`); returns the
/// `f64` norm of the correction (m). Each vertex moves to the blend
/// `(alpha x_i + sum of its active edges' targets) / (alpha + their count)`, or with `balanced`
/// by `sum (t_ij - x_i) / (alpha + max(n_i, n_j))` (`n` the vertices' edge counts): the same
/// weight at both ends of an edge, so the edge's two moves carry equal and opposite momenta.
#[allow(clippy::too_many_arguments)]
pub(super) fn pbd_iteration(
    rest: &ClothRest,
    inv_mass: &[Real],
    x: &[Vector],
    next: &mut [Vector],
    ws: &mut Workspace,
    alpha: Real,
    limits: StrainLimits,
    balanced: bool,
) -> f64 {
    let Workspace {
        partials,
        clamp_n,
        clamp_c,
        clamp_share,
        clamp_push,
        any_clamp,
        ..
    } = ws;
    let (clamp_n, clamp_c, clamp_share, any_clamp) =
        (&*clamp_n, &*clamp_c, &*clamp_share, *any_clamp);
    par::map_chunks2(
        Grain::CHUNK,
        next,
        clamp_push,
        CHUNK,
        partials,
        |first, out, push| {
            let mut c2 = 0.0f64;
            for ((o, p), i) in out.iter_mut().zip(push.iter_mut()).zip(first..) {
                let wi = inv_mass[i];
                let xi = x[i];
                if wi <= 0.0 {
                    *o = xi;
                    continue;
                }
                let mut sum = xi * alpha;
                let mut count = alpha;
                let mut moved = Vector::ZERO;
                let ni = rest.slots(i).len();
                for s in rest.slots(i) {
                    let j = rest.inc_other[s] as usize;
                    let xj = x[j];
                    let len = (xi - xj).length();
                    let Some(target) =
                        strain_limit_target(len, rest.inc_rest[s], limits.compress, limits.stretch)
                    else {
                        continue;
                    };
                    let t = pbd_edge_target(xi, xj, wi, inv_mass[j], target);
                    if balanced {
                        moved += (t - xi) / (alpha + ni.max(rest.slots(j).len()) as Real);
                    } else {
                        sum += t;
                        count += 1.0;
                    }
                }
                let mut new = if balanced { xi + moved } else { sum / count };
                if any_clamp {
                    let n = clamp_n[i];
                    if n != Vector::ZERO {
                        let s = n.dot(new);
                        if s < clamp_c[i] {
                            // The vertex takes its mass-weighted share of the correction; the rest
                            // is the body's, which rapier moves in the next frame.
                            let push = (clamp_c[i] - s) * clamp_share[i];
                            new += n * push;
                            *p += push;
                        }
                    }
                }
                c2 += (new - xi).as_dvec3().length_squared();
                *o = new;
            }
            c2
        },
    )
    .sqrt()
}

/// The impulse-times-`h` (kg m) that the edges of pinned vertex `p` give its free neighbours in
/// one Jacobi PBD iteration from `x`: each neighbour `j` moves by
/// `(t_pj - x_j) / (alpha + n_j)` because of that edge, `t_pj` the edge's target for `j` and
/// `n_j` the number of `j`'s active edges (with `balanced`, `max(n_j, n_p)` of the edge counts:
/// see [`pbd_iteration`]). Summed over the iterations and divided by `h`, it is
/// the momentum the pin injects into the cloth.
pub(super) fn pbd_pin_impulse(
    rest: &ClothRest,
    inv_mass: &[Real],
    x: &[Vector],
    p: usize,
    alpha: Real,
    limits: StrainLimits,
    balanced: bool,
) -> Vector {
    let mut total = Vector::ZERO;
    for s in rest.slots(p) {
        let j = rest.inc_other[s] as usize;
        let wj = inv_mass[j];
        if wj <= 0.0 {
            continue;
        }
        let xj = x[j];
        let Some(target) = strain_limit_target(
            (xj - x[p]).length(),
            rest.inc_rest[s],
            limits.compress,
            limits.stretch,
        ) else {
            continue;
        };
        let mut count = alpha;
        if balanced {
            count += rest.slots(j).len().max(rest.slots(p).len()) as Real;
        } else {
            for t in rest.slots(j) {
                let o = rest.inc_other[t] as usize;
                let len = (xj - x[o]).length();
                if strain_limit_target(len, rest.inc_rest[t], limits.compress, limits.stretch)
                    .is_some()
                {
                    count += 1.0;
                }
            }
        }
        let moved = (pbd_edge_target(xj, x[p], wj, inv_mass[p], target) - xj) / count;
        total += moved / wj;
    }
    total
}

/// Spring damping for PBD at the rate `rate` (1/s), applied to the velocities after a substep:
/// one Gauss–Seidel pass over the springs, each removing the share `c h w / (1 + c h w)` of its
/// ends' relative velocity along it (`c` the spring's coefficient,
/// [`damping_coefficient`](super::solve::damping_coefficient), `w = w_a + w_b`: an implicit
/// damper). Each spring's impulse is equal and opposite on its ends, so the cloth's linear
/// momentum does not change, uniform motion is left alone (free flight, a collision's
/// momentum) and the kinetic energy only falls. Springs to a pinned vertex (`w_b = 0`) are
/// damped against it as well; springs whose both ends are pinned are skipped.
pub(super) fn damp_springs(
    rest: &ClothRest,
    inv_mass: &[Real],
    x: &[Vector],
    v: &mut [Vector],
    rate: Real,
    h: Real,
) {
    if rate <= 0.0 {
        return;
    }
    for sp in &rest.springs {
        let (a, b) = (sp.a as usize, sp.b as usize);
        let w = inv_mass[a] + inv_mass[b];
        if w <= 0.0 {
            continue;
        }
        let c = super::solve::damping_coefficient(rest, a, b, rate);
        let d = (x[a] - x[b]).normalize_or_zero();
        let rel = (v[a] - v[b]).dot(d);
        let j = -rel * (c * h / (1.0 + c * h * w));
        v[a] += d * (j * inv_mass[a]);
        v[b] -= d * (j * inv_mass[b]);
    }
}
