//! A soft jelly block under rapier boxes: three dynamic rapier boxes (and a small ball) drop onto
//! a tetrahedral FEM block lying on a fixed floor. The boxes come to rest on the block, which
//! sags under them; the ball, smaller than the block's elements, rests on its surface.
//!
//! ```text
//! cargo run --release --example jelly -- [--material stvk|stvk-svd|neo-hookean|corotated]
//!     [--seconds 5] [--out out/jelly]
//! ```
//!
//! The block: 1.6 x 0.6 x 1.6 m, 8 x 3 x 8 cells (6 tets each, 1152 tets), E = 50 kPa,
//! nu = 0.3, density 200 kg/m³, velocity damping 4 /s, inelastic contacts, 10 substeps per
//! 1/60 s frame. Writes the surface mesh sequence
//! (OBJ per frame, the block and the boxes), PNG previews and a GIF, and prints where the boxes
//! came to rest.

use std::path::PathBuf;

use pliant::export::{Frame, SceneRecorder, SceneRecorderOptions};
use pliant::fem::{FemBody, FemParameters, Material, Model, TetMesh};
use pliant::prelude::*;

#[path = "common/mod.rs"]
mod common;

const HELP: &str = "\
jelly: a soft FEM block under rapier boxes

USAGE: cargo run --release --example jelly -- [OPTIONS]

OPTIONS:
  --material stvk|stvk-svd|neo-hookean|corotated   constitutive model (default corotated)
  --seconds S                                       simulated time (default 5)
  --out DIR                                         output folder (default out/jelly)
  -h, --help                                        this text
";

struct Args {
    model: Model,
    seconds: Real,
    out: PathBuf,
}

fn parse_args() -> Args {
    let mut cli = common::Cli::new(HELP);
    let model = cli.fem_model(Model::Corotated);
    let args = Args {
        model,
        seconds: cli.seconds(5.0),
        out: cli.out("jelly"),
    };
    cli.finish();
    args
}

fn main() {
    let args = parse_args();
    common::run(|| run(&args));
}

fn run(args: &Args) -> Result<(), pliant::PliantError> {
    let mut world = World::new();
    world.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, -0.5, 0.0)),
        ColliderBuilder::cuboid(6.0, 0.5, 6.0).friction(0.6),
    );
    let top = 0.6;
    let block = TetMesh::cuboid(Vector::new(0.8, 0.3, 0.8), [8, 3, 8])?.translated(Vector::new(
        0.0,
        0.3 + 0.01,
        0.0,
    ));
    let mut params = FemParameters {
        material: Material::from_young_poisson(5.0e4, 0.3)?.with_model(args.model),
        substeps: 10,
        ..FemParameters::default()
    };
    // The jelly's own elasticity makes the boxes bounce; its contacts are inelastic. A jelly is
    // strongly damped: without it the block is a trampoline that throws the boxes off.
    params.contact.material.restitution = 0.0;
    params.damping = 4.0;
    let jelly = world.effects.insert(
        FemBody::builder(block)
            .density(200.0)
            .parameters(params)
            .build()?,
    );
    // Three boxes of different sizes and a small ball, dropped from different heights.
    let mut bodies = Vec::new();
    for (i, (pos, half, density)) in [
        (Vector::new(-0.4, top + 0.3, -0.4), 0.18, 600.0),
        (Vector::new(0.4, top + 0.45, -0.35), 0.15, 900.0),
        (Vector::new(-0.3, top + 0.6, 0.4), 0.22, 400.0),
    ]
    .into_iter()
    .enumerate()
    {
        let rot = Rotation::from_axis_angle(Vector::Y, 0.4 * i as Real);
        let (h, _) = world.physics.insert(
            RigidBodyBuilder::dynamic().pose(Pose::from_parts(pos, rot)),
            ColliderBuilder::cuboid(half, half, half)
                .density(density)
                .friction(0.6),
        );
        bodies.push((format!("box {}", i + 1), h, half));
    }
    let (ball, _) = world.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(0.45, top + 0.4, 0.45)),
        ColliderBuilder::ball(0.06).density(1500.0),
    );
    bodies.push(("ball (r 6 cm)".to_string(), ball, 0.06));

    let mut recorder = SceneRecorder::new(&args.out, SceneRecorderOptions::default())?;
    recorder.capture(&Frame::of(&world))?;
    let frames = (args.seconds * 60.0).round() as usize;
    let mut ms = Vec::with_capacity(frames);
    let mut history: Vec<Vec<Vector>> = Vec::with_capacity(frames);
    for _ in 0..frames {
        world.step();

        ms.push(world.timings().after_rigid.as_secs_f64() * 1e3);
        recorder.capture(&Frame::of(&world))?;
        history.push(
            bodies
                .iter()
                .map(|(_, h, _)| world.physics.bodies[*h].translation())
                .collect(),
        );
    }
    let outputs = recorder.finish("jelly")?;
    let b = &world.effects[jelly];
    ms.sort_by(|a, b| a.total_cmp(b));
    println!(
        "jelly: {} vertices, {} tets, {:.0} kg, model {}; {} frames of 1/60 s, 10 substeps",
        b.positions().len(),
        b.tets().len(),
        b.mass(),
        args.model.name(),
        frames
    );
    println!(
        "{:<14} {:>8} {:>14} {:>16} {:>30}",
        "body", "mass kg", "bottom y (m)", "surface under", "moved in the last 0.5 s (mm)"
    );
    for (k, (name, h, half)) in bodies.iter().enumerate() {
        let rb = &world.physics.bodies[*h];
        let p = rb.translation();
        let bottom = p.y - half;
        let under = b
            .positions()
            .iter()
            .filter(|q| {
                let r = half.max(0.15);
                (q.x - p.x).abs() < r && (q.z - p.z).abs() < r
            })
            .map(|q| q.y)
            .fold(Real::MIN, Real::max);
        let last = history[frames - 1][k];
        let moved = history[frames.saturating_sub(30)..]
            .iter()
            .map(|f| (f[k] - last).length())
            .fold(0.0, Real::max);
        println!(
            "{:<14} {:>8.2} {:>14.3} {:>16.3} {:>30.1}",
            name,
            rb.mass(),
            bottom,
            under,
            moved * 1e3
        );
    }
    println!(
        "block: volume ratio {:.4}, top of the unloaded block {top:.3} m + 0.01 m gap; health {:?}",
        b.volume() / b.rest_volume(),
        b.health()
    );
    println!(
        "median {:.2} ms per frame in pliant (rapier's own step not included)",
        ms[ms.len() / 2]
    );
    println!("{outputs}");
    Ok(())
}
