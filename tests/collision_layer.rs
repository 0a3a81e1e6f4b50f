//! The collision layer inside a world: what is skipped (sensors, rapier's soft-body frames,
//! filtered groups), and contacts against moving (kinematic) colliders.

use pliant::mesh::TriMesh;
use pliant::prelude::*;
use pliant::rigid::{ImpulseBody, ImpulseParameters};
use rapier3d::prelude::{Group, InteractionTestMode, SoftBodyBuilder};

#[derive(Clone)]
struct Probe {
    groups: InteractionGroups,
    seen: Vec<ColliderHandle>,
}

impl Effect for Probe {
    fn after_rigid(&mut self, ctx: &mut StepContext<'_>) {
        let aabb = pliant::collision::points_aabb(&[Vector::ZERO], 10.0).unwrap();
        ctx.colliders.candidates(&aabb, self.groups, &mut self.seen);
    }
}

#[test]
fn sensors_soft_frames_and_filtered_groups_are_skipped() {
    let mut w = World::new();
    let (_, solid) = w.physics.insert(
        RigidBodyBuilder::fixed(),
        ColliderBuilder::cuboid(1.0, 0.1, 1.0),
    );
    w.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(0.0, 2.0, 0.0)),
        ColliderBuilder::ball(0.5).sensor(true),
    );
    let (_, other_group) = w.physics.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(2.0, 0.0, 0.0)),
        ColliderBuilder::ball(0.5).collision_groups(InteractionGroups::new(
            Group::GROUP_2,
            Group::ALL,
            InteractionTestMode::And,
        )),
    );
    // rapier's own cloth: a hidden soft-frame body with a deformable collider.
    w.physics.insert_soft_body(SoftBodyBuilder::cloth(
        Vector::new(-0.5, 1.0, -0.5),
        Vector::X * 0.1,
        Vector::Z * 0.1,
        6,
        6,
    ));
    assert!(w.physics.colliders.len() >= 4);
    let all = w.effects.insert(Probe {
        groups: InteractionGroups::all(),
        seen: Vec::new(),
    });
    let only_1 = w.effects.insert(Probe {
        groups: InteractionGroups::new(Group::GROUP_1, Group::GROUP_1, InteractionTestMode::And),
        seen: Vec::new(),
    });
    w.step();
    assert_eq!(w.effects[all].seen, vec![solid, other_group]);
    assert_eq!(w.effects[only_1].seen, vec![solid]);
}

/// A kinematic paddle moving up at 2 m/s under a resting cube launches it: contacts use the
/// velocity relative to the moving collider.
#[test]
fn kinematic_collider_pushes_with_its_velocity() {
    let mut w = World::new();
    w.physics.gravity = Vector::ZERO;
    let (paddle, _) = w.physics.insert(
        RigidBodyBuilder::kinematic_velocity_based().linvel(Vector::new(0.0, 2.0, 0.0)),
        ColliderBuilder::cuboid(1.0, 0.1, 1.0),
    );
    let params = ImpulseParameters {
        material: ContactMaterial {
            restitution: 0.0,
            ..Default::default()
        },
        linear_damping: 0.0,
        angular_damping: 0.0,
        ..Default::default()
    };
    let h = w.effects.insert(
        ImpulseBody::builder(TriMesh::cuboid(Vector::splat(0.2)).unwrap())
            .pose(Pose::from_translation(Vector::new(0.0, 0.5, 0.0)))
            .parameters(params)
            .build()
            .unwrap(),
    );
    for _ in 0..30 {
        w.step();
    }
    let v = w.effects[h].state().linvel;
    // Pushed up to the paddle's speed (inelastic), and riding on it.
    assert!((v.y - 2.0).abs() < 0.05, "{v:?}");
    let gap = w.effects[h].state().center_of_mass.y
        - 0.2
        - w.physics.bodies[paddle].translation().y
        - 0.1;
    // Within one substep of the paddle's motion (2 m/s x 1/240 s); without the sub-frame rewind
    // of the collider it led by a whole frame (0.033 m).
    assert!(gap.abs() < 0.009, "gap {gap}");
}
