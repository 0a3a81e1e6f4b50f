//! Bounds every builder shares (src/validate.rs): caps on the counts that set a frame's work,
//! unit quaternions, finite inertia and centres of mass, masses that fit in `f32`, body sizes
//! `f32` can step, and the messages of the inputs whose old message named the wrong cause. The
//! same at run time: `tests/bad_input_runtime.rs`.

use pliant::cloth::{ClothBuilder, ClothParameters, ClothSolver};
use pliant::fem::{FemBody, FemParameters, Material, TetMesh};
use pliant::mesh::TriMesh;
use pliant::prelude::*;
use pliant::rigid::{
    ImpulseBody, ImpulseParameters, MassModel, ShapeMatchBody, ShapeMatchParameters,
};
use pliant::validate::{
    MAX_BODY_SIZE, MAX_FOOTPRINT_SAMPLES, MAX_ITERATIONS, MAX_SUBSTEPS, MAX_WAVE_STEPS,
    MIN_BODY_SIZE,
};
use pliant::water::{ShallowWater, ShallowWaterParameters, WaveCoefficients};
use pliant::PliantError;
use rapier3d::math::Matrix;

fn cube() -> TriMesh {
    TriMesh::cuboid(Vector::splat(0.5)).unwrap()
}

fn tet_cube() -> TetMesh {
    TetMesh::cuboid(Vector::splat(0.5), [1, 1, 1]).unwrap()
}

/// The parameter a `BadParameter` names, or a panic naming the case.
fn bad_name<T>(case: &str, r: Result<T, PliantError>) -> &'static str {
    match r {
        Err(PliantError::BadParameter {
            name,
            value,
            expected,
        }) => {
            println!("{case}: `{name}` = {value}: {expected}");
            name
        }
        Err(e) => panic!("{case}: unexpected error {e}"),
        Ok(_) => panic!("{case}: accepted"),
    }
}

/// Water grids are capped with overflow-safe arithmetic (`2^32 x 2^32` used to wrap to 0
/// columns, `usize::MAX x 2` to panic, `1e6 x 1e6` to abort).
#[test]
fn water_grid_sizes_are_capped() {
    for (nx, nz) in [
        (1usize << 32, 1usize << 32),
        (usize::MAX, 2),
        (1_000_000, 1_000_000),
        (2049, 2048),
    ] {
        let r = ShallowWater::builder(nx, nz, 0.1).build();
        assert_eq!(bad_name(&format!("water {nx} x {nz}"), r), "nx * nz");
    }
    assert!(ShallowWater::builder(2048, 8, 0.1).build().is_ok());
}

