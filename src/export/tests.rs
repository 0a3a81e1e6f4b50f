use super::*;
use crate::error::PliantError;
use crate::math::{Pose, Rotation};
use crate::mesh::TriMesh;
use image::{AnimationDecoder, Rgb, RgbImage};
use rapier3d::parry::shape::{Ball, Cuboid, Segment, SharedShape};
use rapier3d::parry::utils::Array2;

const RED: [u8; 3] = [220, 60, 50];
const GREEN: [u8; 3] = [60, 170, 80];

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("pliant-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn cube(name: &str, center: Vector, half: Real, color: [u8; 3], kind: MeshKind) -> FrameMesh {
    let mesh = TriMesh::cuboid(Vector::splat(half))
        .unwrap()
        .translated(center);
    FrameMesh::from_trimesh(name, &mesh, color, kind)
}

fn is_reddish(p: &Rgb<u8>) -> bool {
    p[0] as i32 > p[1] as i32 + 50 && p[0] as i32 > p[2] as i32 + 50
}

fn is_greenish(p: &Rgb<u8>) -> bool {
    p[1] as i32 > p[0] as i32 + 10 && p[1] as i32 > p[2] as i32 + 5
}

fn count(image: &RgbImage, f: impl Fn(&Rgb<u8>) -> bool) -> usize {
    image.pixels().filter(|p| f(p)).count()
}

/// Neutral grey pixels clearly darker than the background: grid lines.
fn grid_pixels(image: &RgbImage, background: [u8; 3]) -> usize {
    count(image, |p| {
        let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
        (r - g).abs() <= 6 && (g - b).abs() <= 6 && r < background[0] as i32 - 15
    })
}

fn scene() -> Frame {
    let ground = Cuboid::new(Vector::new(0.4, 0.2, 0.4));
    let ground_pose = Pose::from_translation(Vector::new(-1.0, 0.2, -0.6));
    Frame::new(0.0)
        .with(collider_mesh(&ground, &ground_pose, "box collider", GREEN).unwrap())
        .with(cube(
            "body",
            Vector::new(0.4, 0.35, 0.2),
            0.35,
            RED,
            MeshKind::Body,
        ))
}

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

fn two_mesh_frame() -> Frame {
    let body = cube(
        "my body",
        Vector::new(0.0, 0.5, 0.0),
        0.25,
        RED,
        MeshKind::Body,
    );
    let sphere = TriMesh::icosphere(0.3, 1)
        .unwrap()
        .translated(Vector::new(1.0, 0.3, 0.0));
    Frame::new(0.25).with(body).with(FrameMesh::from_trimesh(
        "pool",
        &sphere,
        [30, 90, 200],
        MeshKind::Water,
    ))
}

