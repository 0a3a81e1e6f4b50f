//! pliant's rigid bodies ([`ImpulseBody`], [`ShapeMatchBody`]) resting and sliding on rapier
//! bodies at dt 1/60 with default parameters (friction set where a case names it): on a dynamic
//! box, on a stack of two, on ramps (fixed and dynamic), sliding and rolling across a box, and
//! the momentum and energy of a collision with a free rapier box (gravity off).
//!
//! `cargo test --release --test coupling rigid -- --nocapture` prints every case's numbers.

use pliant::mesh::TriMesh;
use pliant::prelude::*;
use pliant::rigid::{ImpulseBody, ImpulseParameters, ShapeMatchBody, ShapeMatchParameters};
use rapier3d::prelude::PhysicsWorld;

const DT: Real = 1.0 / 60.0;
const G: Real = 9.81;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Kind {
    Impulse,
    ShapeMatch,
}

const KINDS: [Kind; 2] = [Kind::Impulse, Kind::ShapeMatch];

/// A pliant body in a world, read back by its centre of mass and velocity.
#[derive(Clone, Copy)]
enum Body {
    Impulse(EffectHandle<ImpulseBody>),
    ShapeMatch(EffectHandle<ShapeMatchBody>),
}

impl Body {
    fn com(&self, w: &World) -> Vector {
        match self {
            Body::Impulse(h) => w.effects[*h].center_of_mass(),
            Body::ShapeMatch(h) => w.effects[*h].center_of_mass(),
        }
    }

    fn linvel(&self, w: &World) -> Vector {
        match self {
            Body::Impulse(h) => w.effects[*h].linvel(),
            Body::ShapeMatch(h) => w.effects[*h].linvel(),
        }
    }

    /// Linear momentum (kg m/s).
    fn momentum(&self, w: &World) -> Vector {
        match self {
            Body::Impulse(h) => w.effects[*h].linvel() * w.effects[*h].mass(),
            Body::ShapeMatch(h) => {
                let b = &w.effects[*h];
                b.velocities().iter().copied().sum::<Vector>()
                    * (b.mass() / b.positions().len() as Real)
            }
        }
    }

    /// Kinetic energy (J).
    fn kinetic(&self, w: &World) -> Real {
        match self {
            Body::Impulse(h) => w.effects[*h].energy(Vector::ZERO),
            Body::ShapeMatch(h) => {
                let b = &w.effects[*h];
                let m = b.mass() / b.positions().len() as Real;
                b.velocities()
                    .iter()
                    .map(|v| 0.5 * m * v.length_squared())
                    .sum()
            }
        }
    }

    fn health(&self, w: &World) -> Health {
        match self {
            Body::Impulse(h) => w.effects[*h].health().clone(),
            Body::ShapeMatch(h) => w.effects[*h].health().clone(),
        }
    }
}

/// What a pliant body is made of.
struct Spec {
    mesh: TriMesh,
    mass: Real,
    pose: Pose,
    linvel: Vector,
    angvel: Vector,
    friction: Option<Real>,
    /// Sleeping off: the body is stepped every frame (resting and creeping tests measure the
    /// coupling's own motion, which a sleeping body would hide).
    awake: bool,
}

impl Spec {
    fn new(mesh: TriMesh, mass: Real, pose: Pose) -> Self {
        Self {
            mesh,
            mass,
            pose,
            linvel: Vector::ZERO,
            angvel: Vector::ZERO,
            friction: None,
            awake: false,
        }
    }

    fn awake(mut self) -> Self {
        self.awake = true;
        self
    }

    fn friction(mut self, mu: Real) -> Self {
        self.friction = Some(mu);
        self
    }

    fn linvel(mut self, v: Vector) -> Self {
        self.linvel = v;
        self
    }

    fn angvel(mut self, w: Vector) -> Self {
        self.angvel = w;
        self
    }
}

fn add(w: &mut World, kind: Kind, spec: Spec) -> Body {
    match kind {
        Kind::Impulse => {
            let mut p = ImpulseParameters::default();
            if spec.awake {
                p.sleep = Sleep::OFF;
            }
            if let Some(mu) = spec.friction {
                p.material.friction = mu;
            }
            let volume = spec.mesh.mass_properties(1.0).expect("closed mesh").volume;
            Body::Impulse(
                w.effects.insert(
                    ImpulseBody::builder(spec.mesh)
                        .density(spec.mass / volume)
                        .pose(spec.pose)
                        .linvel(spec.linvel)
                        .angvel(spec.angvel)
                        .parameters(p)
                        .build()
                        .expect("impulse body"),
                ),
            )
        }
        Kind::ShapeMatch => {
            let mut p = ShapeMatchParameters::default();
            if spec.awake {
                p.sleep = Sleep::OFF;
            }
            if let Some(mu) = spec.friction {
                p.material.friction = mu;
            }
            Body::ShapeMatch(
                w.effects.insert(
                    ShapeMatchBody::builder(spec.mesh)
                        .total_mass(spec.mass)
                        .pose(spec.pose)
                        .linvel(spec.linvel)
                        .angvel(spec.angvel)
                        .parameters(p)
                        .build()
                        .expect("shape-matching body"),
                ),
            )
        }
    }
}

