//! Isotropic hyperelastic materials: Lamé parameters, the constitutive models and their pure
//! per-deformation kernels (energy density and first Piola–Kirchhoff stress).
//!
//! Every model is a strain-energy density `psi(F)` (J/m³) of the deformation gradient `F`, and
//! its stress is `P = d psi / d F` (Pa). Two forms are implemented:
//!
//! - **Green-strain StVK** ([`Model::StVkGreen`]): `G = (FᵀF - I)/2`, `S = 2 mu G + lambda tr(G) I`,
//!   `P = F S`, `psi = mu G:G + lambda/2 tr(G)²`. No decomposition, the cheapest; it has StVK's
//!   known failure: under strong compression it softens, an inverted element is pushed towards
//!   the mirrored rest shape instead of back, and a flattened element feels no stress normal to
//!   its plane (`F` maps that direction to zero, so `P = F S` has no component along it): a body
//!   crushed flat stays flat (tested in `tests/fem.rs`, `crush_to_flat_and_release`).
//! - **Principal stretches** (SVD form, the other models): `F = U diag(s) Vᵀ` with `U`, `V`
//!   proper rotations and the sign of `det F` carried by the smallest singular value (the
//!   contract of [`crate::math::rotation_svd`]; computed by its faster Jacobi twin
//!   [`crate::math::rotation_svd_jacobi`], tested against it); `psi = psi(s)`, `P = U diag(dpsi/ds) Vᵀ`.
//!
//! | model | `psi(s)` | `dpsi/ds_k` |
//! |---|---|---|
//! | StVK | `mu/4 sum (s²-1)² + lambda/8 (sum s² - 3)²` | `s_k (mu (s_k²-1) + lambda/2 (sum s² - 3))` |
//! | Neo-Hookean | `mu/2 (sum s² - 3) - mu ln J + lambda/2 (ln J)²` | `mu (s_k - 1/s_k) + lambda ln J / s_k` |
//! | corotated (fixed, Stomakhin 2012) | `mu sum (s-1)² + lambda/2 (J-1)²` | `2 mu (s_k-1) + lambda (J-1) prod_{j!=k} s_j` |
//!
//! with `J = s_1 s_2 s_3`. At `F = I` every `psi` and every `P` is zero.
//!
//! Where the clamp cannot apply, StVK, Neo-Hookean and corotated are evaluated in closed form
//! (the Green form; `mu (F - F⁻ᵀ) + lambda ln J F⁻ᵀ`; `2 mu (F - R) + lambda (J - 1) cof F` with
//! `R` the polar rotation by Newton's iteration), which equals the principal-stretch form
//! (tested to `1e-5`) and needs no SVD; see [`Material::closed_form`].
//!
//! **Inversion handling** (after Irving, Teran and Fedkiw 2004, "Invertible finite elements"):
//! for the StVK and Neo-Hookean principal-stretch models, below [`Material::inversion_threshold`]
//! `c` the energy is continued by its second-order expansion along each clamped stretch,
//! `psi(ŝ) + psi'(ŝ) (s - ŝ) + psi''(ŝ) (s - ŝ)² / 2` with `ŝ = max(s, c)` and `psi''` the
//! diagonal `d²psi/ds_k²` at `ŝ` (floored at zero; [`Material::principal_below_clamp`]). The
//! Neo-Hookean stress of a flattened or inverted element thus keeps rising the further it is
//! squeezed (`U`, `V` proper rotations, so it points back towards positive volume) with the
//! stiffness it had at `c`: bounded, so the stable explicit substep is that of an element
//! compressed to `c`. (StVK softens: its stiffness at the clamp is negative under strong
//! one-axis compression, floored at zero, so its stress stays the clamp's there.)
//! A stress that stopped rising at `c` (Irving's clamp alone, a first-order continuation) lets a
//! heavy enough load crush the elements under it: a rapier box of 2560 kg on a 256 kg, 50 kPa
//! block (100 kPa under it) flattened and inverted the tets under its edges and sank through
//! the block to the floor; continued to second order the block holds it. Below `c` the force is
//! the gradient of the continued energy along each stretch, but not exactly across stretches
//! (`ŝ` depends on the unclamped ones). The corotated model is defined and restoring for any
//! sign of `J` and needs no clamp.

