//! A collider's boundary as a closed, outward-wound triangle mesh in world coordinates, for the
//! exact footprint ([`super::clip`]): exact for cuboids, convex polyhedra and (closed) triangle
//! meshes; balls and capsules (and cylinders, cones) are tessellated finely and scaled about
//! their axis so that the mesh's volume is the shape's exact volume.

use rapier3d::parry::shape::{Shape, TypedShape};

use crate::math::{Pose, Real, Vector};

/// Segments around a ball's or capsule's axis, and from pole to pole.
const AROUND: u32 = 48;
const POLE_TO_POLE: u32 = 24;

/// Appends the boundary of `shape` at `pose` (`y` above `floor`) to `vertices` / `triangles`.
/// `false` if the shape has no closed boundary this knows (a half space, a height field, a
/// polyline, a voxel set, round shapes): the caller then samples it with vertical lines.
pub(super) fn append_mesh(
    shape: &dyn Shape,
    pose: &Pose,
    floor: f64,
    vertices: &mut Vec<[f64; 3]>,
    triangles: &mut Vec<[u32; 3]>,
) -> bool {
    let mut push = |vs: &[Vector], ts: &[[u32; 3]], pose: &Pose| {
        let base = vertices.len() as u32;
        vertices.extend(vs.iter().map(|&v| {
            let w = pose.rotation * v + pose.translation;
            [w.x as f64, w.y as f64 - floor, w.z as f64]
        }));
        triangles.extend(ts.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base]));
    };
    match shape.as_typed_shape() {
        TypedShape::Cuboid(c) => {
            let (v, t) = c.to_trimesh();
            push(&v, &t, pose);
        }
        TypedShape::ConvexPolyhedron(c) => {
            let (v, t) = c.to_trimesh();
            push(&v, &t, pose);
        }
        TypedShape::TriMesh(m) => push(m.vertices(), m.indices(), pose),
        TypedShape::Ball(b) => {
            let (mut v, t) = b.to_trimesh(AROUND, POLE_TO_POLE);
            let exact = 4.0 / 3.0 * std::f64::consts::PI * (b.radius as f64).powi(3);
            let k = (exact / volume(&v, &t)).cbrt() as Real;
            for p in &mut v {
                *p *= k;
            }
            push(&v, &t, pose);
        }
        TypedShape::Capsule(c) => {
            let local = rapier3d::parry::shape::Capsule::new_y(c.half_height(), c.radius);
            let (mut v, t) = local.to_trimesh(AROUND, POLE_TO_POLE);
            let (r, hh) = (c.radius as f64, c.half_height() as f64);
            let pi = std::f64::consts::PI;
            let exact = pi * r * r * 2.0 * hh + 4.0 / 3.0 * pi * r.powi(3);
            // The offsets from the axis scaled by `k`: the cylinder's volume goes as `k^2`,
            // the caps' as `k^3`.
            let n = AROUND as f64;
            let cylinder = 0.5 * n * (2.0 * pi / n).sin() * r * r * 2.0 * hh;
            let caps = volume(&v, &t) - cylinder;
            let mut k = 1.0f64;
            for _ in 0..8 {
                let f = k * k * cylinder + k * k * k * caps - exact;
                let df = 2.0 * k * cylinder + 3.0 * k * k * caps;
                k -= f / df;
            }
            for p in &mut v {
                let a = Vector::new(0.0, p.y.clamp(-c.half_height(), c.half_height()), 0.0);
                *p = a + (*p - a) * k as Real;
            }
            // The capsule's own frame: its segment's centre, its axis along local y.
            let centre = c.center();
            let axis = c.segment.b - c.segment.a;
            let turn =
                crate::math::Rotation::from_rotation_arc(Vector::Y, axis.normalize_or(Vector::Y));
            let frame = Pose::from_parts(centre, turn);
            let world = Pose::from_parts(
                pose.rotation * frame.translation + pose.translation,
                pose.rotation * frame.rotation,
            );
            push(&v, &t, &world);
        }
        TypedShape::Cylinder(c) => {
            let (v, t) = c.to_trimesh(AROUND);
            push(&v, &t, pose);
        }
        TypedShape::Cone(c) => {
            let (v, t) = c.to_trimesh(AROUND);
            push(&v, &t, pose);
        }
        TypedShape::Compound(c) => {
            for (local, part) in c.shapes() {
                let world = Pose::from_parts(
                    pose.rotation * local.translation + pose.translation,
                    pose.rotation * local.rotation,
                );
                if !append_mesh(part.as_ref(), &world, floor, vertices, triangles) {
                    return false;
                }
            }
        }
        _ => return false,
    }
    true
}

/// Volume enclosed by a closed, outward-wound mesh (m³).
pub(super) fn volume(v: &[Vector], t: &[[u32; 3]]) -> f64 {
    t.iter()
        .map(|&[a, b, c]| {
            let (a, b, c) = (v[a as usize], v[b as usize], v[c as usize]);
            a.as_dvec3().dot(b.as_dvec3().cross(c.as_dvec3())) / 6.0
        })
        .sum()
}