fn cube(half: Real) -> TriMesh {
    TriMesh::cuboid(Vector::splat(half)).expect("cube")
}

/// A fixed ground slab whose top face is y = 0.
fn ground(w: &mut PhysicsWorld) {
    w.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(50.0, 0.5, 50.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
}

/// A dynamic rapier box of half extents `half` and mass `mass`, bottom at `y0`.
fn rapier_box(w: &mut PhysicsWorld, half: Vector, mass: Real, y0: Real) -> RigidBodyHandle {
    let (h, _) = w.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.0, y0 + half.y, 0.0)),
        ColliderBuilder::cuboid(half.x, half.y, half.z).mass(mass),
    );
    h
}

/// Extent of a set of points: the largest coordinate range (m).
#[derive(Default)]
struct Range {
    lo: Option<(Vector, Vector)>,
}

impl Range {
    fn add(&mut self, p: Vector) {
        self.lo = Some(match self.lo {
            None => (p, p),
            Some((a, b)) => (a.min(p), b.max(p)),
        });
    }

    fn extent(&self) -> Real {
        self.lo.map_or(0.0, |(a, b)| (b - a).max_element())
    }
}

struct Resting {
    /// Horizontal offset of the body from the top box's axis at the end (m).
    offset: Real,
    /// Largest coordinate range of the body's centre of mass over the last second (m).
    jitter: Real,
    /// The same for the top rapier box.
    box_jitter: Real,
    /// Height of the body's centre of mass above where it started (m).
    drop: Real,
}

/// A world with the ground and `boxes` rapier boxes of half extents `box_half` (density 1000
/// kg/m³) stacked on it: the world, the top box and a box's mass (kg).
fn stacked_boxes(boxes: usize, box_half: Vector) -> (World, RigidBodyHandle, Real) {
    let mut w = World::new();
    ground(&mut w.physics);
    let box_mass = 1000.0 * 8.0 * box_half.x * box_half.y * box_half.z;
    let mut top = None;
    for i in 0..boxes {
        top = Some(rapier_box(
            &mut w.physics,
            box_half,
            box_mass,
            i as Real * 2.0 * box_half.y,
        ));
    }
    (w, top.expect("at least one box"), box_mass)
}

/// A pliant cube of half size `half` and `ratio` times a box's mass resting on `boxes` stacked
/// rapier boxes of half extents `box_half` (density 1000 kg/m³), for 5 s, the pliant body awake
/// throughout (`Sleep::OFF`; asleep, its jitter would read 0 whatever the coupling does).
fn resting_on_boxes(
    kind: Kind,
    ratio: Real,
    boxes: usize,
    half: Real,
    box_half: Vector,
) -> Resting {
    let (mut w, top, box_mass) = stacked_boxes(boxes, box_half);
    let y0 = boxes as Real * 2.0 * box_half.y + half;
    let body = add(
        &mut w,
        kind,
        Spec::new(
            cube(half),
            ratio * box_mass,
            Pose::from_translation(Vector::new(0.0, y0, 0.0)),
        )
        .awake(),
    );
    let resting = rest_on_stack(&mut w, top, y0, |w| body.com(w));
    assert!(body.health(&w).is_active(), "{kind:?} stopped");
    resting
}

/// Steps `w` for 5 s and measures the body whose centre `at` reads, started at height `y0` on
/// the stack whose top box is `top`: its offset from the box's axis and its sink at the end,
/// and its and the box's jitter over the last second.
fn rest_on_stack(
    w: &mut World,
    top: RigidBodyHandle,
    y0: Real,
    at: impl Fn(&World) -> Vector,
) -> Resting {
    let frames = (5.0 / DT) as usize;
    let last = (1.0 / DT) as usize;
    let (mut r, mut rb) = (Range::default(), Range::default());
    for f in 0..frames {
        w.step();
        if f >= frames - last {
            r.add(at(w));
            rb.add(w.physics.bodies[top].translation());
        }
    }
    let c = at(w);
    let b = w.physics.bodies[top].translation();
    Resting {
        offset: Vector::new(c.x - b.x, 0.0, c.z - b.z).length(),
        jitter: r.extent(),
        box_jitter: rb.extent(),
        drop: y0 - c.y,
    }
}

fn check_resting(name: &str, r: &Resting) -> bool {
    println!(
        "  {name:<44} offset {:7.2} mm  jitter {:7.3} mm  box jitter {:7.3} mm  sink {:6.2} mm",
        r.offset * 1e3,
        r.jitter * 1e3,
        r.box_jitter * 1e3,
        r.drop * 1e3
    );
    r.offset < 0.025 && r.jitter < 2e-3 && r.box_jitter < 2e-3 && r.drop.abs() < 0.01
}

