//! The classic rigid "angry bunny" scene on rapier colliders: a body is thrown at
//! v = (5, 2, 0) m/s from (0, 0.6, 0), turned 80 degrees about x, against a floor (y = 0.01) and a
//! wall (x = 2, facing -x), restitution 0.5, friction 0.3, the classic damping.
//!
//! pliant simulates it (as an impulse-method body or a rigid shape-matching body); beside it, a
//! rapier rigid body with the same mass, inertia and materials runs the same throw 1.2 m further
//! along z, as a cross-check. The example writes a mesh sequence, PNG frames and a GIF, and
//! prints where the two bodies came to rest.
//!
//! The body is the Stanford bunny (`assets/bunny.obj`, 1839 vertices, 3674 triangles, closed,
//! scaled to 0.39 m tall), from the Stanford 3D Scanning Repository
//! (<http://graphics.stanford.edu/data/3Dscanrep/>), by way of the npm package `bunny`;
//! `assets/bunny_to_obj.js` made the OBJ.
//!
//! ```text
//! cargo run --release --example angry_bunny -- [--method impulse|shape-matching]
//!     [--mesh FILE.obj] [--seconds 5] [--out out/angry_bunny]
//! ```

use std::path::PathBuf;
use std::time::Duration;

use pliant::collision::ContactMaterial;
use pliant::export::{Camera, Frame, PreviewSettings, SceneRecorder, SceneRecorderOptions};
use pliant::mesh::TriMesh;
use pliant::prelude::*;

#[path = "common/mod.rs"]
mod common;
use pliant::rigid::{ImpulseBody, ImpulseParameters, ShapeMatchBody, ShapeMatchParameters};
use rapier3d::prelude::{Group, InteractionTestMode, SharedShape};

const HELP: &str = "\
angry_bunny: the classic rigid throw against a floor and a wall, pliant beside rapier

USAGE: cargo run --release --example angry_bunny -- [OPTIONS]

OPTIONS:
  --method impulse|shape-matching   pliant's method (default impulse)
  --mesh FILE.obj                   closed mesh to throw (default: assets/bunny.obj)
  --seconds S                       simulated time (default 5)
  --out DIR                         output folder (default out/angry_bunny)
  -h, --help                        this text
";

#[derive(Clone, Copy, PartialEq)]
enum Method {
    Impulse,
    ShapeMatching,
}

/// The Stanford bunny shipped with the crate.
const BUNNY: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/bunny.obj");

struct Args {
    method: Method,
    mesh: PathBuf,
    seconds: Real,
    out: PathBuf,
}

fn parse_args() -> Args {
    let mut cli = common::Cli::new(HELP);
    let method = match cli
        .choice("--method", &["impulse", "shape-matching"])
        .as_deref()
    {
        Some("shape-matching") => Method::ShapeMatching,
        _ => Method::Impulse,
    };
    let args = Args {
        method,
        mesh: cli.opt("--mesh").unwrap_or_else(|| PathBuf::from(BUNNY)),
        seconds: cli.seconds(5.0),
        out: cli.out("angry_bunny"),
    };
    cli.finish();
    args
}

const RESTITUTION: Real = 0.5;
const FRICTION: Real = 0.3;
/// The classic per-step decays 0.999 and 0.98 at dt = 0.015 s, as damping rates (1/s).
const LINEAR_DAMPING: Real = 0.0667;
const ANGULAR_DAMPING: Real = 1.36;
const TWIN_OFFSET: Vector = Vector::new(0.0, 0.0, 1.2);

fn main() {
    let args = parse_args();
    common::run(|| run(&args));
}