/// Every count that multiplies a frame's work is refused at `u32::MAX` and just past its cap,
/// and accepted at the cap, in every parameter type.
#[test]
fn counts_are_capped_in_every_parameter_type() {
    for (n, ok) in [
        (u32::MAX, false),
        (MAX_SUBSTEPS + 1, false),
        (MAX_SUBSTEPS, true),
    ] {
        let imp = ImpulseParameters {
            substeps: n,
            ..Default::default()
        };
        let sm = ShapeMatchParameters {
            substeps: n,
            ..Default::default()
        };
        let fem = FemParameters {
            substeps: n,
            ..Default::default()
        };
        let fem_max = FemParameters {
            max_substeps: n,
            ..Default::default()
        };
        let cloth = ClothParameters {
            substeps: n,
            ..Default::default()
        };
        for (case, r) in [
            ("impulse substeps", imp.validate()),
            ("shape-match substeps", sm.validate()),
            ("fem substeps", fem.validate()),
            ("fem max_substeps", fem_max.validate()),
            ("cloth substeps", cloth.validate()),
        ] {
            if ok {
                assert!(r.is_ok(), "{case} = {n}: {r:?}");
            } else {
                assert!(bad_name(case, r).ends_with("substeps"), "{case}");
            }
        }
    }
    for (n, ok) in [
        (u32::MAX, false),
        (MAX_ITERATIONS + 1, false),
        (MAX_ITERATIONS, true),
    ] {
        let imp = ImpulseParameters {
            contact_iterations: n,
            ..Default::default()
        };
        let sm = ShapeMatchParameters {
            contact_iterations: n,
            ..Default::default()
        };
        let implicit = ClothParameters {
            solver: match ClothSolver::implicit() {
                ClothSolver::Implicit {
                    chebyshev, hessian, ..
                } => ClothSolver::Implicit {
                    iterations: n,
                    chebyshev,
                    hessian,
                },
                s => s,
            },
            ..Default::default()
        };
        let pbd = ClothParameters {
            solver: match ClothSolver::pbd() {
                ClothSolver::Pbd {
                    alpha,
                    strain_limits,
                    ..
                } => ClothSolver::Pbd {
                    iterations: n,
                    alpha,
                    strain_limits,
                },
                s => s,
            },
            ..Default::default()
        };
        let mut water = ShallowWaterParameters::default();
        water.cg.max_iterations = n;
        for (case, r, name) in [
            ("impulse", imp.validate(), "contact_iterations"),
            ("shape match", sm.validate(), "contact_iterations"),
            ("cloth implicit", implicit.validate(), "iterations"),
            ("cloth pbd", pbd.validate(), "iterations"),
            ("water cg", water.validate(), "cg.max_iterations"),
        ] {
            if ok {
                assert!(r.is_ok(), "{case} = {n}: {r:?}");
            } else {
                assert_eq!(bad_name(case, r), name);
            }
        }
    }
    for (n, ok) in [
        (u32::MAX, false),
        (MAX_WAVE_STEPS + 1, false),
        (MAX_WAVE_STEPS, true),
    ] {
        let per_step = ShallowWaterParameters {
            per_step: Some(WaveCoefficients {
                wave_steps: n,
                ..WaveCoefficients::classic()
            }),
            ..Default::default()
        };
        let min = ShallowWaterParameters {
            min_wave_steps: n,
            ..Default::default()
        };
        for (case, r, name) in [
            ("per_step", per_step.validate(), "per_step.wave_steps"),
            ("min_wave_steps", min.validate(), "min_wave_steps"),
        ] {
            if ok {
                assert!(r.is_ok(), "{case} = {n}: {r:?}");
            } else {
                assert_eq!(bad_name(case, r), name);
            }
        }
    }
    for (n, ok) in [
        (u32::MAX, false),
        (MAX_FOOTPRINT_SAMPLES + 1, false),
        (MAX_FOOTPRINT_SAMPLES, true),
    ] {
        let p = ShallowWaterParameters {
            footprint_samples: n,
            ..Default::default()
        };
        if ok {
            assert!(p.validate().is_ok());
        } else {
            assert_eq!(bad_name("footprint", p.validate()), "footprint_samples");
        }
    }
    let mut fem = FemParameters::default();
    fem.surface.iterations = u32::MAX;
    assert_eq!(
        bad_name("fem surface", fem.validate()),
        "surface.iterations"
    );
    // The builders refuse them too (they call `validate`).
    let r = ImpulseBody::builder(cube())
        .parameters(ImpulseParameters {
            substeps: u32::MAX,
            ..Default::default()
        })
        .build();
    assert_eq!(bad_name("impulse build", r), "substeps");
    let r = ShallowWater::builder(10, 10, 0.1)
        .parameters(ShallowWaterParameters {
            footprint_samples: u32::MAX,
            ..Default::default()
        })
        .build();
    assert_eq!(bad_name("water build", r), "footprint_samples");
}

