//! The narrow phase of cloth self-contact: the closest points of a vertex–triangle or
//! edge–edge pair, and the first time a pair moving linearly over a substep comes within a
//! tolerance (continuous collision detection).
//!
//! A pair is four vertices `x_0..x_3`: a vertex and a triangle's corners
//! ([`Kind::VertexFace`]), or two edges' ends ([`Kind::EdgeEdge`]). Its separation at a
//! configuration is `d = sum w_i x_i` with weights summing to zero (`[1, -b_0, -b_1, -b_2]`
//! for the triangle's closest point's barycentric weights `b`, `[1 - s, s, -(1 - u), -u]` for
//! the edges' closest points at `s` and `u`); an impulse `j n` on the pair moves vertex `i` by
//! `w_i j n / m_i`, so it is equal and opposite on the two sides.
//!
//! Time of impact (Bridson, Fedkiw and Anderson 2002, section 6): with every vertex moving
//! linearly from `a_i` to `b_i`, the four points are coplanar where the cubic
//! `f(t) = det(x_1 - x_0, x_2 - x_0, x_3 - x_0)` vanishes. Its Bernstein coefficients on
//! `[0, 1]` bound it: when all four have one sign the pair never becomes coplanar and cannot
//! cross (the test that rejects almost every pair). Otherwise the cubic's roots (between its
//! critical points, by bisection, in `f64`) are the candidate times, and the pair collides at
//! the first one where its distance is below the tolerance. A pair too far apart at the start
//! for its relative motion to close the gap is rejected before the roots. A pair that stays
//! coplanar all along (its cubic within rounding of zero) is tested at evenly spaced times
//! instead: a heuristic for that degenerate case, which exact predicates would settle.

use rapier3d::glamx::DVec3;

use crate::coupling::closest_on_triangle;
use crate::math::{Real, Vector};

/// Times at which a pair that stays coplanar over the substep is tested.
const COPLANAR_SAMPLES: u32 = 8;

/// Which features a pair joins.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Kind {
    /// `x_0` against the triangle `x_1 x_2 x_3`.
    VertexFace,
    /// The edge `x_0 x_1` against the edge `x_2 x_3`.
    EdgeEdge,
}

/// A vertex–triangle or edge–edge pair of one cloth (vertex indices).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Pair {
    pub kind: Kind,
    pub v: [u32; 4],
}

/// Where a pair touches: the weights of its closest points and the unit normal along which
/// an impulse separates it (from the second feature towards the first).
#[derive(Clone, Copy, Debug)]
pub(super) struct Touch {
    pub w: [Real; 4],
    pub normal: Vector,
    /// Distance (m) at the configuration it was found at.
    pub distance: Real,
}

