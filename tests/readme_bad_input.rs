//! Keeps the README's table "What bad input gets" honest: every row names a case, and this test
//! runs each named case and checks that it gives the error variant and the message exactly as
//! the row writes them; every case here has a row, and every row a case.
//!
//! `cargo test --test readme_bad_input -- --nocapture` prints the rows as the code gives them.

use pliant::cloth::{Chebyshev, ClothBuilder, ClothParameters, ClothSolver, SpectralRadius};
use pliant::fem::{FemBody, Material, TetMesh};
use pliant::mesh::TriMesh;
use pliant::prelude::*;
use pliant::rigid::{ImpulseBody, ImpulseParameters, MassModel};
use pliant::water::{ShallowWater, ShallowWaterParameters, WaveCoefficients};
use pliant::world::StepContext;
use pliant::PliantError;
use rapier3d::math::Matrix;

/// What a case gives: a typed error, or the reason an effect stopped with, or a count of
/// refused ledger entries.
enum Got {
    Error(PliantError),
    Stopped(String),
    Refused(usize),
}

impl Got {
    /// The "error" column: the variant's name (or how the effect reacts).
    fn kind(&self) -> String {
        match self {
            Got::Error(e) => {
                let debug = format!("{e:?}");
                let end = debug.find([' ', '(', '{']).unwrap_or(debug.len());
                debug[..end].to_string()
            }
            Got::Stopped(_) => "Health::Stopped".into(),
            Got::Refused(_) => "EffectTiming::rejected".into(),
        }
    }

    /// The "message" column.
    fn message(&self) -> String {
        match self {
            Got::Error(e) => e.to_string(),
            Got::Stopped(reason) => reason.clone(),
            Got::Refused(n) => format!("{n} entries refused"),
        }
    }
}

fn err<T>(r: Result<T, PliantError>) -> Got {
    match r {
        Err(e) => Got::Error(e),
        Ok(_) => panic!("accepted"),
    }
}

fn cube() -> TriMesh {
    TriMesh::cuboid(Vector::splat(0.5)).unwrap()
}

fn posed(q: Rotation) -> Got {
    err(ImpulseBody::builder(cube())
        .pose(Pose::from_parts(Vector::ZERO, q))
        .build())
}

fn explicit(com: Vector, inertia: Matrix) -> Got {
    err(ImpulseBody::builder(cube())
        .mass_model(MassModel::Explicit {
            mass: 1.0,
            center_of_mass: com,
            inertia,
        })
        .build())
}

/// Steps a world with a ground and `effect` for 3 frames, calls `spoil` on it, steps once
/// more, and returns the reason it stopped with.
fn stopped_after<E: Effect + HasHealth + 'static>(effect: E, spoil: impl FnOnce(&mut E)) -> Got {
    let mut w = World::new();
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(5.0, 0.5, 5.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
    let h = w.effects.insert(effect);
    for _ in 0..3 {
        w.step();
    }
    spoil(&mut w.effects[h]);
    w.step();
    match w.effects[h].health_of() {
        Health::Stopped { reason, .. } => Got::Stopped(reason),
        Health::Active => panic!("still active"),
    }
}

/// The effects' `health()`, for [`stopped_after`].
trait HasHealth {
    fn health_of(&self) -> Health;
}

impl HasHealth for ImpulseBody {
    fn health_of(&self) -> Health {
        self.health().clone()
    }
}

impl HasHealth for ShallowWater {
    fn health_of(&self) -> Health {
        self.health().clone()
    }
}

/// An effect that pushes a thousand impulses of 5000 m/s each on one body in one stage.
#[derive(Clone)]
struct Flood(RigidBodyHandle);

impl Effect for Flood {
    fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
        for _ in 0..1000 {
            ctx.apply_impulse(self.0, Vector::new(1.0e4, 0.0, 0.0));
        }
    }
}

fn flood() -> Got {
    let mut w = World::new();
    w.physics.gravity = Vector::ZERO;
    let (b, _) = w.physics.insert(
        RigidBodyBuilder::dynamic(),
        ColliderBuilder::ball(0.5).mass(2.0),
    );
    w.effects.insert(Flood(b));
    w.step();
    let v = w.physics.bodies[b].linvel().length();
    assert!(v <= pliant::world::MAX_VELOCITY_CHANGE, "{v}");
    Got::Refused(w.timings().effects[0].rejected)
}