/// Issue 11: `ImpulseBody` and `ShapeMatchBody` at 1 : 1 and 5 : 1 on a rapier box (1 x 0.5 x
/// 1 m, on a fixed ground) and on a stack of two: stay, jitter < 2 mm over the last second of
/// 5 s. "Stay": less than 25 mm from the top box's axis and less than 10 mm below the start.
fn rest_case(kind: Kind, ratio: Real, boxes: usize) {
    let r = resting_on_boxes(kind, ratio, boxes, 0.25, Vector::new(0.5, 0.25, 0.5));
    let name = format!("{kind:?} {ratio}:1 on {boxes} box(es)");
    assert!(
        check_resting(&name, &r),
        "{name}: did not stay (see the numbers above)"
    );
}

#[test]
fn impulse_1_to_1_on_a_box() {
    rest_case(Kind::Impulse, 1.0, 1);
}

#[test]
fn impulse_5_to_1_on_a_box() {
    rest_case(Kind::Impulse, 5.0, 1);
}

#[test]
fn impulse_1_to_1_on_a_stack() {
    rest_case(Kind::Impulse, 1.0, 2);
}

#[test]
fn impulse_5_to_1_on_a_stack() {
    rest_case(Kind::Impulse, 5.0, 2);
}

#[test]
fn shape_match_1_to_1_on_a_box() {
    rest_case(Kind::ShapeMatch, 1.0, 1);
}

#[test]
fn shape_match_5_to_1_on_a_box() {
    rest_case(Kind::ShapeMatch, 5.0, 1);
}

#[test]
fn shape_match_1_to_1_on_a_stack() {
    rest_case(Kind::ShapeMatch, 1.0, 2);
}

/// The case that was walked off the stack: the body's corners hovering at the top box's face
/// dropped in and out of contact, and each drop refunded the corner's stage-1 support as a
/// kick (the top box's angular velocity went from 0.002 to 0.09 rad/s in one frame at 1.0 s and
/// the tilt grew until the body fell, 1006 mm off the axis); with the contact margin
/// (speculative contacts within 2 mm) it stays (measured: 10.9 mm off the axis, jitter 0.38 mm).
#[test]
fn shape_match_5_to_1_on_a_stack() {
    rest_case(Kind::ShapeMatch, 5.0, 2);
}

/// Variants: a small light cube and a large heavy one on a box, on a stack of two and on a stack
/// of three, and a cube ten times a box's mass on one box.
#[test]
fn other_sizes_and_masses_rest_on_boxes() {
    let mut ok = true;
    for kind in KINDS {
        for (half, ratio, stacks) in [
            (0.05, 0.1, &[1, 2, 3][..]),
            (0.1, 0.5, &[1, 2, 3]),
            (0.4, 2.0, &[1, 2, 3]),
            (0.25, 10.0, &[1]),
        ] {
            for &boxes in stacks {
                let r = resting_on_boxes(kind, ratio, boxes, half, Vector::new(0.5, 0.25, 0.5));
                ok &= check_resting(
                    &format!("{kind:?} half {half} m, {ratio}:1 on {boxes} box(es)"),
                    &r,
                );
            }
        }
    }
    assert!(ok, "a body did not stay (see the numbers above)");
}

/// Variant: a cube ten times a box's mass on stacks of two and three boxes. rapier's own 0.5 m
/// box of that mass on the same stacks (measured): 1.4 / 3.0 mm off the axis, jitter 0.001 mm,
/// and it sinks 11.8 / 21.5 mm as the stack's own contacts give (so here the sink is held to
/// rapier's plus 2 mm rather than to 10 mm). With the rapier box free in pliant's solve (the
/// classic `held_supports: false`) the cube walked off the axis: Impulse 66.1 / 80.7 mm,
/// ShapeMatch 73.7 / 121.2 mm (jitter up to 15.7 mm); held (default), measured: Impulse 0.95 /
/// 1.75 mm, ShapeMatch 0.93 / 1.85 mm, jitter <= 0.003 mm (the top box's <= 0.015 mm), sink
/// 10.0 / 19.7 mm.
#[test]
fn ten_to_one_on_stacks() {
    let mut ok = true;
    for kind in KINDS {
        for (boxes, rapier_sink) in [(2, 0.0118), (3, 0.0215)] {
            let r = resting_on_boxes(kind, 10.0, boxes, 0.25, Vector::new(0.5, 0.25, 0.5));
            let name = format!("{kind:?} 10:1 on {boxes} box(es)");
            let sink_ok = r.drop < rapier_sink + 0.002;
            println!(
                "  {name}: sink {:.2} mm (rapier's {:.1} mm + 2 mm allowed; the line below omits it)",
                r.drop * 1e3,
                rapier_sink * 1e3
            );
            ok &= check_resting(&name, &Resting { drop: 0.0, ..r }) && sink_ok;
        }
    }
    assert!(ok, "a body did not stay (see the numbers above)");
}

