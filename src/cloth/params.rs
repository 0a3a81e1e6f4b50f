//! The knobs of a cloth: material, solver choice and its accuracy/cost settings, contacts.

use rapier3d::geometry::InteractionGroups;

use crate::collision::ContactMaterial;
use crate::coupling::ContactParameters;
use crate::error::{check_param, Result};
use crate::math::Real;
use crate::validate::{check_iterations, check_substeps};
use crate::world::Sleep;

/// The diagonal approximation `D` of the objective's Hessian used by the implicit solver's
/// Newton (Jacobi) steps `x <- x - D^-1 g`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum DiagonalHessian {
    /// The classic exercise's `D_i = m_i/h^2 + 4 k`, the same for every vertex of equal mass
    /// (bend springs are not counted). Converges fastest on a regular grid, where interior
    /// vertices have 6 springs but most of their stiffness acts along 4 directions; with equal
    /// masses every Jacobi step conserves linear momentum exactly.
    #[default]
    Classic,
    /// `D_i = m_i/h^2 + sum of the stiffnesses of vertex i's springs` (`k` times its degree, plus
    /// `k_bend` per bend spring): an upper bound of the true diagonal, so the plain iteration
    /// contracts on any mesh, at the price of slower convergence where `Classic` also works.
    Degree,
}

/// How the Chebyshev semi-iteration gets the spectral radius `rho` of the plain iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SpectralRadius {
    /// A fixed `rho` in `(0, 1)`. The classic scene uses `0.995`; on the classic cloth `0.98` to
    /// `0.99` converges faster (see the crate's accuracy report). Too high diverges (the
    /// restart safeguard then falls back to plain steps), too low accelerates less.
    Fixed(Real),
    /// Estimated from the observed convergence of the plain iterations during the
    /// [`Chebyshev::delay`] of each solve (before any restart): the ratio of the last two
    /// residuals there, which tends to the spectral radius from below as the delay grows,
    /// averaged over steps (exponential average, weight 0.2 per step) and clamped to
    /// `[0.5, max]`. `initial` is used until the first measurement. Needs a delay of at least
    /// 3 (5 to 8 measure well); costs nothing extra, since the residuals are computed anyway.
    Estimated {
        /// Estimate before the first step (`(0, 1)`). Default `0.98`.
        initial: Real,
        /// Upper clamp (`[0.5, 1)`). Default `0.995`.
        max: Real,
    },
    /// Adapted across steps to the observed convergence: after each solve, the mean residual
    /// reduction per iteration is compared with the previous solve's; `rho` keeps moving (in
    /// steps of `1 - rho` on a log scale) while it improves and turns back, with half the step,
    /// when it gets worse. It settles near the empirical optimum, which on the classic cloth
    /// lies below the spectral radius (the convergence to `1e-2` is dominated by the first
    /// tens of iterations, not the asymptotic rate). `initial` is the starting value; costs
    /// nothing extra.
    Adaptive {
        /// Starting `rho` (`(0, 1)`). Default `0.98`.
        initial: Real,
        /// Upper clamp (`[0.5, 1)`: the estimate is clamped to `[0.5, max]`). Default `0.999`.
        max: Real,
    },
}

/// Chebyshev semi-iterative acceleration of the implicit solver (Wang 2015).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Chebyshev {
    /// The spectral radius estimate. Default `Fixed(0.98)`.
    pub rho: SpectralRadius,
    /// Plain iterations before the acceleration starts (and after each restart). Default `2`.
    /// They damp the high-frequency error the plain iteration removes well anyway and, with
    /// [`SpectralRadius::Estimated`], measure the convergence rate.
    pub delay: u32,
}

impl Default for Chebyshev {
    fn default() -> Self {
        Self {
            rho: SpectralRadius::Fixed(0.98),
            delay: 2,
        }
    }
}

/// Strain limits of the PBD solver: edges whose stretch `sigma = |x_i - x_j| / L` lies outside
/// `[1 - compress, 1 + stretch]` are projected to the nearest limit; edges inside are left alone.
/// `0, 0` (the default) projects every edge to its exact rest length (`sigma = 1`).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StrainLimits {
    /// Allowed compression `s_min` (dimensionless, `[0, 1)`). Default `0`.
    pub compress: Real,
    /// Allowed stretch `s_max` (dimensionless, `>= 0`). Default `0`.
    pub stretch: Real,
}

