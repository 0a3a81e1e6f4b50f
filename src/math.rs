//! Small linear-algebra glue: glam (rapier's math) to nalgebra and back, the cross-product
//! matrix, a proper-rotation polar decomposition and an SVD whose factors are rotations.
//!
//! rapier 0.36 speaks glam (`Vec3`, `Quat`, `Mat3`, all `f32`); nalgebra supplies the robust 3x3
//! SVD. The decompositions here run in `f64` internally: the `f32` SVD loses digits on small
//! singular values, which is exactly where inversion handling and shape matching need them.

pub use rapier3d::math::{Matrix, Pose, Real, Rotation, Vector};
use rapier3d::na;

/// `true` when all three components are finite.
#[inline]
pub fn is_finite(v: Vector) -> bool {
    v.x.is_finite() && v.y.is_finite() && v.z.is_finite()
}

/// The matrix `[r]x` with `[r]x * v == r.cross(v)`.
#[inline]
pub fn cross_matrix(r: Vector) -> Matrix {
    Matrix::from_cols(
        Vector::new(0.0, r.z, -r.y),
        Vector::new(-r.z, 0.0, r.x),
        Vector::new(r.y, -r.x, 0.0),
    )
}

/// The outer product `a b^T`.
#[inline]
pub fn outer(a: Vector, b: Vector) -> Matrix {
    Matrix::from_cols(a * b.x, a * b.y, a * b.z)
}

/// Converts a glam matrix to an `f64` nalgebra matrix.
#[inline]
pub fn to_na64(m: Matrix) -> na::Matrix3<f64> {
    na::Matrix3::from_fn(|i, j| m.col(j)[i] as f64)
}

/// Converts an `f64` nalgebra matrix back to glam.
#[inline]
pub fn from_na64(m: &na::Matrix3<f64>) -> Matrix {
    Matrix::from_cols(
        Vector::new(m[(0, 0)] as Real, m[(1, 0)] as Real, m[(2, 0)] as Real),
        Vector::new(m[(0, 1)] as Real, m[(1, 1)] as Real, m[(2, 1)] as Real),
        Vector::new(m[(0, 2)] as Real, m[(1, 2)] as Real, m[(2, 2)] as Real),
    )
}

/// A singular value decomposition `F = U diag(sigma) V^T` in which `U` and `V` are proper
/// rotations (determinant +1).
///
/// When `det F < 0` the sign goes to the smallest singular value, which is then negative
/// (Irving, Teran and Fedkiw 2004, "Invertible finite elements"). The singular values are sorted
/// by decreasing absolute value except for that sign.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotationSvd {
    /// Left rotation.
    pub u: Matrix,
    /// Singular values; the last one carries the sign of `det F`.
    pub sigma: Vector,
    /// Right rotation.
    pub v: Matrix,
}

/// SVD with rotation factors and the inversion sign on the last singular value
/// (see [`RotationSvd`]). Computed in `f64`; about 1 µs.
pub fn rotation_svd(f: Matrix) -> RotationSvd {
    let (u, s, v) = rotation_svd64(&to_na64(f));
    RotationSvd {
        u: from_na64(&u),
        sigma: Vector::new(s[0] as Real, s[1] as Real, s[2] as Real),
        v: from_na64(&v),
    }
}

/// [`rotation_svd`] on `f64` nalgebra matrices: returns `(U, sigma, V)`.
pub fn rotation_svd64(f: &na::Matrix3<f64>) -> (na::Matrix3<f64>, [f64; 3], na::Matrix3<f64>) {
    let svd = f.svd(true, true);
    let mut u = svd.u.unwrap_or_else(na::Matrix3::identity);
    let mut v = svd.v_t.unwrap_or_else(na::Matrix3::identity).transpose();
    let mut s = [
        svd.singular_values[0],
        svd.singular_values[1],
        svd.singular_values[2],
    ];
    // nalgebra sorts singular values in decreasing order; the smallest is last.
    if u.determinant() < 0.0 {
        for r in 0..3 {
            u[(r, 2)] = -u[(r, 2)];
        }
        s[2] = -s[2];
    }
    if v.determinant() < 0.0 {
        for r in 0..3 {
            v[(r, 2)] = -v[(r, 2)];
        }
        s[2] = -s[2];
    }
    (u, s, v)
}