/// A ramp of `deg` degrees rising along +x: a slab whose top face passes through the origin, its
/// unit normal and downhill direction. `dynamic`: a wedge (a convex hull) of `mass` kg resting on
/// the ground instead of a fixed slab.
fn ramp(w: &mut PhysicsWorld, deg: Real, mu: Real) -> (Vector, Vector) {
    let a = deg.to_radians();
    let n = Vector::new(-a.sin(), a.cos(), 0.0);
    w.insert(
        RigidBodyBuilder::fixed()
            .translation(-n * 0.5)
            .rotation(Vector::new(0.0, 0.0, a)),
        ColliderBuilder::cuboid(20.0, 0.5, 20.0).friction(mu),
    );
    (n, -Vector::new(a.cos(), a.sin(), 0.0))
}

/// What a body on a ramp did: displacement along the ramp (downhill positive) over [0, 2] s and
/// over [0.5, 2.5] s, and its downhill acceleration from the velocities at 0.5 s and 1.5 s.
struct OnRamp {
    creep: Real,
    creep_settled: Real,
    accel: Real,
}

/// Reads a body's centre of mass and velocity.
type Reader = Box<dyn Fn(&World) -> (Vector, Vector)>;

enum RampBody {
    Pliant(Kind),
    Rapier,
}

fn on_ramp(who: RampBody, deg: Real, mu: Real, half: Real, mass: Real) -> OnRamp {
    let mut w = World::new();
    let (n, down) = ramp(&mut w.physics, deg, mu);
    let rot = Rotation::from_axis_angle(Vector::Z, deg.to_radians());
    let start = n * half;
    let read: Reader = match who {
        RampBody::Pliant(kind) => {
            let b = add(
                &mut w,
                kind,
                Spec::new(cube(half), mass, Pose::from_parts(start, rot))
                    .friction(mu)
                    .awake(),
            );
            Box::new(move |w: &World| (b.com(w), b.linvel(w)))
        }
        RampBody::Rapier => {
            let (h, _) = w.physics.insert(
                RigidBodyBuilder::dynamic()
                    .translation(start)
                    .rotation(Vector::new(0.0, 0.0, deg.to_radians())),
                ColliderBuilder::cuboid(half, half, half)
                    .mass(mass)
                    .friction(mu),
            );
            Box::new(move |w: &World| {
                let b = &w.physics.bodies[h];
                (b.center_of_mass(), b.linvel())
            })
        }
    };
    let (mut at_half, mut v_half, mut at_2, mut v_15) = (start, 0.0, start, 0.0);
    for f in 1..=(2.5 / DT) as usize {
        w.step();
        let (x, v) = read(&w);
        let t = f as Real * DT;
        if (t - 0.5).abs() < 1e-4 {
            at_half = x;
            v_half = v.dot(down);
        }
        if (t - 1.5).abs() < 1e-4 {
            v_15 = v.dot(down);
        }
        if (t - 2.0).abs() < 1e-4 {
            at_2 = x;
        }
    }
    let (end, _) = read(&w);
    OnRamp {
        creep: (at_2 - start).dot(down),
        creep_settled: (end - at_half).dot(down),
        accel: v_15 - v_half,
    }
}

/// Issue 11: `ImpulseBody` (and `ShapeMatchBody`) on ramps of 10, 20 and 25 degrees with mu 0.5:
/// creep < 1 mm over 2 s.
#[test]
fn rigid_bodies_hold_on_ramps() {
    println!("0.5 m cube, 125 kg, on fixed ramps, mu 0.5, dt 1/60 (target: creep < 1 mm in 2 s):");
    let mut ok = true;
    for deg in [10.0, 20.0, 25.0] {
        let r = on_ramp(RampBody::Rapier, deg, 0.5, 0.25, 125.0);
        println!(
            "  {deg:>4} deg  rapier box    creep {:8.3} mm  after settling {:8.3} mm",
            r.creep * 1e3,
            r.creep_settled * 1e3
        );
        for kind in KINDS {
            let r = on_ramp(RampBody::Pliant(kind), deg, 0.5, 0.25, 125.0);
            println!(
                "  {deg:>4} deg  {kind:<12?}  creep {:8.3} mm  after settling {:8.3} mm",
                r.creep * 1e3,
                r.creep_settled * 1e3
            );
            ok &= r.creep.abs() < 1e-3 && r.creep_settled.abs() < 1e-3;
        }
    }
    assert!(ok, "a body crept (see the numbers above)");
}

/// Issue 11: at 30 degrees and mu 0.2 the body still slides, within 2 % of g (sin - mu cos) and
/// of rapier's own box.
#[test]
fn rigid_bodies_slide_on_steep_ramps() {
    let (deg, mu): (Real, Real) = (30.0, 0.2);
    let a = deg.to_radians();
    let ideal = G * (a.sin() - mu * a.cos());
    let rapier = on_ramp(RampBody::Rapier, deg, mu, 0.25, 125.0).accel;
    println!(
        "30 deg, mu 0.2: ideal {ideal:.4} m/s²  rapier {rapier:.4} ({:+.2} %)",
        pct(rapier, ideal)
    );
    let mut ok = true;
    for kind in KINDS {
        let got = on_ramp(RampBody::Pliant(kind), deg, mu, 0.25, 125.0).accel;
        println!(
            "  {kind:<12?} {got:.4} m/s²  ({:+.2} % of ideal, {:+.2} % of rapier)",
            pct(got, ideal),
            pct(got, rapier)
        );
        ok &= pct(got, ideal).abs() < 2.0 && pct(got, rapier).abs() < 2.0;
    }
    assert!(ok, "sliding acceleration off (see above)");
}