use crate::error::{check_param, Result};
use crate::math::{
    rotation_svd_jacobi, rotation_svd_jacobi_from, Matrix, Real, RotationSvd, Vector,
};

/// A constitutive model (see the [module docs](self) for the formulas).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Model {
    /// Saint Venant–Kirchhoff in the Green-strain form, `P = F (2 mu G + lambda tr(G) I)`: the
    /// classic exercise. No SVD, no inversion handling.
    StVkGreen,
    /// Saint Venant–Kirchhoff in principal stretches, with the inversion clamp. Equal to
    /// [`Model::StVkGreen`] wherever every singular value is above the clamp.
    StVk,
    /// Compressible Neo-Hookean in principal stretches, with the inversion clamp.
    NeoHookean,
    /// Fixed corotated elasticity in principal stretches; restoring when inverted.
    Corotated,
}

impl Model {
    /// Every model, in documentation order.
    pub const ALL: [Model; 4] = [
        Model::StVkGreen,
        Model::StVk,
        Model::NeoHookean,
        Model::Corotated,
    ];

    /// A short lowercase name (`"stvk-green"`, `"stvk"`, `"neo-hookean"`, `"corotated"`).
    pub fn name(self) -> &'static str {
        match self {
            Model::StVkGreen => "stvk-green",
            Model::StVk => "stvk",
            Model::NeoHookean => "neo-hookean",
            Model::Corotated => "corotated",
        }
    }

    /// Parses [`Model::name`].
    pub fn from_name(name: &str) -> Option<Model> {
        Model::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Whether this model works on principal stretches (an SVD per element where its closed
    /// form, [`Material::closed_form`], does not apply).
    pub fn uses_svd(self) -> bool {
        !matches!(self, Model::StVkGreen)
    }
}

/// Default [`Material::inversion_threshold`].
pub const DEFAULT_INVERSION_THRESHOLD: Real = 0.3;

/// An isotropic elastic material: Lamé parameters, a model and the inversion clamp.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Material {
    /// First Lamé parameter `lambda` (Pa). Classic house: `20000`.
    pub lambda: Real,
    /// Shear modulus, the second Lamé parameter `mu` (Pa). Classic house: `5000`.
    pub mu: Real,
    /// The constitutive model. Default [`Model::NeoHookean`] (it stiffens under compression and,
    /// with the continuation below the clamp, holds heavy loads); the classic scenes set
    /// [`Model::StVkGreen`] (see [`super::FemParameters::classic`]), which softens under
    /// compression: a 0.5 m box at 200 kPa on a 500 kPa StVK block crushes it and sinks to the
    /// floor.
    pub model: Model,
    /// Inversion clamp `c` (dimensionless): below it [`Model::StVk`] and [`Model::NeoHookean`]
    /// continue their energy to second order from `c` along each stretch (see the
    /// [module docs](self); ignored by the others). Default `0.3`. Larger values recover
    /// flattened elements more gently but hold less (the continuation is softer than the model:
    /// at `0.5` the 2560 kg box on the 50 kPa block of the module docs sinks through it again);
    /// the largest stiffness, reached at `c` and kept below it, scales like `1/c²` for
    /// Neo-Hookean, which bounds the stable explicit step. `0.0` switches the clamp off
    /// (Neo-Hookean then fails on a flat element: `ln 0`).
    pub inversion_threshold: Real,
}

impl Material {
    /// A material from the Lamé parameters `lambda` and `mu` (Pa), with [`Model::NeoHookean`]
    /// (the model of the default [`super::FemParameters`]; [`Material::with_model`] picks
    /// another).
    ///
    /// # Errors
    /// [`crate::PliantError::BadParameter`] when `mu <= 0`, `lambda < 0` or either is not finite.
    pub fn from_lame(lambda: Real, mu: Real) -> Result<Material> {
        let m = Material {
            lambda,
            mu,
            model: Model::NeoHookean,
            inversion_threshold: DEFAULT_INVERSION_THRESHOLD,
        };
        m.validate()?;
        Ok(m)
    }

