//! Pure per-element kernels of the cloth solvers: spring energy and gradient, the implicit-Euler
//! objective, the Chebyshev weights, the PBD edge projection and edge strain, and the contact
//! clamp's projection and soft Jacobi step.
//!
//! No state, no loops over the mesh: the solvers in [`super::solve`] call these per spring or per
//! vertex. Each is unit-tested against finite differences or an analytic value.

use crate::math::{Real, Vector};

/// Energy (J) of a spring of stiffness `k` (N/m) and rest length `rest` (m) whose end points are
/// `d = x_a - x_b` apart: `E = k/2 (|d| - L)^2`.
#[inline]
pub fn spring_energy(d: Vector, rest: Real, k: Real) -> Real {
    let s = d.length() - rest;
    0.5 * k * s * s
}

/// Gradient of [`spring_energy`] with respect to `x_a` (N, the negative of the spring's force on
/// `a`): `k (1 - L/|d|) d`. The gradient with respect to `x_b` is its negative. Zero for `d = 0`
/// (no direction to pull in).
#[inline]
pub fn spring_gradient(d: Vector, rest: Real, k: Real) -> Vector {
    let len2 = d.length_squared();
    if len2 <= 0.0 {
        return Vector::ZERO;
    }
    d * (k * (1.0 - rest / len2.sqrt()))
}

/// The inertial-plus-gravity part of the gradient of the implicit-Euler objective at one vertex:
/// `m/h^2 (x - x~) - m g`, with `delta = x - x~` (m), `m` (kg), `inv_h2 = 1/h^2` (1/s^2) and `g`
/// (m/s^2).
#[inline]
pub fn inertial_gradient(delta: Vector, mass: Real, inv_h2: Real, gravity: Vector) -> Vector {
    delta * (mass * inv_h2) - gravity * mass
}

/// The Chebyshev weight of iteration `k` (counted from the start of acceleration), given the
/// previous weight and the spectral-radius estimate `rho` (Wang 2015):
/// `omega_0 = 1`, `omega_1 = 2 / (2 - rho^2)`, `omega_k = 4 / (4 - rho^2 omega_{k-1})`.
#[inline]
pub fn chebyshev_omega(k: u32, previous: Real, rho: Real) -> Real {
    let r2 = rho * rho;
    match k {
        0 => 1.0,
        1 => 2.0 / (2.0 - r2),
        _ => 4.0 / (4.0 - r2 * previous),
    }
}

/// The strain `|d| / L - 1` of an edge of rest length `rest` whose ends are `d` apart
/// (dimensionless; positive when stretched).
#[inline]
pub fn strain(d: Vector, rest: Real) -> Real {
    d.length() / rest - 1.0
}

/// The PBD target of end `a` of an edge: where `a` would go for the edge to have length
/// `target` (m), sharing the correction by inverse masses `w_a`, `w_b` (1/kg; 0 = pinned).
/// With equal masses this is the classic `1/2 (x_a + x_b + L d)` with `d` the unit direction
/// from `b` to `a`. Returns `x_a` itself when both ends are pinned or they coincide.
#[inline]
pub fn pbd_edge_target(xa: Vector, xb: Vector, wa: Real, wb: Real, target: Real) -> Vector {
    let w = wa + wb;
    let d = xa - xb;
    let len = d.length();
    if w <= 0.0 || len <= 0.0 {
        return xa;
    }
    xa - d * ((wa / w) * (len - target) / len)
}

/// The length an edge of rest length `rest` is projected to under strain limits: the nearest end
/// of `[rest (1 - compress), rest (1 + stretch)]`, or `None` when `len` is inside it.
#[inline]
pub fn strain_limit_target(len: Real, rest: Real, compress: Real, stretch: Real) -> Option<Real> {
    let lo = rest * (1.0 - compress);
    let hi = rest * (1.0 + stretch);
    if len > hi {
        Some(hi)
    } else if len < lo {
        Some(lo)
    } else {
        None
    }
}