#[test]
fn obj_sequence_parses_back_with_tobj() {
    let dir = temp_dir("export-obj");
    let mut writer = MeshSequenceWriter::new(&dir, MeshFormat::Obj).unwrap();
    let frame = two_mesh_frame();
    let first = writer.write(&frame).unwrap();
    let second = writer.write(&frame).unwrap();
    assert_eq!(first, dir.join("frame_00000.obj"));
    assert_eq!(second, dir.join("frame_00001.obj"));
    assert_eq!(writer.frames_written(), 2);

    let options = tobj::LoadOptions {
        triangulate: true,
        ..Default::default()
    };
    let (models, materials) = tobj::load_obj(&first, &options).unwrap();
    assert_eq!(models.len(), 2);
    assert_eq!(models[0].name, "my_body");
    assert_eq!(models[1].name, "pool");
    assert_eq!(models[0].mesh.positions.len() / 3, 8);
    assert_eq!(models[0].mesh.indices.len() / 3, 12);
    assert_eq!(models[1].mesh.positions.len() / 3, 42);
    assert_eq!(models[1].mesh.indices.len() / 3, 80);
    let materials = materials.unwrap();
    assert_eq!(materials.len(), 2);
    assert!(models.iter().all(|m| m.mesh.material_id.is_some()));
    // World coordinates survive.
    let loaded = TriMesh::load_obj(&first).unwrap();
    assert_eq!(loaded.num_vertices(), 50);
    let (lo, hi) = loaded.aabb();
    assert!((lo.y - 0.0).abs() < 1e-6 && (hi.x - 1.3).abs() < 1e-6);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ply_header_and_body() {
    let dir = temp_dir("export-ply");
    let mut writer = MeshSequenceWriter::new(&dir, MeshFormat::Ply).unwrap();
    let path = writer.write(&two_mesh_frame()).unwrap();
    assert_eq!(path, dir.join("frame_00000.ply"));
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "ply");
    assert_eq!(lines[1], "format ascii 1.0");
    let header_end = lines.iter().position(|l| *l == "end_header").unwrap();
    let header = &lines[..header_end];
    for expected in [
        "element vertex 50",
        "property float x",
        "property float y",
        "property float z",
        "property uchar red",
        "property uchar green",
        "property uchar blue",
        "element face 92",
        "property list uchar uint vertex_indices",
    ] {
        assert!(header.contains(&expected), "missing {expected:?}");
    }
    let body = &lines[header_end + 1..];
    assert_eq!(body.len(), 50 + 92);
    assert!(body[0].ends_with(" 220 60 50"));
    // Faces of the second mesh are offset by the first mesh's vertices.
    let last: Vec<u32> = body[body.len() - 1]
        .split(' ')
        .map(|s| s.parse().unwrap())
        .collect();
    assert_eq!(last[0], 3);
    assert!(last[1..].iter().all(|&i| (8..50).contains(&i)));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sequence_writer_rejects_bad_meshes_and_paths() {
    let dir = temp_dir("export-bad");
    let mut writer = MeshSequenceWriter::new(&dir, MeshFormat::Obj).unwrap();
    let mut frame = two_mesh_frame();
    frame.meshes[1].triangles[3] = [0, 1, 999];
    assert!(matches!(
        writer.write(&frame),
        Err(PliantError::BadIndex {
            index: 3,
            vertex: 999,
            ..
        })
    ));
    frame.meshes[1].triangles[3] = [0, 1, 2];
    frame.meshes[0].positions[5].x = Real::NAN;
    assert!(matches!(
        writer.write(&frame),
        Err(PliantError::NonFinite { index: 5, .. })
    ));
    assert_eq!(writer.frames_written(), 0);
    assert!(!dir.join("frame_00000.obj").exists());
    // A directory path that is a file.
    let file = dir.join("not-a-dir");
    std::fs::write(&file, "x").unwrap();
    assert!(matches!(
        MeshSequenceWriter::new(file.join("sub"), MeshFormat::Ply),
        Err(PliantError::Write { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn recorder_writes_png_and_looping_gif() {
    let dir = temp_dir("export-gif");
    let preview = Preview::new(PreviewSettings {
        width: 160,
        height: 100,
        ..Default::default()
    })
    .unwrap();
    let mut recorder = PreviewRecorder::new(preview)
        .with_stride(2)
        .with_max_frames(3)
        .with_gif_downscale(2);
    assert!(matches!(
        recorder.save_png(dir.join("none.png")),
        Err(PliantError::Empty { .. })
    ));
    let mut kept = 0;
    for step in 0..10 {
        let y = 0.3 + 0.1 * step as Real;
        let frame = Frame::new(step as Real / 60.0).with(cube(
            "b",
            Vector::new(0.0, y, 0.0),
            0.2,
            RED,
            MeshKind::Body,
        ));
        kept += recorder.record(&frame) as usize;
    }
    assert_eq!(kept, 3);
    assert_eq!(recorder.len(), 3);
    let gif = dir.join("run.gif");
    recorder.write_gif(&gif, 40).unwrap();
    let bytes = std::fs::read(&gif).unwrap();
    assert!(bytes.starts_with(b"GIF89a"));
    let decoder = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap();
    let frames = decoder.into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), 3);
    assert_eq!(frames[0].buffer().dimensions(), (80, 50));
    assert_eq!(frames[0].delay().numer_denom_ms(), (40, 1));

    let png = dir.join("last.png");
    recorder.save_png(&png).unwrap();
    let back = image::open(&png).unwrap();
    assert_eq!((back.width(), back.height()), (160, 100));

    // Frames of different sizes cannot make one GIF.
    recorder.push_image(RgbImage::new(10, 10));
    let mut small = PreviewRecorder::new(recorder.preview().clone());
    small.push_image(RgbImage::new(10, 10));
    small.push_image(RgbImage::new(12, 10));
    assert!(matches!(
        small.write_gif(dir.join("bad.gif"), 40),
        Err(PliantError::BadParameter { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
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
fn render_time_for_twenty_thousand_triangles() {
    let sphere = TriMesh::icosphere(0.5, 5)
        .unwrap()
        .translated(Vector::new(0.0, 0.5, 0.0));
    let frame = Frame::new(0.0)
        .with(FrameMesh::from_trimesh(
            "ball",
            &sphere,
            RED,
            MeshKind::Body,
        ))
        .with(
            collider_mesh(
                &Cuboid::new(Vector::new(2.0, 0.05, 2.0)),
                &Pose::from_translation(Vector::new(0.0, -0.05, 0.0)),
                "ground",
                GREEN,
            )
            .unwrap(),
        );
    assert!(frame.num_triangles() > 20_000);
    let preview = Preview::new(PreviewSettings {
        camera: Camera::looking_at_frame(&frame),
        ..Default::default()
    })
    .unwrap();
    let _ = preview.render(&frame); // warm-up
    let runs = 10;
    let start = std::time::Instant::now();
    for _ in 0..runs {
        std::hint::black_box(preview.render(&frame));
    }
    let ms = start.elapsed().as_secs_f64() * 1e3 / runs as f64;
    println!(
        "render 640x400, {} triangles: {ms:.2} ms",
        frame.num_triangles()
    );
    if !cfg!(debug_assertions) {
        assert!(ms < 100.0, "{ms} ms");
    }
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
