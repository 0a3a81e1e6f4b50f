//! The classic "bouncy house": an elastic house of tets (357 vertices, 1404 tets, 1 kg per
//! vertex) dropped on a floor at y = -3 from 0.92 m above it; Lamé lambda = 20000, mu = 5000
//! (E = 14000 Pa, nu = 0.4), frames of 0.03 s with 10 substeps (dt = 0.003 s), velocity damping
//! 0.999 per substep, Laplacian smoothing beta = 0.9, floor restitution 0.5 and friction 0.5,
//! gravity 9.8 m/s². The house falls, bounces and stays upright.
//!
//! ```text
//! cargo run --release --example bouncy_house -- [--material stvk|stvk-svd|neo-hookean|corotated]
//!     [--seconds 6] [--out out/bouncy_house]
//!     [--mesh FILE.obj|FILE.ele|FILE.msh [--cell 0.25] [--scale 0.4] [--swap-yz]]
//! ```
//!
//! `--mesh` drops another body instead of the generated house: a closed OBJ surface
//! (tetrahedralised on a grid of `--cell` metres), a TetGen pair (`FILE.node` + `FILE.ele`,
//! 0- or 1-based) or a Gmsh 4.1 file; `--scale` and `--swap-yz` map a z-up file such as the
//! classic `house2.ele` (scale 0.4, y and z swapped; its tets are reoriented).
//!
//! `stvk` is the classic Green-strain StVK; `stvk-svd` the same energy in principal stretches
//! with inversion handling. Writes the surface mesh sequence (OBJ per frame), PNG previews and a
//! GIF, and prints the drop, the bounce, the volume and whether the house stayed upright.

use std::path::PathBuf;

use pliant::export::{Camera, Frame, PreviewSettings, SceneRecorder, SceneRecorderOptions};
use pliant::fem::{FemBody, FemParameters, Model, TetMesh};
use pliant::mesh::TriMesh;
use pliant::prelude::*;

#[path = "common/mod.rs"]
mod common;

const HELP: &str = "\
bouncy_house: the classic elastic house dropped on a floor

USAGE: cargo run --release --example bouncy_house -- [OPTIONS]

OPTIONS:
  --material stvk|stvk-svd|neo-hookean|corotated   constitutive model (default stvk)
  --seconds S                                       simulated time (default 6)
  --out DIR                                         output folder (default out/bouncy_house)
  --mesh FILE                                       .obj (closed), .ele/.node (TetGen) or .msh (Gmsh 4.1)
  --cell SIZE                                       grid cell for an .obj (m, default 0.25)
  --scale S                                         scale the loaded mesh (default 1)
  --swap-yz                                         swap y and z of the loaded mesh (z-up files)
  -h, --help                                        this text
";

struct Args {
    model: Model,
    seconds: Real,
    out: PathBuf,
    mesh: Option<PathBuf>,
    cell: Real,
    scale: Real,
    swap_yz: bool,
}

fn parse_args() -> Args {
    let mut cli = common::Cli::new(HELP);
    let model = cli.fem_model(Model::StVkGreen);
    let args = Args {
        model,
        swap_yz: cli.flag("--swap-yz"),
        mesh: cli.opt("--mesh"),
        cell: cli.opt("--cell").unwrap_or(0.25),
        scale: cli.opt("--scale").unwrap_or(1.0),
        seconds: cli.seconds(6.0),
        out: cli.out("bouncy_house"),
    };
    cli.finish();
    args
}

/// Floor height and drop height of the classic scene (m).
const FLOOR: Real = -3.0;
const DROP: Real = 0.92;

fn main() {
    let args = parse_args();
    common::run(|| run(&args));
}