/// [`rotation_svd`] by cyclic Jacobi on `FᵀF` in `f32`, several times faster than the general
/// nalgebra SVD and with the same contract: `U`, `V` proper rotations, singular values in
/// decreasing order, the last one carrying the sign of `det F`.
///
/// `V` diagonalises `FᵀF` (exact Jacobi rotations until the off-diagonal is below `1e-6` of
/// the trace, at most 6 sweeps), `B = F V`, then `u1 = b1 / |b1|`, `u2` the unit part of `b2`
/// orthogonal to `u1`, `u3 = u1 x u2` and `sigma = (|b1|, u2 . b2, u3 . b3)`. Building `u3` as a
/// cross product keeps `U` a rotation even when `b3` is tiny or zero (a flat element), which is
/// where the sign of the last singular value is decided. The singular values are the lengths
/// of `F v_i`, which are first-order insensitive to errors in `V`. Precision (tested against
/// [`rotation_svd`]): singular values to about `2e-5` of the largest; a singular value below
/// about `1e-3` of the largest is resolved only to that absolute size (irrelevant for
/// elasticity, where such elements are clamped).
pub fn rotation_svd_jacobi(f: Matrix) -> RotationSvd {
    rotation_svd_jacobi_from(f, Matrix::IDENTITY)
}

/// [`rotation_svd_jacobi`] warm-started from a rotation `guess` close to the expected `V` (for
/// example the `V` of the same element one time step earlier): the Jacobi sweeps then start
/// from the nearly diagonal `(F G)ᵀ(F G)` and usually end after one or two sweeps instead of
/// three or four. The result does not depend on the guess beyond round-off (and the choice of
/// `U`, `V` within repeated singular values). `guess` must be a rotation.
pub fn rotation_svd_jacobi_from(f: Matrix, guess: Matrix) -> RotationSvd {
    // A = (F G)ᵀ (F G), symmetric; a[i][j] with i, j the columns of F G.
    let m = f * guess;
    let c = [m.x_axis, m.y_axis, m.z_axis];
    let mut a: [[Real; 3]; 3] = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            a[i][j] = c[i].dot(c[j]);
        }
    }
    // V as rows: v[r][k] is row r of column k.
    let g = [guess.x_axis, guess.y_axis, guess.z_axis];
    let mut v = [
        [g[0].x, g[1].x, g[2].x],
        [g[0].y, g[1].y, g[2].y],
        [g[0].z, g[1].z, g[2].z],
    ];
    let trace = a[0][0] + a[1][1] + a[2][2];
    let tol = (JACOBI_TOLERANCE * trace) * (JACOBI_TOLERANCE * trace);
    for _ in 0..JACOBI_MAX_SWEEPS {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        if off <= tol {
            break;
        }
        // Pairs already below a third of the tolerance are skipped.
        let skip = tol / 3.0;
        jacobi_rotation::<0, 1>(&mut a, &mut v, skip);
        jacobi_rotation::<0, 2>(&mut a, &mut v, skip);
        jacobi_rotation::<1, 2>(&mut a, &mut v, skip);
    }
    // Sort the eigenvalues in decreasing order, permuting V's columns.
    let d = [a[0][0], a[1][1], a[2][2]];
    let mut order = [0usize, 1, 2];
    if d[order[0]] < d[order[1]] {
        order.swap(0, 1);
    }
    if d[order[1]] < d[order[2]] {
        order.swap(1, 2);
    }
    if d[order[0]] < d[order[1]] {
        order.swap(0, 1);
    }
    let col = |k: usize| Vector::new(v[0][order[k]], v[1][order[k]], v[2][order[k]]);
    // Re-orthonormalised (a chain of warm starts would otherwise drift), proper: v3 = v1 x v2.
    let v1 = col(0).normalize();
    let v2 = (col(1) - v1 * v1.dot(col(1))).normalize();
    let v3 = v1.cross(v2);
    let (b1, b2, b3) = (f * v1, f * v2, f * v3);
    let n1 = b1.length();
    // A zero matrix: any rotation will do.
    let u1 = if n1 > Real::MIN_POSITIVE { b1 / n1 } else { v1 };
    let mut w = b2 - u1 * u1.dot(b2);
    let mut nw = w.length();
    if nw <= 1.0e-6 * n1.max(Real::MIN_POSITIVE) {
        // b2 is (numerically) parallel to u1 or zero: any unit vector orthogonal to u1.
        let axis = if u1.x.abs() < 0.6 {
            Vector::X
        } else {
            Vector::Y
        };
        w = u1.cross(axis);
        nw = w.length();
    }
    let u2 = w / nw;
    let u3 = u1.cross(u2);
    RotationSvd {
        u: Matrix::from_cols(u1, u2, u3),
        sigma: Vector::new(n1, u2.dot(b2), u3.dot(b3)),
        v: Matrix::from_cols(v1, v2, v3),
    }
}