fn pct(a: Real, b: Real) -> Real {
    100.0 * (a - b) / b
}

/// Variant: a 0.8 m shape-matching cube of twice the mass on a stack of two (fell off, 1013 mm,
/// before the contact margin; 5.1 mm off the axis with it).
#[test]
fn shape_match_large_heavy_cube_on_a_stack() {
    let r = resting_on_boxes(Kind::ShapeMatch, 2.0, 2, 0.4, Vector::new(0.5, 0.25, 0.5));
    assert!(check_resting("ShapeMatch half 0.4 m, 2:1 on 2 box(es)", &r));
}

/// Variant: a cube sliding at 1 m/s across a rapier box of equal mass (mu 0.5 everywhere):
/// stops after Coulomb's distance on the box (within 5 %), stays on top, the box stays put
/// (the ground's friction holds it).
#[test]
fn bodies_slide_across_a_rapier_box() {
    let (v0, mu): (Real, Real) = (1.0, 0.5);
    let ideal = v0 * v0 / (2.0 * mu * G);
    println!(
        "0.5 m cube sliding at 1 m/s on a 3 x 0.5 x 3 m rapier box of equal mass: ideal {:.1} mm",
        ideal * 1e3
    );
    let mut ok = true;
    for kind in KINDS {
        let mut w = World::new();
        ground(&mut w.physics);
        let half = Vector::new(1.5, 0.25, 1.5);
        let b = rapier_box(&mut w.physics, half, 125.0, 0.0);
        let start = Vector::new(-0.5, 0.75, 0.0);
        let body = add(
            &mut w,
            kind,
            Spec::new(cube(0.25), 125.0, Pose::from_translation(start))
                .friction(mu)
                .linvel(Vector::new(v0, 0.0, 0.0)),
        );
        for _ in 0..(2.0 / DT) as usize {
            w.step();
        }
        let c = body.com(&w);
        let bx = w.physics.bodies[b].translation();
        let slid = c.x - start.x - bx.x;
        let speed = body.linvel(&w).length();
        println!(
            "  {kind:<12?} slid {:.1} mm ({:+.2} %), speed {:.4} m/s, height {:+.2} mm, box moved {:.2} mm",
            slid * 1e3,
            pct(slid, ideal),
            speed,
            (c.y - start.y) * 1e3,
            (bx - Vector::new(0.0, 0.25, 0.0)).length() * 1e3
        );
        ok &= pct(slid, ideal).abs() < 5.0 && speed < 0.01 && (c.y - start.y).abs() < 0.005;
    }
    assert!(ok, "see the numbers above");
}

/// Variant: a ball (icosphere r 0.2 m, 162 vertices) rolling at 1 m/s across a rapier box of
/// equal mass: stays on the box and is not launched (height range < 15 mm: the faceted ball
/// bumps over its own facets, and loses speed doing so), keeps rolling forward.
#[test]
fn ball_rolls_across_a_rapier_box() {
    println!("ball r 0.2 m rolling at 1 m/s on a 4 x 0.5 x 4 m rapier box:");
    {
        // rapier's own body with the same faceted shape (the hull of the icosphere's vertices).
        let mut w = World::new();
        ground(&mut w.physics);
        let r = 0.2;
        let mesh = TriMesh::icosphere(r, 2).expect("ball");
        let mass = 1000.0 * mesh.mass_properties(1.0).expect("closed").volume;
        rapier_box(&mut w.physics, Vector::new(2.0, 0.25, 2.0), mass, 0.0);
        let (h, _) = w.physics.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(-1.0, 0.5 + r, 0.0))
                .linvel(Vector::new(1.0, 0.0, 0.0))
                .angvel(Vector::new(0.0, 0.0, -1.0 / r)),
            ColliderBuilder::convex_hull(mesh.positions())
                .expect("hull")
                .density(1000.0),
        );
        let mut hr = Range::default();
        for _ in 0..(2.0 / DT) as usize {
            w.step();
            hr.add(Vector::new(0.0, w.physics.bodies[h].translation().y, 0.0));
        }
        let b = &w.physics.bodies[h];
        println!(
            "  rapier hull   rolled {:.3} m, speed {:.3} m/s, height range {:.2} mm",
            b.translation().x + 1.0,
            b.linvel().length(),
            hr.extent() * 1e3
        );
    }
    let mut ok = true;
    for kind in KINDS {
        let mut w = World::new();
        ground(&mut w.physics);
        let r = 0.2;
        let mesh = TriMesh::icosphere(r, 2).expect("ball");
        let mass = 1000.0 * mesh.mass_properties(1.0).expect("closed").volume;
        let b = rapier_box(&mut w.physics, Vector::new(2.0, 0.25, 2.0), mass, 0.0);
        let start = Vector::new(-1.0, 0.5 + r, 0.0);
        let body = add(
            &mut w,
            kind,
            Spec::new(mesh, mass, Pose::from_translation(start))
                .linvel(Vector::new(1.0, 0.0, 0.0))
                .angvel(Vector::new(0.0, 0.0, -1.0 / r)),
        );
        let mut hr = Range::default();
        for _ in 0..(2.0 / DT) as usize {
            w.step();
            hr.add(Vector::new(0.0, body.com(&w).y, 0.0));
        }
        let c = body.com(&w);
        let bx = w.physics.bodies[b].translation();
        println!(
            "  {kind:<12?} rolled {:.3} m, speed {:.3} m/s, height range {:.2} mm, box moved {:.2} mm",
            c.x - start.x,
            body.linvel(&w).length(),
            hr.extent() * 1e3,
            (bx - Vector::new(0.0, 0.25, 0.0)).length() * 1e3
        );
        ok &= hr.extent() < 0.015 && c.x - start.x > 0.5 && body.health(&w).is_active();
    }
    assert!(ok, "see the numbers above");
}

