//! The software preview: visibility, clipping, translucency, settings, framing, cost.

use super::*;

#[test]
fn render_shows_body_collider_grid_and_background() {
    let frame = scene();
    let settings = PreviewSettings {
        camera: Camera::fit(Vector::new(-1.5, 0.0, -1.0), Vector::new(1.0, 0.7, 0.6)),
        ..Default::default()
    };
    let image = Preview::new(settings).unwrap().render(&frame);
    assert_eq!(image.dimensions(), (640, 400));
    let total = (640 * 400) as usize;
    let red = count(&image, is_reddish);
    let green = count(&image, is_greenish);
    let background = count(&image, |p| p.0 == settings.background);
    let grid = grid_pixels(&image, settings.background);
    assert!(red > total / 50, "body pixels: {red}");
    assert!(green > total / 200, "collider pixels: {green}");
    assert!(background > total / 10, "background pixels: {background}");
    assert!(grid > 500, "grid pixels: {grid}");

    // Without the grid, no grid-like pixels remain.
    let no_grid = Preview::new(PreviewSettings {
        draw_grid: false,
        ..settings
    })
    .unwrap()
    .render(&frame);
    assert_eq!(grid_pixels(&no_grid, settings.background), 0);
    // The body is shaded: its faces are not all one colour.
    let mut shades: Vec<[u8; 3]> = image
        .pixels()
        .filter(|p| is_reddish(p))
        .map(|p| p.0)
        .collect();
    shades.sort();
    shades.dedup();
    assert!(shades.len() >= 3, "{shades:?}");

    // Keep a copy to look at.
    let path = std::env::temp_dir().join("pliant-preview-test.png");
    save_png(&image, &path).unwrap();
}

#[test]
fn z_buffer_not_draw_order_decides_visibility() {
    let camera = Camera {
        eye: Vector::new(0.0, 0.0, 5.0),
        target: Vector::ZERO,
        up: Vector::Y,
        fov_y_degrees: 40.0,
    };
    let settings = PreviewSettings {
        camera,
        draw_grid: false,
        ..Default::default()
    };
    let preview = Preview::new(settings).unwrap();
    let wall = |z: Real| {
        let c = Cuboid::new(Vector::new(1.0, 1.0, 0.1));
        collider_mesh(
            &c,
            &Pose::from_translation(Vector::new(0.0, 0.0, z)),
            "wall",
            GREEN,
        )
        .unwrap()
    };
    let body = |z: Real| cube("body", Vector::new(0.0, 0.0, z), 0.2, RED, MeshKind::Body);
    for body_first in [true, false] {
        let (a, b) = (body(1.0), wall(-1.0));
        let meshes = if body_first { vec![a, b] } else { vec![b, a] };
        let image = preview.render(&Frame { time: 0.0, meshes });
        assert!(is_reddish(image.get_pixel(320, 200)), "body in front");
        assert!(is_greenish(image.get_pixel(320, 120)), "wall around it");
        // Now the wall is in front and hides the body completely.
        let (a, b) = (body(-1.0), wall(1.0));
        let meshes = if body_first { vec![a, b] } else { vec![b, a] };
        let image = preview.render(&Frame { time: 0.0, meshes });
        assert!(is_greenish(image.get_pixel(320, 200)));
        assert_eq!(count(&image, is_reddish), 0);
    }
}

#[test]
fn triangles_crossing_the_near_plane_are_clipped_not_dropped() {
    // A big floor that reaches behind the camera: every triangle crosses the near plane.
    let floor = FrameMesh::new(
        "floor",
        vec![
            Vector::new(-50.0, 0.0, -50.0),
            Vector::new(50.0, 0.0, -50.0),
            Vector::new(50.0, 0.0, 50.0),
            Vector::new(-50.0, 0.0, 50.0),
        ],
        vec![[0, 2, 1], [0, 3, 2]],
        RED,
        MeshKind::Body,
    );
    let settings = PreviewSettings {
        camera: Camera {
            eye: Vector::new(0.0, 1.0, 0.0),
            target: Vector::new(0.0, 0.0, -3.0),
            up: Vector::Y,
            fov_y_degrees: 60.0,
        },
        draw_grid: false,
        ..Default::default()
    };
    let image = Preview::new(settings)
        .unwrap()
        .render(&Frame::new(0.0).with(floor));
    // The whole lower half is floor.
    for x in (0..640).step_by(40) {
        for y in (250..400).step_by(30) {
            assert!(is_reddish(image.get_pixel(x, y)), "hole at ({x}, {y})");
        }
    }
    // Above the horizon there is sky.
    assert_eq!(image.get_pixel(320, 5).0, settings.background);
}

