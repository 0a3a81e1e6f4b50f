//! Cost of the software preview renderer: one 640 x 400 picture of an icosphere of 20,480
//! triangles on a box, the size of a typical scene's frame. Target: median under 100 ms per
//! picture (an example scene renders one picture per recorded frame). The target is printed as a
//! verdict, never asserted: machines are shared.
//!
//! Run: `cargo bench --bench preview` (`-- --quick` for 5 pictures instead of 30).

use std::time::Instant;

use pliant::export::{collider_mesh, Camera, Frame, FrameMesh, MeshKind, Preview, PreviewSettings};
use pliant::mesh::TriMesh;
use rapier3d::parry::shape::Cuboid;
use rapier3d::prelude::*;

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let sphere = TriMesh::icosphere(0.5, 5)
        .expect("icosphere")
        .translated(Vector::new(0.0, 0.5, 0.0));
    let ground = collider_mesh(
        &Cuboid::new(Vector::new(2.0, 0.05, 2.0)),
        &Pose::from_translation(Vector::new(0.0, -0.05, 0.0)),
        "ground",
        [60, 170, 80],
    )
    .expect("box mesh");
    let frame = Frame::new(0.0)
        .with(FrameMesh::from_trimesh(
            "ball",
            &sphere,
            [220, 60, 50],
            MeshKind::Body,
        ))
        .with(ground);
    let preview = Preview::new(PreviewSettings {
        camera: Camera::looking_at_frame(&frame),
        ..Default::default()
    })
    .expect("preview settings");
    let _ = preview.render(&frame); // warm-up
    let runs = if quick { 5 } else { 30 };
    let mut ms: Vec<f64> = (0..runs)
        .map(|_| {
            let t0 = Instant::now();
            std::hint::black_box(preview.render(&frame));
            t0.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    let median = ms[ms.len() / 2];
    println!(
        "preview 640x400, {} triangles: median {median:.2} ms over {runs} pictures (min {:.2}, max {:.2})",
        frame.num_triangles(),
        ms[0],
        ms[ms.len() - 1]
    );
    println!(
        "target median < 100 ms: {}",
        if median < 100.0 { "met" } else { "MISSED" }
    );
}