/// Variant: the ramp is a dynamic rapier body, a 20 degree wedge of 500 kg resting on the
/// ground, mu 0.5: the cube creeps < 1 mm on it over 2 s and the wedge stays put.
#[test]
fn bodies_hold_on_a_dynamic_wedge() {
    let deg: Real = 20.0;
    let a = deg.to_radians();
    let (len, width) = (2.0, 1.0);
    let h = len * a.tan();
    println!("0.5 m cube, 125 kg, on a dynamic 20 deg wedge of 500 kg, mu 0.5:");
    let mut ok = true;
    for kind in KINDS {
        let mut w = World::new();
        ground(&mut w.physics);
        let pts = vec![
            Vector::new(0.0, 0.0, -width),
            Vector::new(len, 0.0, -width),
            Vector::new(len, h, -width),
            Vector::new(0.0, 0.0, width),
            Vector::new(len, 0.0, width),
            Vector::new(len, h, width),
        ];
        let volume = 0.5 * len * h * 2.0 * width;
        let (wedge, _) = w.physics.insert(
            RigidBodyBuilder::dynamic(),
            ColliderBuilder::convex_hull(&pts)
                .expect("wedge")
                .density(500.0 / volume)
                .friction(0.5),
        );
        let n = Vector::new(-a.sin(), a.cos(), 0.0);
        let down = -Vector::new(a.cos(), a.sin(), 0.0);
        let foot = Vector::new(1.2, 1.2 * a.tan(), 0.0);
        let start = foot + n * 0.25;
        let body = add(
            &mut w,
            kind,
            Spec::new(
                cube(0.25),
                125.0,
                Pose::from_parts(start, Rotation::from_axis_angle(Vector::Z, a)),
            )
            .friction(0.5),
        );
        let w0 = w.physics.bodies[wedge].translation();
        for _ in 0..(2.0 / DT) as usize {
            w.step();
        }
        let moved = w.physics.bodies[wedge].translation() - w0;
        let creep = (body.com(&w) - start - moved).dot(down);
        println!(
            "  {kind:<12?} creep {:.3} mm, wedge moved {:.3} mm",
            creep * 1e3,
            moved.length() * 1e3
        );
        ok &= creep.abs() < 1e-3 && moved.length() < 1e-3;
    }
    assert!(ok, "see the numbers above");
}

