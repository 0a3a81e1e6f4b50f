//! A playground where pliant's effects meet each other: a flag that folds against itself
//! (cloth self-collision), a jelly falling onto a hammock cloth (FEM against cloth), and a
//! soft cube beside a rapier box in a `ShallowWater` pool.
//!
//! ```text
//! cargo run --release --example playground -- [--seconds 3] [--out out/playground]
//! ```
//!
//! The flag: 1.2 x 0.8 m, 25 x 17 vertices, pinned along the pole, self-collision 1 cm. The
//! hammock: 2 x 2 m, 21 x 21 vertices, pinned at its corners 1 m up; the jelly: a 0.4 m FEM
//! cube of density 200 kg/m³ dropped from 0.6 m above it. The pool: 2.8 x 2.8 m, water 0.5 m
//! deep; a 0.3 m rapier box and a 0.3 m FEM cube, both of density 500 kg/m³, dropped in. The
//! rapier box floats; the soft cube floats once the water meets pliant's bodies (until then
//! it sinks to the pool's floor). Writes the mesh sequence (OBJ per frame), PNG previews and
//! a GIF, and prints where the bodies ended.

use std::path::PathBuf;

use pliant::cloth::{ClothBuilder, ClothParameters};
use pliant::export::{Frame, SceneRecorder, SceneRecorderOptions};
use pliant::fem::{FemBody, FemParameters, TetMesh};
use pliant::prelude::*;
use pliant::water::ShallowWater;

#[path = "common/mod.rs"]
mod common;

const HELP: &str = "\
playground: a self-colliding flag, a jelly on a hammock, soft and rigid bodies in a pool

USAGE: cargo run --release --example playground -- [OPTIONS]

OPTIONS:
  --seconds S   simulated time (default 3)
  --out DIR     output folder (default out/playground)
  -h, --help    this text
";

struct Args {
    seconds: Real,
    out: PathBuf,
}

fn main() {
    let mut cli = common::Cli::new(HELP);
    let args = Args {
        seconds: cli.seconds(3.0),
        out: cli.out("playground"),
    };
    cli.finish();
    common::run(|| run(&args));
}

fn fixed_box(world: &mut World, at: Vector, half: Vector) {
    world.physics.insert(
        RigidBodyBuilder::fixed().translation(at),
        ColliderBuilder::cuboid(half.x, half.y, half.z).friction(0.6),
    );
}

