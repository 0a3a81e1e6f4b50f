//! Triangulating rapier collider shapes for drawing.

use rapier3d::parry::shape::{Cone, Cuboid, Cylinder, Shape, TypedShape};

use super::{FrameMesh, MeshKind};
use crate::math::{Pose, Real, Vector};

/// Angular subdivisions used by [`collider_mesh`] for round shapes (balls, capsules,
/// cylinders, cones): 32 segments around, 16 from pole to pole.
pub const DEFAULT_SUBDIVISIONS: u32 = 32;

/// Side length (m) of the square drawn for a half-space (an infinite plane).
pub const HALF_SPACE_SIZE: Real = 20.0;

/// A drawable triangle mesh of a rapier collider shape at `pose`, tagged
/// [`MeshKind::Collider`], or `None` for shapes without area (segments, polylines) and custom
/// shapes.
///
/// - `shape`: any parry shape, for example `collider.shape()`;
/// - `pose`: where it is, for example `collider.position()`;
/// - `name`, `color`: copied into the [`FrameMesh`].
///
/// Shapes are triangulated with parry's `to_trimesh` at [`DEFAULT_SUBDIVISIONS`]; see
/// [`collider_triangles`] for what each shape becomes.
pub fn collider_mesh(
    shape: &dyn Shape,
    pose: &Pose,
    name: impl Into<String>,
    color: [u8; 3],
) -> Option<FrameMesh> {
    let (positions, triangles) = collider_triangles(shape, pose, DEFAULT_SUBDIVISIONS)?;
    Some(FrameMesh::new(
        name,
        positions,
        triangles,
        color,
        MeshKind::Collider,
    ))
}

/// World-space vertices and triangles of a collider shape at `pose`, or `None` if it has no
/// surface to draw.
///
/// - `subdivisions`: segments around round shapes (at least 3 are used); pole-to-pole rings
///   are half of that.
///
/// Ball, cuboid, capsule, cylinder, cone, convex polyhedron, triangle mesh, height field,
/// voxels and triangle are exact (up to the subdivision of curved surfaces). A compound is the
/// merge of its parts (recursively). Rounded shapes are drawn approximately: a round cuboid,
/// cylinder or cone as the sharp shape of the same outer size, a round convex polyhedron with
/// its vertices pushed out along their normals by the border radius, a round triangle as the
/// triangle. A half-space becomes a [`HALF_SPACE_SIZE`] square on its boundary plane, centred
/// at the point of the plane closest to the world origin. Segments, polylines and custom shapes
/// give `None`.
pub fn collider_triangles(
    shape: &dyn Shape,
    pose: &Pose,
    subdivisions: u32,
) -> Option<(Vec<Vector>, Vec<[u32; 3]>)> {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    append_shape(
        shape,
        pose,
        subdivisions.max(3),
        &mut positions,
        &mut triangles,
    );
    (!triangles.is_empty()).then_some((positions, triangles))
}

fn append_shape(
    shape: &dyn Shape,
    pose: &Pose,
    n: u32,
    positions: &mut Vec<Vector>,
    triangles: &mut Vec<[u32; 3]>,
) {
    let rings = (n / 2).max(2);
    let local: Option<(Vec<Vector>, Vec<[u32; 3]>)> = match shape.as_typed_shape() {
        TypedShape::Ball(s) => Some(s.to_trimesh(n, rings)),
        TypedShape::Cuboid(s) => Some(s.to_trimesh()),
        TypedShape::Capsule(s) => Some(s.to_trimesh(n, rings)),
        TypedShape::Cylinder(s) => Some(s.to_trimesh(n)),
        TypedShape::Cone(s) => Some(s.to_trimesh(n)),
        TypedShape::ConvexPolyhedron(s) => Some(s.to_trimesh()),
        TypedShape::TriMesh(s) => Some((s.vertices().to_vec(), s.indices().to_vec())),
        TypedShape::HeightField(s) => Some(s.to_trimesh()),
        TypedShape::Voxels(s) => Some(s.to_trimesh()),
        TypedShape::Triangle(t) => Some((vec![t.a, t.b, t.c], vec![[0, 1, 2]])),
        TypedShape::RoundTriangle(s) => {
            let t = &s.inner_shape;
            Some((vec![t.a, t.b, t.c], vec![[0, 1, 2]]))
        }
        TypedShape::RoundCuboid(s) => Some(
            Cuboid::new(s.inner_shape.half_extents + Vector::splat(s.border_radius)).to_trimesh(),
        ),
        TypedShape::RoundCylinder(s) => Some(
            Cylinder::new(
                s.inner_shape.half_height + s.border_radius,
                s.inner_shape.radius + s.border_radius,
            )
            .to_trimesh(n),
        ),
        TypedShape::RoundCone(s) => Some(
            Cone::new(
                s.inner_shape.half_height + s.border_radius,
                s.inner_shape.radius + s.border_radius,
            )
            .to_trimesh(n),
        ),
        TypedShape::RoundConvexPolyhedron(s) => {
            let (mut vtx, idx) = s.inner_shape.to_trimesh();
            let mut normals = vec![Vector::ZERO; vtx.len()];
            for t in &idx {
                let [a, b, c] = t.map(|i| vtx[i as usize]);
                let nrm = (b - a).cross(c - a);
                for &i in t {
                    normals[i as usize] += nrm;
                }
            }
            for (v, nrm) in vtx.iter_mut().zip(&normals) {
                *v += nrm.normalize_or_zero() * s.border_radius;
            }
            Some((vtx, idx))
        }
        TypedShape::Compound(c) => {
            for (sub_pose, sub_shape) in c.shapes() {
                let world = *pose * *sub_pose;
                append_shape(&**sub_shape, &world, n, positions, triangles);
            }
            None
        }
        TypedShape::HalfSpace(h) => {
            let normal = (pose.rotation * h.normal).normalize_or_zero();
            if normal == Vector::ZERO {
                return;
            }
            let origin = pose.translation;
            let center = normal * origin.dot(normal);
            let t1 = normal.any_orthonormal_vector();
            let t2 = normal.cross(t1);
            let s = 0.5 * HALF_SPACE_SIZE;
            let base = positions.len() as u32;
            positions.extend([
                center - t1 * s - t2 * s,
                center + t1 * s - t2 * s,
                center + t1 * s + t2 * s,
                center - t1 * s + t2 * s,
            ]);
            // t1 x t2 = normal: counter-clockwise seen from outside the half-space.
            triangles.push([base, base + 1, base + 2]);
            triangles.push([base, base + 2, base + 3]);
            None
        }
        _ => None,
    };
    if let Some((vtx, idx)) = local {
        let base = positions.len() as u32;
        positions.extend(vtx.into_iter().map(|p| pose.transform_point(p)));
        triangles.extend(idx.into_iter().map(|t| t.map(|i| i + base)));
    }
}