/// Design rules, gravity off: a pliant cube thrown at a free rapier box (head-on, and off-centre
/// and spinning, with restitution 0 and 0.5): linear momentum balances to 1e-6 relative, and the
/// kinetic energy never rises.
#[test]
fn collision_with_a_free_box_balances_momentum_and_loses_energy() {
    println!("gravity off, 0.5 m cube (125 kg) thrown at 2 m/s at a free 1 m rapier box (250 kg):");
    let mut ok = true;
    for kind in KINDS {
        for (offset, spin, e) in [
            (0.0, 0.0, 0.0),
            (0.0, 0.0, 0.5),
            (0.3, 3.0, 0.0),
            (0.3, 3.0, 0.5),
        ] {
            let mut w = World::new();
            w.physics.gravity = Vector::ZERO;
            let (b, _) = w.physics.insert(
                RigidBodyBuilder::dynamic().translation(Vector::new(1.0, 0.0, 0.0)),
                ColliderBuilder::cuboid(0.5, 0.5, 0.5)
                    .mass(250.0)
                    .restitution(e),
            );
            let mut spec = Spec::new(
                cube(0.25),
                125.0,
                Pose::from_translation(Vector::new(-0.1, offset, 0.0)),
            )
            .linvel(Vector::new(2.0, 0.0, 0.0))
            .angvel(Vector::new(0.0, spin, spin));
            spec.friction = Some(0.5);
            let body = match kind {
                Kind::Impulse => {
                    let mut p = ImpulseParameters::default();
                    p.material.restitution = e;
                    p.material.friction = 0.5;
                    // Momentum to 1e-6: a body left at rest would fall asleep and have its
                    // last micro-velocity zeroed, as rapier's bodies do.
                    p.sleep = Sleep::OFF;
                    let volume = 0.125;
                    Body::Impulse(
                        w.effects.insert(
                            ImpulseBody::builder(spec.mesh)
                                .density(spec.mass / volume)
                                .pose(spec.pose)
                                .linvel(spec.linvel)
                                .angvel(spec.angvel)
                                .parameters(p)
                                .build()
                                .expect("impulse body"),
                        ),
                    )
                }
                Kind::ShapeMatch => {
                    let mut p = ShapeMatchParameters::default();
                    p.material.restitution = e;
                    p.material.friction = 0.5;
                    p.sleep = Sleep::OFF;
                    Body::ShapeMatch(
                        w.effects.insert(
                            ShapeMatchBody::builder(spec.mesh)
                                .total_mass(spec.mass)
                                .pose(spec.pose)
                                .linvel(spec.linvel)
                                .angvel(spec.angvel)
                                .parameters(p)
                                .build()
                                .expect("shape-matching body"),
                        ),
                    )
                }
            };
            let momentum = |w: &World| body.momentum(w) + w.physics.bodies[b].linvel() * 250.0;
            let energy = |w: &World| {
                let rb = &w.physics.bodies[b];
                let inertia = 250.0 / 6.0;
                body.kinetic(w)
                    + 0.5 * 250.0 * rb.linvel().length_squared()
                    + 0.5 * inertia * rb.angvel().length_squared()
            };
            let (p0, e0) = (momentum(&w), energy(&w));
            let mut e_max: Real = e0;
            for _ in 0..60 {
                w.step();
                e_max = e_max.max(energy(&w));
            }
            let (p1, e1) = (momentum(&w), energy(&w));
            let rel = (p1 - p0).length() / p0.length();
            let box_speed = w.physics.bodies[b].linvel().x;
            println!(
                "  {kind:<12?} offset {offset} spin {spin} e {e}: momentum error {rel:.1e}, energy {e0:.2} -> {e1:.2} J (max {e_max:.2}), box {box_speed:.3} m/s, body {:.3} m/s",
                body.linvel(&w).x
            );
            ok &= rel < 1e-6 && e_max <= e0 * (1.0 + 1e-5) && box_speed > 0.1;
        }
    }
    assert!(ok, "see the numbers above");
}

/// rapier's own cube of half size `half` and `ratio` times a box's mass on `boxes` stacked boxes,
/// as [`resting_on_boxes`] measures a pliant one.
fn rapier_on_boxes(ratio: Real, boxes: usize, half: Real, box_half: Vector) -> Resting {
    let (mut w, top, box_mass) = stacked_boxes(boxes, box_half);
    let y0 = boxes as Real * 2.0 * box_half.y + half;
    let (h, _) = w.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.0, y0, 0.0)),
        ColliderBuilder::cuboid(half, half, half).mass(ratio * box_mass),
    );
    rest_on_stack(&mut w, top, y0, |w| w.physics.bodies[h].translation())
}

/// A cube twenty times a box's mass on `boxes` stacked boxes, with rapier's own box of that
/// mass: whether each kind stays (the thresholds of [`check_resting`], the sink held to
/// rapier's own box on the same stack plus 2 mm).
fn twenty_to_one(boxes: usize) -> bool {
    let box_half = Vector::new(0.5, 0.25, 0.5);
    let rapier = rapier_on_boxes(20.0, boxes, 0.25, box_half);
    check_resting(&format!("rapier box 20:1 on {boxes} box(es)"), &rapier);
    let mut ok = true;
    for kind in KINDS {
        let r = resting_on_boxes(kind, 20.0, boxes, 0.25, box_half);
        let name = format!("{kind:?} 20:1 on {boxes} box(es)");
        let sink_ok = r.drop < rapier.drop.max(0.0) + 0.002;
        ok &= check_resting(&name, &Resting { drop: 0.0, ..r }) && sink_ok;
        println!(
            "    sink {:.2} mm (rapier's {:.2} mm + 2 mm allowed)",
            r.drop * 1e3,
            rapier.drop * 1e3
        );
    }
    ok
}

/// Variant: a cube twenty times a box's mass on one box and on stacks of two and three stays
/// (measured: Impulse 0.36 / 1.22 / 2.93 mm off the axis, ShapeMatch 0.35 / 1.80 / 3.18 mm,
/// jitter <= 0.008 mm, the top box's <= 0.044 mm, sink 2.1 / 19.0 / 36.7 mm; rapier's own box
/// 0.4 / 1.4 / 0.7 mm, sink 5.2 / 21.2 / 38.6 mm; with the box free in pliant's solve,
/// `held_supports: false`: 55 / 49 mm on one box, and both fell off the stacks).
#[test]
fn twenty_to_one_on_boxes() {
    let ok = twenty_to_one(1) & twenty_to_one(2) & twenty_to_one(3);
    assert!(ok, "a body did not stay (see the numbers above)");
}