/// One Jacobi rotation in the `(P, Q)` plane: `A <- Jᵀ A J` zeroing `A[P][Q]`, `V <- V J`.
/// Constant indices keep the 3x3 arrays in registers.
#[inline(always)]
fn jacobi_rotation<const P: usize, const Q: usize>(
    a: &mut [[Real; 3]; 3],
    v: &mut [[Real; 3]; 3],
    skip: Real,
) {
    let apq = a[P][Q];
    if apq * apq <= skip {
        return;
    }
    // t = tan(angle), |angle| <= pi/4.
    let tau = 0.5 * (a[Q][Q] - a[P][P]);
    let r = (tau * tau + apq * apq).sqrt();
    let t = if tau >= 0.0 {
        apq / (tau + r)
    } else {
        -apq / (r - tau)
    };
    let cs = 1.0 / (1.0 + t * t).sqrt();
    let sn = t * cs;
    for row in a.iter_mut() {
        let (akp, akq) = (row[P], row[Q]);
        row[P] = cs * akp - sn * akq;
        row[Q] = sn * akp + cs * akq;
    }
    let (rp, rq) = (a[P], a[Q]);
    for k in 0..3 {
        a[P][k] = cs * rp[k] - sn * rq[k];
        a[Q][k] = sn * rp[k] + cs * rq[k];
    }
    for row in v.iter_mut() {
        let (vp, vq) = (row[P], row[Q]);
        row[P] = cs * vp - sn * vq;
        row[Q] = sn * vp + cs * vq;
    }
}

/// Stop criterion of [`rotation_svd_jacobi_from`]: off-diagonal norm of `FᵀF` below this times
/// its trace.
const JACOBI_TOLERANCE: Real = 1.0e-6;
/// Sweep cap of [`rotation_svd_jacobi_from`].
const JACOBI_MAX_SWEEPS: usize = 6;

