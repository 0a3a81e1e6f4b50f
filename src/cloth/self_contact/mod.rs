//! Cloth self-collision ([`ClothParameters::self_collision`](super::ClothParameters)): once
//! per contact substep, after its solver steps and collider contacts, the motion of every
//! vertex from `x0` (where the last pass left it, free of self-intersection; the substep's
//! start on the first pass or after the positions were set by hand) to its end `x1` is made
//! free of self-intersection, following Bridson, Fedkiw and Anderson 2002 ("Robust treatment
//! of collisions, contact and friction for cloth animation"). Starting from the last pass's
//! end rather than the substep's start puts whatever moved the cloth in between (the
//! pipeline's contacts with other effects, between slices of the frame) into the motion
//! checked: without it a FEM cube landing on a self-colliding cloth pushed layers through
//! each other unseen, and the pass then fought the tangle with tens of thousands of impacts
//! per frame.
//!
//! 1. **Broad phase** ([`grid`]): vertex–triangle and edge–edge pairs whose motion boxes
//!    meet (pairs sharing a vertex skipped), found by testing a tree of triangle patches
//!    ([`bvh`], built once from the rest shape, refit each search) against itself, kept
//!    only if an exact distance test says they are closer than the thickness at `x0` or may
//!    touch on the way (most pairs of a smooth sheet are neither). Parts of the cloth that
//!    are flat over the substep are skipped: patches whose normal cone and outline show they
//!    cannot touch themselves ([`bvh`]), and the pairs inside a vertex's flat star
//!    ([`stars`]); both are tested again whenever the pass moves their vertices. The pairs
//!    stay valid while impulses move each end by less than [`SLACK`] thicknesses; beyond
//!    that a local update finds again only the pairs of the triangles that moved. When the
//!    whole motion is that small, the pairs are found around the end instead (nothing
//!    skipped) and kept for the next substeps while the cloth stays near it.
//! 2. **Proximity** at `x0`: every pair closer than the thickness `t` whose relative normal
//!    motion over the substep would not open the gap by a tenth of its overlap gets an
//!    inelastic impulse that does, with Coulomb friction bounded by it (equal and opposite,
//!    weighted by the closest points' barycentric weights and the vertices' inverse masses),
//!    in one Gauss–Seidel pass in the pairs' fixed order. This keeps layers of a fold apart
//!    and lets them rest and slide on each other with friction.
//! 3. **Continuous collisions** ([`ccd`]): every pair whose linear motion from `x0` to `x1`
//!    comes within a tolerance of touching (vertex–face and edge–edge time of impact, the
//!    cubic's roots in `f64`) gets an impulse that makes it separate, with friction; detection
//!    and impulses repeat up to [`CCD_PASSES`] times, then the cloth's strain limit runs
//!    (the caller's `relax`: stretch and compression limited, so that a vertex stopped by a
//!    collision pushes its neighbours back rather than crushing its springs), for up to
//!    [`RELAX_ROUNDS`] rounds.
//! 4. **Collisions again, then rigid impact zones** ([`zones`]): impulses for what the strain
//!    limit made collide, then the vertices of pairs that still collide are merged into
//!    zones that move rigidly, until no pair collides (pairs inside one zone cannot, and are
//!    checked once at the end), for at most [`ZONE_PASSES`] passes. If the zones do not
//!    converge, or that last check finds a collision, every free vertex stays at `x0` for the
//!    substep (the fail-safe of last resort, counted in [`SelfCollisionReport::held`]).
//!
//! The impulses change positions and velocities together (`x1 += h dv`, `v += dv`), so what
//! the pass does is a velocity change the next substep carries on, not a position fix the
//! springs would undo. Everything runs in a fixed order (the narrow phases in parallel,
//! collected in pair order; the impulses serial), so results are bitwise the same for any
//! thread count.

mod bvh;
mod ccd;
mod grid;
mod stars;
mod zones;

use std::time::{Duration, Instant};

use ccd::{proximity, time_of_impact, Pair, Touch};
use grid::{Candidates, Features, Topology};
use zones::Zones;

use crate::math::{Real, Vector};
use crate::par::{self, Grain};