/// What a cube sliding on a stack did.
struct SlidOn {
    /// How far it slid relative to the top box (m).
    slid: Real,
    /// Its speed at the end (m/s).
    speed: Real,
    /// Its centre's height above the top box's top face at the end, less its half size (m).
    height: Real,
    /// How far the top box moved (m).
    box_moved: Real,
}

/// A cube of half size 0.25 m and ten times a box's mass set down on the top box of a stack of
/// two 1 x 0.5 x 1 m boxes 0.3 m off its axis, sliding at `v0` m/s towards the axis (mu 0.5
/// everywhere); 3 s. `None`: rapier's own box of that mass.
fn slide_on_stack(kind: Option<Kind>, v0: Real) -> SlidOn {
    let mut w = World::new();
    ground(&mut w.physics);
    let box_half = Vector::new(0.5, 0.25, 0.5);
    let box_mass = 1000.0 * 8.0 * box_half.x * box_half.y * box_half.z;
    let mut top = None;
    for i in 0..2 {
        top = Some(rapier_box(
            &mut w.physics,
            box_half,
            box_mass,
            i as Real * 2.0 * box_half.y,
        ));
    }
    let top = top.expect("two boxes");
    let start = Vector::new(-0.3, 1.0 + 0.25, 0.0);
    let mass = 10.0 * box_mass;
    let read: Reader = match kind {
        Some(kind) => {
            let b = add(
                &mut w,
                kind,
                Spec::new(cube(0.25), mass, Pose::from_translation(start))
                    .friction(0.5)
                    .linvel(Vector::new(v0, 0.0, 0.0)),
            );
            Box::new(move |w: &World| (b.com(w), b.linvel(w)))
        }
        None => {
            let (h, _) = w.physics.insert(
                RigidBodyBuilder::dynamic()
                    .translation(start)
                    .linvel(Vector::new(v0, 0.0, 0.0)),
                ColliderBuilder::cuboid(0.25, 0.25, 0.25)
                    .mass(mass)
                    .friction(0.5),
            );
            Box::new(move |w: &World| {
                let b = &w.physics.bodies[h];
                (b.center_of_mass(), b.linvel())
            })
        }
    };
    let b0 = w.physics.bodies[top].translation();
    for _ in 0..(3.0 / DT) as usize {
        w.step();
    }
    let (c, v) = read(&w);
    let b = w.physics.bodies[top].translation();
    SlidOn {
        slid: (c.x - b.x) - (start.x - b0.x),
        speed: v.length(),
        height: c.y - (b.y + box_half.y) - 0.25,
        box_moved: (b - b0).length(),
    }
}

/// Variant: a cube ten times a box's mass sliding at 1 m/s across the top box of a stack of two
/// (mu 0.5: Coulomb's distance 102 mm; its drag, 0.5 of its weight, is 10/11 of what the
/// friction under the top box can hold): it stops on the top box (speed < 0.01 m/s, within 10
/// mm of its face) after Coulomb's distance within 10 %, and the top box moves no more than
/// under rapier's own box of that mass plus 5 mm.
#[test]
#[ignore = "fails: both fall off the stack (the top box moved: Impulse 1119.6 mm, ShapeMatch 176.0 mm; \
            rapier's own box slides 93.0 mm and the top box moves 10.3 mm): the cube sinks into the top box \
            from the first frames and the top box is kicked sideways (with the load blend at 1/2: \
            -0.23 m/s down after 3 frames, the top box at 0.9 m/s at frame 3); they fell off with the \
            box free in the solve too"]
fn ten_to_one_slides_on_a_stack() {
    let v0: Real = 1.0;
    let ideal = v0 * v0 / (2.0 * 0.5 * G);
    let rapier = slide_on_stack(None, v0);
    let show = |name: &str, r: &SlidOn| {
        println!(
            "  {name:<12} slid {:.1} mm ({:+.1} %), speed {:.4} m/s, height {:+.2} mm, top box moved {:.2} mm",
            r.slid * 1e3,
            pct(r.slid, ideal),
            r.speed,
            r.height * 1e3,
            r.box_moved * 1e3
        )
    };
    println!(
        "10:1 cube sliding at {v0} m/s on a stack of two boxes (ideal {:.1} mm):",
        ideal * 1e3
    );
    show("rapier box", &rapier);
    let mut ok = true;
    for kind in KINDS {
        let r = slide_on_stack(Some(kind), v0);
        show(&format!("{kind:?}"), &r);
        ok &= r.speed < 0.01
            && r.height.abs() < 0.01
            && pct(r.slid, ideal).abs() < 10.0
            && r.box_moved < rapier.box_moved + 0.005;
    }
    assert!(ok, "see the numbers above");
}