/// The rotation `R` of the polar decomposition `A = R S` with `R` a proper rotation
/// (`det R = +1`) even when `det A <= 0`, and `S` symmetric.
///
/// For `det A < 0` the closest proper rotation flips the axis of the smallest singular value, so
/// `S` then has one negative eigenvalue. Computed in `f64` through [`rotation_svd64`].
pub fn polar_rotation(a: Matrix) -> Matrix {
    let (u, _, v) = rotation_svd64(&to_na64(a));
    from_na64(&(u * v.transpose()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn mat_close(a: Matrix, b: Matrix, eps: Real) -> bool {
        (0..3).all(|j| (a.col(j) - b.col(j)).abs().max_element() <= eps)
    }

    #[test]
    fn cross_matrix_matches_cross_product() {
        let r = Vector::new(0.3, -1.2, 2.0);
        let v = Vector::new(-0.7, 0.4, 1.1);
        let a = cross_matrix(r) * v;
        let b = r.cross(v);
        assert!((a - b).length() < 1e-6);
    }

    #[test]
    fn polar_rotation_is_proper_for_a_reflection() {
        // A rotation times a reflection: det A < 0.
        let rot = Matrix::from_quat(Rotation::from_axis_angle(
            Vector::new(1.0, 2.0, 3.0).normalize(),
            0.7,
        ));
        let a = rot * Matrix::from_diagonal(Vector::new(1.5, 0.8, -0.3));
        assert!(a.determinant() < 0.0);
        let r = polar_rotation(a);
        assert_relative_eq!(r.determinant(), 1.0, epsilon = 1e-5);
        assert!(mat_close(r.transpose() * r, Matrix::IDENTITY, 1e-5));
        // S = R^T A must be symmetric.
        let s = r.transpose() * a;
        assert!(mat_close(s, s.transpose(), 1e-5));
    }

    #[test]
    fn polar_rotation_recovers_the_rotation_of_a_stretch() {
        let rot = Matrix::from_quat(Rotation::from_axis_angle(Vector::Y, 1.1));
        let a = rot * Matrix::from_diagonal(Vector::new(2.0, 1.0, 0.5));
        assert!(mat_close(polar_rotation(a), rot, 1e-5));
    }

    #[test]
    fn rotation_svd_reconstructs_and_carries_the_sign() {
        let rot = Matrix::from_quat(Rotation::from_axis_angle(
            Vector::new(-1.0, 0.5, 0.2).normalize(),
            2.0,
        ));
        for diag in [
            Vector::new(1.3, 0.9, 0.4),
            Vector::new(1.3, 0.9, -0.4),
            Vector::new(1.0, 1.0, 1.0e-4),
        ] {
            let f = rot * Matrix::from_diagonal(diag) * rot.transpose();
            let svd = rotation_svd(f);
            assert_relative_eq!(svd.u.determinant(), 1.0, epsilon = 1e-5);
            assert_relative_eq!(svd.v.determinant(), 1.0, epsilon = 1e-5);
            let back = svd.u * Matrix::from_diagonal(svd.sigma) * svd.v.transpose();
            assert!(mat_close(back, f, 1e-5));
            assert_eq!(svd.sigma.z < 0.0, f.determinant() < 0.0);
        }
    }

    #[test]
    fn jacobi_svd_agrees_with_the_general_svd() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut cases: Vec<Matrix> = (0..2000)
            .map(|_| {
                Matrix::from_cols_array(&std::array::from_fn(|_| next() as Real))
                    + Matrix::IDENTITY * 0.5
            })
            .collect();
        let rot = Matrix::from_quat(Rotation::from_axis_angle(
            Vector::new(0.3, 1.0, -0.2).normalize(),
            0.8,
        ));
        // Flat, inverted, repeated and zero singular values.
        for d in [
            Vector::new(1.2, 0.7, 0.0),
            Vector::new(1.0, 1.0, -0.3),
            Vector::new(1.0, 1.0, 1.0),
            Vector::new(2.0, 0.0, 0.0),
            Vector::ZERO,
        ] {
            cases.push(rot * Matrix::from_diagonal(d) * rot.transpose());
        }
        for f in cases {
            let a = rotation_svd(f);
            let b = rotation_svd_jacobi(f);

            let scale = a.sigma.abs().max_element().max(1e-6);
            assert!(
                (a.sigma - b.sigma).abs().max_element() <= 2e-5 * scale,
                "{f:?}: {:?} vs {:?}",
                a.sigma,
                b.sigma
            );
            // Warm-started from a nearby rotation: the same answer.
            let warm = rotation_svd_jacobi_from(
                f,
                b.v * Matrix::from_quat(Rotation::from_rotation_x(0.05)),
            );
            assert!(
                (warm.sigma - b.sigma).abs().max_element() <= 2e-5 * scale,
                "warm {f:?}"
            );
            let back = warm.u * Matrix::from_diagonal(warm.sigma) * warm.v.transpose();
            assert!(
                mat_close(back, f, 2e-5 * scale.max(1.0)),
                "warm {f:?} vs {back:?}"
            );
            assert_relative_eq!(b.u.determinant(), 1.0, epsilon = 1e-5);
            assert_relative_eq!(b.v.determinant(), 1.0, epsilon = 1e-5);
            let back = b.u * Matrix::from_diagonal(b.sigma) * b.v.transpose();
            assert!(
                mat_close(back, f, 2e-5 * scale.max(1.0)),
                "{f:?} vs {back:?}"
            );
            if f.determinant().abs() > 1e-4 * scale.powi(3) {
                assert_eq!(b.sigma.z < 0.0, f.determinant() < 0.0, "{f:?}");
            }
        }
    }
}
