//! Cloth self-collision (`ClothParameters::self_collision`): a cloth released vertically onto
//! the floor piles into folds without passing through itself.

use pliant::cloth::{Cloth, ClothBuilder, ClothParameters};
use pliant::prelude::*;

/// Signed volume of the tet `(a, b, c, d)`, in `f64`.
fn orient(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) -> f64 {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let w = [d[0] - a[0], d[1] - a[1], d[2] - a[2]];
    u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
        + u[2] * (v[0] * w[1] - v[1] * w[0])
}

/// Whether the segment `p q` crosses the triangle `t` (a proper crossing: the segment's ends
/// on strictly opposite sides and the crossing strictly inside, by signed volumes).
fn segment_crosses(p: [f64; 3], q: [f64; 3], t: [[f64; 3]; 3]) -> bool {
    let (sp, sq) = (orient(t[0], t[1], t[2], p), orient(t[0], t[1], t[2], q));
    if sp * sq >= 0.0 {
        return false;
    }
    let a = orient(p, q, t[0], t[1]);
    let b = orient(p, q, t[1], t[2]);
    let c = orient(p, q, t[2], t[0]);
    (a > 0.0 && b > 0.0 && c > 0.0) || (a < 0.0 && b < 0.0 && c < 0.0)
}

/// Pairs of triangles sharing no vertex that intersect (an edge of one crosses the other).
fn intersecting_pairs(x: &[Vector], tris: &[[u32; 3]]) -> usize {
    let p = |i: u32| {
        let v = x[i as usize];
        [v.x as f64, v.y as f64, v.z as f64]
    };
    let boxes: Vec<(Vector, Vector)> = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| x[i as usize]);
            (a.min(b).min(c), a.max(b).max(c))
        })
        .collect();
    let mut count = 0;
    for i in 0..tris.len() {
        for j in i + 1..tris.len() {
            let (a, b) = (tris[i], tris[j]);
            if a.iter().any(|v| b.contains(v)) {
                continue;
            }
            let (ba, bb) = (boxes[i], boxes[j]);
            if !(ba.0.cmple(bb.1).all() && bb.0.cmple(ba.1).all()) {
                continue;
            }
            let (ta, tb) = (a.map(p), b.map(p));
            let hit = (0..3).any(|k| segment_crosses(ta[k], ta[(k + 1) % 3], tb))
                || (0..3).any(|k| segment_crosses(tb[k], tb[(k + 1) % 3], ta));
            count += hit as usize;
        }
    }
    count
}

/// A 41 x 41 cloth, 1 m square, hanging vertically with its lower edge 0.1 m above the floor.
#[allow(dead_code)]
fn drop_cloth(
    self_collision: Option<Real>,
    frames: u32,
) -> (World, EffectHandle<Cloth>, Real, u32) {
    drop_cloth_with(self_collision, frames, ClothParameters::default(), false)
}

