//! Builders refuse bad input with a typed error that names the problem.

use pliant::mesh::TriMesh;
use pliant::prelude::*;
use pliant::rigid::{
    ImpulseBody, ImpulseParameters, MassModel, ShapeMatchBody, ShapeMatchParameters,
};
use pliant::PliantError;
use rapier3d::math::Matrix;

fn cube() -> TriMesh {
    TriMesh::cuboid(Vector::splat(0.5)).unwrap()
}

fn open_sheet() -> TriMesh {
    TriMesh::new(
        vec![
            Vector::new(0.0, 0.0, 0.0),
            Vector::new(1.0, 0.0, 0.0),
            Vector::new(0.0, 0.0, 1.0),
        ],
        vec![[0, 2, 1]],
    )
    .unwrap()
}

#[test]
fn mesh_errors() {
    assert!(matches!(
        TriMesh::new(vec![], vec![]),
        Err(PliantError::Empty { .. })
    ));
    assert!(matches!(
        TriMesh::new(
            vec![Vector::ZERO, Vector::X, Vector::new(Real::NAN, 0.0, 0.0)],
            vec![[0, 1, 2]]
        ),
        Err(PliantError::NonFinite {
            what: "vertex",
            index: 2
        })
    ));
    assert!(matches!(
        TriMesh::new(vec![Vector::ZERO, Vector::X, Vector::Y], vec![[0, 1, 7]]),
        Err(PliantError::BadIndex {
            element: "triangle",
            index: 0,
            vertex: 7,
            count: 3
        })
    ));
}

#[test]
fn impulse_body_errors() {
    // The solid mass model needs a closed mesh.
    assert!(matches!(
        ImpulseBody::builder(open_sheet()).build(),
        Err(PliantError::NotClosed(..))
    ));
    assert!(matches!(
        ImpulseBody::builder(cube()).density(0.0).build(),
        Err(PliantError::BadParameter {
            name: "density",
            ..
        })
    ));
    assert!(matches!(
        ImpulseBody::builder(cube())
            .mass_model(MassModel::Explicit {
                mass: -1.0,
                center_of_mass: Vector::ZERO,
                inertia: Matrix::IDENTITY,
            })
            .build(),
        Err(PliantError::NonPositiveMass { .. })
    ));
    assert!(matches!(
        ImpulseBody::builder(cube())
            .mass_model(MassModel::Explicit {
                mass: 1.0,
                center_of_mass: Vector::ZERO,
                inertia: Matrix::from_diagonal(Vector::new(1.0, 1.0, 0.0)),
            })
            .build(),
        Err(PliantError::DegenerateInertia { .. })
    ));
    assert!(matches!(
        ImpulseBody::builder(cube())
            .linvel(Vector::new(0.0, Real::INFINITY, 0.0))
            .build(),
        Err(PliantError::NonFinite {
            what: "velocity",
            ..
        })
    ));
    for (params, name) in [
        (
            ImpulseParameters {
                substeps: 0,
                ..Default::default()
            },
            "substeps",
        ),
        (
            ImpulseParameters {
                position_correction: 1.5,
                ..Default::default()
            },
            "position_correction",
        ),
        (
            ImpulseParameters {
                material: ContactMaterial {
                    restitution: -0.5,
                    ..Default::default()
                },
                ..Default::default()
            },
            "restitution",
        ),
    ] {
        match ImpulseBody::builder(cube()).parameters(params).build() {
            Err(PliantError::BadParameter { name: n, .. }) => assert_eq!(n, name),
            Err(e) => panic!("{name}: unexpected error {e}"),
            Ok(_) => panic!("{name}: accepted"),
        }
    }
    // The classic lumped-vertex model accepts an open mesh.
    assert!(ImpulseBody::builder(open_sheet())
        .mass_model(MassModel::Vertices { total_mass: 1.0 })
        .build()
        .is_ok());
}