fn rotation_cases() -> [(&'static str, Rotation, bool); 3] {
    [
        (
            "zero quaternion",
            Rotation::from_xyzw(0.0, 0.0, 0.0, 0.0),
            false,
        ),
        (
            "(3, 0, 0, 0)",
            Rotation::from_xyzw(3.0, 0.0, 0.0, 0.0),
            false,
        ),
        (
            "NaN quaternion",
            Rotation::from_xyzw(Real::NAN, 0.0, 0.0, 1.0),
            true,
        ),
    ]
}

/// One pose check in every builder: a non-finite rotation is `NonFinite { what: "pose" }`; a
/// zero or unnormalised quaternion (which would scale the body) is
/// `BadParameter { name: "pose.rotation" }` with its length.
#[test]
fn every_builder_checks_its_quaternion_the_same_way() {
    for (case, q, non_finite) in rotation_cases() {
        let pose = Pose::from_parts(Vector::new(0.0, 1.0, 0.0), q);
        let errors = [
            (
                "ImpulseBody",
                ImpulseBody::builder(cube()).pose(pose).build().err(),
            ),
            (
                "ShapeMatchBody",
                ShapeMatchBody::builder(cube()).pose(pose).build().err(),
            ),
            (
                "FemBody",
                FemBody::builder(tet_cube()).pose(pose).build().err(),
            ),
            (
                "Cloth",
                ClothBuilder::grid(Vector::ZERO, Vector::X, Vector::Z, 3, 3)
                    .pose(pose)
                    .build()
                    .err(),
            ),
        ];
        for (who, e) in errors {
            let e = e.unwrap_or_else(|| panic!("{who}: {case} accepted"));
            println!("{who}, {case}: {e}");
            match (&e, non_finite) {
                (PliantError::NonFinite { what: "pose", .. }, true) => {}
                (
                    PliantError::BadParameter {
                        name: "pose.rotation",
                        value,
                        ..
                    },
                    false,
                ) => assert_eq!(*value, q.length()),
                _ => panic!("{who}, {case}: {e:?}"),
            }
        }
    }
}

/// An explicit mass model is checked like a computed one: a non-finite centre of mass, an
/// inertia with a NaN or an infinity, an infinite mass.
#[test]
fn explicit_mass_models_are_checked() {
    let explicit = |mass: Real, com: Vector, inertia: Matrix| {
        ImpulseBody::builder(cube())
            .mass_model(MassModel::Explicit {
                mass,
                center_of_mass: com,
                inertia,
            })
            .build()
            .err()
            .expect("accepted")
    };
    let e = explicit(1.0, Vector::new(Real::NAN, 0.0, 0.0), Matrix::IDENTITY);
    println!("{e}");
    assert!(matches!(
        e,
        PliantError::NonFinite {
            what: "center of mass",
            ..
        }
    ));
    for d in [Real::NAN, Real::INFINITY] {
        let e = explicit(
            1.0,
            Vector::ZERO,
            Matrix::from_diagonal(Vector::new(1.0, d, 1.0)),
        );
        println!("{e}");
        assert!(matches!(
            e,
            PliantError::NonFinite {
                what: "inertia tensor",
                ..
            }
        ));
    }
    let e = explicit(Real::INFINITY, Vector::ZERO, Matrix::IDENTITY);
    println!("{e}");
    assert!(matches!(e, PliantError::TooLarge { .. }), "{e:?}");
    assert!(e.to_string().contains("too large for f32"));
}

/// A FEM body whose total mass overflows `f32` (density `f32::MAX`), or whose stable substep is
/// zero (a material too stiff for its mass), is refused at build.
#[test]
fn fem_mass_overflow_and_zero_stable_substep_are_errors() {
    // 8 m³: the total, 8 f32::MAX, overflows.
    let e = FemBody::builder(TetMesh::cuboid(Vector::splat(1.0), [1, 1, 1]).unwrap())
        .density(Real::MAX)
        .build()
        .err()
        .expect("accepted");
    println!("density f32::MAX: {e}");
    assert!(matches!(e, PliantError::TooLarge { .. }), "{e:?}");
    assert!(e.to_string().contains("too large for f32"));
    for (case, b) in [
        (
            "subnormal vertex mass",
            FemBody::builder(tet_cube()).vertex_mass(1.0e-45),
        ),
        (
            "mu = f32::MAX",
            FemBody::builder(tet_cube()).material(Material::from_lame(0.0, Real::MAX).unwrap()),
        ),
    ] {
        let e = b
            .build()
            .err()
            .unwrap_or_else(|| panic!("{case}: accepted"));
        println!("{case}: {e}");
        assert!(
            matches!(
                e,
                PliantError::BadParameter {
                    name: "stable substep",
                    ..
                }
            ),
            "{case}: {e:?}"
        );
    }
}

/// A mesh made non-finite through `positions_mut` after it was validated is refused by the
/// cloth builder (the builder validates it again).
#[test]
fn cloth_from_an_edited_mesh_is_validated() {
    let mut mesh = TriMesh::grid(Vector::ZERO, Vector::X, Vector::Z, 3, 3).unwrap();
    mesh.positions_mut()[4].y = Real::NAN;
    let e = ClothBuilder::from_mesh(mesh)
        .build()
        .err()
        .expect("accepted");
    println!("{e}");
    assert_eq!(
        e,
        PliantError::NonFinite {
            what: "vertex",
            index: 4
        }
    );
}

/// Bodies outside the sizes `f32` can step are a typed error naming the size, in every
/// builder; the cloth of 1e19 m spacing says so instead of "zero rest length".
#[test]
fn bodies_too_small_or_too_large_for_f32_are_errors() {
    for (size, ok) in [
        (1.0e-6, false),
        (MIN_BODY_SIZE * 0.5, false),
        (MIN_BODY_SIZE * 2.0, true),
        (1.0e-3, true),
    ] {
        let mesh = TriMesh::cuboid(Vector::splat(size / (2.0 * 3.0_f32.sqrt()))).unwrap();
        for (who, r) in [
            (
                "ImpulseBody",
                ImpulseBody::builder(mesh.clone()).build().map(|_| ()),
            ),
            (
                "ShapeMatchBody",
                ShapeMatchBody::builder(mesh.clone()).build().map(|_| ()),
            ),
        ] {
            if ok {
                assert!(r.is_ok(), "{who} of {size} m: {r:?}");
            } else {
                assert_eq!(bad_name(&format!("{who} of {size} m"), r), "body size");
            }
        }
    }
    let r =
        ClothBuilder::grid(Vector::ZERO, Vector::X * 1.0e19, Vector::Z * 1.0e19, 21, 21).build();
    let e = r.err().expect("accepted");
    println!("cloth spacing 1e19: {e}");
    assert!(
        matches!(
            e,
            PliantError::BadParameter {
                name: "body size",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("MAX_BODY_SIZE"));
    let big = Real::sqrt(MAX_BODY_SIZE);
    assert!(
        ClothBuilder::grid(Vector::ZERO, Vector::X * big, Vector::Z * big, 3, 3)
            .build()
            .is_ok()
    );
}

/// An inside-out closed surface is named as such by the tetrahedraliser (it used to say "use
/// smaller cells"), and by the mass properties.
#[test]
fn inside_out_surface_is_named() {
    let cube = TriMesh::cuboid(Vector::splat(0.5)).unwrap();
    let flipped: Vec<[u32; 3]> = cube
        .triangles()
        .iter()
        .map(|t| [t[0], t[2], t[1]])
        .collect();
    let inside_out = TriMesh::new(cube.positions().to_vec(), flipped).unwrap();
    for (case, e) in [
        (
            "tetrahedralise",
            TetMesh::from_closed_surface(&inside_out, 0.1).err(),
        ),
        ("mass properties", inside_out.mass_properties(1000.0).err()),
    ] {
        let e = e.unwrap_or_else(|| panic!("{case}: accepted"));
        println!("{case}: {e}");
        assert!(
            matches!(e, PliantError::Degenerate { reason, .. } if reason.starts_with("inside out")),
            "{case}: {e:?}"
        );
    }
    assert!(TetMesh::from_closed_surface(&cube, 0.1).is_ok());
}
