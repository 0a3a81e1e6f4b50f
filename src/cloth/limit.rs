//! Strain limiting for the implicit solver: after the Jacobi-Newton iterations, Gauss–Seidel
//! passes over the stretch springs shorten every spring longer than `(1 + s) L` to that length.
//!
//! Why: a light cloth (fabric weight, grams per vertex) under a heavy body is stiff against its
//! own mass (`4 k` against `m / h^2` on the diagonal), so a fixed number of Jacobi iterations
//! cannot carry the body's load from the contact to the pins within one substep; the springs
//! next to the contact then stretch several times over and the body tears through. Each pass
//! here moves a spring's two ends along it by their inverse masses, in sweep order (forwards,
//! then backwards), so a correction crosses the whole cloth in one pass instead of one ring per
//! iteration. A vertex held against a dynamic body counts with the body's share of mass
//! (`m + k h^2`), so the cloth is pulled up to a heavy body rather than the body sliding
//! through; one held against a fixed collider stays on its plane. The solver's momentum
//! bookkeeping (`share_injected_momentum`) then sends what the passes gave the held vertices to
//! the body.

use super::kernels::clamp_delta;
use super::rest::{ClothRest, SpringKind};
use super::workspace::Workspace;
use crate::math::{Real, Vector};

/// `passes` Gauss–Seidel passes limiting the stretch springs to `1 + stretch` of their rest
/// length (and, with `compress`, to at least `1 - compress` of it), on `ws.delta` (`x = x~ + delta`), for the substep `h` (s). Pinned vertices
/// (`inv_mass == 0`) do not move.
pub(super) fn limit_strain(
    rest: &ClothRest,
    ws: &mut Workspace,
    inv_mass: &[Real],
    stretch: Real,
    compress: Option<Real>,
    passes: u32,
    h: Real,
) {
    let h2 = h * h;
    let weight = |ws: &Workspace, i: usize| -> Real {
        let w = inv_mass[i];
        if w <= 0.0 {
            return 0.0;
        }
        if ws.any_clamp && ws.clamp_n[i] != Vector::ZERO {
            let k = ws.clamp_k[i];
            if k < Real::INFINITY {
                return 1.0 / (rest.masses[i] + k * h2);
            }
        }
        w
    };
    let limit = 1.0 + stretch;
    let n = rest.springs.len();
    for pass in 0..passes {
        for step in 0..n {
            let e = if pass % 2 == 0 { step } else { n - 1 - step };
            let sp = &rest.springs[e];
            if sp.kind != SpringKind::Stretch {
                continue;
            }
            let (a, b) = (sp.a as usize, sp.b as usize);
            let d = ws.x_tilde[a] + ws.delta[a] - ws.x_tilde[b] - ws.delta[b];
            let len = d.length();
            let max = sp.rest_length * limit;
            let target = if len > max {
                max
            } else if let Some(c) = compress.filter(|&c| len < sp.rest_length * (1.0 - c)) {
                if len <= 0.0 {
                    continue;
                }
                sp.rest_length * (1.0 - c)
            } else {
                continue;
            };
            let (wa, wb) = (weight(ws, a), weight(ws, b));
            let w = wa + wb;
            if w <= 0.0 {
                continue;
            }
            let corr = d * ((len - target) / (len * w));
            ws.delta[a] -= corr * wa;
            ws.delta[b] += corr * wb;
            for i in [a, b] {
                if ws.any_clamp && ws.clamp_n[i] != Vector::ZERO && ws.clamp_k[i] == Real::INFINITY
                {
                    ws.delta[i] =
                        clamp_delta(ws.clamp_n[i], ws.clamp_c[i], ws.x_tilde[i], ws.delta[i]);
                }
            }
        }
    }
}