fn run(args: &Args) -> Result<(), pliant::PliantError> {
    let mut world = World::new();
    // The ground, up to the pool's wall at x = 2.4.
    fixed_box(
        &mut world,
        Vector::new(-1.5, -0.1, 0.0),
        Vector::new(3.9, 0.1, 3.0),
    );

    // The flag on its pole.
    let pole_x = -3.0;
    fixed_box(
        &mut world,
        Vector::new(pole_x, 1.1, 0.0),
        Vector::new(0.03, 1.1, 0.03),
    );
    let (nu, nv) = (25, 17);
    let s = 0.05;
    let mut flag = ClothBuilder::grid(
        Vector::new(pole_x + 0.05, 2.0 - s * (nv - 1) as Real, 0.0),
        Vector::new(s, 0.0, 0.0),
        Vector::new(0.0, s, 0.0),
        nu,
        nv,
    )
    .total_mass(0.15)
    .parameters(ClothParameters {
        self_collision: Some(0.01),
        ..ClothParameters::default()
    });
    for j in 0..nv {
        flag = flag.pin(j * nu);
    }
    let mut flag = flag.build()?;
    flag.color = [60, 110, 200];
    // A gust at the start so the flag folds as it falls.
    let x: Vec<Vector> = flag.positions().to_vec();
    for (v, p) in flag.velocities_mut().iter_mut().zip(&x) {
        v.z = 1.5 * (p.x - pole_x) * (p.y * 6.0).sin();
    }
    let flag = world.effects.insert(flag);

    // The hammock between four posts, and the jelly above it.
    let n = 21;
    let hs = 2.0 / (n - 1) as Real;
    for (x, z) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        fixed_box(
            &mut world,
            Vector::new(x * 1.04, 0.5, z * 1.04),
            Vector::new(0.03, 0.5, 0.03),
        );
    }
    let mut hammock = ClothBuilder::grid(
        Vector::new(-1.0, 1.0, -1.0),
        Vector::new(hs, 0.0, 0.0),
        Vector::new(0.0, 0.0, hs),
        n,
        n,
    )
    .total_mass(1.0)
    .parameters(ClothParameters {
        linear_damping: 2.0,
        ..ClothParameters::default()
    });
    for c in [0, n - 1, n * (n - 1), n * n - 1] {
        hammock = hammock.pin(c);
    }
    let hammock = world.effects.insert(hammock.build()?);
    let mut soft = FemParameters {
        damping: 4.0,
        ..FemParameters::default()
    };
    soft.contact.material.restitution = 0.0;
    let jelly = world.effects.insert(
        FemBody::builder(
            TetMesh::cuboid(Vector::splat(0.2), [3, 3, 3])?.translated(Vector::new(0.1, 1.8, 0.0)),
        )
        .density(200.0)
        .parameters(soft)
        .build()?,
    );

    // The pool: floor at y = -0.6, water 0.5 m deep, walls up to the ground.
    let (cols, spacing) = (28, 0.1);
    let origin = Vector::new(2.6, -0.6, -1.4);
    let water = ShallowWater::builder(cols, cols, spacing)
        .origin(origin)
        .rest_depth(0.5)
        .build()?;
    let (lo, hi) = (
        origin.x - 0.5 * spacing,
        origin.x + (cols as Real - 0.5) * spacing,
    );
    let (zlo, zhi) = (
        origin.z - 0.5 * spacing,
        origin.z + (cols as Real - 0.5) * spacing,
    );
    let (cx, cz) = (0.5 * (lo + hi), 0.5 * (zlo + zhi));
    let (hx, hz) = (0.5 * (hi - lo), 0.5 * (zhi - zlo));
    let t = 0.1;
    fixed_box(
        &mut world,
        Vector::new(cx, origin.y - t, cz),
        Vector::new(hx + 2.0 * t, t, hz + 2.0 * t),
    );
    for (at, half) in [
        (
            Vector::new(lo - t, -0.3, cz),
            Vector::new(t, 0.3, hz + 2.0 * t),
        ),
        (
            Vector::new(hi + t, -0.3, cz),
            Vector::new(t, 0.3, hz + 2.0 * t),
        ),
        (Vector::new(cx, -0.3, zlo - t), Vector::new(hx, 0.3, t)),
        (Vector::new(cx, -0.3, zhi + t), Vector::new(hx, 0.3, t)),
    ] {
        fixed_box(&mut world, at, half);
    }
    let water = world.effects.insert(water);
    let (rigid_box, _) = world.physics.insert(
        RigidBodyBuilder::dynamic().translation(Vector::new(cx - 0.6, 0.4, cz - 0.3)),
        ColliderBuilder::cuboid(0.15, 0.15, 0.15).density(500.0),
    );
    let soft_cube = world.effects.insert(
        FemBody::builder(
            TetMesh::cuboid(Vector::splat(0.15), [2, 2, 2])?.translated(Vector::new(
                cx + 0.6,
                0.4,
                cz + 0.3,
            )),
        )
        .density(500.0)
        .parameters(soft)
        .build()?,
    );

    let mut recorder = SceneRecorder::new(&args.out, SceneRecorderOptions::default())?;
    recorder.capture(&Frame::of(&world))?;
    let frames = (args.seconds * 60.0).round() as usize;
    let mut ms = Vec::with_capacity(frames);
    let mut contacts = 0;
    for _ in 0..frames {
        world.step();
        ms.push(world.timings().after_rigid.as_secs_f64() * 1e3);
        contacts += world.effects.surface_contacts().contacts;
        recorder.capture(&Frame::of(&world))?;
    }
    let outputs = recorder.finish("playground")?;
    ms.sort_by(|a, b| a.total_cmp(b));

    let j = &world.effects[jelly];
    let h = &world.effects[hammock];
    let com = j.center_of_mass();
    let bottom = j.positions().iter().map(|p| p.y).fold(Real::MAX, Real::min);
    let under = h
        .positions()
        .iter()
        .filter(|p| (p.x - com.x).abs() < 0.2 && (p.z - com.z).abs() < 0.2)
        .map(|p| p.y)
        .fold(Real::MIN, Real::max);
    println!("playground: {frames} frames of 1/60 s, {contacts} contacts between effects in all");
    println!(
        "jelly: centre {:.3} m up, bottom {bottom:.3} m, hammock under it {under:.3} m; {:?}",
        com.y,
        j.health()
    );
    let f = &world.effects[flag];
    println!(
        "flag: max strain {:.3}, {:?}",
        f.report().max_strain,
        f.health()
    );
    let water_level = world.effects[water].rest_depth() + origin.y;
    println!(
        "pool (still surface {water_level:.2} m): rapier box at {:.3} m, soft cube at {:.3} m",
        world.physics.bodies[rigid_box].translation().y,
        world.effects[soft_cube].center_of_mass().y
    );
    println!(
        "median {:.2} ms per frame in pliant (rapier's own step not included)",
        ms[ms.len() / 2]
    );
    println!("{outputs}");
    if !(j.health().is_active() && h.health().is_active() && f.health().is_active()) {
        return Err(pliant::PliantError::BadParameter {
            name: "playground",
            value: 0.0,
            expected: "every effect still running at the end",
        });
    }
    Ok(())
}
