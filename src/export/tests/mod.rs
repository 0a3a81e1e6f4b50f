//! Tests of the export layer: the preview renderer, collider triangulation, the writers.

mod preview;
mod shapes;
mod writers;

use super::*;
use crate::error::PliantError;
use crate::math::{Pose, Rotation};
use crate::mesh::TriMesh;
use image::{AnimationDecoder, Rgb, RgbImage};
use rapier3d::parry::shape::{Ball, Cuboid, Segment, SharedShape};
use rapier3d::parry::utils::Array2;

pub(super) const RED: [u8; 3] = [220, 60, 50];
pub(super) const GREEN: [u8; 3] = [60, 170, 80];

pub(super) fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("pliant-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub(super) fn cube(
    name: &str,
    center: Vector,
    half: Real,
    color: [u8; 3],
    kind: MeshKind,
) -> FrameMesh {
    let mesh = TriMesh::cuboid(Vector::splat(half))
        .unwrap()
        .translated(center);
    FrameMesh::from_trimesh(name, &mesh, color, kind)
}

pub(super) fn is_reddish(p: &Rgb<u8>) -> bool {
    p[0] as i32 > p[1] as i32 + 50 && p[0] as i32 > p[2] as i32 + 50
}

pub(super) fn is_greenish(p: &Rgb<u8>) -> bool {
    p[1] as i32 > p[0] as i32 + 10 && p[1] as i32 > p[2] as i32 + 5
}

pub(super) fn count(image: &RgbImage, f: impl Fn(&Rgb<u8>) -> bool) -> usize {
    image.pixels().filter(|p| f(p)).count()
}

/// Neutral grey pixels clearly darker than the background: grid lines.
pub(super) fn grid_pixels(image: &RgbImage, background: [u8; 3]) -> usize {
    count(image, |p| {
        let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
        (r - g).abs() <= 6 && (g - b).abs() <= 6 && r < background[0] as i32 - 15
    })
}

pub(super) fn scene() -> Frame {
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