#[test]
fn water_is_translucent() {
    let settings = PreviewSettings {
        camera: Camera {
            eye: Vector::new(0.0, 3.0, 0.01),
            target: Vector::ZERO,
            up: Vector::Y,
            fov_y_degrees: 40.0,
        },
        draw_grid: false,
        ..Default::default()
    };
    let preview = Preview::new(settings).unwrap();
    let water = FrameMesh::new(
        "water",
        vec![
            Vector::new(-2.0, 0.5, -2.0),
            Vector::new(2.0, 0.5, -2.0),
            Vector::new(2.0, 0.5, 2.0),
            Vector::new(-2.0, 0.5, 2.0),
        ],
        vec![[0, 2, 1], [0, 3, 2]],
        [40, 120, 220],
        MeshKind::Water,
    );
    let body = cube("body", Vector::ZERO, 0.3, RED, MeshKind::Body);
    let both = preview.render(&Frame::new(0.0).with(body.clone()).with(water.clone()));
    let water_only = preview.render(&Frame::new(0.0).with(water));
    let body_only = preview.render(&Frame::new(0.0).with(body));
    let (c, w, b) = (
        both.get_pixel(320, 200).0,
        water_only.get_pixel(320, 200).0,
        body_only.get_pixel(320, 200).0,
    );
    assert_ne!(c, w);
    assert_ne!(c, b);
    // The water is bluish; over the body it is bluer than the body and has the body's low
    // green showing through.
    assert!(w[2] > w[0] + 50, "{w:?}");
    assert!(c[2] > b[2] + 40 && c[1] + 30 < w[1], "{c:?} {w:?} {b:?}");
}

#[test]
fn preview_settings_are_checked() {
    let ok = PreviewSettings::default();
    Preview::new(ok).unwrap();
    let bad = [
        PreviewSettings { width: 0, ..ok },
        PreviewSettings {
            supersampling: 5,
            ..ok
        },
        PreviewSettings { ambient: 1.5, ..ok },
        PreviewSettings {
            grid_spacing: 0.0,
            ..ok
        },
        PreviewSettings {
            light_dir: Vector::ZERO,
            ..ok
        },
        PreviewSettings {
            camera: Camera {
                fov_y_degrees: 0.0,
                ..ok.camera
            },
            ..ok
        },
        PreviewSettings {
            camera: Camera {
                target: ok.camera.eye,
                ..ok.camera
            },
            ..ok
        },
        PreviewSettings {
            camera: Camera {
                up: ok.camera.target - ok.camera.eye,
                ..ok.camera
            },
            ..ok
        },
    ];
    for s in bad {
        assert!(
            matches!(Preview::new(s), Err(PliantError::BadParameter { .. })),
            "{s:?}"
        );
    }
    let mut preview = Preview::new(ok).unwrap();
    let nan = Camera {
        eye: Vector::new(Real::NAN, 0.0, 0.0),
        ..ok.camera
    };
    assert!(matches!(
        preview.set_camera(nan),
        Err(PliantError::NonFinite { .. })
    ));
    assert_eq!(preview.settings().camera, ok.camera);
    // Grid settings do not matter when the grid is off.
    Preview::new(PreviewSettings {
        draw_grid: false,
        grid_spacing: 0.0,
        ..ok
    })
    .unwrap();
}

#[test]
fn bad_frame_meshes_are_skipped_when_rendering() {
    let mut body = cube("b", Vector::new(0.0, 0.3, 0.0), 0.2, RED, MeshKind::Body);
    body.triangles.push([0, 1, 100]);
    body.positions.push(Vector::splat(Real::NAN));
    body.triangles.push([0, 1, 8]);
    let frame = Frame::new(0.0).with(body);
    let preview = Preview::new(PreviewSettings {
        camera: Camera::looking_at_frame(&frame),
        ..Default::default()
    })
    .unwrap();
    // The NaN vertex makes the bounding box unusable; the camera falls back to all meshes,
    // then to the default.
    let image = preview.render(&frame);
    assert!(count(&image, is_reddish) > 100);
}

#[test]
fn camera_fits_the_bodies() {
    let frame = scene();
    let camera = Camera::looking_at_frame(&frame);
    // Bodies only: the target is the body's centre.
    assert!((camera.target - Vector::new(0.4, 0.35, 0.2)).length() < 1e-5);
    let dir = (camera.eye - camera.target).normalize();
    assert!((dir - Camera::default_view_direction()).length() < 1e-5);
    assert_eq!(
        Camera::looking_at_frame(&Frame::new(0.0)),
        Camera::default()
    );
}