    /// A material from Young's modulus `e` (Pa) and Poisson's ratio `nu`, with
    /// [`Model::NeoHookean`] (as [`Material::from_lame`]):
    /// `lambda = E nu / ((1 + nu)(1 - 2 nu))`, `mu = E / (2 (1 + nu))`.
    ///
    /// # Errors
    /// [`crate::PliantError::BadParameter`] when `e <= 0` or `nu` is outside `[0, 0.5)`.
    pub fn from_young_poisson(e: Real, nu: Real) -> Result<Material> {
        check_param("young_modulus", e, "> 0 (Pa)", |e| e > 0.0)?;
        check_param("poisson_ratio", nu, "in [0, 0.5)", |nu| {
            (0.0..0.5).contains(&nu)
        })?;
        let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
        let mu = e / (2.0 * (1.0 + nu));
        Material::from_lame(lambda, mu)
    }

    /// The same material with another model.
    pub fn with_model(mut self, model: Model) -> Material {
        self.model = model;
        self
    }

    /// Young's modulus (Pa).
    pub fn young_modulus(&self) -> Real {
        self.mu * (3.0 * self.lambda + 2.0 * self.mu) / (self.lambda + self.mu)
    }

    /// Poisson's ratio.
    pub fn poisson_ratio(&self) -> Real {
        self.lambda / (2.0 * (self.lambda + self.mu))
    }

    /// P-wave modulus `lambda + 2 mu` (Pa): the stiffness that sets the explicit stability limit.
    pub fn p_wave_modulus(&self) -> Real {
        self.lambda + 2.0 * self.mu
    }

