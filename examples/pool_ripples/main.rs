//! The classic "pool ripples" scene: a 100 x 100 shallow-water pool with
//! two 1 x 1 x 1 m rapier cubes of density 500 floating and bobbing, the first pushed across the
//! pool by a scripted force, and a drop of water at the start. The example writes the water
//! surface and the cubes as a mesh sequence, PNG frames and a GIF, and checks itself: the
//! volume of water, Archimedes (buoyancy against weight, draft against half the height), the
//! waves that reached a probe near the wall, and the cost per frame.
//!
//! ```text
//! cargo run --release --example pool_ripples -- [--seconds 8] [--format obj|ply|none]
//!     [--mesh-stride 4] [--out out/pool_ripples]
//! ```

mod scene;

use std::path::PathBuf;
use std::time::Duration;

use pliant::export::{
    Camera, Frame, MeshFormat, PreviewSettings, SceneRecorder, SceneRecorderOptions,
};
use pliant::prelude::*;

#[path = "../common/mod.rs"]
mod common;
use pliant::water::ShallowWaterParameters;

use scene::{Pool, PUSH, PUSH_END, PUSH_START};

const HELP: &str = "\
pool_ripples: two floating cubes, a push and a drop in the classic 100 x 100 pool

USAGE: cargo run --release --example pool_ripples -- [OPTIONS]

OPTIONS:
  --seconds S          simulated time (default 8)
  --format F           mesh sequence format: obj, ply or none (default obj)
  --mesh-stride N      write a mesh file every N frames (default 4)
  --out DIR            output folder (default out/pool_ripples)
  -h, --help           this text
";

struct Args {
    seconds: Real,
    format: Option<MeshFormat>,
    mesh_stride: usize,
    out: PathBuf,
}

fn parse_args() -> Args {
    let mut cli = common::Cli::new(HELP);
    let format = match cli.choice("--format", &["obj", "ply", "none"]).as_deref() {
        Some("ply") => Some(MeshFormat::Ply),
        Some("none") => None,
        _ => Some(MeshFormat::Obj),
    };
    let args = Args {
        seconds: cli.seconds(8.0),
        format,
        mesh_stride: cli.opt("--mesh-stride").unwrap_or(4),
        out: cli.out("pool_ripples"),
    };
    cli.finish();
    args
}

fn main() {
    let args = parse_args();
    common::run(|| run(&args));
}

/// Mean surface (world y) on the ring of columns 0.9 to 1.5 m from `(x, z)`.
fn level_around(pool: &Pool, x: Real, z: Real) -> Real {
    let water = &pool.world.effects[pool.water];
    let g = water.grid();
    let (mut sum, mut n) = (0.0f64, 0usize);
    for j in 0..g.nz() {
        for i in 0..g.nx() {
            let (cx, cz) = g.column_xz(i, j);
            let d = ((cx - x).powi(2) + (cz - z).powi(2)).sqrt();
            if (0.9..1.5).contains(&d) {
                sum += water.heights()[g.index(i, j)];
                n += 1;
            }
        }
    }
    g.floor() + (sum / n.max(1) as f64) as Real
}

fn median(v: &mut [Duration]) -> f64 {
    v.sort_unstable();
    v.get(v.len() / 2).map_or(0.0, |d| d.as_secs_f64() * 1e3)
}