/// Detection and impulse passes before impact zones take over.
const CCD_PASSES: u32 = 4;
/// Rounds of collision impulses followed by the strain limit.
const RELAX_ROUNDS: u32 = 3;
/// Zone passes before the fail-safe of last resort (every free vertex stays at `x0`).
const ZONE_PASSES: u32 = 16;
/// The share of a proximity's overlap the impulse opens per substep.
const PUSH: Real = 0.1;
/// The relative normal motion over the substep (in thicknesses) a collision's impulse gives.
const SEPARATE: Real = 0.1;
/// How far (in thicknesses) impulses may move a vertex's end before the broad phase runs
/// again (below a half, so the boxes stay grown by half the thickness, what the proximities
/// need).
const SLACK: Real = 0.45;
/// The collision tolerance, in thicknesses.
const TOLERANCE: Real = 0.01;

/// What the self-collision pass did in the last frame (summed over the substeps).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SelfCollisionReport {
    /// Candidate pairs at the start of each substep's pass (found then, or kept from the
    /// last pass when no vertex has moved far since).
    pub candidates: usize,
    /// Broad-phase searches (one per substep at most, none when the pairs of the last one
    /// still hold, and one more each time impulses moved many vertices farther than the
    /// search allowed for).
    pub searches: usize,
    /// Local updates of the broad phase's pairs (instead of a search, when impulses moved
    /// fewer than one vertex in eight beyond what the search allowed for: only the pairs of
    /// the triangles with such a vertex are found again).
    pub updates: usize,
    /// Pairs closer than the thickness at a substep's start (proximity impulses).
    pub proximities: usize,
    /// Continuous collisions answered with an impulse.
    pub impacts: usize,
    /// Vertices moved as rigid impact zones.
    pub zone_vertices: usize,
    /// Substeps in which the zones did not converge and the free vertices were held at their
    /// start positions (the fail-safe of last resort).
    pub held: u32,
    /// Wall time of the pass.
    pub time: Duration,
}

/// The cloth's self-collision state: which features each triangle owns, built on first use.
#[derive(Clone, Debug, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(super) struct SelfContact {
    #[cfg_attr(feature = "serde", serde(skip))]
    topology: Topology,
    #[cfg_attr(feature = "serde", serde(skip))]
    cand: Candidates,
    /// The start of the motion the pass in progress makes free of self-intersection.
    #[cfg_attr(feature = "serde", serde(skip))]
    x0: Vec<Vector>,
    /// The positions the last pass left (free of self-intersection), if nothing but the
    /// simulation has moved the cloth since.
    #[cfg_attr(feature = "serde", serde(skip))]
    end: Vec<Vector>,
}

/// What one substep's pass reads.
pub(super) struct Motion<'a> {
    pub x0: &'a [Vector],
    /// The rest positions (the broad phase's patches are built from them).
    pub rest: &'a [Vector],
    pub inv_mass: &'a [Real],
    pub masses: &'a [Real],
    pub triangles: &'a [[u32; 3]],
    /// The distance (m) two parts of the cloth keep.
    pub thickness: Real,
    pub friction: Real,
    pub h: Real,
}

/// What an impulse asks of a pair, along its normal.
#[derive(Clone, Copy)]
enum Target {
    /// A relative normal motion over the substep of at least this (m): a proximity opens.
    Opening(Real),
    /// A gap of at least this (m) at the end of the substep (with the touch's weights): a
    /// collision ends clear of the tolerance, not touching.
    EndGap(Real),
}