    /// Checks the ranges documented on the fields.
    ///
    /// # Errors
    /// [`crate::PliantError::BadParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check_param("lambda", self.lambda, ">= 0 (Pa)", |x| x >= 0.0)?;
        check_param("mu", self.mu, "> 0 (Pa)", |x| x > 0.0)?;
        check_param(
            "inversion_threshold",
            self.inversion_threshold,
            "in [0, 1)",
            |x| (0.0..1.0).contains(&x),
        )
    }

    /// Energy density `psi(F)` (J/m³). See the [module docs](self).
    pub fn energy_density(&self, f: Matrix) -> Real {
        if let Some((_, psi)) = self.closed_form(f) {
            return psi;
        }
        match self.model {
            Model::StVkGreen => unreachable!("Green StVK always has a closed form"),
            _ => {
                let sigma = rotation_svd_jacobi(f).sigma;
                self.principal_below_clamp(sigma).1
            }
        }
    }

    /// First Piola–Kirchhoff stress `P(F)` (Pa). See the [module docs](self).
    pub fn stress(&self, f: Matrix) -> Matrix {
        self.stress_and_energy(f).0
    }

    /// `(P(F), psi(F))` in one evaluation (one SVD for the principal-stretch models).
    pub fn stress_and_energy(&self, f: Matrix) -> (Matrix, Real) {
        let mut v = Matrix::IDENTITY;
        self.stress_and_energy_warm(f, &mut v)
    }

    /// [`Material::stress_and_energy`] with the SVD warm-started from `v` (a rotation: the `V`
    /// of the same element at the previous evaluation), which is updated to this evaluation's
    /// `V`. Same result up to round-off; about a third cheaper on slowly changing elements.
    pub fn stress_and_energy_warm(&self, f: Matrix, v: &mut Matrix) -> (Matrix, Real) {
        if let Some(pe) = self.closed_form(f) {
            return pe;
        }
        let svd = rotation_svd_jacobi_from(f, *v);
        *v = svd.v;
        self.stress_and_energy_of_svd(&svd)
    }

    /// `(P, psi)` without a decomposition where that gives the same value as the
    /// principal-stretch form: always for Green StVK; for StVK, Neo-Hookean and corotated when
    /// every singular value is certainly above the clamp (corotated: above the clamp threshold,
    /// though it is not clamped, so that the polar rotation's Newton iteration converges in a
    /// few steps; it also returns `None` if that iteration does not converge). `None` otherwise.
    ///
    /// The test is `2 J / |F|² > c` (with `J = det F`, `c` the clamp): since
    /// `s_1 s_2 <= (s_1² + s_2²) / 2 <= |F|² / 2`, the smallest singular value `J / (s_1 s_2)`
    /// then exceeds `c`. The closed forms are StVK's Green-strain form, and Neo-Hookean's
    /// `P = mu (F - F⁻ᵀ) + lambda ln J F⁻ᵀ`, `psi = mu/2 (|F|² - 3) - mu ln J + lambda/2 (ln J)²`,
    /// with `F⁻ᵀ = cof(F) / J`.
    #[inline]
    pub fn closed_form(&self, f: Matrix) -> Option<(Matrix, Real)> {
        let green = |f: Matrix| {
            let g = green_strain(f);
            let tr = g.x_axis.x + g.y_axis.y + g.z_axis.z;
            let s = g * (2.0 * self.mu) + Matrix::from_diagonal(Vector::splat(self.lambda * tr));
            (f * s, self.mu * frobenius2(g) + 0.5 * self.lambda * tr * tr)
        };
        let unclamped = |f: Matrix| {
            let j = f.determinant();
            j > 0.0 && 2.0 * j > self.inversion_threshold * frobenius2(f)
        };
        match self.model {
            Model::StVkGreen => Some(green(f)),
            Model::StVk if unclamped(f) => Some(green(f)),
            Model::Corotated if unclamped(f) => {
                // psi = mu |F - R|² + lambda/2 (J - 1)², P = 2 mu (F - R) + lambda (J - 1) cof F,
                // with R the rotation of F's polar decomposition (= U Vᵀ, as det F > 0).
                let r = polar_rotation(f)?;
                let (a, b, c) = (f.x_axis, f.y_axis, f.z_axis);
                let cof = Matrix::from_cols(b.cross(c), c.cross(a), a.cross(b));
                let j = a.dot(b.cross(c));
                let p = (f - r) * (2.0 * self.mu) + cof * (self.lambda * (j - 1.0));
                let psi = self.mu * frobenius2(f - r) + 0.5 * self.lambda * (j - 1.0) * (j - 1.0);
                Some((p, psi))
            }
            Model::NeoHookean if unclamped(f) => {
                let (a, b, c) = (f.x_axis, f.y_axis, f.z_axis);
                let cof = Matrix::from_cols(b.cross(c), c.cross(a), a.cross(b));
                let j = a.dot(b.cross(c));
                let lnj = j.ln();
                let f_inv_t = cof * (1.0 / j);
                let p = (f - f_inv_t) * self.mu + f_inv_t * (self.lambda * lnj);
                let psi = 0.5 * self.mu * (frobenius2(f) - 3.0) - self.mu * lnj
                    + 0.5 * self.lambda * lnj * lnj;
                Some((p, psi))
            }
            _ => None,
        }
    }

    /// `(P, psi)` of a principal-stretch model from a decomposition of `F` with the contract of
    /// [`crate::math::rotation_svd`] (the clamp is applied here).
    pub fn stress_and_energy_of_svd(&self, svd: &RotationSvd) -> (Matrix, Real) {
        let (p_hat, psi) = self.principal_below_clamp(svd.sigma);
        (
            svd.u * Matrix::from_diagonal(p_hat) * svd.v.transpose(),
            psi,
        )
    }

    /// `(dpsi/ds, psi)` (Pa, J/m³) at the singular values `sigma` (the sign of `det F` on the
    /// smallest): the model's own where every stretch is above the clamp; below it, the
    /// energy's second-order continuation along the clamped stretches (the stress at the clamp
    /// plus the stiffness there, [`Material::stiffness_principal`] floored at zero, times the
    /// distance below it), so the restoring stress keeps rising, with a bounded stiffness,
    /// however far an element is flattened or inverted. See the [module docs](self).
    #[inline]
    pub fn principal_below_clamp(&self, sigma: Vector) -> (Vector, Real) {
        let s = self.clamped(sigma);
        let p_hat = self.stress_principal(s);
        let d = sigma - s;
        if d == Vector::ZERO {
            return (p_hat, self.energy_principal(s));
        }
        let h = self.stiffness_principal(s).max(Vector::ZERO);
        let p = p_hat + h * d;
        let psi = self.energy_principal(s) + p_hat.dot(d) + 0.5 * (h * d).dot(d);
        (p, psi)
    }

    /// The diagonal `d²psi/ds_k²` of a principal-stretch model (Pa), at stretches `s` as given
    /// (no clamp). Neo-Hookean: `mu (1 + 1/s_k²) + lambda (1 - ln J) / s_k²`; StVK:
    /// `mu (3 s_k² - 1) + lambda/2 (sum s² - 3) + lambda s_k²`; corotated:
    /// `2 mu + lambda (prod_{j!=k} s_j)²`.
    pub fn stiffness_principal(&self, s: Vector) -> Vector {
        let (mu, lambda) = (self.mu, self.lambda);
        match self.model {
            Model::StVkGreen | Model::StVk => {
                let sum = s.length_squared() - 3.0;
                mu * (3.0 * s * s - Vector::ONE)
                    + Vector::splat(0.5 * lambda * sum)
                    + lambda * s * s
            }
            Model::NeoHookean => {
                let j = s.x * s.y * s.z;
                let inv2 = Vector::ONE / (s * s);
                mu * (Vector::ONE + inv2) + lambda * (1.0 - j.ln()) * inv2
            }
            Model::Corotated => {
                let others = Vector::new(s.y * s.z, s.x * s.z, s.x * s.y);
                Vector::splat(2.0 * mu) + lambda * others * others
            }
        }
    }

    /// The singular values the principal-stretch stress is evaluated at (the Irving clamp).
    #[inline]
    pub fn clamped(&self, s: Vector) -> Vector {
        match self.model {
            Model::StVk | Model::NeoHookean => s.max(Vector::splat(self.inversion_threshold)),
            _ => s,
        }
    }

    /// `psi(s)` of a principal-stretch model (J/m³), at stretches `s` as given (no clamp).
    /// For [`Model::StVkGreen`] it is the StVK formula, which it equals for `det F > 0`.
    pub fn energy_principal(&self, s: Vector) -> Real {
        let (mu, lambda) = (self.mu, self.lambda);
        match self.model {
            Model::StVkGreen | Model::StVk => {
                let e = s * s - Vector::ONE;
                let sum = e.x + e.y + e.z;
                0.25 * mu * e.length_squared() + 0.125 * lambda * sum * sum
            }
            Model::NeoHookean => {
                let j = s.x * s.y * s.z;
                let lnj = j.ln();
                0.5 * mu * (s.length_squared() - 3.0) - mu * lnj + 0.5 * lambda * lnj * lnj
            }
            Model::Corotated => {
                let j = s.x * s.y * s.z;
                mu * (s - Vector::ONE).length_squared() + 0.5 * lambda * (j - 1.0) * (j - 1.0)
            }
        }
    }

    /// `dpsi/ds` of a principal-stretch model (Pa), at stretches `s` as given (no clamp).
    pub fn stress_principal(&self, s: Vector) -> Vector {
        let (mu, lambda) = (self.mu, self.lambda);
        match self.model {
            Model::StVkGreen | Model::StVk => {
                let sum = s.length_squared() - 3.0;
                s * (mu * (s * s - Vector::ONE) + Vector::splat(0.5 * lambda * sum))
            }
            Model::NeoHookean => {
                let j = s.x * s.y * s.z;
                let lnj = j.ln();
                let inv = Vector::ONE / s;
                mu * (s - inv) + lambda * lnj * inv
            }
            Model::Corotated => {
                let j = s.x * s.y * s.z;
                let others = Vector::new(s.y * s.z, s.x * s.z, s.x * s.y);
                2.0 * mu * (s - Vector::ONE) + lambda * (j - 1.0) * others
            }
        }
    }
}

