//! A small Bevy game with bevy_rapier bodies and pliant's effects: a flag attached to a pole, a
//! jelly block with boxes dropped on it, and a pool with floating crates.
//!
//! `cargo +nightly run --release --ignore-rust-version --features render --example flag_and_jelly`
//! (needs a GPU and a window). Space drops another box on the jelly.

use bevy::prelude::*;
use bevy_pliant::prelude::*;
use bevy_rapier3d::prelude::*;

fn main() {
    App::new()
        .add_plugins((
            DefaultPlugins,
            RapierPhysicsPlugin::<NoUserData>::default().in_fixed_schedule(),
            PliantPlugin::default().in_fixed_schedule(),
        ))
        .insert_resource(Time::<Fixed>::from_hz(60.0))
        .insert_resource(TimestepMode::Fixed {
            dt: 1.0 / 60.0,
            substeps: 1,
        })
        .add_systems(Startup, setup)
        .add_systems(Update, (drop_box, report))
        .run();
}

#[derive(Resource)]
struct Looks {
    crate_mesh: Handle<Mesh>,
    crate_material: Handle<StandardMaterial>,
}

fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    commands.spawn((
        Camera3d::default(),
        Transform::from_xyz(-1.0, 4.0, 9.0).looking_at(Vec3::new(0.0, 1.0, 0.0), Vec3::Y),
    ));
    commands.spawn((
        DirectionalLight {
            illuminance: 8000.0,
            shadow_maps_enabled: true,
            ..default()
        },
        Transform::from_xyz(4.0, 8.0, 4.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));

    // The ground.
    commands.spawn((
        RigidBody::Fixed,
        Collider::cuboid(8.0, 0.5, 8.0),
        Transform::from_xyz(0.0, -0.5, 0.0),
        Mesh3d(meshes.add(Cuboid::new(16.0, 1.0, 16.0))),
        MeshMaterial3d(materials.add(Color::srgb(0.35, 0.5, 0.3))),
    ));

    // A flag attached to a pole at two vertices of its left edge.
    let pole = commands
        .spawn((
            RigidBody::Fixed,
            Collider::cuboid(0.04, 1.6, 0.04),
            Transform::from_xyz(-3.0, 1.6, 0.0),
            Mesh3d(meshes.add(Cuboid::new(0.08, 3.2, 0.08))),
            MeshMaterial3d(materials.add(Color::srgb(0.6, 0.6, 0.65))),
        ))
        .id();
    let (nu, nv) = (18, 12);
    let flag = ClothBuilder::grid(
        Vec3::new(-2.95, 3.1, 0.0),
        Vec3::new(0.1, 0.0, 0.02),
        Vec3::new(0.0, -0.1, 0.0),
        nu,
        nv,
    )
    .density(0.3);
    commands.spawn((
        PliantBody::cloth(flag)
            .attach_here(0, pole)
            .attach_here(nu * (nv - 1), pole)
            .with_uvs(pliant::mesh::RenderMesh::grid(nu, nv).unwrap().uvs),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgb(0.8, 0.15, 0.1),
            double_sided: true,
            cull_mode: None,
            ..default()
        })),
    ));

    // A jelly block and boxes dropped on it.
    let block = TetMesh::cuboid(Vec3::new(0.8, 0.3, 0.8), [8, 3, 8])
        .unwrap()
        .translated(Vec3::new(0.0, 0.31, 0.0));
    let params = FemParameters {
        material: pliant::fem::Material::from_young_poisson(5.0e4, 0.3).unwrap(),
        substeps: 10,
        damping: 4.0,
        ..FemParameters::default()
    };
    commands.spawn((
        PliantBody::fem(FemBody::builder(block).density(200.0).parameters(params)),
        MeshMaterial3d(materials.add(Color::srgb(0.95, 0.55, 0.2))),
    ));
    let looks = Looks {
        crate_mesh: meshes.add(Cuboid::new(0.36, 0.36, 0.36)),
        crate_material: materials.add(Color::srgb(0.55, 0.4, 0.25)),
    };
    for (i, p) in [Vec3::new(-0.3, 1.2, -0.3), Vec3::new(0.35, 1.6, 0.3)]
        .into_iter()
        .enumerate()
    {
        spawn_crate(&mut commands, &looks, p, 0.4 * i as f32);
    }

    // A pool, 4 x 4 m, 0.4 m deep, with two floating crates.
    let pool = ShallowWater::builder(40, 40, 0.1)
        .origin(Vec3::new(1.5, 0.0, -2.0))
        .rest_depth(0.4);
    commands.spawn((
        PliantBody::water(pool),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgba(0.2, 0.45, 0.8, 0.7),
            alpha_mode: AlphaMode::Blend,
            double_sided: true,
            cull_mode: None,
            ..default()
        })),
    ));
    for p in [Vec3::new(2.5, 1.0, -1.0), Vec3::new(4.0, 1.5, 0.5)] {
        spawn_crate(&mut commands, &looks, p, 0.2);
    }
    commands.insert_resource(looks);
}

fn spawn_crate(commands: &mut Commands, looks: &Looks, at: Vec3, yaw: f32) {
    commands.spawn((
        RigidBody::Dynamic,
        Collider::cuboid(0.18, 0.18, 0.18),
        ColliderMassProperties::Density(400.0),
        Transform::from_translation(at).with_rotation(Quat::from_rotation_y(yaw)),
        Mesh3d(looks.crate_mesh.clone()),
        MeshMaterial3d(looks.crate_material.clone()),
    ));
}

fn drop_box(keys: Res<ButtonInput<KeyCode>>, mut commands: Commands, looks: Res<Looks>) {
    if keys.just_pressed(KeyCode::Space) {
        spawn_crate(&mut commands, &looks, Vec3::new(0.0, 2.0, 0.0), 0.3);
    }
}

/// Prints each effect's health and contacts once a second.
fn report(time: Res<Time>, mut last: Local<f32>, q: Query<&PliantDiagnostics>) {
    if time.elapsed_secs() - *last < 1.0 {
        return;
    }
    *last = time.elapsed_secs();
    for d in &q {
        println!(
            "{}: {:?}, {} contacts",
            d.name, d.diagnostics.health, d.diagnostics.contacts
        );
    }
}