fn run(args: &Args) -> Result<(), pliant::PliantError> {
    let mesh = TriMesh::load_obj(&args.mesh)?;
    // Centre the mesh on its centre of mass so the classic start pose places the body.
    let mp = mesh.mass_properties(1000.0)?;
    let mesh = mesh.translated(-mp.center_of_mass);
    let mp = mesh.mass_properties(1000.0)?;

    let mut world = World::new();
    world.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.01, 0.0)),
        ColliderBuilder::new(SharedShape::halfspace(Vector::Y))
            .restitution(RESTITUTION)
            .friction(FRICTION),
    );
    world.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(2.0, 0.0, 0.0)),
        ColliderBuilder::new(SharedShape::halfspace(-Vector::X))
            .restitution(RESTITUTION)
            .friction(FRICTION),
    );

    let start = Pose::from_parts(
        Vector::new(0.0, 0.6, 0.0),
        Rotation::from_axis_angle(Vector::X, 80f32.to_radians()),
    );
    let v0 = Vector::new(5.0, 2.0, 0.0);
    let material = ContactMaterial {
        restitution: RESTITUTION,
        friction: FRICTION,
        ..Default::default()
    };
    // pliant's body collides with group 1 only: the rapier twin lives in group 2.
    let groups = InteractionGroups::new(Group::GROUP_1, Group::GROUP_1, InteractionTestMode::And);

    // The rapier twin: the same mass properties, a convex decomposition of the mesh.
    let twin_collider = ColliderBuilder::convex_decomposition(mesh.positions(), mesh.triangles())
        .mass_properties(mp.to_rapier())
        .restitution(RESTITUTION)
        .friction(FRICTION)
        .collision_groups(InteractionGroups::new(
            Group::GROUP_2,
            Group::ALL,
            InteractionTestMode::And,
        ));
    let (twin, _) = world.physics.insert(
        RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(
                start.translation + TWIN_OFFSET,
                start.rotation,
            ))
            .linvel(v0)
            .linear_damping(LINEAR_DAMPING)
            .angular_damping(ANGULAR_DAMPING),
        twin_collider,
    );

    enum Handle {
        Impulse(EffectHandle<ImpulseBody>),
        Shape(EffectHandle<ShapeMatchBody>),
    }
    let handle = match args.method {
        Method::Impulse => Handle::Impulse(
            world.effects.insert(
                ImpulseBody::builder(mesh.clone())
                    .density(1000.0)
                    .pose(start)
                    .linvel(v0)
                    .parameters(ImpulseParameters {
                        material,
                        linear_damping: LINEAR_DAMPING,
                        angular_damping: ANGULAR_DAMPING,
                        groups,
                        ..ImpulseParameters::classic()
                    })
                    .build()?,
            ),
        ),
        Method::ShapeMatching => Handle::Shape(
            world.effects.insert(
                ShapeMatchBody::builder(mesh.clone())
                    .total_mass(mp.mass)
                    .pose(start)
                    .linvel(v0)
                    .parameters(ShapeMatchParameters {
                        material,
                        linear_damping: LINEAR_DAMPING,
                        groups,
                        ..ShapeMatchParameters::classic()
                    })
                    .build()?,
            ),
        ),
    };
    let com = |w: &World| match &handle {
        Handle::Impulse(h) => w.effects[*h].state().center_of_mass,
        Handle::Shape(h) => w.effects[*h].center_of_mass(),
    };
    let rotation = |w: &World| match &handle {
        Handle::Impulse(h) => w.effects[*h].state().rotation,
        // Shape matching reports the rotation since the start pose.
        Handle::Shape(h) => w.effects[*h].rotation() * start.rotation,
    };

    // A fixed view of the throw from the open side, the wall at the back; the grid just above
    // the floor plane (y = 0.01) so it shows on it.
    let options = SceneRecorderOptions {
        preview: PreviewSettings {
            camera: Camera::fit_from(
                Vector::new(-0.6, 0.0, -0.6),
                Vector::new(2.0, 1.0, 1.8),
                Vector::new(-0.5, 0.55, 1.0),
                40.0,
                1.6,
            ),
            grid_y: 0.012,
            grid_spacing: 0.25,
            ..Default::default()
        },
        fit_camera: false,
        ..Default::default()
    };
    let mut recorder = SceneRecorder::new(&args.out, options)?;
    let dt = world.physics.integration_parameters.dt;
    let frames = (args.seconds / dt).round() as usize;
    let mut effect_time = Duration::ZERO;
    let mut rapier_time = Duration::ZERO;
    let settle = frames.saturating_sub((1.0 / dt) as usize);
    let (mut lo_p, mut hi_p, mut lo_r, mut hi_r) = (Real::MAX, Real::MIN, Real::MAX, Real::MIN);
    recorder.capture(&Frame::of(&world))?;
    for f in 0..frames {
        world.step();
        let t = world.timings();
        effect_time += t.after_rigid;
        rapier_time += t.rigid;
        recorder.capture(&Frame::of(&world))?;
        let (yp, yr) = (com(&world).y, world.physics.bodies[twin].center_of_mass().y);
        if f >= settle {
            (lo_p, hi_p) = (lo_p.min(yp), hi_p.max(yp));
            (lo_r, hi_r) = (lo_r.min(yr), hi_r.max(yr));
        }
    }
    let outputs = recorder.finish("angry_bunny")?;

    let name = match args.method {
        Method::Impulse => "ImpulseBody",
        Method::ShapeMatching => "ShapeMatchBody",
    };
    let pc = com(&world);
    let rc = world.physics.bodies[twin].center_of_mass() - TWIN_OFFSET;
    println!(
        "angry_bunny: {} ({} vertices, mass {:.2} kg), {frames} frames of {:.4} s",
        args.mesh.display(),
        mesh.num_vertices(),
        mp.mass,
        dt
    );
    println!(
        "{:<16} {:>26} {:>22} {:>14} {:>10}",
        "", "rest position (m)", "down, in mesh axes", "jitter last 1s", "ms/frame"
    );
    let fmt = |v: Vector| format!("({:.3}, {:.3}, {:.3})", v.x, v.y, v.z);
    let down_p = rotation(&world).inverse() * -Vector::Y;
    let down_r = world.physics.bodies[twin].rotation().inverse() * -Vector::Y;
    println!(
        "{:<16} {:>26} {:>22} {:>11.3} mm {:>10.3}",
        name,
        fmt(pc),
        fmt(down_p),
        (hi_p - lo_p) * 1e3,
        effect_time.as_secs_f64() * 1e3 / frames as f64
    );
    println!(
        "{:<16} {:>26} {:>22} {:>11.3} mm {:>10.3}",
        "rapier twin",
        fmt(rc),
        fmt(down_r),
        (hi_r - lo_r) * 1e3,
        rapier_time.as_secs_f64() * 1e3 / frames as f64
    );
    println!(
        "angle between the two resting 'down' directions {:.1} deg",
        down_p.angle_between(down_r).to_degrees()
    );
    println!(
        "rest height difference {:+.2} %, rest distance between the two {:.3} m",
        100.0 * (pc.y - rc.y) / rc.y,
        (pc - rc).length()
    );
    if let Some(d) = world.effects.diagnostics().first() {
        if !d.2.health.is_active() {
            println!("warning: {} stopped: {:?}", d.1, d.2.health);
        }
    }
    println!("{outputs}");
    Ok(())
}
