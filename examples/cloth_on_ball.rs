//! The classic cloth scene: a 21 x 21 cloth over 10 x 10 m, pinned at two
//! corners, swings down from the horizontal; then a ball (collider radius 2.7 m) on a scripted
//! kinematic path moves into it, and the cloth wraps around the ball without passing through.
//!
//! The example writes a mesh sequence, PNG frames and a GIF under `out/cloth_on_ball/`, and
//! prints what it measured: the deepest vertex inside the ball (must be none), the vertices
//! behind the ball's front (must be none), the strain, the solver residual and the cost.
//!
//! ```text
//! cargo run --release --example cloth_on_ball -- [--solver implicit|pbd] [--iterations 32] [--seconds 10]
//!     [--out out/cloth_on_ball]
//! ```

use std::path::PathBuf;
use std::time::Duration;

use pliant::cloth::{ClothBuilder, ClothParameters, ClothSolver};
use pliant::export::{Camera, Frame, PreviewSettings, SceneRecorder, SceneRecorderOptions};
use pliant::prelude::*;

#[path = "common/mod.rs"]
mod common;

const HELP: &str = "\
cloth_on_ball: the classic cloth, pinned at two corners, pushed by a moving ball

USAGE: cargo run --release --example cloth_on_ball -- [OPTIONS]

OPTIONS:
  --solver implicit|pbd   cloth solver (default implicit: 32 Chebyshev iterations)
  --iterations N          solver iterations per substep (default 32)
  --seconds S             simulated time (default 10)
  --out DIR               output folder (default out/cloth_on_ball)
  -h, --help              this text
";

struct Args {
    solver: ClothSolver,
    name: &'static str,
    seconds: Real,
    out: PathBuf,
}

fn parse_args() -> Args {
    let mut cli = common::Cli::new(HELP);
    let (solver, name) = cli.cloth_solver();
    let args = Args {
        solver,
        name,
        seconds: cli.seconds(10.0),
        out: cli.out("cloth_on_ball"),
    };
    cli.finish();
    args
}

/// Collider radius of the ball (the classic 2.7; drawn at the same size here).
const RADIUS: Real = 2.7;

/// When the ball starts moving (s): the cloth has swung down and mostly settled by then.
const START: Real = 5.0;

/// The ball's scripted path: waits while the cloth swings down and settles, then moves from in
/// front of the hanging cloth (+z) through where it hangs (z = -5) and stops behind it.
fn ball_position(t: Real) -> Vector {
    let start = Vector::new(0.0, -5.5, 3.0);
    let end = Vector::new(0.0, -5.5, -9.0);
    let s = ((t - START) / 4.0).clamp(0.0, 1.0);
    let s = s * s * (3.0 - 2.0 * s);
    start.lerp(end, s)
}

fn main() {
    let args = parse_args();
    common::run(|| run(&args));
}

fn run(args: &Args) -> Result<(), pliant::PliantError> {
    let mut world = World::new();
    world.physics.gravity = Vector::new(0.0, -9.8, 0.0);
    world.physics.integration_parameters.dt = 1.0 / 30.0;
    let dt = world.physics.integration_parameters.dt;
    let ball = world
        .physics
        .insert_body(RigidBodyBuilder::kinematic_position_based().translation(ball_position(0.0)));
    world
        .physics
        .insert_collider(ColliderBuilder::ball(RADIUS).friction(0.3), Some(ball));
    let params = ClothParameters {
        solver: args.solver,
        ..ClothParameters::classic()
    };
    let cloth = world
        .effects
        .insert(ClothBuilder::classic(0.0).parameters(params).build()?);

    let options = SceneRecorderOptions {
        preview: PreviewSettings {
            camera: Camera::fit_from(
                Vector::new(-6.0, -11.0, -11.0),
                Vector::new(6.0, 1.0, 4.0),
                Vector::new(12.0, 3.0, 6.0),
                40.0,
                1.6,
            ),
            grid_y: -12.0,
            grid_spacing: 1.0,
            ..Default::default()
        },
        fit_camera: false,
        ..Default::default()
    };
    let mut recorder = SceneRecorder::new(&args.out, options)?;
    recorder.capture(&Frame::of(&world))?;
    let frames = (args.seconds / dt).round() as usize;
    let mut cloth_time = Duration::ZERO;
    let (mut deepest, mut behind, mut max_strain, mut contacts): (Real, usize, Real, usize) =
        (0.0, 0, 0.0, 0);
    let mut residual_sum = 0.0;
    for f in 0..frames {
        let t = (f + 1) as Real * dt;
        world.physics.bodies[ball].set_next_kinematic_translation(ball_position(t));
        world.step();
        cloth_time += world.timings().after_rigid;
        let c = &world.effects[cloth];
        let centre = world.physics.bodies[ball].translation();
        for p in c.positions() {
            let d = *p - centre;
            deepest = deepest.max(RADIUS - d.length());
            // Behind the ball's front: near the ball, inside its silhouette along its motion
            // (-z) and on its trailing side, where the cloth could only be had it passed
            // through.
            if d.x.hypot(d.y) < 0.5 * RADIUS && d.z > 0.0 && d.length() < RADIUS + 1.0 && t > START
            {
                behind += 1;
            }
        }
        let r = c.report();
        max_strain = r.max_strain.max(max_strain);
        contacts = contacts.max(r.contacts);
        residual_sum += r.relative_residual;
        recorder.capture(&Frame::of(&world))?;
    }
    let outputs = recorder.finish("cloth_on_ball")?;
    let c = &world.effects[cloth];
    println!(
        "cloth_on_ball ({} solver): {} vertices, {} springs, {frames} frames of {:.4} s",
        args.name,
        c.positions().len(),
        c.rest().springs().len(),
        dt
    );
    println!(
        "deepest vertex inside the ball (radius {RADIUS}): {:.4} m (thickness {} m; <= 0 means none)",
        deepest, c.params.contact.thickness
    );
    println!("vertex-frames behind the ball's front: {behind}");
    println!(
        "max edge strain {:.4}, final max/mean {:.4}/{:.5}; most vertices in contact {contacts}",
        max_strain,
        c.report().max_strain,
        c.report().mean_strain
    );
    if matches!(args.solver, ClothSolver::Implicit { .. }) {
        println!(
            "mean relative residual after the iterations {:.2e}",
            residual_sum / frames as f64
        );
    }
    println!(
        "cloth time {:.3} ms/frame; health {:?}",
        cloth_time.as_secs_f64() * 1e3 / frames as f64,
        c.health()
    );
    println!("{outputs}");
    if deepest > 0.0 || behind > 0 || !c.health().is_active() {
        eprintln!("FAILED: the cloth passed into or through the ball");
        std::process::exit(1);
    }
    Ok(())
}
