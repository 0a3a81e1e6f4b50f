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
}