/// Moves the pair's vertices in `x` by an impulse so that it meets `target`, with Coulomb
/// friction; `false` if nothing changed.
fn apply(m: &Motion<'_>, x: &mut [Vector], pair: &Pair, touch: &Touch, target: Target) -> bool {
    let idx = pair.v.map(|i| i as usize);
    let im = idx.map(|i| m.inv_mass[i]);
    let w = touch.w;
    let denom: Real = (0..4).map(|k| w[k] * w[k] * im[k]).sum();
    if denom <= 0.0 {
        return false;
    }
    let u: Vector = (0..4).map(|k| (x[idx[k]] - m.x0[idx[k]]) * w[k]).sum();
    let n = touch.normal;
    let un = u.dot(n);
    let target = match target {
        Target::Opening(t) => t,
        Target::EndGap(g) => {
            let d0: Vector = (0..4).map(|k| m.x0[idx[k]] * w[k]).sum();
            g - d0.dot(n)
        }
    };
    if un >= target {
        return false;
    }
    let j = (target - un) / denom;
    let ut = u - n * un;
    let tl = ut.length();
    let mut imp = n * j;
    if tl > 1e-12 {
        imp -= ut * ((tl / denom).min(m.friction * j) / tl);
    }
    for k in 0..4 {
        x[idx[k]] += imp * (w[k] * im[k]);
    }
    true
}

impl SelfContact {
    /// Records the positions `x` at the start of a contact substep (the start of the motion
    /// the pass at its end makes free of self-intersection).
    ///
    /// The motion starts where the last pass ended, not at `x`, when there was one: whatever
    /// moved the cloth in between (another effect's contacts in the pipeline's contact pass,
    /// between slices of the frame) is then part of the motion checked, so it cannot carry
    /// one layer through another unseen.
    pub(super) fn begin(&mut self, x: &[Vector]) {
        if self.end.len() == x.len() {
            std::mem::swap(&mut self.x0, &mut self.end);
        } else {
            self.x0.clear();
            self.x0.extend_from_slice(x);
        }
        self.end.clear();
    }

    /// Forgets where the last pass ended (the cloth was moved by hand).
    pub(super) fn forget(&mut self) {
        self.end.clear();
    }

    /// Makes the motion from `m.x0` to `x` free of self-intersection (see the
    /// [module docs](self)), changing `v` by the same velocity changes. `relax` runs once
    /// after the first impulses, if there were any (the cloth's strain limit, so that the
    /// impulses on single vertices do not leave their springs stretched); the collisions are
    /// then resolved again from there, with impact zones as the fail-safe.
    pub(super) fn resolve(
        &mut self,
        m: &Motion<'_>,
        x: &mut [Vector],
        v: &mut [Vector],
        report: &mut SelfCollisionReport,
        mut relax: impl FnMut(&mut [Vector]),
    ) {
        let start = Instant::now();
        if self.topology.edges.is_empty() {
            self.topology = Topology::new(m.triangles, m.rest);
        }
        let x_in = x.to_vec();
        let t = m.thickness;
        let eps = TOLERANCE * t;
        let mut search = Search {
            cand: std::mem::take(&mut self.cand),
            topology: &self.topology,
            dirty: vec![false; x.len()],
            all: true,
            before: Vec::new(),
        };
        // The pairs of the last pass hold if they were found around positions both ends of
        // this motion are still near.
        if !(search.cand.around && search.cand.holds(m.x0) && search.cand.holds(x)) {
            search.find(m, x);
        }
        search.all = true;
        report.candidates += search.cand.pairs.len();
        // Proximity at the start positions.
        let cand = &search.cand;
        let near: Vec<(usize, Touch)> = filter_map(cand.pairs.len(), |k| {
            let p = &cand.pairs[k];
            let (a, b) = ends(m, x, p);
            proximity(p.kind, a, b, t).map(|c| (k, c))
        });
        report.proximities += near.len();
        // The strain limit runs after collision impulses only (after the proximity impulses
        // too it raised the ball test's max strain from 0.317 to 0.481).
        let mut moved = false;
        for (k, c) in &near {
            apply(
                m,
                x,
                &search.cand.pairs[*k],
                c,
                Target::Opening(PUSH * (t - c.distance)),
            );
        }
        // Continuous collisions: rounds of impulses and the strain limit, then impulses again
        // and zones.
        for _ in 0..RELAX_ROUNDS {
            for _ in 0..CCD_PASSES {
                let hits = search.detect(m, x, None, eps);
                if hits.is_empty() {
                    break;
                }
                for (k, c) in &hits {
                    let hit = apply(
                        m,
                        x,
                        &search.cand.pairs[*k],
                        c,
                        Target::EndGap(SEPARATE * t),
                    );
                    report.impacts += hit as usize;
                    moved |= hit;
                }
            }
            if !moved {
                break;
            }
            search.remember(x);
            relax(x);
            search.mark_changed(x);
            moved = false;
        }
        let mut zones: Option<Zones> = None;
        let mut converged = false;
        for pass in 0..CCD_PASSES + ZONE_PASSES {
            let hits = search.detect(m, x, zones.as_ref(), eps);
            if hits.is_empty() {
                // Pairs inside one zone were skipped: check them once (they should not
                // collide, but rounding of the zones' motion can make them).
                converged = zones.is_none() || {
                    search.all = true;
                    search.detect(m, x, None, eps).is_empty()
                };
                break;
            }
            if pass < CCD_PASSES {
                for (k, c) in &hits {
                    report.impacts += apply(
                        m,
                        x,
                        &search.cand.pairs[*k],
                        c,
                        Target::EndGap(SEPARATE * t),
                    ) as usize;
                }
            } else {
                let z = zones.get_or_insert_with(|| Zones::new(x.len()));
                for (k, _) in &hits {
                    z.merge(search.cand.pairs[*k].v);
                }
                search.remember(x);
                report.zone_vertices += z.rigidify(m.x0, x, m.inv_mass, m.masses);
                search.mark_changed(x);
            }
        }
        if !converged {
            for ((x, x0), &w) in x.iter_mut().zip(m.x0).zip(m.inv_mass) {
                if w > 0.0 {
                    *x = *x0;
                }
            }
            report.held += 1;
        }
        for ((v, x), xi) in v.iter_mut().zip(x.iter()).zip(&x_in) {
            *v += (*x - *xi) / m.h;
        }
        self.end.clear();
        self.end.extend_from_slice(x);
        report.searches += search.cand.searches;
        report.updates += search.cand.updates;
        search.cand.searches = 0;
        search.cand.updates = 0;
        search.cand.skipped = 0;
        search.cand.unskipped = 0;
        self.cand = search.cand;
        report.time += start.elapsed();
    }
}