fn run(args: &Args) -> Result<(), pliant::PliantError> {
    let mut world = World::new();
    world.physics.gravity = Vector::new(0.0, -9.8, 0.0);
    world.physics.integration_parameters.dt = 0.03;
    world.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, FLOOR - 0.5, 0.0)),
        ColliderBuilder::cuboid(8.0, 0.5, 8.0)
            .restitution(0.5)
            .friction(0.5),
    );
    let mesh = match &args.mesh {
        None => TetMesh::house(),
        Some(path) => {
            let loaded = match path.extension().and_then(|e| e.to_str()) {
                Some("obj") => TetMesh::from_closed_surface(&TriMesh::load_obj(path)?, args.cell)?,
                Some("msh") => TetMesh::load_gmsh(path)?,
                _ => TetMesh::load_tetgen(path)?,
            };
            let (scale, swap) = (args.scale, args.swap_yz);
            let m = loaded.map_positions(|p| {
                let p = if swap { Vector::new(p.x, p.z, p.y) } else { p };
                p * scale
            })?;
            println!(
                "loaded {}: {} vertices, {} tets, {} reoriented",
                path.display(),
                m.num_vertices(),
                m.num_tets(),
                m.reoriented()
            );
            // Centred in x and z, bottom on y = 0.
            let (lo, hi) = m.aabb();
            m.translated(Vector::new(
                -(lo.x + hi.x) * 0.5,
                -lo.y,
                -(lo.z + hi.z) * 0.5,
            ))
        }
    };
    let house = mesh.translated(Vector::new(0.0, FLOOR + DROP, 0.0));
    let (lo0, hi0) = house.aabb();
    let mut params = FemParameters::classic();
    params.material.model = args.model;
    let handle = world.effects.insert(
        FemBody::builder(house)
            .vertex_mass(1.0)
            .parameters(params)
            .build()?,
    );

    // A fixed view of the drop, with the grid on the floor.
    let options = SceneRecorderOptions {
        preview: PreviewSettings {
            camera: Camera::fit_from(
                Vector::new(lo0.x - 1.5, FLOOR, lo0.z - 1.5),
                Vector::new(hi0.x + 1.5, hi0.y + 0.3, hi0.z + 1.5),
                Camera::default_view_direction(),
                40.0,
                1.6,
            ),
            grid_y: FLOOR + 0.002,
            ..Default::default()
        },
        fit_camera: false,
        ..Default::default()
    };
    let mut recorder = SceneRecorder::new(&args.out, options)?;
    recorder.capture(&Frame::of(&world))?;
    let frames = (args.seconds / 0.03).round() as usize;
    let body = &world.effects[handle];
    let height0 = hi0.y - lo0.y;
    let com0 = body.center_of_mass().y;
    let up = |b: &FemBody| {
        // The ridge (top vertices) over the floor plate (bottom vertices).
        let (lo, hi) = (
            b.positions().iter().map(|p| p.y).fold(Real::MAX, Real::min),
            b.positions().iter().map(|p| p.y).fold(Real::MIN, Real::max),
        );
        let mean = |pick: &dyn Fn(Real) -> bool| {
            let pts: Vec<Vector> = b
                .positions()
                .iter()
                .copied()
                .filter(|p| pick(p.y))
                .collect();
            pts.iter().copied().sum::<Vector>() / pts.len().max(1) as Real
        };
        let top = mean(&|y| y > hi - 0.3);
        let bottom = mean(&|y| y < lo + 0.3);
        (top - bottom).normalize_or_zero()
    };
    println!(
        "bouncy_house: {} vertices, {} tets, mass {:.0} kg, model {}, estimated stable substep {:.4} s (used 0.003 s)",
        body.positions().len(),
        body.tets().len(),
        body.mass(),
        args.model.name(),
        body.stable_dt_estimate()
    );
    println!(
        "{:>6} {:>9} {:>9} {:>9} {:>8} {:>8}",
        "t (s)", "com y", "lowest y", "height", "volume", "tilt"
    );
    let mut first_contact = None;
    let mut apex_after = Real::MIN;
    let mut lowest_com = Real::MAX;
    let mut ms = Vec::with_capacity(frames);
    for f in 0..frames {
        world.step();
        ms.push(world.timings().after_rigid.as_secs_f64() * 1e3);
        recorder.capture(&Frame::of(&world))?;
        let b = &world.effects[handle];
        let lowest = b.positions().iter().map(|p| p.y).fold(Real::MAX, Real::min);
        let com = b.center_of_mass();
        if first_contact.is_none() && lowest < FLOOR + 0.02 {
            first_contact = Some(f);
        }
        if let Some(fc) = first_contact {
            lowest_com = lowest_com.min(com.y);
            if f > fc + 5 {
                apex_after = apex_after.max(com.y);
            }
        }
        if f % 20 == 19 || f + 1 == frames {
            let top = b.positions().iter().map(|p| p.y).fold(Real::MIN, Real::max);
            println!(
                "{:>6.2} {:>9.3} {:>9.3} {:>9.3} {:>8.4} {:>7.1}°",
                (f + 1) as Real * 0.03,
                com.y,
                lowest,
                top - lowest,
                b.volume() / b.rest_volume(),
                up(b).angle_between(Vector::Y).to_degrees()
            );
        }
    }
    let outputs = recorder.finish("bouncy_house")?;
    let b = &world.effects[handle];
    ms.sort_by(|a, b| a.total_cmp(b));
    let tilt = up(b).angle_between(Vector::Y).to_degrees();
    let lowest = b.positions().iter().map(|p| p.y).fold(Real::MAX, Real::min);
    println!(
        "start com y {:.3}; lowest com after impact {:.3}; rebound apex {:.3} (com y); final height {:.3} of {:.3} m",
        com0,
        lowest_com,
        apex_after,
        b.positions().iter().map(|p| p.y).fold(Real::MIN, Real::max) - lowest,
        height0
    );
    println!(
        "health {:?}; tilt {:.1}° ({}); median {:.2} ms per frame (10 substeps)",
        b.health(),
        tilt,
        if tilt < 10.0 {
            "upright"
        } else {
            "NOT upright"
        },
        ms[ms.len() / 2]
    );
    println!("{outputs}");
    Ok(())
}
