//! The solvers' scratch buffers, reused across steps, and the Chebyshev `rho` state kept
//! between steps.

use crate::math::{Real, Vector};
use rapier3d::glamx::Vec3A;

/// One incidence slot, packed for the gather: the spring, and `+1` or `-1` for the end.
#[derive(Clone, Copy, Debug, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Slot {
    pub spring: u32,
    pub sign: Real,
}

/// One spring, packed for the force pass.
#[derive(Clone, Copy, Debug, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct SpringData {
    pub a: u32,
    pub b: u32,
    pub rest: Real,
    pub k: Real,
}

/// Scratch buffers of the solvers, reused across steps.
#[derive(Default, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct Workspace {
    pub x_tilde: Vec<Vector>,
    pub delta: Vec<Vector>,
    pub delta_prev: Vec<Vector>,
    pub delta_next: Vec<Vector>,
    pub inv_diag: Vec<Real>,
    /// Each incidence slot's spring and sign, packed for the gather.
    pub slot: Vec<Slot>,
    /// Each spring's ends, rest length and stiffness.
    pub spring: Vec<SpringData>,
    /// The `(k, k_bend)` that `slot` and `spring` were packed for.
    pub packed_for: Option<(Real, Real)>,
    /// Each spring's `x~_a - x~_b` for the substep (m).
    pub spring_dt: Vec<Vector>,
    /// Each spring's gradient with respect to its `a` end at the current `delta` (N), in
    /// 16-byte SIMD vectors for the gather.
    pub spring_f: Vec<Vec3A>,
    pub partials: Vec<f64>,
    /// Contact planes of clamped vertices: outward normal (zero = not clamped) and offset `c`,
    /// the constraint being `n . x >= c`.
    pub clamp_n: Vec<Vector>,
    pub clamp_c: Vec<Real>,
    /// A dynamic body's share of mass behind each clamp, over `h^2` (N/m): the clamp is then
    /// soft, the vertex pushing the body's share along; `INFINITY` for colliders that do not
    /// move in response (a hard clamp).
    pub clamp_k: Vec<Real>,
    /// PBD: the fraction of a clamp violation the vertex takes, `M / (m + M)` (1 for hard).
    pub clamp_share: Vec<Real>,
    /// Whether any vertex is clamped this substep.
    pub any_clamp: bool,
    /// PBD: normal push (m) the clamps gave each vertex, summed over the iterations.
    pub clamp_push: Vec<Real>,
    /// Spring damping: `c / h` (N/m, 0 = off), per-vertex `x~ - x_start`, per-spring direction.
    pub damping_c: Real,
    pub u: Vec<Vector>,
    pub d_hat: Vec<Vector>,
    /// Each spring's damping coefficient over the substep, `c_e / h` (N/m), when damping is on.
    pub spring_c: Vec<Real>,
}

impl Workspace {
    pub fn resize(&mut self, n: usize, slots: usize) {
        for v in [
            &mut self.x_tilde,
            &mut self.delta,
            &mut self.delta_prev,
            &mut self.delta_next,
        ] {
            v.resize(n, Vector::ZERO);
        }
        self.inv_diag.resize(n, 0.0);
        self.slot.resize(slots, Slot::default());
        self.clamp_n.resize(n, Vector::ZERO);
        self.clamp_c.resize(n, 0.0);
        self.clamp_k.resize(n, Real::INFINITY);
        self.clamp_share.resize(n, 1.0);
        self.clamp_push.resize(n, 0.0);
    }

    /// Removes every clamp.
    pub fn clear_clamps(&mut self) {
        if self.any_clamp {
            self.clamp_n.fill(Vector::ZERO);
            self.any_clamp = false;
        }
    }
}

/// The state of an estimated or adaptive Chebyshev `rho`, kept across steps.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct RhoState {
    pub rho: Real,
    /// Adaptive: step in `ln(1 - rho)`, its direction, and the last mean reduction factor.
    pub step: Real,
    pub dir: Real,
    pub last_factor: Option<f64>,
}

impl RhoState {
    pub fn new(rho: Real) -> Self {
        Self {
            rho,
            step: 0.3,
            dir: -1.0,
            last_factor: None,
        }
    }

    /// One adaptive update from a solve's mean reduction factor per iteration.
    pub(super) fn adapt(&mut self, factor: f64, max: Real) {
        if let Some(last) = self.last_factor {
            if factor > last {
                self.dir = -self.dir;
                self.step = (self.step * 0.5).max(0.05);
            } else {
                self.step = (self.step * 1.2).min(0.5);
            }
        }
        self.last_factor = Some(factor);
        let u = (1.0 - self.rho).ln() + self.dir * self.step;
        self.rho = (1.0 - u.exp()).clamp(0.5, max);
    }
}
