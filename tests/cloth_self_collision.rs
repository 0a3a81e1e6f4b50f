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

/// A 41 x 41 cloth, 1 m square, hanging vertically with its lower edge `y0` above the floor.
fn drop_cloth(self_collision: Option<Real>, frames: u32) -> (World, EffectHandle<Cloth>, Real) {
    let mut w = World::new();
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(5.0, 0.5, 5.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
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
        ..ClothParameters::default()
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
    let mut max_strain: Real = 0.0;
    for _ in 0..frames {
        w.step();
        max_strain = max_strain.max(w.effects[h].report().max_strain);
    }
    (w, h, max_strain)
}

#[test]
#[ignore = "fails: 1238 intersecting triangle pairs after 3 s (1960 without self-collision), max strain 0.172 against 0.043 without: vertex-triangle contacts alone (no edge-edge yet) do not keep sharp folds apart and the pushes fight the bending"]
fn cloth_dropped_vertically_folds_without_passing_through_itself() {
    let (w, h, strain) = drop_cloth(Some(0.008), 180);
    let c = &w.effects[h];
    let pairs = intersecting_pairs(c.positions(), c.triangles());
    let top = c.positions().iter().map(|p| p.y).fold(Real::MIN, Real::max);
    let (w0, h0, strain0) = drop_cloth(None, 180);
    let c0 = &w0.effects[h0];
    let pairs0 = intersecting_pairs(c0.positions(), c0.triangles());
    println!(
        "self-collision: {pairs} intersecting triangle pairs, max strain {strain:.4}, pile top {top:.3} m, {:?}; without: {pairs0} pairs, max strain {strain0:.4}",
        w.effects.surface_contacts()
    );
    assert!(c.health().is_active());
    assert_eq!(pairs, 0);
    assert!(strain <= strain0 + 0.02, "strain {strain} vs {strain0}");
}