/// The cloth solver.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ClothSolver {
    /// Implicit Euler on the mass-spring energy: each substep minimises
    /// `F(x) = 1/(2h^2) |x - x~|_M^2 + E(x) - x.Mg` by Jacobi-Newton steps with a diagonal
    /// Hessian, optionally Chebyshev-accelerated.
    Implicit {
        /// Newton (Jacobi) iterations per substep. Default `32`. Cost: linear (one gather over
        /// the springs each). Accuracy: see the crate's accuracy report. In
        /// `1..=`[`MAX_ITERATIONS`](crate::validate::MAX_ITERATIONS).
        iterations: u32,
        /// Acceleration; `None` for the plain iteration. Default `Some(Chebyshev::default())`.
        chebyshev: Option<Chebyshev>,
        /// Diagonal Hessian. Default [`DiagonalHessian::Classic`].
        hessian: DiagonalHessian,
    },
    /// Position-based dynamics with Jacobi strain limiting: predict `x + h v`, then move every
    /// free vertex to the blend `(alpha x + sum of its edges' targets) / (alpha + n)` each
    /// iteration.
    Pbd {
        /// Jacobi iterations per substep. Default `32`. Cost: linear. The cloth's apparent
        /// stiffness grows with it (and falls with resolution): that is PBD's known trait. In
        /// `1..=`[`MAX_ITERATIONS`](crate::validate::MAX_ITERATIONS).
        iterations: u32,
        /// Blend weight `alpha` of the current position (dimensionless, `> 0`). Default `0.2`.
        /// Larger is softer and slower to converge.
        alpha: Real,
        /// Strain limits. Default exact length.
        strain_limits: StrainLimits,
    },
}

impl ClothSolver {
    /// The implicit solver with the defaults: 32 iterations, Chebyshev with `rho = 0.98`, the
    /// classic Hessian.
    pub fn implicit() -> Self {
        ClothSolver::Implicit {
            iterations: 32,
            chebyshev: Some(Chebyshev::default()),
            hessian: DiagonalHessian::Classic,
        }
    }

    /// PBD with the defaults: 32 iterations, `alpha = 0.2`, exact lengths.
    pub fn pbd() -> Self {
        ClothSolver::Pbd {
            iterations: 32,
            alpha: 0.2,
            strain_limits: StrainLimits::default(),
        }
    }

    /// The same solver with `iterations` iterations per substep.
    pub fn with_iterations(mut self, n: u32) -> Self {
        match &mut self {
            ClothSolver::Implicit { iterations, .. } | ClothSolver::Pbd { iterations, .. } => {
                *iterations = n
            }
        }
        self
    }

    /// The iteration count of either solver.
    pub fn iterations(&self) -> u32 {
        match *self {
            ClothSolver::Implicit { iterations, .. } | ClothSolver::Pbd { iterations, .. } => {
                iterations
            }
        }
    }
}

impl Default for ClothSolver {
    fn default() -> Self {
        Self::implicit()
    }
}

/// Which colliders a cloth's triangles (not only its vertices) collide with (see
/// [`ClothParameters::triangle_contacts`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum TriangleContacts {
    /// Vertices only (the classic behaviour, [`ClothParameters::classic`]: a collider may pass
    /// between vertices or cut into a triangle's face).
    Off,
    /// Fixed and kinematic colliders only (drapes, a cloth lying on the ground); dynamic bodies
    /// meet the vertices only.
    Static,
    /// Every collider, dynamic rapier bodies too (they receive the opposite impulses). The
    /// default.
    #[default]
    All,
}

impl TriangleContacts {
    /// Whether a collider whose body is dynamic (`reactive`) is met by triangles.
    pub fn meets(self, reactive: bool) -> bool {
        match self {
            TriangleContacts::Off => false,
            TriangleContacts::Static => !reactive,
            TriangleContacts::All => true,
        }
    }
}

