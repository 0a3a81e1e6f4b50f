//! The checks every builder and every parameter type share: caps on the counts that set how
//! long a frame runs, poses and their quaternions, mass and inertia, and the smallest body `f32`
//! can simulate.
//!
//! Each check is written once here and called by every builder (at build) and every
//! `validate()` (at build and before every step), so a value that one effect refuses is refused
//! by all of them with the same error.
//!
//! # Caps
//!
//! A count that multiplies the work of a frame (substeps, solver iterations, wave steps, sampling
//! rays) has an upper bound: past it a single frame would run for minutes or never finish
//! (`u32::MAX` substeps), which no game or test wants, so it is refused as
//! [`PliantError::BadParameter`] naming the field, with the range in the message.

use crate::error::{PliantError, Result};
use crate::math::{from_na64, is_finite, to_na64, Matrix, Pose, Real, Vector};

/// The most substeps per frame any effect takes (`substeps` of every parameter type, FEM's
/// `max_substeps`): `10_000`, a 1.7 µs substep at 60 Hz, enough for converged reference runs
/// (the FEM comparison's reference takes 4000) while `u32::MAX` is refused. The defaults are 4
/// (10 classic; FEM's automatic choice is capped at 200 by default).
pub const MAX_SUBSTEPS: u32 = 10_000;
/// The most iterations of one solve (contact passes, cloth Jacobi or PBD iterations, water CG
/// iterations): `100_000`, enough for a converged reference solve (the cloth accuracy study
/// runs 20,000 Jacobi iterations on a 15 x 15 cloth) while `u32::MAX` is refused. The defaults
/// are 10 to 128.
pub const MAX_ITERATIONS: u32 = 100_000;
/// The most wave steps of a water frame (`per_step.wave_steps`, `min_wave_steps`, and the count
/// the Courant rule asks for): `1000`. The defaults run 1 to 8.
pub const MAX_WAVE_STEPS: u32 = 1000;
/// The most sub-rays per axis of a water body's footprint (`footprint_samples`): `64`, 4096
/// vertical lines per edge column. The default is 4.
pub const MAX_FOOTPRINT_SAMPLES: u32 = 64;
/// The most columns of a water grid (`nx * nz`): `2^22` (2048 x 2048, about 200 MB of
/// heights and scratch). The classic pool has 10,000.
pub const MAX_WATER_COLUMNS: u64 = 1 << 22;
/// The smallest body (m, the diagonal of its bounding box) the rigid solvers build: `1e-4`
/// (0.1 mm). Below it the mass (`rho L^3`) and the inertia (`rho L^5`, `1e-17` kg m² for 0.1 mm
/// of water) approach the bottom of `f32`'s range and the contact impulses lose their digits.
pub const MIN_BODY_SIZE: Real = 1.0e-4;
/// The largest body (m, the diagonal of its bounding box) the solvers build: `1e6` (1000 km).
/// Beyond it `f32` positions are coarser than 6 cm and spring energies (`k L^2`) overflow.
pub const MAX_BODY_SIZE: Real = 1.0e6;
/// How far a unit quaternion's length may be from 1 (`|1 - |q|| <= 1e-4`): a rotation is
/// applied as it is, so an unnormalised one scales what it rotates (`(3, 0, 0, 0)` by 9).
pub const QUATERNION_TOLERANCE: Real = 1.0e-4;

/// Checks a count against `1..=max`: [`PliantError::BadParameter`] with `expected` (which
/// states the range, e.g. `"in [1, 10000] (MAX_SUBSTEPS)"`) when it is outside.
pub(crate) fn check_count(
    name: &'static str,
    value: u32,
    min: u32,
    max: u32,
    expected: &'static str,
) -> Result<()> {
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(PliantError::BadParameter {
            name,
            value: value as Real,
            expected,
        })
    }
}

/// Substeps per frame: `1..=`[`MAX_SUBSTEPS`].
pub(crate) fn check_substeps(name: &'static str, value: u32) -> Result<()> {
    check_count(name, value, 1, MAX_SUBSTEPS, "in [1, 10000] (MAX_SUBSTEPS)")
}

/// Iterations of a solve: `1..=`[`MAX_ITERATIONS`].
pub(crate) fn check_iterations(name: &'static str, value: u32) -> Result<()> {
    check_count(
        name,
        value,
        1,
        MAX_ITERATIONS,
        "in [1, 100000] (MAX_ITERATIONS)",
    )
}

/// A water grid of `nx x nz` columns: at most [`MAX_WATER_COLUMNS`], the product taken without
/// overflow (`2^32 x 2^32` does not wrap to 0).
#[cfg_attr(not(feature = "water"), allow(dead_code))]
pub(crate) fn check_columns(nx: usize, nz: usize) -> Result<()> {
    let n = (nx as u64).checked_mul(nz as u64);
    match n {
        Some(n) if n <= MAX_WATER_COLUMNS => Ok(()),
        _ => Err(PliantError::BadParameter {
            name: "nx * nz",
            value: nx as Real * nz as Real,
            expected: "at most MAX_WATER_COLUMNS (2^22) columns",
        }),
    }
}