/// The rotation `R` of the polar decomposition `F = R S` of a matrix with `det F > 0`, by
/// Newton's iteration `X <- (X + X⁻ᵀ) / 2` from `X = F` (quadratic once near `R`: two or three
/// iterations for strains of a few percent). `None` if it has not converged to about `1e-6`
/// per entry within 12 iterations (a badly conditioned `F`: the caller then decomposes).
fn polar_rotation(f: Matrix) -> Option<Matrix> {
    let mut x = f;
    for _ in 0..12 {
        let (a, b, c) = (x.x_axis, x.y_axis, x.z_axis);
        let cof = Matrix::from_cols(b.cross(c), c.cross(a), a.cross(b));
        let det = a.dot(cof.x_axis);
        if det <= 0.0 || !det.is_finite() {
            return None;
        }
        let next = (x + cof * (1.0 / det)) * 0.5;
        let step = frobenius2(next - x);
        x = next;
        // Quadratic convergence: the error left is about the square of this step.
        if step < 1.0e-10 {
            return Some(x);
        }
    }
    None
}

/// Green–Lagrange strain `(FᵀF - I) / 2`.
#[inline]
pub fn green_strain(f: Matrix) -> Matrix {
    (f.transpose() * f - Matrix::IDENTITY) * 0.5
}

#[inline]
fn frobenius2(m: Matrix) -> Real {
    m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared()
}
