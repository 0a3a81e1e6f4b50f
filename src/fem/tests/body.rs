//! Tests of a [`FemBody`]: its gather loop against the energy, and the checks at step time.

use super::kernel::classic;
use super::Rng;
use crate::fem::*;
use crate::math::{Real, Vector};

#[test]
fn body_gather_matches_finite_differences_of_the_total_energy() {
    let mesh = TetMesh::cuboid(Vector::new(0.5, 0.4, 0.3), [2, 2, 2]).unwrap();
    let mut rng = Rng(99);
    for model in Model::ALL {
        let mut body = FemBody::builder(mesh.clone())
            .material(classic(model))
            .build()
            .unwrap();
        for p in body.positions_mut() {
            *p += rng.vec() * 0.04;
        }
        let (f, _) = body.elastic_forces();
        let scale = f.iter().map(|f| f.length_squared()).sum::<Real>().sqrt();
        let h = 1.0e-3;
        let mut err2 = 0.0;
        for i in [0usize, 5, 13, 26] {
            for (axis, &fa) in f[i].to_array().iter().enumerate() {
                body.positions_mut()[i][axis] += h;
                let ep = body.elastic_energy();
                body.positions_mut()[i][axis] -= 2.0 * h;
                let em = body.elastic_energy();
                body.positions_mut()[i][axis] += h;
                err2 += (-(ep - em) / (2.0 * h) - fa).powi(2);
            }
        }
        // Only 12 of the 81 components are checked: compare to their share of the norm.
        let checked: Real = [0usize, 5, 13, 26]
            .iter()
            .map(|&i| f[i].length_squared())
            .sum::<Real>()
            .sqrt();
        assert!(
            err2.sqrt() < 2e-3 * checked.max(1e-3 * scale),
            "{model:?}: {} vs {checked}",
            err2.sqrt()
        );
        let total: Vector = f.iter().copied().sum();
        assert!(
            total.length() < 1e-4 * scale,
            "{model:?}: net force {total:?}"
        );
    }
}

#[test]
fn a_bad_parameter_set_between_steps_stops_the_body_with_the_reason() {
    let mesh = TetMesh::cuboid(Vector::splat(0.2), [2, 2, 2]).unwrap();
    let mut world = crate::World::new();
    let h = world.effects.insert(
        FemBody::builder(mesh)
            .pose(crate::math::Pose::from_translation(Vector::new(
                0.0, 1.0, 0.0,
            )))
            .build()
            .unwrap(),
    );
    world.step();
    assert!(world.effects[h].health().is_active());
    assert_eq!(world.effects[h].steps(), 1);
    let before = world.effects[h].positions().to_vec();
    world.effects[h].params.contact.thickness = -1.0;
    world.step();
    let body = &world.effects[h];
    match body.health() {
        crate::Health::Stopped { reason, step } => {
            assert!(reason.starts_with("bad parameters: "), "{reason}");
            assert!(reason.contains("thickness"), "{reason}");
            assert_eq!(*step, 1);
        }
        crate::Health::Active => panic!("a negative thickness was accepted"),
    }
    // Rolled back to the state the frame began in, at rest; the world keeps stepping.
    assert_eq!(body.positions(), &before[..]);
    assert!(body.velocities().iter().all(|v| *v == Vector::ZERO));
    assert_eq!(body.steps(), 1);
    world.step();
    assert_eq!(world.effects[h].positions(), &before[..]);
}

#[test]
fn contact_parameters_are_validated_by_the_shared_check() {
    let mesh = TetMesh::cuboid(Vector::splat(0.2), [1, 1, 1]).unwrap();
    let mut params = FemParameters::default();
    params.contact.resting_speed = -0.1;
    assert!(matches!(
        FemBody::builder(mesh).parameters(params).build(),
        Err(crate::error::PliantError::BadParameter {
            name: "resting_speed",
            ..
        })
    ));
}