/// Below this many pairs the narrow phases run on the calling thread: a pair's test takes
/// tens of nanoseconds, less than waking the workers costs for a few thousand of them (the
/// detections after the first test only the pairs whose vertices moved, usually few).
const SERIAL_PAIRS: usize = 4096;

/// [`par::filter_map`] over `n` pairs, serial below [`SERIAL_PAIRS`] (the same results).
fn filter_map<T: Send>(n: usize, f: impl Fn(usize) -> Option<T> + Sync + Send) -> Vec<T> {
    if n < SERIAL_PAIRS {
        (0..n).filter_map(f).collect()
    } else {
        par::filter_map(Grain::ELEMENT, n, f)
    }
}

/// The pair's vertices at the substep's start and at `x`.
fn ends(m: &Motion<'_>, x: &[Vector], p: &Pair) -> ([Vector; 4], [Vector; 4]) {
    (p.v.map(|i| m.x0[i as usize]), p.v.map(|i| x[i as usize]))
}

/// The candidate pairs and which vertices moved since the last detection.
struct Search<'a> {
    cand: Candidates,
    topology: &'a Topology,
    dirty: Vec<bool>,
    /// Whether every pair is to be tested (after a new broad phase).
    all: bool,
    /// The positions before a strain limit or a zone pass.
    before: Vec<Vector>,
}

/// What the broad phase reads for the motion from `m.x0` to `x`.
fn features<'b>(m: &Motion<'b>, x: &'b [Vector], topology: &'b Topology) -> Features<'b> {
    Features {
        x0: m.x0,
        x1: x,
        inv_mass: m.inv_mass,
        triangles: m.triangles,
        topology,
        thickness: m.thickness,
        eps: TOLERANCE * m.thickness,
    }
}

