//! Every rapier collider shape triangulates for drawing.

use super::*;

#[test]
fn collider_shapes_triangulate() {
    let pose = Pose::from_parts(
        Vector::new(1.0, 2.0, 3.0),
        Rotation::from_axis_angle(Vector::new(0.3, 1.0, -0.2).normalize(), 0.7),
    );
    let shapes: Vec<(&str, SharedShape)> = vec![
        ("ball", SharedShape::ball(0.5)),
        ("cuboid", SharedShape::cuboid(0.3, 0.4, 0.5)),
        ("capsule", SharedShape::capsule_y(0.4, 0.2)),
        ("cylinder", SharedShape::cylinder(0.4, 0.2)),
        ("cone", SharedShape::cone(0.4, 0.2)),
        (
            "round cuboid",
            SharedShape::round_cuboid(0.3, 0.3, 0.3, 0.05),
        ),
        (
            "round cylinder",
            SharedShape::round_cylinder(0.3, 0.3, 0.05),
        ),
        (
            "convex",
            SharedShape::convex_hull(&[Vector::ZERO, Vector::X, Vector::Y, Vector::Z, Vector::ONE])
                .unwrap(),
        ),
        (
            "trimesh",
            SharedShape::trimesh(vec![Vector::ZERO, Vector::X, Vector::Y], vec![[0, 1, 2]])
                .unwrap(),
        ),
        (
            "heightfield",
            SharedShape::heightfield(Array2::new(3, 4, vec![0.0; 12]), Vector::new(4.0, 1.0, 3.0)),
        ),
        ("halfspace", SharedShape::halfspace(Vector::Y)),
    ];
    for (name, shape) in &shapes {
        let mesh = collider_mesh(shape.as_ref(), &pose, *name, GREEN)
            .unwrap_or_else(|| panic!("{name} gave no mesh"));
        assert_eq!(mesh.kind, MeshKind::Collider);
        assert!(!mesh.triangles.is_empty(), "{name}");
        mesh.validate().unwrap();
    }

    // The ball's vertices lie on the sphere around the pose's origin, and the mesh encloses
    // about the sphere's volume (parry's winding is outward).
    let ball = collider_mesh(&Ball::new(0.5), &pose, "b", GREEN).unwrap();
    for p in &ball.positions {
        assert!(((*p - pose.translation).length() - 0.5).abs() < 1e-5);
    }
    let vol = TriMesh::new(ball.positions, ball.triangles)
        .unwrap()
        .mass_properties(1.0)
        .unwrap()
        .volume;
    let exact = 4.0 / 3.0 * std::f32::consts::PI * 0.125;
    assert!((vol - exact).abs() / exact < 0.03, "{vol} vs {exact}");
    let cuboid =
        collider_mesh(&Cuboid::new(Vector::new(0.3, 0.4, 0.5)), &pose, "c", GREEN).unwrap();
    let mp = TriMesh::new(cuboid.positions, cuboid.triangles)
        .unwrap()
        .mass_properties(1.0)
        .unwrap();
    assert!((mp.volume - 0.48).abs() < 1e-5);
    assert!((mp.center_of_mass - pose.translation).length() < 1e-5);

    // A half-space is a square on its plane, centred under the origin.
    let ground = Pose::from_translation(Vector::new(3.0, -1.0, 2.0));
    let plane = collider_mesh(&*SharedShape::halfspace(Vector::Y), &ground, "g", GREEN).unwrap();
    assert_eq!(plane.positions.len(), 4);
    let mut center = Vector::ZERO;
    for p in &plane.positions {
        assert!((p.y + 1.0).abs() < 1e-6);
        center += *p * 0.25;
    }
    assert!((center - Vector::new(0.0, -1.0, 0.0)).length() < 1e-5);
    let [a, b, c] = plane.triangles[0].map(|i| plane.positions[i as usize]);
    assert!(
        (b - a).cross(c - a).y > 0.0,
        "faces up, out of the half-space"
    );

    // A compound is the merge of its parts, each at its own pose.
    let parts = vec![
        (
            Pose::from_translation(Vector::X),
            SharedShape::cuboid(0.1, 0.1, 0.1),
        ),
        (Pose::from_translation(-Vector::X), SharedShape::ball(0.2)),
    ];
    let compound =
        collider_mesh(&*SharedShape::compound(parts), &Pose::IDENTITY, "k", GREEN).unwrap();
    let ball_tris = collider_mesh(&Ball::new(0.2), &Pose::IDENTITY, "b", GREEN)
        .unwrap()
        .triangles
        .len();
    assert_eq!(compound.triangles.len(), 12 + ball_tris);
    let (lo, hi) = compound.aabb().unwrap();
    assert!((lo.x + 1.2).abs() < 1e-5 && (hi.x - 1.1).abs() < 1e-5);

    // Shapes without area.
    assert!(collider_mesh(&Segment::new(Vector::ZERO, Vector::X), &pose, "s", GREEN).is_none());
}
