//! A trampoline: a 21 x 21 cloth over 4 x 4 m, pinned at its four corners 1.5 m above the
//! ground, catches a dynamic rapier box (0.5 m, 10 kg) dropped from 1 m above it. The box
//! bounces, comes to rest on the sagging cloth, and nothing passes through.
//!
//! The cloth and the box are coupled two-way: the cloth's vertices near the box are held on its
//! surface inside the implicit solve, its triangles are kept out of the box's shape (so the
//! box's edges and corners rest on the cloth rather than cutting into it), and the contact multipliers (the springs' tension carried
//! to the box) go to rapier as impulses; rapier moves the box in the next frame (the one-frame
//! lag of the coupling contract). Stability with the lag: each vertex held against the box
//! carries its share of the box's mass inside the solve (mass splitting), so the impulse the
//! box receives is what that share's motion needs, never more. What makes it settle: the
//! cloth's velocity and spring damping, and its implicit integration, dissipate the bounce.
//!
//! ```text
//! cargo run --release --example trampoline -- [--solver implicit|pbd] [--iterations 32] [--seconds 12]
//!     [--out out/trampoline]
//! ```

use std::path::PathBuf;
use std::time::Duration;

use pliant::cloth::{ClothBuilder, ClothParameters, ClothSolver, TriangleContacts};
use pliant::export::{Camera, Frame, PreviewSettings, SceneRecorder, SceneRecorderOptions};
use pliant::prelude::*;

#[path = "common/mod.rs"]
mod common;

const HELP: &str = "\
trampoline: a cloth pinned at four corners catches a dynamic rapier box

USAGE: cargo run --release --example trampoline -- [OPTIONS]

OPTIONS:
  --solver implicit|pbd   cloth solver (default implicit: 32 Chebyshev iterations)
  --iterations N          solver iterations per substep (default 32)
  --seconds S             simulated time (default 12)
  --out DIR               output folder (default out/trampoline)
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
        seconds: cli.seconds(12.0),
        out: cli.out("trampoline"),
    };
    cli.finish();
    args
}

const N: u32 = 21;
const SIZE: Real = 4.0;
const HEIGHT: Real = 1.5;
const HALF: Real = 0.25;

fn main() {
    let args = parse_args();
    common::run(|| run(&args));
}

fn run(args: &Args) -> Result<(), pliant::PliantError> {
    let mut world = World::new();
    world.physics.gravity = Vector::new(0.0, -9.81, 0.0);
    let dt = world.physics.integration_parameters.dt;
    world.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(4.0, 0.1, 4.0).translation(Vector::new(0.0, -0.1, 0.0)),
    );
    let drop = HEIGHT + 1.0 + HALF;
    let (bx, _) = world.physics.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.1, drop, -0.05))
            .rotation(Vector::new(0.05, 0.3, 0.0)),
        ColliderBuilder::cuboid(HALF, HALF, HALF)
            .mass(10.0)
            .friction(0.6),
    );
    let s = SIZE / (N - 1) as Real;
    let mut builder = ClothBuilder::grid(
        Vector::new(-SIZE / 2.0, HEIGHT, -SIZE / 2.0),
        Vector::new(s, 0.0, 0.0),
        Vector::new(0.0, 0.0, s),
        N,
        N,
    )
    .vertex_mass(0.05);
    for c in [0, N - 1, N * (N - 1), N * N - 1] {
        builder = builder.pin(c);
    }
    let params = ClothParameters {
        solver: args.solver,
        stiffness: 4000.0,
        linear_damping: 4.0,
        spring_damping: 2000.0,
        substeps: 2,
        // The box's edges and corners meet the cloth's triangles, not only its vertices: it
        // rests on the cloth, not in it.
        triangle_contacts: TriangleContacts::All,
        // This light, well-damped cloth catches without tethers (with them, PBD cuts 0.028 m
        // into the box).
        stretch_limit: None,
        // The classic PBD blend, so this classic scene's numbers stay (the balanced default
        // conserves momentum exactly; see `ClothParameters::pbd_balanced`).
        pbd_balanced: false,
        ..Default::default()
    };
    let cloth = world.effects.insert(builder.parameters(params).build()?);

    let options = SceneRecorderOptions {
        preview: PreviewSettings {
            camera: Camera::fit_from(
                Vector::new(-2.2, 0.0, -2.2),
                Vector::new(2.2, 2.8, 2.2),
                Vector::new(1.0, 0.7, 1.4),
                40.0,
                1.6,
            ),
            grid_y: 0.001,
            grid_spacing: 0.5,
            ..Default::default()
        },
        fit_camera: false,
        ..Default::default()
    };
    let mut recorder = SceneRecorder::new(&args.out, options)?;
    recorder.capture(&Frame::of(&world))?;
    let frames = (args.seconds / dt).round() as usize;
    let mut cloth_time = Duration::ZERO;
    let (mut inside, mut lowest, mut max_strain): (usize, Real, Real) = (0, Real::MAX, 0.0);
    // Speed from the box's displacement per frame: with the staggered coupling a body resting on
    // the cloth ends each frame with the upward velocity `g dt` that rapier's gravity takes back
    // in the next step, so its velocity right after the cloth's impulses is not zero at rest.
    let mut last_second_speed: Real = 0.0;
    let mut last = world.physics.bodies[bx].translation();
    for f in 0..frames {
        world.step();
        cloth_time += world.timings().after_rigid;
        let c = &world.effects[cloth];
        let b = &world.physics.bodies[bx];
        for p in c.positions() {
            let l = b.position().inverse_transform_point(*p).abs();
            if l.max_element() < HALF - 1e-3 {
                inside += 1;
            }
        }
        lowest = lowest.min(b.translation().y);
        max_strain = max_strain.max(c.report().max_strain);
        let now = b.translation();
        if f + (1.0 / dt) as usize >= frames {
            last_second_speed = last_second_speed.max((now - last).length() / dt);
        }
        last = now;
        recorder.capture(&Frame::of(&world))?;
    }
    let outputs = recorder.finish("trampoline")?;
    let c = &world.effects[cloth];
    let b = &world.physics.bodies[bx];
    let cloth_low = c.positions().iter().map(|p| p.y).fold(Real::MAX, Real::min);
    println!(
        "trampoline ({} solver): {} vertices, cloth {:.2} kg, box 10 kg dropped from 1 m, {frames} frames of {:.4} s",
        args.name,
        c.positions().len(),
        c.rest().total_mass(),
        dt
    );
    println!(
        "box at rest: centre y {:.3} m (cloth plane {HEIGHT}), speed over the last second <= {:.4} m/s",
        b.translation().y,
        last_second_speed
    );
    println!(
        "lowest box centre {:.3} m, lowest cloth vertex {:.3} m (ground 0), vertex-frames inside the box {inside}",
        lowest, cloth_low
    );
    println!(
        "max edge strain {:.4}, at rest max/mean {:.4}/{:.5}",
        max_strain,
        c.report().max_strain,
        c.report().mean_strain
    );
    println!(
        "cloth time {:.3} ms/frame; health {:?}",
        cloth_time.as_secs_f64() * 1e3 / frames as f64,
        c.health()
    );
    println!("{outputs}");
    let resting = last_second_speed < 0.05;
    if inside > 0 || cloth_low < 0.0 || !resting || !c.health().is_active() {
        eprintln!("FAILED: the box passed through or did not come to rest");
        std::process::exit(1);
    }
    Ok(())
}