impl Search<'_> {
    /// A new broad phase for the motion from `m.x0` to `x`.
    fn find(&mut self, m: &Motion<'_>, x: &[Vector]) {
        let f = features(m, x, self.topology);
        // Around the end when the motion is small (it then starts within the slack of it).
        let slack = SLACK * m.thickness;
        let around =
            m.x0.iter()
                .zip(x)
                .all(|(a, b)| (*a - *b).length_squared() <= 0.25 * slack * slack);
        self.cand.find(&f, slack, around);
        self.all = true;
    }

    fn remember(&mut self, x: &[Vector]) {
        self.before.clear();
        self.before.extend_from_slice(x);
    }

    /// Marks the vertices that moved since [`Search::remember`].
    fn mark_changed(&mut self, x: &[Vector]) {
        for ((d, a), b) in self.dirty.iter_mut().zip(x).zip(&self.before) {
            *d |= a != b;
        }
    }

    /// The pairs that collide on the way from `m.x0` to `x` (in pair order), skipping pairs
    /// inside one zone and, unless `all`, pairs none of whose vertices moved since the last
    /// call; runs the broad phase again first when the ends moved beyond its slack.
    fn detect(
        &mut self,
        m: &Motion<'_>,
        x: &[Vector],
        zones: Option<&Zones>,
        eps: Real,
    ) -> Vec<(usize, Touch)> {
        let f = features(m, x, self.topology);
        if !self.cand.holds(x) {
            self.cand.update(&f);
            self.all = true;
        }
        // Flat patches the pass has bent since they were skipped are searched.
        if self.cand.verify(&f) {
            self.all = true;
        }
        let (cand, dirty, all) = (&self.cand, &self.dirty, self.all);
        // The pairs to test (in pair order): after the first detection, only those with a
        // vertex that moved, usually few.
        let test: Vec<u32> = (0..cand.pairs.len() as u32)
            .filter(|&k| {
                let p = &cand.pairs[k as usize];
                (all || p.v.iter().any(|&i| dirty[i as usize]))
                    && !zones.is_some_and(|z| z.same(p.v))
            })
            .collect();
        let hits: Vec<(usize, Touch)> = filter_map(test.len(), |j| {
            let k = test[j] as usize;
            let p = &cand.pairs[k];
            let (a, b) = ends(m, x, p);
            time_of_impact(p.kind, a, b, eps).map(|c| (k, c))
        });
        self.dirty.fill(false);
        self.all = false;
        for (k, _) in &hits {
            for i in self.cand.pairs[*k].v {
                self.dirty[i as usize] = true;
            }
        }
        hits
    }
}

impl super::Cloth {
    /// The self-collision pass of a substep of `h` (s), last in it, when
    /// [`ClothParameters::self_collision`](super::ClothParameters::self_collision) is on.
    pub(super) fn resolve_self_collision(&mut self, h: Real, report: &mut SelfCollisionReport) {
        let p = self.params;
        let Some(thickness) = p.self_collision else {
            return;
        };
        let x0 = std::mem::take(&mut self.self_contact.x0);
        let m = Motion {
            x0: &x0,
            rest: &self.rest.rest_positions,
            inv_mass: &self.inv_mass,
            masses: &self.rest.masses,
            triangles: &self.rest.triangles,
            thickness,
            friction: p.contact.material.friction,
            h,
        };
        let (rest, ws, inv_mass) = (&self.rest, &mut self.ws, &self.inv_mass);
        // After the impulses: the strain limit, both ways (a vertex stopped by a collision
        // pushes its neighbours back rather than crushing its springs), on `x = x~ + delta`.
        let relax = |x: &mut [Vector]| {
            if let Some(s) = p.stretch_limit {
                for ((d, xt), x) in ws.delta.iter_mut().zip(&ws.x_tilde).zip(x.iter()) {
                    *d = *x - *xt;
                }
                let passes = super::step::STRAIN_PASSES;
                super::limit::limit_strain(rest, ws, inv_mass, s, Some(s), passes, h);
                for ((x, xt), d) in x.iter_mut().zip(&ws.x_tilde).zip(&ws.delta) {
                    *x = *xt + *d;
                }
            }
        };
        self.self_contact.resolve(
            &m,
            &mut self.state.positions,
            &mut self.state.velocities,
            report,
            relax,
        );
        self.self_contact.x0 = x0;
    }
}