fn rho_max_below_half() -> Got {
    let solver = match ClothSolver::implicit() {
        ClothSolver::Implicit {
            iterations,
            hessian,
            ..
        } => ClothSolver::Implicit {
            iterations,
            chebyshev: Some(Chebyshev {
                rho: SpectralRadius::Adaptive {
                    initial: 0.3,
                    max: 0.09,
                },
                delay: 4,
            }),
            hessian,
        },
        s => s,
    };
    err(ClothBuilder::grid(Vector::ZERO, Vector::X, Vector::Z, 3, 3)
        .parameters(ClothParameters {
            solver,
            ..Default::default()
        })
        .build())
}

/// A named case of the table.
type Case = (&'static str, Box<dyn Fn() -> Got>);

/// Every case of the table, by name.
fn cases() -> Vec<Case> {
    let node4 = "4 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n";
    vec![
        (
            "tetgen_huge_count",
            Box::new(|| {
                err(TetMesh::parse_tetgen(
                    "1000000000000 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n",
                    "1 4 0\n1 1 2 3 4\n",
                ))
            }),
        ),
        (
            "tetgen_extra_record",
            Box::new(move || {
                err(TetMesh::parse_tetgen(
                    node4,
                    "1 4 0\n1 1 2 3 4\n2 1 2 3 4\n",
                ))
            }),
        ),
        (
            "tetgen_unknown_point",
            Box::new(move || err(TetMesh::parse_tetgen(node4, "1 4 0\n1 1 2 3 -2\n"))),
        ),
        (
            "gmsh_header_mshio_panicked_on",
            Box::new(|| {
                err(TetMesh::parse_gmsh(
                    b"$MeshFormat\n4.1 0 4294967296\n$EndMeshFormat\n",
                ))
            }),
        ),
        (
            "obj_face_out_of_range",
            Box::new(|| err(TriMesh::parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n"))),
        ),
        (
            "cloth_grid_65536",
            Box::new(|| {
                err(ClothBuilder::grid(Vector::ZERO, Vector::X, Vector::Z, 65536, 65536).build())
            }),
        ),
        (
            "water_grid_2p32",
            Box::new(|| err(ShallowWater::builder(1 << 32, 1 << 32, 0.1).build())),
        ),
        (
            "restitution_above_1",
            Box::new(|| {
                let mut p = ImpulseParameters::default();
                p.material.restitution = 1.5;
                err(ImpulseBody::builder(cube()).parameters(p).build())
            }),
        ),
        (
            "substeps_u32_max",
            Box::new(|| {
                err(ImpulseBody::builder(cube())
                    .parameters(ImpulseParameters {
                        substeps: u32::MAX,
                        ..Default::default()
                    })
                    .build())
            }),
        ),
        (
            "wave_steps_u32_max",
            Box::new(|| {
                err(ShallowWater::builder(10, 10, 0.1)
                    .parameters(ShallowWaterParameters {
                        per_step: Some(WaveCoefficients {
                            wave_steps: u32::MAX,
                            ..WaveCoefficients::classic()
                        }),
                        ..Default::default()
                    })
                    .build())
            }),
        ),
        (
            "footprint_samples_u32_max",
            Box::new(|| {
                err(ShallowWater::builder(10, 10, 0.1)
                    .parameters(ShallowWaterParameters {
                        footprint_samples: u32::MAX,
                        ..Default::default()
                    })
                    .build())
            }),
        ),
        (
            "zero_quaternion",
            Box::new(|| posed(Rotation::from_xyzw(0.0, 0.0, 0.0, 0.0))),
        ),
        (
            "unnormalised_quaternion",
            Box::new(|| posed(Rotation::from_xyzw(3.0, 0.0, 0.0, 0.0))),
        ),
        (
            "nan_inertia",
            Box::new(|| {
                explicit(
                    Vector::ZERO,
                    Matrix::from_diagonal(Vector::new(1.0, Real::NAN, 1.0)),
                )
            }),
        ),
        (
            "nan_center_of_mass",
            Box::new(|| explicit(Vector::new(Real::NAN, 0.0, 0.0), Matrix::IDENTITY)),
        ),
        (
            "fem_density_f32_max",
            Box::new(|| {
                let mesh = TetMesh::cuboid(Vector::splat(1.0), [1, 1, 1]).unwrap();
                err(FemBody::builder(mesh).density(Real::MAX).build())
            }),
        ),
        (
            "fem_zero_stable_substep",
            Box::new(|| {
                let mesh = TetMesh::cuboid(Vector::splat(0.5), [1, 1, 1]).unwrap();
                err(FemBody::builder(mesh)
                    .material(Material::from_lame(0.0, Real::MAX).unwrap())
                    .build())
            }),
        ),
        (
            "cloth_mesh_made_nan",
            Box::new(|| {
                let mut mesh = TriMesh::grid(Vector::ZERO, Vector::X, Vector::Z, 3, 3).unwrap();
                mesh.positions_mut()[4].y = Real::NAN;
                err(ClothBuilder::from_mesh(mesh).build())
            }),
        ),
        (
            "body_1e-6_m",
            Box::new(|| {
                err(ImpulseBody::builder(TriMesh::cuboid(Vector::splat(0.5e-6)).unwrap()).build())
            }),
        ),
        (
            "cloth_spacing_1e19",
            Box::new(|| {
                err(
                    ClothBuilder::grid(Vector::ZERO, Vector::X * 1e19, Vector::Z * 1e19, 21, 21)
                        .build(),
                )
            }),
        ),
        (
            "inside_out_surface",
            Box::new(|| {
                let c = cube();
                let flipped = c.triangles().iter().map(|t| [t[0], t[2], t[1]]).collect();
                let inside_out = TriMesh::new(c.positions().to_vec(), flipped).unwrap();
                err(TetMesh::from_closed_surface(&inside_out, 0.1))
            }),
        ),
        ("cloth_rho_max_below_half", Box::new(rho_max_below_half)),
        (
            "friction_nan_between_steps",
            Box::new(|| {
                let body = ImpulseBody::builder(cube())
                    .pose(Pose::from_translation(Vector::new(0.0, 1.0, 0.0)))
                    .build()
                    .unwrap();
                stopped_after(body, |b| b.params.material.friction = Real::NAN)
            }),
        ),
        (
            "wave_speed_1e30_between_steps",
            Box::new(|| {
                let water = ShallowWater::builder(10, 10, 0.1).build().unwrap();
                stopped_after(water, |w| w.params.wave_speed = 1.0e30)
            }),
        ),
        ("ledger_flood", Box::new(flood)),
    ]
}

/// The README's rows: `(case, error, message)`, from the table under "What bad input gets".
fn readme_rows() -> Vec<(String, String, String)> {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"))
        .expect("README.md");
    let start = readme
        .find("### What bad input gets")
        .expect("README has a section \"### What bad input gets\"");
    let code = |cell: &str| -> String {
        let cell = cell.trim();
        if let Some(inner) = cell.strip_prefix("`` ").and_then(|c| c.strip_suffix(" ``")) {
            inner.to_string()
        } else {
            cell.trim_matches('`').to_string()
        }
    };
    readme[start..]
        .lines()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2)
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split(" | ").collect();
            assert_eq!(cells.len(), 4, "a row has case, input, error, message: {l}");
            (code(cells[0]), code(cells[2]), code(cells[3]))
        })
        .collect()
}

fn cell(text: &str) -> String {
    if text.contains('`') {
        format!("`` {text} ``")
    } else {
        format!("`{text}`")
    }
}

#[test]
fn readme_bad_input_table_matches_the_code() {
    let cases = cases();
    println!("the rows as the code gives them:");
    let mut got = Vec::new();
    for (name, case) in &cases {
        let g = case();
        println!(
            "| `{name}` | ... | {} | {} |",
            cell(&g.kind()),
            cell(&g.message())
        );
        got.push((name.to_string(), g.kind(), g.message()));
    }
    let rows = readme_rows();
    for (name, kind, message) in &got {
        let row = rows
            .iter()
            .find(|r| &r.0 == name)
            .unwrap_or_else(|| panic!("case `{name}` has no README row"));
        assert_eq!(&row.1, kind, "case `{name}`: the README's error column");
        assert_eq!(
            &row.2, message,
            "case `{name}`: the README's message column"
        );
    }
    for row in &rows {
        assert!(
            got.iter().any(|g| g.0 == row.0),
            "README row `{}` names no case of this test",
            row.0
        );
    }
}
