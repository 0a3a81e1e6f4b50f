//! Mesh sequences (OBJ, PLY) and the PNG/GIF recorder.

use super::*;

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
