//! A [`super::FemBody`]'s mass moments and momenta, summed in `f64`: what the rigid-frame
//! substep keeps of the body's linear and angular momentum (see [`Momenta`]).

use rapier3d::na::{Matrix3, Vector3};

use crate::math::{Real, Vector};

/// A body's mass moments and momenta, summed in `f64` relative to its first vertex `o`: mass
/// `M`, first moment `sum m r`, second moment `sum m r rᵀ`, linear momentum `P = sum m v` and
/// angular momentum `L = sum m r x v` (`r = x - o`).
pub(super) struct Momenta {
    o: Vector,
    mass: f64,
    first: Vector3<f64>,
    second: Matrix3<f64>,
    p: Vector3<f64>,
    l: Vector3<f64>,
}

fn to64(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

fn to32(v: Vector3<f64>) -> Vector {
    Vector::new(v.x as Real, v.y as Real, v.z as Real)
}

impl Momenta {
    /// Gives vertex `k` the linear momentum that velocities `v` lack (or have too much of)
    /// against `P + M gdt`, summed in f64.
    pub(super) fn settle(&self, m: &[Real], v: &mut [Vector], gdt: Vector, k: usize) {
        if k >= v.len() || m[k] <= 0.0 {
            return;
        }
        let mut p_now = Vector3::<f64>::zeros();
        for (vi, &mi) in v.iter().zip(m) {
            p_now += to64(*vi) * mi as f64;
        }
        let r = self.p + to64(gdt) * self.mass - p_now;
        v[k] = to32(to64(v[k]) + r / m[k] as f64);
    }

    /// Takes the impulse `j` (N s) that the body gave away (to rapier bodies) off these momenta
    /// as a uniform velocity change: `P - j`, `L - c x j` (`c` the centre of mass), so that
    /// [`Momenta::correction`] and [`Momenta::settle`] keep it given and turn nothing.
    pub(super) fn exchange(&mut self, j: Vector3<f64>) {
        if self.mass <= 0.0 {
            return;
        }
        self.p -= j;
        self.l -= (self.first / self.mass).cross(&j);
    }

    /// The mean velocity `P / M` (m/s).
    pub(super) fn mean_velocity(&self) -> Vector {
        if self.mass > 0.0 {
            to32(self.p / self.mass)
        } else {
            Vector::ZERO
        }
    }

    /// The moments and momenta of positions `x`, masses `m` and velocities `v`.
    pub(super) fn of(x: &[Vector], m: &[Real], v: &[Vector]) -> Momenta {
        let o = x.first().copied().unwrap_or(Vector::ZERO);
        let mut s = Momenta {
            o,
            mass: 0.0,
            first: Vector3::zeros(),
            second: Matrix3::zeros(),
            p: Vector3::zeros(),
            l: Vector3::zeros(),
        };
        for ((xi, &mi), vi) in x.iter().zip(m).zip(v) {
            let r = to64(*xi - o);
            let u = to64(*vi);
            let mi = mi as f64;
            s.mass += mi;
            s.first += r * mi;
            s.second += r * r.transpose() * mi;
            s.p += u * mi;
            s.l += r.cross(&u) * mi;
        }
        s
    }

    /// The rigid velocity field `dv + dw x (x - c)` (`c` the centre of mass) that brings the
    /// momenta of velocities `v` at the same positions `x` and masses `m` to these momenta plus what a uniform
    /// velocity change `gdt` (gravity over the substep) adds: `P + M gdt`, `L + (sum m r) x gdt`.
    /// Returns `(c, dv, dw)`.
    pub(super) fn correction(
        &self,
        x: &[Vector],
        m: &[Real],
        v: &[Vector],
        gdt: Vector,
    ) -> (Vector, Vector, Vector) {
        if self.mass <= 0.0 {
            return (Vector::ZERO, Vector::ZERO, Vector::ZERO);
        }
        let (mut p_now, mut l_now) = (Vector3::<f64>::zeros(), Vector3::<f64>::zeros());
        for ((xi, &mi), vi) in x.iter().zip(m).zip(v) {
            let r = to64(*xi - self.o);
            let u = to64(*vi);
            p_now += u * mi as f64;
            l_now += r.cross(&u) * mi as f64;
        }
        let g = to64(gdt);
        let p = self.p + g * self.mass - p_now;
        let l = self.l + self.first.cross(&g) - l_now;
        let c = self.first / self.mass;
        let s = self.second - c * c.transpose() * self.mass;
        let inertia = Matrix3::identity() * s.trace() - s;
        let l_c = l - c.cross(&p);
        let dw = inertia
            .try_inverse()
            .map_or(Vector3::zeros(), |inv| inv * l_c);
        (self.o + to32(c), to32(p / self.mass), to32(dw))
    }
}
