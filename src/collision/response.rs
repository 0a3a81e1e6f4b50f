//! The contact response kernel: restitution and Coulomb friction on a relative velocity, and the
//! effective mass of a point on a rigid body (for the equal and opposite reaction).
//!
//! Pure functions, no state: each solver calls them per contact.

use rapier3d::dynamics::{CoefficientCombineRule, RigidBody};
use rapier3d::geometry::Collider;

use crate::math::{cross_matrix, Matrix, Real, Vector};

/// The restitution and friction an effect brings to its contacts, combined with each collider's
/// own coefficients by rapier's rules.
///
/// rapier combines two colliders' coefficients with the rule of higher precedence
/// (`GeometricMean > ClampedSum > Max > Multiply > Min > Average`); pliant does the same between
/// the effect's material and the collider's, so a scene tuned for rapier behaves the same with
/// pliant bodies in it.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContactMaterial {
    /// Restitution `mu_N` (dimensionless, 0 = no bounce, 1 = elastic). Default `0.0`.
    pub restitution: Real,
    /// Coulomb friction coefficient `mu_T` (dimensionless). Default `0.5` (rapier's default).
    pub friction: Real,
    /// How `restitution` combines with the collider's. Default `Average` (rapier's default).
    pub restitution_combine_rule: CoefficientCombineRule,
    /// How `friction` combines with the collider's. Default `Average` (rapier's default).
    pub friction_combine_rule: CoefficientCombineRule,
}

impl Default for ContactMaterial {
    fn default() -> Self {
        Self {
            restitution: 0.0,
            friction: 0.5,
            restitution_combine_rule: CoefficientCombineRule::Average,
            friction_combine_rule: CoefficientCombineRule::Average,
        }
    }
}

impl ContactMaterial {
    /// Checks the coefficients: restitution in `[0, 1]` (above 1 a contact would add energy),
    /// friction `>= 0`, both finite.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`](crate::PliantError::BadParameter) naming `restitution` or
    /// `friction`.
    pub fn validate(&self) -> crate::Result<()> {
        crate::error::check_param("restitution", self.restitution, "in [0, 1]", |x| {
            (0.0..=1.0).contains(&x)
        })?;
        crate::error::check_param("friction", self.friction, ">= 0", |x| x >= 0.0)
    }

    /// The effective `(restitution, friction)` against `collider`.
    pub fn combined_with(&self, collider: &Collider) -> (Real, Real) {
        let e = CoefficientCombineRule::combine(
            self.restitution,
            collider.restitution(),
            self.restitution_combine_rule,
            collider.material().restitution_combine_rule,
        );
        let mu = CoefficientCombineRule::combine(
            self.friction,
            collider.friction(),
            self.friction_combine_rule,
            collider.material().friction_combine_rule,
        );
        (e, mu)
    }
}

/// New relative velocity after an impulsive contact: with `v_N = (v.N) N` and `v_T = v - v_N`,
/// `v_new = -mu_N v_N + a v_T`, `a = max(1 - mu_T (1 + mu_N) |v_N| / |v_T|, 0)` (Coulomb's
/// cone on the velocity change; Bridson, Fedkiw and Anderson 2002, section 7.2).
///
/// `v_rel` is the velocity of the contact point relative to the collider's surface, `n` the
/// collider's unit outward normal. When the point separates (`v_rel . n >= 0`) the velocity is
/// returned unchanged. Otherwise, with `v_N = (v_rel . n) n` and `v_T = v_rel - v_N`:
///
/// ```text
/// a     = max(1 - mu_T (1 + mu_N) |v_N| / |v_T|, 0)
/// v_new = -mu_N v_N + a v_T
/// ```
///
/// so the tangential speed drops by `mu_T` times the normal speed change (Coulomb), and stops
/// rather than reverses. `restitution` is `mu_N`; it is taken as 0 when `|v_N|` is below
/// `resting_speed` (m/s), the resting-contact threshold that keeps a body at rest from
/// jittering. Pass `0.0` to switch the threshold off.
#[inline]
pub fn respond(
    v_rel: Vector,
    n: Vector,
    restitution: Real,
    friction: Real,
    resting_speed: Real,
) -> Vector {
    let vn = v_rel.dot(n);
    if vn >= 0.0 {
        return v_rel;
    }
    let v_n = n * vn;
    let v_t = v_rel - v_n;
    let e = if -vn < resting_speed {
        0.0
    } else {
        restitution
    };
    let vt_len = v_t.length();
    let a = if vt_len > 1.0e-9 {
        (1.0 - friction * (1.0 + e) * (-vn) / vt_len).max(0.0)
    } else {
        0.0
    };
    -e * v_n + a * v_t
}