fn run(args: &Args) -> Result<(), pliant::PliantError> {
    let params = ShallowWaterParameters::classic();
    let mut pool = Pool::classic(params);
    let dt = pool.world.physics.integration_parameters.dt;
    let frames = (args.seconds / dt).round() as usize;
    let options = SceneRecorderOptions {
        mesh_format: args.format,
        mesh_stride: args.mesh_stride.max(1),
        preview: PreviewSettings {
            camera: Camera::fit_from(
                Vector::new(-5.0, -0.4, -4.0),
                Vector::new(4.9, 0.4, 4.9),
                Vector::new(0.35, 0.75, 1.0),
                40.0,
                1.6,
            ),
            grid_y: -0.99,
            ..Default::default()
        },
        fit_camera: false,
        ..Default::default()
    };
    let mut recorder = SceneRecorder::new(&args.out, options)?;
    recorder.capture(&Frame::of(&pool.world))?;

    let water = pool.water;
    let [a, b] = [pool.bodies[0], pool.bodies[1]];
    let volume0 = pool.world.effects[water].volume();
    let probe = (4.5, 0.0);
    let mut probe_max: Real = 0.0;
    let (mut t_water, mut t_rigid, mut t_total) = (Vec::new(), Vec::new(), Vec::new());
    let (mut cg_it, mut cg_solves, mut capped, mut cg_res) = (0.0, 0.0, 0.0, 0.0f64);
    println!(
        "pool_ripples: 100 x 100 columns 0.1 m apart, two 1 m cubes of density 500, push \
         ({}, {}, {}) N on cube A from {PUSH_START} s to {PUSH_END} s, a drop at (2.5, 2.0); \
         {frames} frames of {dt:.4} s, gravity {}",
        PUSH.x, PUSH.y, PUSH.z, pool.world.physics.gravity.y
    );
    println!(
        "{:>6} {:>24} {:>24} {:>10} {:>8}",
        "t (s)", "cube A (m)", "cube B (m)", "probe (mm)", "CG it"
    );
    let fmt = |v: Vector| format!("({:.2}, {:.2}, {:.2})", v.x, v.y, v.z);
    for f in 0..frames {
        pool.step();
        let w = &pool.world;
        let t = w.timings();
        t_water.push(t.before_rigid);
        t_rigid.push(t.rigid);
        t_total.push(t.total);
        let d = w.effects[water].diagnostics();
        let m = |n: &str| d.measure(n).unwrap_or(0.0);
        cg_it += m("cg_iterations");
        cg_solves += m("cg_solves");
        capped += m("cg_capped");
        cg_res = cg_res.max(m("cg_residual"));
        let y = w.effects[water].surface_at(probe.0, probe.1).unwrap_or(0.0);
        probe_max = probe_max.max(y.abs());
        recorder.capture(&Frame::of(w))?;
        if (f + 1) % 60 == 0 {
            println!(
                "{:>6.1} {:>24} {:>24} {:>10.1} {:>8.1}",
                (f + 1) as Real * dt,
                fmt(w.physics.bodies[a].translation()),
                fmt(w.physics.bodies[b].translation()),
                y * 1e3,
                m("cg_iterations") / m("cg_solves").max(1.0)
            );
        }
    }
    let outputs = recorder.finish("pool_ripples")?;

    let w = &pool.world;
    let water_fx = &w.effects[water];
    println!();
    let weight = |h: RigidBodyHandle| w.physics.bodies[h].mass() * 9.81;
    let buoyancy = water_fx.diagnostics().measure("buoyancy").unwrap_or(0.0) as Real;
    println!(
        "buoyancy / weight of both cubes at the end: {:.4} (Archimedes at rest: 1)",
        buoyancy / (weight(a) + weight(b))
    );
    for (name, h) in [("A", a), ("B", b)] {
        let rb = &w.physics.bodies[h];
        let p = rb.translation();
        let tilt = (*rb.rotation() * Vector::Y)
            .dot(Vector::Y)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        println!(
            "cube {name}: centre {:.3} m from the surface around it, tilted {tilt:.1} deg, \
             speed {:.3} m/s",
            p.y - level_around(&pool, p.x, p.z),
            rb.linvel().length()
        );
    }
    println!(
        "volume of water: relative change {:.2e} over {} wave steps",
        (water_fx.volume() - volume0) / volume0,
        frames * params.per_step.map_or(0, |p| p.wave_steps) as usize
    );
    println!(
        "largest wave at the probe ({}, {}) near the wall: {:.1} mm",
        probe.0,
        probe.1,
        probe_max * 1e3
    );
    println!(
        "CG: {:.1} iterations per solve, largest relative residual {cg_res:.1e} (tolerance \
         {:.0e}), {capped} solves capped",
        cg_it / cg_solves.max(1.0),
        params.cg.tolerance
    );
    println!(
        "ms per frame (median): water {:.3}, rapier {:.3}, whole step {:.3}",
        median(&mut t_water),
        median(&mut t_rigid),
        median(&mut t_total)
    );
    if !water_fx.health().is_active() {
        println!("warning: the water stopped: {:?}", water_fx.health());
    }
    println!("{outputs}");
    Ok(())
}