#[test]
fn shape_match_errors() {
    let square = vec![
        Vector::new(0.0, 0.0, 0.0),
        Vector::new(1.0, 0.0, 0.0),
        Vector::new(1.0, 0.0, 1.0),
        Vector::new(0.0, 0.0, 1.0),
    ];
    assert!(matches!(
        ShapeMatchBody::builder_from_points(vec![]).build(),
        Err(PliantError::Empty { .. })
    ));
    assert!(matches!(
        ShapeMatchBody::builder_from_points(vec![Vector::ZERO, Vector::splat(Real::NAN)]).build(),
        Err(PliantError::NonFinite {
            what: "particle",
            index: 1
        })
    ));
    assert!(matches!(
        ShapeMatchBody::builder_from_points(square.clone())
            .masses(vec![1.0, 1.0])
            .build(),
        Err(PliantError::BadParameter {
            name: "masses.len()",
            ..
        })
    ));
    assert!(matches!(
        ShapeMatchBody::builder_from_points(square.clone())
            .masses(vec![1.0, 1.0, 0.0, 1.0])
            .build(),
        Err(PliantError::NonPositiveMass { .. })
    ));
    // Collinear particles have no rotational inertia about their line.
    assert!(matches!(
        ShapeMatchBody::builder_from_points(vec![Vector::ZERO, Vector::X, Vector::X * 2.0]).build(),
        Err(PliantError::DegenerateInertia { .. })
    ));
    // A flat set is fine as a rigid body, but deformable matching needs a volume.
    assert!(ShapeMatchBody::builder_from_points(square.clone())
        .build()
        .is_ok());
    assert!(matches!(
        ShapeMatchBody::builder_from_points(square)
            .parameters(ShapeMatchParameters {
                beta: 0.5,
                ..Default::default()
            })
            .build(),
        Err(PliantError::BadParameter { name: "beta", .. })
    ));
}

/// A bad parameter set between steps (the fields are public) stops the body at its next step
/// with the reason, where it stands, instead of being used.
#[test]
fn parameters_set_between_steps_are_validated() {
    let mut w = World::new();
    w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(5.0, 0.5, 5.0).translation(Vector::new(0.0, -0.5, 0.0)),
    );
    let pose = Pose::from_translation(Vector::new(0.0, 1.0, 0.0));
    let imp = w
        .effects
        .insert(ImpulseBody::builder(cube()).pose(pose).build().unwrap());
    let sm = w.effects.insert(
        ShapeMatchBody::builder(cube())
            .pose(Pose::from_translation(Vector::new(2.0, 1.0, 0.0)))
            .build()
            .unwrap(),
    );
    for _ in 0..10 {
        w.step();
    }
    let (y_imp, y_sm) = (
        w.effects[imp].center_of_mass().y,
        w.effects[sm].center_of_mass().y,
    );
    w.effects[imp].params.material.friction = Real::NAN;
    w.effects[sm].params.material.restitution = 1.5;
    w.step();
    for (name, health) in [
        ("ImpulseBody", w.effects[imp].health().clone()),
        ("ShapeMatchBody", w.effects[sm].health().clone()),
    ] {
        match health {
            Health::Stopped { reason, step } => {
                println!("{name}: stopped at step {step}: {reason}");
                assert!(reason.starts_with("bad parameters:"), "{reason}");
                assert_eq!(step, 10);
            }
            Health::Active => panic!("{name}: a bad parameter went unnoticed"),
        }
    }
    // Stopped where they stood, at rest, and no longer moving.
    assert_eq!(w.effects[imp].center_of_mass().y, y_imp);
    assert_eq!(w.effects[imp].linvel(), Vector::ZERO);
    assert_eq!(w.effects[sm].center_of_mass().y, y_sm);
    w.step();
    assert_eq!(w.effects[imp].center_of_mass().y, y_imp);
    assert_eq!(w.effects[sm].center_of_mass().y, y_sm);
}