/// Projects displacement `d` of vertex `i` (implicit form, `x = x~ + d`) onto its clamp plane.
#[inline]
pub(super) fn clamp_delta(n: Vector, c: Real, x_tilde: Vector, d: Vector) -> Vector {
    let b = c - n.dot(x_tilde);
    let s = n.dot(d);
    if s < b {
        d + n * (b - s)
    } else {
        d
    }
}

/// The gradient with its normal part removed where a clamp holds the vertex against it (the
/// part the contact balances).
#[inline]
pub(super) fn projected(g: Vector, n: Vector, c: Real, x: Vector) -> Vector {
    if n != Vector::ZERO && n.dot(x) - c <= CLAMP_ACTIVE {
        let gn = g.dot(n);
        if gn > 0.0 {
            return g - n * gn;
        }
    }
    g
}

/// One Jacobi step of a vertex softly clamped against a dynamic body: below its plane
/// (`s = n . x - c < 0`) the vertex carries the body's share of mass `k h^2` along `n`, an
/// inertial term `k s` in the gradient and `k` in the diagonal. Returns the gradient (for the
/// residual) and the new displacement.
#[inline]
pub(super) fn soft_clamp_step(
    g: Vector,
    n: Vector,
    c: Real,
    k: Real,
    x_tilde: Vector,
    d: Vector,
    w: Real,
) -> (Vector, Vector) {
    let s = n.dot(x_tilde + d) - c;
    let g = g + n * (k * s.min(0.0));
    let gn = g.dot(n);
    let gt = g - n * gn;
    let wn = if s < 0.0 || s - gn * w < 0.0 {
        1.0 / (1.0 / w + k)
    } else {
        w
    };
    (g, d - gt * w - n * (gn * wn))
}

/// A clamped vertex this close (m) to its plane counts as touching it.
pub(super) const CLAMP_ACTIVE: Real = 1.0e-5;

#[cfg(test)]
mod tests {
    use super::*;

    fn fd_gradient(f: impl Fn(Vector) -> f64, x: Vector, eps: f64) -> [f64; 3] {
        let mut g = [0.0; 3];
        for (k, gk) in g.iter_mut().enumerate() {
            let mut e = Vector::ZERO;
            e[k] = eps as Real;
            *gk = (f(x + e) - f(x - e)) / (2.0 * eps);
        }
        g
    }

    #[test]
    fn spring_gradient_matches_finite_differences() {
        let xb = Vector::new(0.1, -0.2, 0.3);
        for (xa, rest, k) in [
            (Vector::new(0.7, 0.1, 0.2), 0.5, 8000.0),
            (Vector::new(0.2, -0.1, 0.35), 0.5, 100.0),
            (Vector::new(-1.0, 2.0, 0.5), 0.75, 1.0e6),
        ] {
            // Energy in f64 from f32 inputs, to keep the finite difference clean.
            let e = |x: Vector| {
                let d = (x - xb).as_dvec3();
                let s = d.length() - rest as f64;
                0.5 * k as f64 * s * s
            };
            let fd = fd_gradient(e, xa, 1e-3);
            let g = spring_gradient(xa - xb, rest, k);
            for c in 0..3 {
                let scale = (k as f64).max(1.0);
                assert!(
                    (g[c] as f64 - fd[c]).abs() < 1e-4 * scale,
                    "component {c}: {} vs {}",
                    g[c],
                    fd[c]
                );
            }
        }
        assert_eq!(spring_gradient(Vector::ZERO, 1.0, 5.0), Vector::ZERO);
    }

    #[test]
    fn energy_is_zero_at_rest_and_quadratic() {
        let d = Vector::new(0.3, 0.4, 0.0);
        assert_eq!(spring_energy(d, 0.5, 10.0), 0.0);
        let e = spring_energy(d * 2.0, 0.5, 10.0);
        assert!((e - 0.5 * 10.0 * 0.25).abs() < 1e-6);
    }

