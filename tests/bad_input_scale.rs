//! Small bodies: the rigid solvers' penetration slop scales with the body (at most 1 % of its
//! size, `pliant::validate::SLOP_FRACTION`), so a millimetre body rests on the ground instead of
//! inside it (a body smaller than `MIN_BODY_SIZE` is a typed build error:
//! `tests/bad_input_bounds.rs`).

use pliant::mesh::TriMesh;
use pliant::prelude::*;
use pliant::rigid::{ImpulseBody, ShapeMatchBody};
use pliant::validate::{MIN_BODY_SIZE, SLOP_FRACTION};

/// How deep (m) the lowest vertex of a cube of edge `edge` rests below the ground after two
/// seconds, and its largest speed over the last half second, for each rigid solver.
fn resting(edge: Real, shape_match: bool) -> (Real, Real) {
    let mut w = World::new();
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(1.0, 0.5, 1.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
    let mesh = TriMesh::cuboid(Vector::splat(edge / 2.0)).unwrap();
    let pose = Pose::from_translation(Vector::new(0.0, edge, 0.0));
    // The lowest vertex's height and the speed, read from the world.
    type Probe = Box<dyn Fn(&World) -> (Real, Real)>;
    let lowest: Probe = if shape_match {
        let h = w
            .effects
            .insert(ShapeMatchBody::builder(mesh).pose(pose).build().unwrap());
        Box::new(move |w: &World| {
            let b = &w.effects[h];
            let y = b.positions().iter().map(|p| p.y).fold(Real::MAX, Real::min);
            (y, b.linvel().length())
        })
    } else {
        let h = w
            .effects
            .insert(ImpulseBody::builder(mesh).pose(pose).build().unwrap());
        Box::new(move |w: &World| {
            let b = &w.effects[h];
            let y = b
                .world_vertices()
                .iter()
                .map(|p| p.y)
                .fold(Real::MAX, Real::min);
            (y, b.linvel().length())
        })
    };
    let mut speed: Real = 0.0;
    for frame in 0..120 {
        w.step();
        let (y, v) = lowest(&w);
        assert!(y.is_finite() && v.is_finite(), "frame {frame}: {y} {v}");
        if frame >= 90 {
            speed = speed.max(v);
        }
    }
    (-lowest(&w).0, speed)
}

/// A cube of 1 mm (and of 2 MIN_BODY_SIZE, 1 cm, 1 m) rests with its lowest vertex at most
/// the slop, `SLOP_FRACTION` (1 %) of its diagonal (1.73 % of its edge), below the ground (the
/// old fixed 1 mm slop left a 1 mm body 0.075 mm, 7.5 % of its edge, inside), and at rest
/// (below 1 % of its edge per second, plus 0.1 mm/s).
#[test]
fn small_bodies_rest_on_the_ground_not_inside_it() {
    for shape_match in [false, true] {
        for edge in [2.0 * MIN_BODY_SIZE, 1.0e-3, 1.0e-2, 1.0] {
            let (depth, speed) = resting(edge, shape_match);
            let who = if shape_match {
                "ShapeMatchBody"
            } else {
                "ImpulseBody"
            };
            println!(
                "{who} edge {edge} m: rests {depth:.3e} m inside ({:.2} % of its edge), \
                 speed {speed:.2e} m/s over the last 0.5 s",
                100.0 * depth / edge
            );
            assert!(
                depth <= 1.01 * SLOP_FRACTION * edge * 3.0_f32.sqrt() && depth >= -0.01 * edge,
                "{who} {edge}: {depth}"
            );
            assert!(speed <= 0.01 * edge + 1.0e-4, "{who} {edge}: {speed}");
        }
    }
}