/// The knobs of a [`Cloth`](super::Cloth). May be changed between steps.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ClothParameters {
    /// The solver and its iterations. Default [`ClothSolver::implicit`].
    pub solver: ClothSolver,
    /// Stiffness `k` of the stretch springs (N/m). Default `8000` (the classic scene). The
    /// implicit solver is stable at any value; PBD ignores it (its stiffness comes from the
    /// iteration count). Catching and resting: stiffer springs stop a body in a shorter
    /// distance and sag less under it, but the implicit solver's fixed iterations converge
    /// only while `4 k` is not much larger than a vertex's `m / h^2` (mass over the squared
    /// substep): far beyond that (a cloth of a few grams per vertex at `k = 8000` and
    /// 1/60 s, where the ratio is about 700) the iterations cannot carry a load from a
    /// contact to the pins within a substep, the cloth behaves much softer than `k` and sags,
    /// and a heavy body tears through. Lower `k`, or add substeps (the ratio falls with `h^2`).
    pub stiffness: Real,
    /// Stiffness of the bend springs (N/m), if the cloth was built with them. Default `100`.
    pub bending_stiffness: Real,
    /// Damping rate (1/s) of the springs' stretching: each spring between vertices `i` and `j`
    /// gets the force `c ((v_i - v_j) . d) d` along its direction `d`, with
    /// `c = rate m_i m_j / (m_i + m_j)` (N s/m, the ends' reduced mass), so the stretching
    /// velocity of a spring between free vertices decays at `rate` whatever the cloth weighs.
    /// Default `100` (`c = 50` N s/m between two 1 kg vertices); classic `0`.
    /// It damps deformation only: a cloth in free flight or moving rigidly feels nothing, and
    /// its impulses are equal and opposite on a spring's ends, so a collision's momentum is
    /// kept. **It sets how long a cloth bounces**: how fast a body caught by a trampoline comes
    /// to rest (at the default, 10 kg boxes dropped 1 m onto the coupling suite's 21 x 21
    /// trampoline move at 0.01–0.05 m/s in the last second of 10 s; at `0` they keep bouncing)
    /// and how fast a drape stops swinging. It does not change whether a body is caught. With
    /// PBD a strong damping also slows the strain correction (the default stretches a drape
    /// over a box to 0.84, against 0.10 at 20). The implicit solver integrates it implicitly
    /// with the springs (stable at any value); PBD applies it after each substep as one
    /// Gauss–Seidel pass over the springs, each removing the share `c h w / (1 + c h w)` of its
    /// ends' relative velocity along it (`w` the ends' summed inverse mass: also stable at any
    /// value). Cost: one more dot product per spring and iteration (implicit) or one pass over
    /// the springs per substep (PBD).
    pub spring_damping: Real,
    /// Air drag (1/s) on absolute vertex velocities: `v *= 1 / (1 + h c)` each substep.
    /// Default `0` (off): it slows free flight (about `c` times the speed per second) and takes
    /// momentum out of collisions, so deformation is damped by
    /// [`ClothParameters::spring_damping`] instead. [`ClothParameters::classic`] has `0.303`
    /// (the classic `0.99` per 1/30 s step). It damps a body's bouncing only through the
    /// cloth's motion, and it slows a body that rests on the cloth as the cloth swings.
    pub linear_damping: Real,
    /// Substeps per frame. Default `1`. Cost: linear (each substep runs the whole solver and
    /// the contacts). More substeps make PBD stiffer and contacts with fast bodies smoother;
    /// the implicit solver is stable without. In
    /// `1..=`[`MAX_SUBSTEPS`](crate::validate::MAX_SUBSTEPS).
    pub substeps: u32,
    /// Contact thickness, restitution, friction and resting threshold. Default: thickness
    /// `0.02` m, restitution `0`, friction `0.5`, resting speed `0.05` m/s.
    pub contact: ContactParameters,
    /// Continuous (swept) contacts in the first substep of each frame, against each collider's
    /// motion over the frame. Default `true`. Cost: one ray cast per vertex and nearby collider
    /// for vertices moving relative to it by more than the thickness. `false` switches it off
    /// (fast or thin colliders can then pass through).
    pub swept_contacts: bool,
    /// Triangle contacts after each substep's vertex contacts: every triangle near a collider
    /// is kept [`ContactParameters::thickness`] away from the collider's shape (parry's
    /// contact query between the triangle and the shape, for every rapier shape), so that a
    /// ball smaller than a cell cannot pass between vertices and a box's corner or edge does
    /// not cut into a triangle's face. The triangle's point moves out by the overlap less what
    /// the impulses already queued on a dynamic body will move it within the substep, but
    /// never less than the depth the shape cuts into the triangle (the body's queued motion
    /// may restore the thickness, not take the shape out of the cloth), its vertices by
    /// barycentric weights `b_i` scaled by their inverse masses (the rapier body cannot move
    /// before its next step); the part of the overlap that the body's share of the
    /// pair's inverse mass would have removed becomes an impulse, given to the vertices and,
    /// opposite, to a dynamic body (so a light body that sank in during rapier's step is pushed
    /// back out, and a heavy one does not kick the light vertices away from under it). An
    /// inelastic impulse with Coulomb friction, shared by the triangle's generalised inverse
    /// mass `sum b_i^2 w_i` and the body's inverse mass matrix at the contact, then removes the
    /// approaching relative velocity. Each contact's overlap is re-evaluated against what the
    /// earlier contacts of the pass moved (shared vertices, impulses already queued on a
    /// dynamic body), so nothing is corrected twice. Default [`TriangleContacts::All`];
    /// [`ClothParameters::classic`] has [`TriangleContacts::Off`]. Cost: one parry contact query
    /// per triangle whose bounds meet a collider's, plus a second pass over the touching ones,
    /// per substep; nothing for a cloth away from colliders.
    ///
    /// What it does to catching and resting (the coupling suite, `tests/coupling/cloth.rs`:
    /// 21 x 21 over 4 x 4 m pinned at its corners, bodies dropped 1 m, both solvers): at the
    /// defaults a 1 kg ball (r 0.15 m, cells 0.2 m), a 10 kg box and the box corner-first are
    /// all caught, cutting at most 0.0044 m into the cloth (the thickness is 0.02 m; 0.03 m in
    /// the impact frame while the queued motion was counted on to take the shape out); with vertex
    /// contacts only the implicit cloth lets the ball and the box through and the others cut
    /// 0.06–0.17 m. At the `trampoline` example's parameters all three are caught with cuts
    /// of at most 0.018 m (0.06–0.19 m without). Drapes over a capsule, a hull and a box: no
    /// cut deeper than 0.017 m (0.07–0.20 m without). It does not damp: how long a body keeps
    /// bouncing is set by [`ClothParameters::spring_damping`] (and shortened by
    /// [`ClothParameters::stretch_limit`]).
    pub triangle_contacts: TriangleContacts,
    /// How far (m) beyond the cloth's bounds a collider may start a frame and still be swept
    /// against it. Default `1.0` (a body at 60 m/s at 1/60 s). Cost: a larger broad-phase query.
    pub sweep_reach: Real,
    /// Self-collision: `Some(t)`, the thickness `t` (m, finite, `> 0`), keeps a cloth that
    /// folds from passing through itself. Once per contact substep, after its solver steps
    /// and collider contacts, the cloth's own pass (Bridson, Fedkiw and Anderson 2002) takes
    /// the motion of every vertex from where the last pass left it (so the pipeline's
    /// contacts with other effects between slices are checked too) to its end now, gives
    /// every vertex–triangle and edge–edge pair closer than `t` at the start an inelastic
    /// impulse with friction ([`ContactParameters`]'s friction) that stops it approaching,
    /// then finds every pair whose motion crosses (continuous collision detection:
    /// vertex–face and edge–edge time of impact) and stops it with an impulse, runs the
    /// strain limit ([`ClothParameters::stretch_limit`], here both ways: stretch and
    /// compression) after such collision impulses, and resolves what crosses after that
    /// again, with rigid impact zones as the fail-safe (the vertices of pairs that still
    /// collide move as one rigid body over the substep). A cloth that starts free of
    /// self-intersection stays free of it (tested: a 41 x 41 cloth dropped into folds on the
    /// floor has no intersecting triangle pair after 3 s). Keep `t` below the rest edge
    /// length (a flat cloth's vertices then stay clear of their neighbours' triangles).
    /// Default `None` (off: the cloth pays nothing, and steps bitwise as without the
    /// feature); [`ClothParameters::classic`] `None`. Cost, per contact substep: a tree of
    /// triangle patches (built once from the rest shape) refit to the triangles' motion
    /// boxes (less the mean motion of the parts compared, so a cloth moving as a whole costs
    /// no more than one at rest) and to their normal cones over the motion, one test of the
    /// tree against itself that skips the patches and the vertex stars flat enough that they
    /// cannot touch themselves (98 % of the triangles of the benchmark's gently waving sheet
    /// in its first frames, about 70 % while it folds on the floor), a distance
    /// test per pair of features whose boxes meet elsewhere (none while the cloth rests: the
    /// pairs are kept while no vertex moves more than `0.45 t`), and proximity and
    /// time-of-impact tests on the few that pass. Measured on the `effects_meet`
    /// benchmark's 64 x 64 cloth falling into folds (2-core machine shared with other
    /// builds, load 2-3.6, fifteen runs): the pass takes 1.21-1.45 times (median 1.30) the
    /// rest of the cloth's own step (2.13 before the tree).
    pub self_collision: Option<Real>,
    /// Multiplier on rapier's gravity. Default `1.0`.
    pub gravity_scale: Real,
    /// Which colliders the cloth collides with, as rapier's collision groups. Default: all.
    pub groups: InteractionGroups,
    /// Keep each substep's residual after every iteration (see
    /// [`Cloth::residual_history`](super::Cloth::residual_history)). Default `false`. Cost: a
    /// small vector push per iteration.
    pub record_residuals: bool,
    /// Strain limit `s` (dimensionless, `>= 0`) applied after each substep's solve, both
    /// solvers; `None` switches it off. Default `Some(0.1)`; [`ClothParameters::classic`]
    /// `None`. Two parts:
    ///
    /// - *Tethers* (long-range attachments, Kim, Tang and Müller 2012): every free vertex is
    ///   kept within `1 + s` times its rest distance of each of its four nearest fixed pins
    ///   ([`PinTarget::Fixed`](super::PinTarget::Fixed)); the pin has infinite mass, so one
    ///   projection holds the vertex whatever it carries.
    /// - *Implicit solver*: four Gauss–Seidel passes (alternating sweep order) that shorten every
    ///   stretch spring longer than `1 + s` of its rest length, moving its ends by their
    ///   inverse masses (a vertex pressed against a dynamic body counting with the body's share
    ///   of mass, so the cloth is pulled up to a heavy body rather than the body slipping
    ///   through). PBD has its own limits ([`StrainLimits`]).
    ///
    /// What it does to catching and resting: a body caught by a pinned cloth cannot push it
    /// further than the tethers allow, so it is stopped in a shorter distance and bounces
    /// less (the coupling suite's trampoline: boxes at rest, below 0.04 m/s in the last second
    /// of 10 s, against 0.22–0.36 m/s without it, both solvers; their cut into the cloth is
    /// the same). It keeps a cloth within `s` of the distances to its pins in the rest shape,
    /// so it does not hold a cloth that is meant to stretch further: raise `s` (or pass
    /// `None`) for a rubber sheet. The rest distance is the straight line in the rest shape
    /// for a flat mesh, otherwise the shortest path along the springs (never tighter than
    /// the rest shape). Cost: up to four distance checks per free vertex and a pass over the
    /// springs per Gauss–Seidel pass, per substep, only when on; the tethers are rebuilt
    /// (one shortest-path search per fixed pin, or a distance per vertex and pin on a flat
    /// mesh) when the set of fixed pins changes.
    pub stretch_limit: Option<Real>,
    /// Implicit solver: when nothing holds the cloth in a substep (no pin, no contact), set the
    /// mass-weighted mean of the solve's displacement to its exact value `h^2 g` (the springs'
    /// forces sum to zero), removing what the fixed iterations leave of the uniform mode, the
    /// slowest to converge. Free flight is then exact (to f32 rounding; 0.14 m/s short of
    /// `g t` after 1 s without it, at 1 kg per vertex). PBD: in such a substep the free
    /// vertices' velocities are shifted uniformly so that their momentum is the predicted one
    /// (`sum m (v + h g)`, damped): the constraints carry none, but the f32 rounding of every
    /// position update, divided by `h`, did (a co-integrated PBD cloth hit by a ball drifted
    /// 2.4e-4 of the ball's momentum, 3.8e-7 now). Default `true`;
    /// [`ClothParameters::classic`] `false`. Cost: one pass (two for PBD) over the vertices
    /// per substep in flight; nothing to catching or resting (it is off while anything touches
    /// the cloth).
    pub exact_free_flight: bool,
    /// When the cloth falls asleep (no substeps, no contact search: one query of rapier's
    /// broad phase and a look at its pins' targets per frame; see [`crate::world::Sleep`]):
    /// its fastest vertex and the dynamic bodies touching it slower than `0.05` m/s for `0.5`
    /// s. It wakes when a pin's target moves. Default [`Sleep::ON`];
    /// [`ClothParameters::classic`] has [`Sleep::OFF`].
    pub sleep: Sleep,
    /// Automatic solver steps: `Some(r)` splits each substep into as many solver steps as
    /// make the *stiffness ratio* of a solver step `h`, `4 k h^2 / m + 4 c h` (`k` the
    /// [`ClothParameters::stiffness`], `m` the mean mass of the free vertices, `c` the
    /// [`ClothParameters::spring_damping`] rate), at most `r` (up to [`AUTO_SUBSTEPS_MAX`] in
    /// all). Each solver step runs the solve (with its clamps), the velocities and the pins'
    /// and clamps' reactions; the vertex and triangle contacts run once per substep, after
    /// the last of its solver steps (after every solver step with
    /// [`ClothParameters::co_integrate`]). The ratio is how much stiffer a vertex's springs are
    /// than its inertia on the implicit solver's diagonal: the fixed iterations converge only
    /// while it is small (`8.9` for the classic 1 kg per vertex at 1/60 s; about `740` for a
    /// fabric-weight cloth of 0.3 kg/m² on a 0.2 m grid at `k = 8000`, where 32 iterations
    /// leave half the residual and the cloth sags 0.6–0.9 m under its own weight). Default
    /// `None` (off: the substeps as given), and [`ClothParameters::classic`] `None`.
    ///
    /// Not yet a default because the coupling does not hold with it alone: at `Some(20)` the
    /// fabric-weight trampoline of the coupling suite (7 solver steps per frame) holds its
    /// shape, but the lagged contact reactions, summed over the solver steps against a body
    /// that rapier moves only once per frame, leave a 1 kg ball bouncing at 1.6 m/s and let a
    /// 10 kg box through (both solvers). With [`ClothParameters::co_integrate`] all are
    /// caught, but not yet at rest. Cost: linear in the solver steps it adds.
    ///
    /// With it on, the velocities after each solver step are taken from the step's
    /// displacement beyond the prediction (`v + delta / h`; PBD: `v + (x - x~) / h`) rather
    /// than from the difference of two positions (`(x - x0) / h`): the same in exact
    /// arithmetic, but the difference of two f32 positions far from the origin loses the
    /// small change of a short step (a cloth falling at 50 m with 14 solver steps of 1/840 s
    /// was 10 % short of `g`; from the displacement, 5e-6 m/s after 1 s).
    pub max_stiffness_ratio: Option<Real>,
    /// Implicit solver: start each substep's iterations from the prediction with gravity,
    /// `x + h v + h^2 g`, rather than `x + h v`, so that iterations that stop short of
    /// convergence still apply gravity in full (what is left unconverged is then the springs'
    /// correction). An unconverged solve from `x + h v` under-applies gravity: a cloth falls
    /// and swings down more slowly than it should; from the gravity start it under-applies the
    /// springs instead: a cloth stretches more. Default `false`, and
    /// [`ClothParameters::classic`] `false`: measured at 1 kg per vertex, the gravity start
    /// stretches a cloth draped over a box to 0.85 (from 0.75) and a `k = 1e6` cloth at
    /// 1/30 s up to its 10 % strain limit. Neither is a substitute for a solve that
    /// converges (see [`ClothParameters::max_stiffness_ratio`]). Cost: none.
    pub predict_gravity: bool,
    /// PBD: weight each edge's correction by `1 / (alpha + max(n_a, n_b))` at both its ends
    /// (`n` the vertices' edge counts), so that the two ends of every edge move by equal and
    /// opposite momenta and every iteration conserves the cloth's linear momentum exactly
    /// (the classic Jacobi blend divides by each vertex's own count, so an edge between a
    /// boundary and an interior vertex pushes its ends unequally: a free cloth hit by a ball
    /// gains momentum, 1.2e-1 of the ball's in the coupling suite's collision; balanced,
    /// 3.3e-6). The clamps' impulses on a dynamic body (the sums of their pushes over the
    /// iterations, which grow with the iteration count) are then bounded per body by what
    /// stops the body's approach to the clamped vertices and carries its weight for the
    /// substep: unbounded, a 1 kg ball rolling across the coupling suite's PBD trampoline was
    /// thrown off at 81 m/s.
    /// Default `true`; [`ClothParameters::classic`] `false`. Cost: none.
    pub pbd_balanced: bool,
    /// Co-integrate the dynamic rapier bodies the cloth touches inside its solver steps: each
    /// such body moves with the contacts' impulses within the frame (its velocity includes
    /// every impulse the cloth queued on it so far, and its colliders are met where that
    /// velocity has carried it beyond rapier's path, rotation included); at the end of the frame
    /// the displacement beyond rapier's path is queued with
    /// [`StepContext::displace_body`](crate::world::StepContext::displace_body). And in stage
    /// 1 each such body gets the mean force and torque the cloth's contacts gave it over the
    /// last frame (the weaker of the last two frames), given back a solver step's share at a
    /// time, so rapier does not first integrate gravity into a body resting on the cloth. The
    /// shared machinery is the FEM's (its surface coupling's `co_integrate`).
    ///
    /// With it on, the vertex and triangle contacts also run after every solver step (not
    /// once per substep, after its last one; the same when there is one solver step per
    /// substep): the bodies move between the solver steps.
    ///
    /// Without it the bodies follow rapier's path through the frame whatever the cloth does
    /// to them, and the contacts of the frame's later solver steps meet a body that has not
    /// moved out of the way. Measured on the coupling suite's fabric trampoline (0.3 kg/m²,
    /// `max_stiffness_ratio` `Some(20)`: 7 solver steps per frame; a 1 kg ball, a 10 kg box
    /// and the box corner-first dropped 1 m, 10 s at 1/60 s): without it the box goes through
    /// with both solvers, the corner-first box and the ball through with PBD; with it all
    /// three are caught by both solvers and no triangle is cut (0.0000 m). Without
    /// [`ClothParameters::support_damping`] they are not at rest (0.25–1.40 m/s in the last
    /// second; no energy is gained, the box's scene goes from 331 J at the drop to 188 J after
    /// 10 s): the triangle contacts carry the box, the clamps that would put its mass into the
    /// solve find the vertices under its face already out of it, so the cloth's
    /// [`ClothParameters::spring_damping`] (a rate on the vertices' own masses) reaches the box
    /// only through the light vertices' momentum (at 1000 /s instead of 100 the box still moves
    /// at 1.27 m/s). With the default support damping the box and the box corner-first rest
    /// (0.0017–0.0025 m/s), the ball does not (it rolls: 0.049 / 0.169 m/s, implicit / PBD).
    /// Not the default because on the default 1 kg-per-vertex cloth (one
    /// solver step per frame) it rests worse (coupling suite, speed in the last second of
    /// 10 s, implicit / PBD, with the default rolling resistance and support damping): the ball
    /// 0.24 / 0.22 m/s (0.043 / 0.069 without), the 10 kg box 0.085 / 0.072 (0.018 / 0.037),
    /// the ball rolling across 0.24 / 0.22 (0.040 / 0.047); only the 50 kg box rests better
    /// (0.0018 / 0.057, against 1.87 / 0.28).
    /// Default `false`, and [`ClothParameters::classic`] `false`. Cost: per solver step and
    /// touching body, a few vector operations, and the contact queries of such a body
    /// transform the query point once more; with several solver steps per substep, the
    /// vertex and triangle contacts run that many times more often (only while a collider is
    /// near; the fabric trampoline with a body on it: 3.0–3.6 ms per frame, against 3.2–3.4
    /// ms without co-integration, on the 2-core test machine).
    #[cfg_attr(feature = "serde", serde(default))]
    pub co_integrate: bool,
    /// Kelvin–Voigt damping time `beta` (s) of the cloth's stretching as felt by the bodies it
    /// carries (co-integrated bodies only, [`ClothParameters::co_integrate`]; only on a cloth
    /// with at least one fixed pin). A cloth whose stress is `k (e + beta de/dt)` and that is
    /// light against the body on it follows the body quasi-statically, so it gives the body its
    /// elastic force `F` plus `beta dF/dt`, and the reaction of the extra force reaches the
    /// pins. Each frame, a body the cloth's contacts held in this frame and the last gets the
    /// impulse `beta (F - F_prev)` (`F` the contacts' mean force over the frame), but only the
    /// part that opposes the body's velocity relative to the fixed pins (their mean velocity
    /// over the frame), and never more than stops that velocity along it: it only takes energy
    /// out, and the fixed pins (the world) take the reaction.
    ///
    /// **It sets how long a heavy body bounces on a light cloth**:
    /// [`ClothParameters::spring_damping`] is a rate on the vertices' own masses, so it cannot
    /// reach a 10 kg box carried by a few grams per vertex (and a damping strong enough inside
    /// the solve needs tens of solver steps per frame to converge). Measured on the coupling
    /// suite's fabric trampoline (21 x 21 over 4 x 4 m pinned at its corners, 0.3 kg/m², a
    /// 10 kg box of 0.3 m dropped 1 m, both solvers, speed in the last second of 10 s): `0`:
    /// 1.23 / 1.17 m/s (implicit / PBD); `0.02`: 0.028 / 0.021; `0.05`: 0.0017 / 0.0020;
    /// `0.1`: 0.0024 / 0.0017; `0.15`: 0.0025 / 0.0011. A body rolling on the cloth (whose
    /// support hardly changes) is not slowed by it (see
    /// [`ClothParameters::rolling_resistance`]). Without co-integration it is not applied: the
    /// frame's impulses then reach the body after rapier's step, and damping their changes made
    /// the default trampoline's box bounce more (0.0089 -> 0.17 m/s in the last second).
    /// Default `0.1` (the same as the contact pass between effects,
    /// [`SurfaceContactParameters::support_damping`](crate::coupling::SurfaceContactParameters::support_damping));
    /// [`ClothParameters::classic`] `0`. Cost: a few vector operations per carried body and
    /// frame.
    #[cfg_attr(feature = "serde", serde(default))]
    pub support_damping: Real,
    /// Rolling resistance coefficient `mu_r` (dimensionless) of the bodies the cloth carries:
    /// a cloth dents under a rolling body and its damping resists the dent's travel, which
    /// acts on the body as a torque against its rolling of at most `mu_r N r` (`N` the
    /// support force, `r` how far the body reaches from its centre of mass towards the cloth;
    /// `mu_r r` is the lever by which the support shifts ahead of the contact). Each frame, a
    /// dynamic body the cloth's contacts pushed gets the angular impulse
    /// `min(mu_r |J| r, stop)` against the part of its spin about axes across the support
    /// direction (`J` the contacts' impulse over the frame, `stop` what takes that spin to
    /// zero); the contacts' friction then slows its rolling. Spin about the support direction
    /// is left to friction. The cloth's vertices do not receive the reaction (the world does,
    /// through the pins or the ground). It is a contact model (like rolling friction in other
    /// engines), not something the springs compute: pliant's cloth has no hysteresis of its
    /// own, so without it a ball keeps rolling in the dent of a trampoline, a mode with almost
    /// no loss.
    ///
    /// **It sets how long a ball rolls on a cloth.** Measured on the coupling suite's default
    /// trampoline (a 1 kg ball of radius 0.15 m dropped 1 m, speed in the last second of 10 s,
    /// implicit / PBD): `0`: 0.32 / 0.64 m/s; `0.05`: 0.058 / 0.061; `0.1`: 0.043 / 0.069;
    /// `0.2`: 0.026 / 0.050; on the co-integrated fabric trampoline at `0.1`: 0.0015 / 0.0004
    /// (0.049 / 0.169 at `0`). Against the analytic case (a solid ball rolling under the torque
    /// decelerates at `(5/7) mu_r g`), a ball rolling at 2 m/s on a default cloth lying on the
    /// floor is slowed by 53 % (`0.05`) and 68 % (`0.1`) of that beyond the cloth's own
    /// 0.27 m/s²: the angular impulse is the analytic one, but the contacts that follow give
    /// part of the spin back. Default `0.1`; [`ClothParameters::classic`] `0`. Cost: a
    /// support-point query per carried body and frame.
    #[cfg_attr(feature = "serde", serde(default))]
    pub rolling_resistance: Real,
}