    #[test]
    fn chebyshev_weights() {
        let rho = 0.9;
        let w1 = chebyshev_omega(1, 1.0, rho);
        assert!((w1 - 2.0 / (2.0 - 0.81)).abs() < 1e-6);
        let w2 = chebyshev_omega(2, w1, rho);
        assert!((w2 - 4.0 / (4.0 - 0.81 * w1)).abs() < 1e-6);
        // The weights converge to the optimal over-relaxation 2 / (1 + sqrt(1 - rho^2)).
        let mut w = w1;
        for k in 2..200 {
            w = chebyshev_omega(k, w, rho);
        }
        let opt = 2.0 / (1.0 + (1.0 - rho * rho).sqrt());
        assert!((w - opt).abs() < 1e-5, "{w} vs {opt}");
    }

    #[test]
    fn pbd_target_restores_length_and_conserves_momentum() {
        let xa = Vector::new(1.0, 0.0, 0.0);
        let xb = Vector::new(-0.5, 0.2, 0.0);
        let (wa, wb) = (1.0, 0.5);
        let ta = pbd_edge_target(xa, xb, wa, wb, 1.0);
        let tb = pbd_edge_target(xb, xa, wb, wa, 1.0);
        assert!(((ta - tb).length() - 1.0).abs() < 1e-6);
        // m_a dx_a + m_b dx_b = 0.
        let p = (ta - xa) / wa + (tb - xb) / wb;
        assert!(p.length() < 1e-6);
        // Equal masses: the classic midpoint formula.
        let d = (xa - xb).normalize();
        let classic = 0.5 * (xa + xb + d);
        assert!((pbd_edge_target(xa, xb, 1.0, 1.0, 1.0) - classic).length() < 1e-6);
        // Pinned b: a takes the whole correction.
        let t = pbd_edge_target(xa, xb, 1.0, 0.0, 1.0);
        assert!(((t - xb).length() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn strain_limits() {
        assert_eq!(strain_limit_target(1.05, 1.0, 0.1, 0.1), None);
        assert_eq!(strain_limit_target(1.2, 1.0, 0.1, 0.1), Some(1.1));
        assert_eq!(strain_limit_target(0.8, 1.0, 0.1, 0.1), Some(0.9));
        assert_eq!(strain_limit_target(1.0, 1.0, 0.0, 0.0), None);
        assert!((strain(Vector::new(0.6, 0.0, 0.0), 0.5) - 0.2).abs() < 1e-6);
    }

    #[test]
    fn clamp_kernels() {
        let n = Vector::Y;
        // Below the plane y >= 1 the projection lifts the displacement onto it.
        let d = clamp_delta(n, 1.0, Vector::ZERO, Vector::new(0.3, 0.5, 0.0));
        assert_eq!(d, Vector::new(0.3, 1.0, 0.0));
        assert_eq!(
            clamp_delta(n, 1.0, Vector::ZERO, Vector::Y * 2.0),
            Vector::Y * 2.0
        );
        // Touching the plane, a gradient pushing into it loses its normal part.
        let g = Vector::new(1.0, 2.0, 0.0);
        assert_eq!(projected(g, n, 1.0, Vector::Y), Vector::X);
        assert_eq!(projected(-g, n, 1.0, Vector::Y), -g);
        assert_eq!(projected(g, n, 1.0, Vector::Y * 2.0), g);
        // Soft: below the plane the normal step is weighted by the body's share `k`.
        let (gs, next) =
            soft_clamp_step(Vector::ZERO, n, 1.0, 3.0, Vector::ZERO, Vector::ZERO, 1.0);
        assert_eq!(gs, Vector::Y * -3.0);
        assert!((next - Vector::Y * (3.0 / 4.0)).length() < 1e-6);
    }
}