/// The contact impulse on a body whose contact point responds to an impulse `j` with a velocity
/// change `K j` (`K` symmetric positive definite, e.g. a rigid body's
/// `M^-1 - [r]x I^-1 [r]x`, see [`body_inverse_mass_matrix`]).
///
/// `v_rel` is the point's velocity relative to the collider, `v_new` the target of [`respond`];
/// only its normal component is used as the target: `j_N = max((v_new - v_rel) . n / (n . K n), 0)`.
/// Friction is Coulomb's law on impulses: the tangential impulse that would stop the point's
/// sliding (after the normal impulse), capped at `mu j_N`.
///
/// For a point mass (`K = Id / m`) this is exactly the velocity rule of [`respond`],
/// `a = max(1 - mu (1 + e)|v_N| / |v_T|, 0)`. For a contact point off a rigid body's centre of
/// mass the two differ, because `K` couples normal and tangential directions: the velocity rule
/// then asks for too little friction impulse under the centre of mass and too much at a leading
/// edge (a box sliding at 3 m/s stopped 10.7 % short with it), while this rule gives Coulomb's
/// stopping distance.
pub fn coulomb_impulse(k: Matrix, v_rel: Vector, v_new: Vector, n: Vector, mu: Real) -> Vector {
    let kn = n.dot(k * n);
    if kn <= 0.0 {
        return Vector::ZERO;
    }
    let target = v_new.dot(n);
    // A few Gauss-Seidel passes on the accumulated normal and friction impulses: `K` couples
    // them, so each pass corrects what the other moved.
    let (mut jn, mut jt) = (0.0, Vector::ZERO);
    for _ in 0..COULOMB_PASSES {
        let v = v_rel + k * (n * jn + jt);
        jn = (jn + (target - v.dot(n)) / kn).max(0.0);
        let v = v_rel + k * (n * jn + jt);
        let vt = v - n * v.dot(n);
        let vt_len = vt.length();
        if vt_len > 1.0e-9 {
            let t = vt / vt_len;
            let kt = t.dot(k * t);
            if kt > 0.0 {
                jt -= t * (vt_len / kt);
            }
        }
        let max = mu * jn;
        let len = jt.length();
        if len > max {
            jt *= max / len;
        }
    }
    n * jn + jt
}

/// Gauss-Seidel passes of [`coulomb_impulse`].
const COULOMB_PASSES: usize = 8;