/// The most substeps [`ClothParameters::max_stiffness_ratio`] adds to a frame.
pub const AUTO_SUBSTEPS_MAX: u32 = 64;

impl ClothParameters {
    /// The substeps of a frame of `dt` (s) for a cloth whose free vertices weigh `mean_mass`
    /// (kg) on average: [`ClothParameters::substeps`], raised by
    /// [`ClothParameters::max_stiffness_ratio`].
    pub fn frame_substeps(&self, dt: Real, mean_mass: Real) -> u32 {
        let given = self.substeps.max(1);
        let Some(r) = self.max_stiffness_ratio else {
            return given;
        };
        if mean_mass.is_nan() || mean_mass <= 0.0 || dt.is_nan() || dt <= 0.0 {
            return given;
        }
        let ratio = |n: u32| {
            let h = dt / n as Real;
            4.0 * self.stiffness * h * h / mean_mass + 4.0 * self.spring_damping * h
        };
        let mut n = given;
        while n < AUTO_SUBSTEPS_MAX.max(given) && ratio(n) > r {
            n += 1;
        }
        n
    }
}

impl Default for ClothParameters {
    fn default() -> Self {
        Self {
            solver: ClothSolver::default(),
            stiffness: 8000.0,
            bending_stiffness: 100.0,
            spring_damping: 100.0,
            linear_damping: 0.0,
            substeps: 1,
            contact: ContactParameters {
                material: ContactMaterial {
                    restitution: 0.0,
                    friction: 0.5,
                    ..ContactMaterial::default()
                },
                thickness: 0.02,
                resting_speed: 0.05,
            },
            swept_contacts: true,
            triangle_contacts: TriangleContacts::All,
            sweep_reach: 1.0,
            self_collision: None,
            gravity_scale: 1.0,
            groups: InteractionGroups::all(),
            record_residuals: false,
            stretch_limit: Some(0.1),
            exact_free_flight: true,
            sleep: Sleep::ON,
            max_stiffness_ratio: None,
            predict_gravity: false,
            pbd_balanced: true,
            co_integrate: false,
            support_damping: 0.1,
            rolling_resistance: 0.1,
        }
    }
}

