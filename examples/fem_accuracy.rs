//! Accuracy against cost of the explicit FEM house drop: the classic house (lambda 20000,
//! mu 5000, 1 kg per vertex, smoothing beta 0.9 per 0.003 s, damping 0.999 per 0.003 s, floor
//! at y = -3 with restitution 0.5 and friction 0.5, released 0.92 m above it), frames of 0.02 s,
//! substeps per frame swept. For each material and substep count: the vertex position error at
//! t = 1 s (after the impact at 0.43 s) against a reference run with 1000 substeps per frame
//! (2e-5 s), and the milliseconds per frame.
//!
//! ```text
//! cargo run --release --example fem_accuracy -- [--reference 1000] [--out out/fem_accuracy]
//! ```
//!
//! Writes the table as Markdown to `out/fem_accuracy/table.md` and prints it.

use std::path::PathBuf;
use std::time::Instant;

use pliant::fem::{FemBody, FemParameters, Model, TetMesh};
use pliant::prelude::*;

const FRAME: Real = 0.02;
const FRAMES: usize = 50;
const SWEEP: [u32; 9] = [3, 4, 5, 6, 8, 10, 16, 32, 64];

fn run(model: Model, substeps: u32) -> (Vec<Vector>, f64, Health) {
    let mut world = World::new();
    world.physics.gravity = Vector::new(0.0, -9.8, 0.0);
    world.physics.integration_parameters.dt = FRAME;
    world.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, -3.5, 0.0)),
        ColliderBuilder::cuboid(8.0, 0.5, 8.0)
            .restitution(0.5)
            .friction(0.5),
    );
    let mut params = FemParameters {
        substeps,
        ..FemParameters::default()
    };
    params.material.model = model;
    let house = TetMesh::house().translated(Vector::new(0.0, -3.0 + 0.92, 0.0));
    let h = world
        .effects
        .insert(FemBody::builder(house).parameters(params).build().unwrap());
    let mut ms = Vec::with_capacity(FRAMES);
    for _ in 0..FRAMES {
        let t0 = Instant::now();
        world.step();
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    ms.sort_by(|a, b| a.total_cmp(b));
    let b = &world.effects[h];
    (b.positions().to_vec(), ms[ms.len() / 2], b.health().clone())
}

fn main() {
    let mut a = pico_args::Arguments::from_env();
    let reference: u32 = a.opt_value_from_str("--reference").unwrap().unwrap_or(1000);
    let out: PathBuf = a
        .opt_value_from_str("--out")
        .unwrap()
        .unwrap_or_else(|| PathBuf::from("out/fem_accuracy"));
    let mut table = String::new();
    table.push_str(&format!(
        "House drop, frames of {FRAME} s, error at t = {:.2} s against {reference} substeps per frame ({:.1e} s).\n\n",
        FRAME * FRAMES as Real,
        FRAME / reference as Real
    ));
    table.push_str("| material | substeps/frame | substep (s) | RMS error (mm) | max error (mm) | ms/frame |\n");
    table.push_str("|---|---|---|---|---|---|\n");
    for model in Model::ALL {
        let (xr, ms_ref, health) = run(model, reference);
        assert!(health.is_active(), "reference run failed: {health:?}");
        eprintln!("{}: reference done ({ms_ref:.1} ms/frame)", model.name());
        for n in SWEEP {
            let (x, ms, health) = run(model, n);
            let dt = FRAME / n as Real;
            if !health.is_active() {
                table.push_str(&format!(
                    "| {} | {n} | {dt:.5} | unstable (stopped) | - | {ms:.2} |\n",
                    model.name()
                ));
                continue;
            }
            let mut sum = 0.0f64;
            let mut max: Real = 0.0;
            for (p, q) in x.iter().zip(&xr) {
                let d = (*p - *q).length();
                sum += (d as f64).powi(2);
                max = max.max(d);
            }
            let rms = (sum / x.len() as f64).sqrt();
            table.push_str(&format!(
                "| {} | {n} | {dt:.5} | {:.2} | {:.2} | {ms:.2} |\n",
                model.name(),
                rms * 1e3,
                max * 1e3
            ));
        }
        table.push_str(&format!(
            "| {} | {reference} (reference) | {:.1e} | 0 | 0 | {ms_ref:.1} |\n",
            model.name(),
            FRAME / reference as Real
        ));
    }
    print!("{table}");
    std::fs::create_dir_all(&out).unwrap();
    let path = out.join("table.md");
    std::fs::write(&path, &table).unwrap();
    println!("\nwrote {}", path.display());
}