#[test]
fn rich_scene_renders_every_kind() {
    // Ground half-space, a few colliders, an asymmetric body, an open cloth sheet and a wavy
    // water surface: a smoke test that also leaves a picture to look at.
    let mut frame = Frame::new(1.5);
    frame.meshes.extend(collider_mesh(
        &*SharedShape::halfspace(Vector::Y),
        &Pose::IDENTITY,
        "ground",
        [170, 170, 160],
    ));
    frame.meshes.extend(collider_mesh(
        &*SharedShape::ball(0.35),
        &Pose::from_translation(Vector::new(-0.9, 0.35, -0.4)),
        "ball",
        [90, 110, 200],
    ));
    frame.meshes.extend(collider_mesh(
        &*SharedShape::capsule_x(0.3, 0.15),
        &Pose::from_parts(Vector::new(0.9, 0.15, -0.6), Rotation::from_rotation_y(0.6)),
        "capsule",
        [200, 170, 60],
    ));
    let body = TriMesh::asymmetric_body().transformed(&Pose::from_parts(
        Vector::new(0.0, 0.25, 0.0),
        Rotation::from_rotation_y(-0.5),
    ));
    frame
        .meshes
        .push(FrameMesh::from_trimesh("bunny", &body, RED, MeshKind::Body));
    // Cloth: an open, draped 20 x 20 sheet over the ball.
    let n = 20;
    let mut cloth_p = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (u, v) = (i as Real / n as Real - 0.5, j as Real / n as Real - 0.5);
            let r2 = u * u + v * v;
            let y = 0.75 - 0.9 * r2;
            cloth_p.push(Vector::new(-0.9 + 1.2 * u, y, -0.4 + 1.2 * v));
        }
    }
    let mut cloth_t = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = (j * (n + 1) + i) as u32;
            let b = a + 1;
            let c = a + (n + 1) as u32;
            let d = c + 1;
            cloth_t.push([a, c, b]);
            cloth_t.push([b, c, d]);
        }
    }
    frame.meshes.push(FrameMesh::new(
        "cloth",
        cloth_p,
        cloth_t,
        [240, 240, 235],
        MeshKind::Body,
    ));
    // Water: a wavy 1.6 x 1.2 m pool surface in front.
    let (nx, nz) = (32, 24);
    let mut water_p = Vec::new();
    for j in 0..=nz {
        for i in 0..=nx {
            let (x, z) = (
                -0.8 + 1.6 * i as Real / nx as Real,
                0.5 + 1.2 * j as Real / nz as Real,
            );
            water_p.push(Vector::new(
                x,
                0.12 + 0.03 * (6.0 * x).sin() * (5.0 * z).cos(),
                z,
            ));
        }
    }
    let mut water_t = Vec::new();
    for j in 0..nz {
        for i in 0..nx {
            let a = (j * (nx + 1) + i) as u32;
            let c = a + (nx + 1) as u32;
            water_t.push([a, c, a + 1]);
            water_t.push([a + 1, c, c + 1]);
        }
    }
    frame.meshes.push(FrameMesh::new(
        "water",
        water_p,
        water_t,
        [60, 140, 220],
        MeshKind::Water,
    ));
    // A submerged box, seen through the water.
    frame.meshes.push(cube(
        "sunk",
        Vector::new(0.3, 0.05, 1.0),
        0.08,
        [240, 200, 40],
        MeshKind::Body,
    ));

    let (lo, hi) = frame.aabb_of_kinds(|k| k != MeshKind::Collider).unwrap();
    let settings = PreviewSettings {
        camera: Camera::fit(lo.min(Vector::new(-1.3, 0.0, -1.0)), hi),
        ..Default::default()
    };
    let image = Preview::new(settings).unwrap().render(&frame);
    assert!(count(&image, is_reddish) > 1000);
    assert!(count(&image, |p| p.0 == settings.background) > 1000);
    save_png(
        &image,
        std::env::temp_dir().join("pliant-preview-scene.png"),
    )
    .unwrap();
    let smooth = Preview::new(PreviewSettings {
        supersampling: 2,
        ..settings
    })
    .unwrap()
    .render(&frame);
    save_png(
        &smooth,
        std::env::temp_dir().join("pliant-preview-scene-ss2.png"),
    )
    .unwrap();
}