/// The inverse effective-mass matrix `K` of a dynamic rigid body at world point `p`:
/// an impulse `j` at `p` changes the velocity of the material point at `p` by `K j`, with
/// `K = M^-1 - [r]x I^-1 [r]x` and `r = p - com`.
///
/// Zero for fixed, kinematic and rapier soft-frame bodies (they do not react).
pub fn body_inverse_mass_matrix(body: &RigidBody, p: Vector) -> Matrix {
    if !body.is_dynamic() || body.is_soft_frame() {
        return Matrix::ZERO;
    }
    let mp = body.mass_properties();
    let rx = cross_matrix(p - mp.world_com);
    let inv_i = mp.effective_world_inv_inertia.mul_mat(Matrix::IDENTITY);
    Matrix::from_diagonal(mp.effective_inv_mass) - rx * inv_i * rx
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn separating_contact_is_untouched() {
        let v = Vector::new(1.0, 0.5, 0.0);
        assert_eq!(respond(v, Vector::Y, 0.5, 0.3, 0.0), v);
    }

    #[test]
    fn head_on_bounce_is_restitution() {
        let v = respond(Vector::new(0.0, -4.0, 0.0), Vector::Y, 0.5, 0.3, 0.0);
        assert_relative_eq!(v.y, 2.0, epsilon = 1e-6);
        assert_eq!(v.x, 0.0);
    }

    #[test]
    fn coulomb_friction_slows_by_mu_times_normal_change() {
        // Normal change (1 + e)|v_N| = 1.5 * 2 = 3; friction 0.2 -> tangential drop 0.6.
        let v = respond(Vector::new(5.0, -2.0, 0.0), Vector::Y, 0.5, 0.2, 0.0);
        assert_relative_eq!(v.x, 5.0 - 0.6, epsilon = 1e-5);
        assert_relative_eq!(v.y, 1.0, epsilon = 1e-6);
    }

    #[test]
    fn friction_stops_without_reversing() {
        let v = respond(Vector::new(0.1, -2.0, 0.0), Vector::Y, 0.0, 1.0, 0.0);
        assert_eq!(v, Vector::ZERO);
    }

    #[test]
    fn resting_threshold_removes_bounce() {
        let slow = respond(Vector::new(0.0, -0.1, 0.0), Vector::Y, 0.9, 0.0, 0.2);
        assert_eq!(slow.y, 0.0);
        let fast = respond(Vector::new(0.0, -1.0, 0.0), Vector::Y, 0.9, 0.0, 0.2);
        assert_relative_eq!(fast.y, 0.9, epsilon = 1e-6);
    }

    #[test]
    fn coulomb_impulse_of_a_point_mass_is_the_velocity_rule() {
        let m = 2.5;
        let k = Matrix::IDENTITY / m;
        for v_rel in [
            Vector::new(5.0, -2.0, 1.0),
            Vector::new(0.1, -2.0, 0.0),
            Vector::new(-1.0, -0.05, 0.3),
        ] {
            let v_new = respond(v_rel, Vector::Y, 0.5, 0.3, 0.0);
            let j = coulomb_impulse(k, v_rel, v_new, Vector::Y, 0.3);
            let got = v_rel + k * j;
            assert!((got - v_new).length() < 1e-5, "{got:?} vs {v_new:?}");
        }
    }

    #[test]
    fn coulomb_impulse_stays_in_the_cone_off_centre() {
        // A cube's leading bottom edge: K couples normal and tangent.
        let (mass, h) = (125.0, 0.25);
        let inertia = mass * (2.0 * h) * (2.0 * h) / 6.0;
        let rx = crate::math::cross_matrix(Vector::new(h, -h, 0.0));
        let k = Matrix::IDENTITY / mass - rx * rx / inertia;
        let v_rel = Vector::new(3.0, -0.05, 0.0);
        let v_new = respond(v_rel, Vector::Y, 0.0, 0.3, 0.0);
        let j = coulomb_impulse(k, v_rel, v_new, Vector::Y, 0.3);
        let jn = j.y;
        let jt = (j - Vector::Y * jn).length();
        assert!(jn > 0.0);
        assert!((jt - 0.3 * jn).abs() < 1e-4 * jn, "sliding: |j_T| = mu j_N");
        assert!(((v_rel + k * j).y).abs() < 1e-3, "normal target met");
    }

    #[test]
    fn tilted_normal() {
        let n = Vector::new(1.0, 1.0, 0.0).normalize();
        let v_rel = Vector::new(-1.0, -1.0, 0.0);
        let v = respond(v_rel, n, 1.0, 0.5, 0.0);
        assert!((v - Vector::new(1.0, 1.0, 0.0)).length() < 1e-5);
    }
}