/// A placement: a finite translation and a finite unit quaternion.
///
/// # Errors
/// [`PliantError::NonFinite`] (`"pose"`) for a non-finite translation or rotation;
/// [`PliantError::BadParameter`] (`"pose.rotation"`, the length as value) for a quaternion whose
/// length is not 1 within [`QUATERNION_TOLERANCE`] (a zero quaternion among them).
pub(crate) fn check_pose(pose: &Pose) -> Result<()> {
    if !is_finite(pose.translation) || !pose.rotation.is_finite() {
        return Err(PliantError::NonFinite {
            what: "pose",
            index: 0,
        });
    }
    let length = pose.rotation.length();
    if (length - 1.0).abs() > QUATERNION_TOLERANCE {
        return Err(PliantError::BadParameter {
            name: "pose.rotation",
            value: length,
            expected: "a unit quaternion (length 1 within 1e-4; normalize it)",
        });
    }
    Ok(())
}

/// A velocity given to a builder (`what` names it: `"velocity"`, `"angular velocity"`).
pub(crate) fn check_vector(what: &'static str, v: Vector) -> Result<()> {
    if is_finite(v) {
        Ok(())
    } else {
        Err(PliantError::NonFinite { what, index: 0 })
    }
}

/// A mass (kg) of `what` ("impulse body", "vertex 3", "density"): positive, and finite
/// ([`PliantError::TooLarge`] when it overflowed, [`PliantError::NonPositiveMass`] for zero,
/// negative or NaN).
pub(crate) fn check_mass(what: &str, mass: Real) -> Result<()> {
    if mass.is_infinite() && mass > 0.0 {
        return Err(PliantError::TooLarge {
            what: format!("mass of {what}"),
            value: mass,
            hint: "lower the density or the masses",
        });
    }
    if mass.is_nan() || mass <= 0.0 || mass.is_infinite() {
        return Err(PliantError::NonPositiveMass {
            what: what.into(),
            value: mass,
        });
    }
    Ok(())
}

/// Inverse of a symmetric inertia tensor, refusing one with a non-finite entry or one that is
/// not positive definite ([`PliantError::DegenerateInertia`]).
pub(crate) fn checked_inverse_inertia(inertia: Matrix) -> Result<Matrix> {
    let finite = [inertia.x_axis, inertia.y_axis, inertia.z_axis]
        .iter()
        .all(|c| is_finite(*c));
    if !finite {
        return Err(PliantError::NonFinite {
            what: "inertia tensor",
            index: 0,
        });
    }
    let eig = to_na64(inertia).symmetric_eigen().eigenvalues;
    let smallest = eig.min();
    let largest = eig.max();
    if !(smallest.is_finite() && largest.is_finite()) || smallest <= 1.0e-9 * largest.max(1e-30) {
        return Err(PliantError::DegenerateInertia {
            smallest: smallest as Real,
            largest: largest as Real,
        });
    }
    // In f64: the determinant of a small body's inertia (`(rho L^5)^3`) underflows f32.
    let inverse = to_na64(inertia)
        .try_inverse()
        .map(|i| from_na64(&i))
        .unwrap_or(Matrix::ZERO);
    let finite = [inverse.x_axis, inverse.y_axis, inverse.z_axis]
        .iter()
        .all(|c| is_finite(*c));
    if !finite || inverse == Matrix::ZERO {
        return Err(PliantError::DegenerateInertia {
            smallest: smallest as Real,
            largest: largest as Real,
        });
    }
    Ok(inverse)
}

/// The diagonal of the bounding box of `points` (m), computed in `f64` (coordinates near
/// `f32::MAX` give `inf`, not a wrapped or NaN value); 0 for no points.
pub(crate) fn extent(points: &[Vector]) -> Real {
    let (lo, hi) = points.iter().fold(
        (
            Vector::splat(Real::INFINITY),
            Vector::splat(Real::NEG_INFINITY),
        ),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    if points.is_empty() {
        0.0
    } else {
        (hi.as_dvec3() - lo.as_dvec3()).length() as Real
    }
}

/// A simulated body's size (m, [`extent`] of its points) in
/// `[`[`MIN_BODY_SIZE`]`, `[`MAX_BODY_SIZE`]`]`, else [`PliantError::BadParameter`]
/// (`"body size"`).
pub(crate) fn check_body_size(size: Real) -> Result<()> {
    if size.is_nan() || size < MIN_BODY_SIZE {
        return Err(PliantError::BadParameter {
            name: "body size",
            value: size,
            expected: ">= 1e-4 m (MIN_BODY_SIZE: a smaller body is beyond f32's precision; \
                       scale the scene up)",
        });
    }
    if size > MAX_BODY_SIZE {
        return Err(PliantError::BadParameter {
            name: "body size",
            value: size,
            expected: "<= 1e6 m (MAX_BODY_SIZE: a larger body is beyond f32's precision; \
                       scale the scene down)",
        });
    }
    Ok(())
}

/// The penetration depth a rigid solver leaves uncorrected for a body `size` metres across:
/// the parameter `slop`, but at most [`SLOP_FRACTION`] of the size, so a millimetre body does
/// not rest inside the ground by a millimetre.
pub(crate) fn scaled_slop(slop: Real, size: Real) -> Real {
    slop.min(SLOP_FRACTION * size)
}

/// The largest share of a body's size (its bounding-box diagonal) left uncorrected as
/// penetration: `0.01`. The rigid bodies' `penetration_slop` (default 1 mm) is capped at it.
pub const SLOP_FRACTION: Real = 0.01;