/// The parameters `(s, u)` in `[0, 1]` of the closest points of the segments `p0 p1` and
/// `q0 q1` (Ericson, "Real-Time Collision Detection", 5.1.9).
pub(super) fn closest_on_segments(p0: Vector, p1: Vector, q0: Vector, q1: Vector) -> (Real, Real) {
    const TINY: Real = 1e-12;
    let (d1, d2, r) = (p1 - p0, q1 - q0, p0 - q0);
    let (a, e, f) = (d1.dot(d1), d2.dot(d2), d2.dot(r));
    if a <= TINY && e <= TINY {
        return (0.0, 0.0);
    }
    if a <= TINY {
        return (0.0, (f / e).clamp(0.0, 1.0));
    }
    let c = d1.dot(r);
    if e <= TINY {
        return ((-c / a).clamp(0.0, 1.0), 0.0);
    }
    let b = d1.dot(d2);
    let denom = a * e - b * b;
    let mut s = if denom > TINY * a * e {
        ((b * f - c * e) / denom).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut u = (b * s + f) / e;
    if u < 0.0 {
        u = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if u > 1.0 {
        u = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    (s, u)
}

/// The closest-point weights of `kind` at the points `p` (best given relative to `p[0]`) and
/// the separation `d = sum w_i p_i`.
pub(super) fn closest(kind: Kind, p: [Vector; 4]) -> ([Real; 4], Vector) {
    let w = match kind {
        Kind::VertexFace => {
            let b = closest_on_triangle(p[0], [p[1], p[2], p[3]]);
            [1.0, -b[0], -b[1], -b[2]]
        }
        Kind::EdgeEdge => {
            let (s, u) = closest_on_segments(p[0], p[1], p[2], p[3]);
            [1.0 - s, s, u - 1.0, -u]
        }
    };
    let d = p[0] * w[0] + p[1] * w[1] + p[2] * w[2] + p[3] * w[3];
    (w, d)
}

/// The geometric normal of the pair at `p`: the triangle's (vertex–face) or the edges' cross
/// product (edge–edge), unnormalised.
fn feature_normal(kind: Kind, p: [Vector; 4]) -> Vector {
    match kind {
        Kind::VertexFace => (p[2] - p[1]).cross(p[3] - p[1]),
        Kind::EdgeEdge => (p[1] - p[0]).cross(p[3] - p[2]),
    }
}

/// The touch of the pair at the points `p` (relative to `p[0]`), its normal turned against
/// the relative motion `rel = sum w_i (b_i - a_i)` when the points are closer than `tiny`.
fn touch_at(kind: Kind, p: [Vector; 4], motion: [Vector; 4], tiny: Real) -> Touch {
    let (w, d) = closest(kind, p);
    let distance = d.length();
    let normal = if distance > tiny {
        d / distance
    } else {
        let rel = motion[0] * w[0] + motion[1] * w[1] + motion[2] * w[2] + motion[3] * w[3];
        let n = feature_normal(kind, p)
            .try_normalize()
            .or_else(|| rel.try_normalize())
            .unwrap_or(Vector::Y);
        if n.dot(rel) > 0.0 {
            -n
        } else {
            n
        }
    };
    Touch {
        w,
        normal,
        distance,
    }
}

/// The touch of the pair at the start positions `a` if closer than `reach` (a proximity).
pub(super) fn proximity(kind: Kind, a: [Vector; 4], b: [Vector; 4], reach: Real) -> Option<Touch> {
    let p = a.map(|x| x - a[0]);
    let (_, d) = closest(kind, p);
    if d.length_squared() >= reach * reach {
        return None;
    }
    let motion = [0, 1, 2, 3].map(|i| b[i] - a[i]);
    Some(touch_at(kind, p, motion, 1e-3 * reach))
}

/// The first time in `[0, 1]` at which the pair, moving linearly from `a` to `b`, comes within
/// `eps` of touching (see the [module docs](self)), and how it touches then.
pub(super) fn time_of_impact(
    kind: Kind,
    a: [Vector; 4],
    b: [Vector; 4],
    eps: Real,
) -> Option<Touch> {
    let a64 = a.map(|x| x.as_dvec3());
    let b64 = b.map(|x| x.as_dvec3());
    // Relative to x_0: P_i(t) = A_i + t D_i.
    let rel_a = |i: usize| a64[i] - a64[0];
    let rel_d = |i: usize| (b64[i] - b64[0]) - (a64[i] - a64[0]);
    let (a1, a2, a3) = (rel_a(1), rel_a(2), rel_a(3));
    let (d1, d2, d3) = (rel_d(1), rel_d(2), rel_d(3));
    let det = |u: DVec3, v: DVec3, w: DVec3| u.dot(v.cross(w));
    let c0 = det(a1, a2, a3);
    let c1 = det(d1, a2, a3) + det(a1, d2, a3) + det(a1, a2, d3);
    let c2 = det(a1, d2, d3) + det(d1, a2, d3) + det(d1, d2, a3);
    let c3 = det(d1, d2, d3);
    let bern = [
        c0,
        c0 + c1 / 3.0,
        c0 + (2.0 * c1 + c2) / 3.0,
        c0 + c1 + c2 + c3,
    ];
    if bern.iter().all(|&x| x > 0.0) || bern.iter().all(|&x| x < 0.0) {
        return None;
    }
    // The distance can shrink by at most twice the largest relative motion.
    let reach = 2.0 * d1.length().max(d2.length()).max(d3.length()) as Real + eps;
    let p0 = a.map(|x| x - a[0]);
    if closest(kind, p0).1.length_squared() >= reach * reach {
        return None;
    }
    let motion = [0, 1, 2, 3].map(|i| b[i] - a[i]);
    let at = |t: f64| {
        let p = [0, 1, 2, 3].map(|i| a64[i] + (b64[i] - a64[i]) * t);
        p.map(|x| (x - p[0]).as_vec3())
    };
    // Coplanar all along (a flat sheet moving in its plane, parallel edges): the cubic's roots
    // are rounding noise, so the distance is sampled over the substep instead.
    let size = [a1, a2, a3, a1 + d1, a2 + d2, a3 + d3]
        .iter()
        .fold(0.0f64, |m, v| m.max(v.length()));
    if bern.iter().all(|x| x.abs() <= 1e-9 * size * size * size) {
        return (0..=COPLANAR_SAMPLES).find_map(|k| {
            let t = k as f64 / COPLANAR_SAMPLES as f64;
            let touch = touch_at(kind, at(t), motion, 1e-3 * eps);
            (touch.distance < eps).then_some(touch)
        });
    }
    let f = |t: f64| ((c3 * t + c2) * t + c1) * t + c0;
    // Interval ends: 0, the critical points inside, 1.
    let mut ends = [0.0f64, 1.0, 1.0, 1.0];
    let mut n = 1;
    let (qa, qb, qc) = (3.0 * c3, 2.0 * c2, c1);
    let mut crit = [f64::NAN; 2];
    if qa.abs() > 1e-300 {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let s = disc.sqrt();
            let q = -0.5 * (qb + s.copysign(qb));
            crit = [q / qa, if q != 0.0 { qc / q } else { f64::NAN }];
        }
    } else if qb.abs() > 1e-300 {
        crit[0] = -qc / qb;
    }
    if crit[0] > crit[1] {
        crit.swap(0, 1);
    }
    for c in crit {
        if c > 0.0 && c < 1.0 {
            ends[n] = c;
            n += 1;
        }
    }
    ends[n] = 1.0;
    for k in 0..n {
        let (mut lo, mut hi) = (ends[k], ends[k + 1]);
        let (flo, fhi) = (f(lo), f(hi));
        let root = if flo == 0.0 {
            lo
        } else if flo * fhi > 0.0 {
            continue;
        } else {
            for _ in 0..48 {
                let mid = 0.5 * (lo + hi);
                if f(mid) * flo > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            hi
        };
        let p = at(root);
        let touch = touch_at(kind, p, motion, 1e-3 * eps);
        if touch.distance < eps {
            return Some(touch);
        }
    }
    None
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A small deterministic generator (xorshift), values in `[-1, 1)` (shared with the grid's
    /// tests).
    pub(in crate::cloth::self_contact) struct Rng(pub(in crate::cloth::self_contact) u64);
    impl Rng {
        pub(in crate::cloth::self_contact) fn next(&mut self) -> Real {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            ((self.0 >> 40) as Real / (1u64 << 24) as Real) * 2.0 - 1.0
        }
        pub(in crate::cloth::self_contact) fn vec(&mut self, s: Real) -> Vector {
            Vector::new(self.next(), self.next(), self.next()) * s
        }
    }

    /// Whether the segment `p q` crosses the inside of the triangle `t`: the point where it
    /// meets the plane, in `f64`, with all three barycentric weights positive.
    fn crosses(p: Vector, q: Vector, t: [Vector; 3]) -> bool {
        let [a, b, c] = t.map(|v| v.as_dvec3());
        let (p, q) = (p.as_dvec3(), q.as_dvec3());
        let n = (b - a).cross(c - a);
        let (hp, hq) = ((p - a).dot(n), (q - a).dot(n));
        if hp * hq >= 0.0 {
            return false;
        }
        let x = p + (q - p) * (hp / (hp - hq));
        let area = |u: DVec3, v: DVec3| (u - x).cross(v - x).dot(n);
        area(a, b) > 0.0 && area(b, c) > 0.0 && area(c, a) > 0.0
    }

    #[test]
    fn vertex_through_a_triangle_is_found() {
        let t = [Vector::ZERO, Vector::X, Vector::Y];
        let a = [Vector::new(0.2, 0.2, 0.5), t[0], t[1], t[2]];
        let b = [Vector::new(0.2, 0.2, -0.5), t[0], t[1], t[2]];
        let hit = time_of_impact(Kind::VertexFace, a, b, 1e-5).expect("crossing");
        assert!(hit.normal.z > 0.99, "{:?}", hit.normal);
        // Passing beside it: nothing.
        let a = [Vector::new(1.2, 1.2, 0.5), t[0], t[1], t[2]];
        let b = [Vector::new(1.2, 1.2, -0.5), t[0], t[1], t[2]];
        assert!(time_of_impact(Kind::VertexFace, a, b, 1e-5).is_none());
    }

    /// Random motions: every vertex path that crosses a still triangle, and every edge whose
    /// translation sweeps across a still edge, is found.
    #[test]
    fn random_crossings_are_all_found() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let (mut vf, mut ee) = (0, 0);
        for _ in 0..20_000 {
            let t = [rng.vec(0.05), rng.vec(0.05), rng.vec(0.05)];
            let (p, q) = (rng.vec(0.05), rng.vec(0.05));
            if crosses(p, q, t) {
                vf += 1;
                let hit = time_of_impact(
                    Kind::VertexFace,
                    [p, t[0], t[1], t[2]],
                    [q, t[0], t[1], t[2]],
                    1e-6,
                );
                assert!(hit.is_some(), "missed {p:?} -> {q:?} through {t:?}");
            }
            let (e0, e1, f0, f1) = (rng.vec(0.05), rng.vec(0.05), rng.vec(0.05), rng.vec(0.05));
            let d = rng.vec(0.05);
            let swept = crosses(f0, f1, [e0, e1, e1 + d]) || crosses(f0, f1, [e0, e1 + d, e0 + d]);
            if swept {
                ee += 1;
                let hit = time_of_impact(
                    Kind::EdgeEdge,
                    [e0, e1, f0, f1],
                    [e0 + d, e1 + d, f0, f1],
                    1e-6,
                );
                assert!(
                    hit.is_some(),
                    "missed edge {e0:?} {e1:?} by {d:?} across {f0:?} {f1:?}"
                );
            }
        }
        println!("{vf} vertex-face and {ee} edge-edge crossings found");
        assert!(vf > 100 && ee > 100);
    }
}