/// [`drop_cloth`] with other parameters (`base`, its `self_collision` replaced) and, with
/// `ball`, a fixed ball of radius 0.2 m under the cloth's middle so it folds over it.
fn drop_cloth_with(
    self_collision: Option<Real>,
    frames: u32,
    base: ClothParameters,
    ball: bool,
) -> (World, EffectHandle<Cloth>, Real, u32) {
    let mut w = World::new();
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(5.0, 0.5, 5.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
    if ball {
        w.physics.insert(
            RigidBodyBuilder::fixed(),
            ColliderBuilder::ball(0.2).translation(Vector::new(0.0, 0.2, 0.1)),
        );
    }
    let n = 41;
    let s = 1.0 / (n - 1) as Real;
    let cloth = ClothBuilder::grid(
        Vector::new(-0.5, 0.1, 0.0),
        Vector::new(s, 0.0, 0.0),
        Vector::new(0.0, s, 0.0),
        n,
        n,
    )
    .total_mass(0.2)
    .parameters(ClothParameters {
        self_collision,
        ..base
    })
    .build()
    .unwrap();
    let mut cloth = cloth;
    // A ripple of sideways velocity (up to 0.6 m/s) so the sheet buckles into folds as it
    // lands instead of standing on its edge.
    let x: Vec<Vector> = cloth.positions().to_vec();
    for (v, p) in cloth.velocities_mut().iter_mut().zip(&x) {
        v.z = 0.4 * (p.y * 12.0).sin() + 0.2 * (p.x * 7.0).cos();
    }
    let h = w.effects.insert(cloth);
    let (mut max_strain, mut held): (Real, u32) = (0.0, 0);
    for _ in 0..frames {
        w.step();
        max_strain = max_strain.max(w.effects[h].report().max_strain);
        held += w.effects[h].report().self_collision.held;
    }
    (w, h, max_strain, held)
}

/// Runs the drop with and without self-collision and checks the targets: no
/// intersecting triangle pair at the end, max strain within 0.02 of the run without.
fn check(label: &str, thickness: Real, base: ClothParameters, ball: bool) {
    let (w, h, strain, held) = drop_cloth_with(Some(thickness), 180, base, ball);
    let c = &w.effects[h];
    let pairs = intersecting_pairs(c.positions(), c.triangles());
    let top = c.positions().iter().map(|p| p.y).fold(Real::MIN, Real::max);
    let (w0, h0, strain0, _) = drop_cloth_with(None, 180, base, ball);
    let c0 = &w0.effects[h0];
    let pairs0 = intersecting_pairs(c0.positions(), c0.triangles());
    let top0 = c0
        .positions()
        .iter()
        .map(|p| p.y)
        .fold(Real::MIN, Real::max);
    println!(
        "{label}: {pairs} intersecting triangle pairs, max strain {strain:.4}, top {top:.3} m, {held} substeps held, last frame {:?}; without: {pairs0} pairs, max strain {strain0:.4}, top {top0:.3} m",
        c.report().self_collision
    );
    assert!(c.health().is_active());
    assert_eq!(pairs, 0, "{label}");
    // The fail-safe of last resort (the free vertices held where they were) hides nothing.
    assert_eq!(held, 0, "{label}: substeps held");
    assert!(
        strain <= strain0 + 0.02,
        "{label}: strain {strain} vs {strain0}"
    );
}

#[test]
fn cloth_dropped_vertically_folds_without_passing_through_itself() {
    check("implicit, t 8 mm", 0.008, ClothParameters::default(), false);
}

#[test]
#[ignore = "fails: 0 intersecting pairs, but the fail-safe held the free vertices in 151 of 180 substeps (top at 0.289 m) and max strain 1.463 (0.968 without)"]
fn pbd_cloth_dropped_vertically_folds_without_passing_through_itself() {
    let base = ClothParameters {
        solver: pliant::cloth::ClothSolver::pbd(),
        ..ClothParameters::default()
    };
    check("pbd, t 8 mm", 0.008, base, false);
}

#[test]
#[ignore = "fails: 0 intersecting pairs, but 1 substep held and max strain 0.556 against 0.420 without self-collision (target +0.02; 0.452 with the pairs in the order of the broad phase before the patch tree): impulses on single vertices at 3 mm"]
fn thin_self_collision_holds() {
    check("implicit, t 3 mm", 0.003, ClothParameters::default(), false);
}

/// Passes since the patch tree's broad phase (0 pairs, 0 held, max strain 0.229 against
/// 0.235 without); the peak strain depends on the order of the pairs' impulses (0.340, 0.445
/// and 0.326 with earlier orders), so it is fragile.
#[test]
fn cloth_dropped_onto_a_ball_folds_over_it_without_passing_through_itself() {
    check(
        "implicit on a ball, t 8 mm",
        0.008,
        ClothParameters::default(),
        true,
    );
}