impl ClothParameters {
    /// The classic scenes' settings: vertex contacts only ([`TriangleContacts::Off`]), air drag
    /// `linear_damping = 0.303` /s, no spring damping, no strain limit, no free-flight
    /// correction, the classic PBD blend (not [`ClothParameters::pbd_balanced`]); everything
    /// else as
    /// [`ClothParameters::default`]. The classic examples, the `cloth_vs_rapier` benchmark and
    /// the accuracy report use it, so their numbers stay.
    pub fn classic() -> Self {
        Self {
            triangle_contacts: TriangleContacts::Off,
            linear_damping: 0.303,
            spring_damping: 0.0,
            stretch_limit: None,
            exact_free_flight: false,
            sleep: Sleep::OFF,
            max_stiffness_ratio: None,
            predict_gravity: false,
            pbd_balanced: false,
            co_integrate: false,
            support_damping: 0.0,
            rolling_resistance: 0.0,
            ..Self::default()
        }
    }

    /// Checks every value's range (the contact's through [`ContactParameters::validate`]).
    /// Called when building and at the start of every step.
    ///
    /// # Errors
    /// [`PliantError::BadParameter`](crate::PliantError::BadParameter) naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        match self.solver {
            ClothSolver::Implicit {
                iterations,
                chebyshev,
                ..
            } => {
                check_iterations("iterations", iterations)?;
                if let Some(c) = chebyshev {
                    let unit = |x: Real| x > 0.0 && x < 1.0;
                    let upper = |x: Real| (0.5..1.0).contains(&x);
                    match c.rho {
                        SpectralRadius::Fixed(r) => check_param("rho", r, "in (0, 1)", unit)?,
                        // The estimates are clamped to `[0.5, max]`.
                        SpectralRadius::Adaptive { initial, max } => {
                            check_param("rho initial", initial, "in (0, 1)", unit)?;
                            check_param("rho max", max, "in [0.5, 1)", upper)?;
                        }
                        SpectralRadius::Estimated { initial, max } => {
                            check_param("rho initial", initial, "in (0, 1)", unit)?;
                            check_param("rho max", max, "in [0.5, 1)", upper)?;
                            check_param(
                                "delay",
                                c.delay as Real,
                                ">= 3 with an estimated rho (it measures the plain rate)",
                                |x| x >= 3.0,
                            )?;
                        }
                    }
                }
            }
            ClothSolver::Pbd {
                iterations,
                alpha,
                strain_limits,
            } => {
                check_iterations("iterations", iterations)?;
                check_param("alpha", alpha, "> 0", |x| x > 0.0)?;
                check_param("compress", strain_limits.compress, "in [0, 1)", |x| {
                    (0.0..1.0).contains(&x)
                })?;
                check_param("stretch", strain_limits.stretch, ">= 0", |x| x >= 0.0)?;
            }
        }
        check_param("stiffness", self.stiffness, "> 0 (N/m)", |x| x > 0.0)?;
        check_param(
            "bending_stiffness",
            self.bending_stiffness,
            ">= 0 (N/m)",
            |x| x >= 0.0,
        )?;
        check_param("spring_damping", self.spring_damping, ">= 0 (1/s)", |x| {
            x >= 0.0
        })?;
        check_param("linear_damping", self.linear_damping, ">= 0 (1/s)", |x| {
            x >= 0.0
        })?;
        check_substeps("substeps", self.substeps)?;
        check_param(
            "rolling_resistance",
            self.rolling_resistance,
            "finite and >= 0",
            |x| x.is_finite() && x >= 0.0,
        )?;
        check_param(
            "support_damping",
            self.support_damping,
            "finite and >= 0 (s)",
            |x| x.is_finite() && x >= 0.0,
        )?;
        if let Some(s) = self.stretch_limit {
            check_param("stretch_limit", s, ">= 0", |x| x >= 0.0)?;
        }
        if let Some(r) = self.max_stiffness_ratio {
            check_param("max_stiffness_ratio", r, "finite and > 0", |x| {
                x.is_finite() && x > 0.0
            })?;
        }
        self.contact.validate()?;
        self.sleep.validate()?;
        check_param("sweep_reach", self.sweep_reach, ">= 0 (m)", |x| x >= 0.0)?;
        if let Some(t) = self.self_collision {
            check_param("self_collision", t, "finite and > 0 (m)", |x| {
                x.is_finite() && x > 0.0
            })?;
        }
        check_param("gravity_scale", self.gravity_scale, "finite", |_| true)
    }
}
