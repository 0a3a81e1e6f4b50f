//! Signed distance, outward normal and closest surface point of a parry shape.
//!
//! One function, [`signed_distance`], answers for every shape a rapier collider can carry. The
//! sign convention is the one every solver in pliant relies on: **negative inside**, and the
//! normal points **out of** the shape (so `p - distance * normal` is the closest surface point).
//!
//! | shape | inside test | notes |
//! |---|---|---|
//! | ball, cuboid, capsule, cylinder, cone, convex polyhedron, round shapes, triangle, segment | parry's projection | exact at any depth |
//! | half-space | parry's projection | exact |
//! | compound | the union of its parts | `min` over the parts' signed distances: exact outside, the deepest part's depth inside |
//! | height field | below the surface at the point's `(x, z)` | exact at any depth inside the field's footprint; outside the footprint nothing is inside |
//! | triangle mesh with `TriMeshFlags::ORIENTED` | angle-weighted pseudo-normals (parry) | a closed, outward mesh gives a true solid at any depth |
//! | triangle mesh without `ORIENTED` (open or not) | **one-sided**: behind the nearest triangle's front face (counter-clockwise winding) | inside only within `max_dist` of the surface, so a point deeper than `max_dist` behind an open sheet is not reported |
//!
//! The one-sided rule for open meshes makes a terrain or a ramp made of triangles behave like the
//! solid ground under it, up to `max_dist` deep; points far behind it (the other side of a thin
//! wall) are left alone instead of being pulled through. To make a closed triangle mesh solid at
//! any depth, build its collider with `TriMeshFlags::ORIENTED`.

use rapier3d::parry::query::{PointQuery, PointQueryWithLocation};
use rapier3d::parry::shape::{HeightField, Shape, TriMesh, TrianglePointLocation, TypedShape};

use crate::math::{Pose, Real, Vector};

/// The answer of a signed-distance query at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    /// Signed distance in metres from the query point to the surface: negative inside.
    pub distance: Real,
    /// Unit outward normal of the surface at `point` (world frame).
    pub normal: Vector,
    /// Closest point on the surface (world frame).
    pub point: Vector,
}

/// Below this length (m) the direction from the surface to the query point is not trusted and the
/// surface feature's own normal is used.
const NORMAL_EPS: Real = 1.0e-6;

/// Signed distance from `p` to `shape` placed at `pose`, with the outward normal and the closest
/// surface point.
///
/// Returns `None` when `p` is outside and farther than `max_dist` (m) from the surface. Points
/// inside are always reported, at any depth, except for the one-sided open triangle meshes
/// described in the [module docs](self), which report inside points only within `max_dist`.
/// Cost: one parry projection (constant time for convex primitives, a BVH descent for meshes and
/// compounds).
pub fn signed_distance(
    shape: &dyn Shape,
    pose: &Pose,
    p: Vector,
    max_dist: Real,
) -> Option<SurfacePoint> {
    match shape.as_typed_shape() {
        TypedShape::Compound(c) => {
            let mut best: Option<SurfacePoint> = None;
            for (part_pose, part) in c.shapes() {
                let world = *pose * *part_pose;
                if let Some(sp) = signed_distance(part.as_ref(), &world, p, max_dist) {
                    if best.is_none_or(|b| sp.distance < b.distance) {
                        best = Some(sp);
                    }
                }
            }
            best
        }
        TypedShape::HeightField(hf) => heightfield_distance(hf, pose, p, max_dist),
        TypedShape::TriMesh(tm) => trimesh_distance(tm, shape, pose, p, max_dist),
        TypedShape::Voxels(_) | TypedShape::Polyline(_) => {
            let proj = shape.project_point_with_max_dist(pose, p, false, max_dist)?;
            finish(shape, pose, p, proj.point, proj.is_inside, max_dist)
        }
        _ => {
            // Convex primitives: an unbounded projection is cheap and exact at any depth.
            let proj = shape.project_point(pose, p, false);
            finish(shape, pose, p, proj.point, proj.is_inside, max_dist)
        }
    }
}

/// Builds the answer from a projection, choosing a trustworthy normal.
fn finish(
    shape: &dyn Shape,
    pose: &Pose,
    p: Vector,
    surface: Vector,
    inside: bool,
    max_dist: Real,
) -> Option<SurfacePoint> {
    let d = p - surface;
    let len = d.length();
    if !inside && len > max_dist {
        return None;
    }
    let sign = if inside { -1.0 } else { 1.0 };
    let normal = if len > NORMAL_EPS {
        d * (sign / len)
    } else {
        feature_normal(shape, pose, p)
    };
    Some(SurfacePoint {
        distance: sign * len,
        normal,
        point: surface,
    })
}

/// The normal of the surface feature nearest `p`, for points lying on the surface.
fn feature_normal(shape: &dyn Shape, pose: &Pose, p: Vector) -> Vector {
    let local = pose.inverse_transform_point(p);
    let (proj, feature) = shape.project_local_point_and_get_feature(local);
    if let Some(n) = shape.feature_normal_at_point(proj.subshape, feature, proj.point) {
        if n.length_squared() > 0.0 {
            return pose.transform_vector(n.normalize());
        }
    }
    // No feature normal (a sharp vertex of some shapes): point away from the shape's centre.
    let centre = shape.compute_local_aabb().center();
    let dir = local - centre;
    if dir.length_squared() > 0.0 {
        pose.transform_vector(dir.normalize())
    } else {
        pose.transform_vector(Vector::Y)
    }
}

fn trimesh_distance(
    tm: &TriMesh,
    shape: &dyn Shape,
    pose: &Pose,
    p: Vector,
    max_dist: Real,
) -> Option<SurfacePoint> {
    if tm.pseudo_normals_if_oriented().is_some() {
        // Closed, oriented mesh: parry's pseudo-normal inside test is exact.
        if let Some(proj) = shape.project_point_with_max_dist(pose, p, false, max_dist) {
            return finish(shape, pose, p, proj.point, proj.is_inside, max_dist);
        }
        // Nothing within `max_dist`: either far outside or deep inside.
        if shape.contains_point(pose, p) {
            let proj = shape.project_point(pose, p, false);
            return finish(shape, pose, p, proj.point, true, Real::MAX);
        }
        return None;
    }
    // One-sided: behind the nearest triangle's front face is inside.
    let local = pose.inverse_transform_point(p);
    let (proj, (tri, location)) =
        tm.project_local_point_and_get_location_with_max_dist(local, false, max_dist)?;
    let face_normal = tm.triangle(tri).normal()?;
    let d = local - proj.point;
    let len = d.length();
    let behind = d.dot(face_normal) < 0.0;
    let normal_local = if len > NORMAL_EPS && !matches!(location, TrianglePointLocation::OnFace(..))
    {
        // Edge or vertex: the direction to the point is the true gradient of the distance.
        if behind {
            -d / len
        } else {
            d / len
        }
    } else {
        face_normal
    };
    Some(SurfacePoint {
        distance: if behind { -len } else { len },
        normal: pose.transform_vector(normal_local),
        point: pose.transform_point(proj.point),
    })
}

/// Height of the height field's surface at local `(x, z)`, if inside its footprint.
fn heightfield_height(hf: &HeightField, local: Vector) -> Option<(Real, Vector)> {
    let (i, j) = hf.cell_at_point(local)?;
    let (t1, t2) = hf.triangles_at(i, j);
    for tri in [t1, t2].into_iter().flatten() {
        // Barycentric coordinates of (x, z) in the triangle's projection on the xz plane.
        let (a, b, c) = (tri.a, tri.b, tri.c);
        let det = (b.x - a.x) * (c.z - a.z) - (c.x - a.x) * (b.z - a.z);
        if det.abs() <= Real::EPSILON {
            continue;
        }
        let u = ((local.x - a.x) * (c.z - a.z) - (c.x - a.x) * (local.z - a.z)) / det;
        let v = ((b.x - a.x) * (local.z - a.z) - (local.x - a.x) * (b.z - a.z)) / det;
        let tol = 1.0e-5;
        if u >= -tol && v >= -tol && u + v <= 1.0 + tol {
            let y = a.y + u * (b.y - a.y) + v * (c.y - a.y);
            let mut n = (b - a).cross(c - a);
            if n.y < 0.0 {
                n = -n;
            }
            return Some((y, n.normalize_or(Vector::Y)));
        }
    }
    None
}

fn heightfield_distance(
    hf: &HeightField,
    pose: &Pose,
    p: Vector,
    max_dist: Real,
) -> Option<SurfacePoint> {
    let local = pose.inverse_transform_point(p);
    let below = heightfield_height(hf, local).map(|(y, n)| (local.y < y, n));
    let inside = below.is_some_and(|(b, _)| b);
    let proj = if inside {
        hf.project_local_point(local, false)
    } else {
        hf.project_local_point_with_max_dist(local, false, max_dist)?
    };
    let d = local - proj.point;
    let len = d.length();
    if !inside && len > max_dist {
        return None;
    }
    let sign = if inside { -1.0 } else { 1.0 };
    let normal_local = if len > NORMAL_EPS {
        d * (sign / len)
    } else {
        below.map_or(Vector::Y, |(_, n)| n)
    };
    Some(SurfacePoint {
        distance: sign * len,
        normal: pose.transform_vector(normal_local),
        point: pose.transform_point(proj.point),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rotation;
    use rapier3d::parry::shape::{
        Ball, Capsule, Compound, Cone, ConvexPolyhedron, Cuboid, Cylinder, HalfSpace, SharedShape,
        TriMeshFlags,
    };
    use rapier3d::parry::utils::Array2;

    const EPS: Real = 1.0e-5;

    fn sd(shape: &dyn Shape, pose: &Pose, p: Vector) -> SurfacePoint {
        signed_distance(shape, pose, p, 10.0).expect("within range")
    }

    fn check(shape: &dyn Shape, pose: &Pose, p: Vector, dist: Real, normal: Vector) {
        let s = sd(shape, pose, p);
        assert!(
            (s.distance - dist).abs() < EPS,
            "distance at {p:?}: {} vs {dist}",
            s.distance
        );
        assert!(
            (s.normal - normal).length() < 1.0e-4,
            "normal at {p:?}: {:?} vs {normal:?}",
            s.normal
        );
        // The closest point is the query point moved back along the normal.
        assert!((s.point - (p - s.distance * s.normal)).length() < 1.0e-4);
    }

    fn box_mesh(h: Vector) -> (Vec<Vector>, Vec<[u32; 3]>) {
        let v = (0..8)
            .map(|i| {
                Vector::new(
                    if i & 1 == 0 { -h.x } else { h.x },
                    if i & 2 == 0 { -h.y } else { h.y },
                    if i & 4 == 0 { -h.z } else { h.z },
                )
            })
            .collect();
        let t = vec![
            [0, 2, 3],
            [0, 3, 1], // -z
            [4, 5, 7],
            [4, 7, 6], // +z
            [0, 1, 5],
            [0, 5, 4], // -y
            [2, 6, 7],
            [2, 7, 3], // +y
            [0, 4, 6],
            [0, 6, 2], // -x
            [1, 3, 7],
            [1, 7, 5], // +x
        ];
        (v, t)
    }

    #[test]
    fn ball() {
        let pose = Pose::from_translation(Vector::new(1.0, 2.0, 3.0));
        let b = Ball::new(0.5);
        check(&b, &pose, Vector::new(1.0, 3.0, 3.0), 0.5, Vector::Y);
        check(&b, &pose, Vector::new(1.2, 2.0, 3.0), -0.3, Vector::X);
    }

    #[test]
    fn cuboid_rotated() {
        let rot = Rotation::from_axis_angle(Vector::Y, std::f32::consts::FRAC_PI_2);
        let pose = Pose::from_parts(Vector::new(0.0, 1.0, 0.0), rot);
        let c = Cuboid::new(Vector::new(1.0, 0.5, 0.25));
        // After 90 degrees about y, the local x half-extent 1.0 lies along world z.
        check(&c, &pose, Vector::new(0.0, 1.0, 1.5), 0.5, Vector::Z);
        check(&c, &pose, Vector::new(0.0, 1.4, 0.0), -0.1, Vector::Y);
        check(&c, &pose, Vector::new(0.45, 1.0, 0.0), 0.2, Vector::X);
        // Corner region: distance to the corner.
        let corner = Vector::new(0.25, 1.5, 1.0);
        let p = corner + Vector::new(0.3, 0.4, 0.0);
        check(&c, &pose, p, 0.5, Vector::new(0.6, 0.8, 0.0));
    }

    #[test]
    fn capsule_cylinder_cone() {
        let id = Pose::IDENTITY;
        let cap = Capsule::new_y(1.0, 0.3);
        check(&cap, &id, Vector::new(0.5, 0.0, 0.0), 0.2, Vector::X);
        check(&cap, &id, Vector::new(0.0, 1.5, 0.0), 0.2, Vector::Y);
        check(&cap, &id, Vector::new(0.0, 0.5, 0.1), -0.2, Vector::Z);
        let cyl = Cylinder::new(1.0, 0.5);
        check(&cyl, &id, Vector::new(0.0, 1.25, 0.0), 0.25, Vector::Y);
        check(&cyl, &id, Vector::new(-0.75, 0.0, 0.0), 0.25, -Vector::X);
        check(&cyl, &id, Vector::new(0.0, 0.9, 0.1), -0.1, Vector::Y);
        // Cone of half-height 1 and radius 1: the lateral side makes 45 degrees.
        let cone = Cone::new(1.0, 1.0);
        check(&cone, &id, Vector::new(0.0, -1.5, 0.0), 0.5, -Vector::Y);
        // The origin is inside, closer to the slanted side than to the base: that side's line
        // through (1, -1) and the apex (0, 1) has outward normal (2, 1) / sqrt(5).
        let n = Vector::new(2.0, 1.0, 0.0).normalize();
        let d_side = (Vector::ZERO - Vector::Y).dot(n);
        let s = sd(&cone, &id, Vector::ZERO);
        assert!(
            (s.distance - d_side).abs() < EPS,
            "{} vs {d_side}",
            s.distance
        );
    }

    #[test]
    fn convex_polyhedron_matches_cuboid() {
        let h = Vector::new(0.5, 0.3, 0.2);
        let (v, _) = box_mesh(h);
        let poly = ConvexPolyhedron::from_convex_hull(&v).expect("hull");
        let cub = Cuboid::new(h);
        let pose = Pose::from_parts(
            Vector::new(0.1, -0.2, 0.3),
            Rotation::from_axis_angle(Vector::new(1.0, 1.0, 0.0).normalize(), 0.6),
        );
        for p in [
            Vector::new(0.0, 0.0, 0.0),
            Vector::new(1.0, 0.5, -0.2),
            Vector::new(-0.3, 0.1, 0.5),
            Vector::new(0.2, -0.4, 0.3),
        ] {
            let a = sd(&poly, &pose, p);
            let b = sd(&cub, &pose, p);
            assert!((a.distance - b.distance).abs() < EPS, "{p:?}");
            assert!((a.normal - b.normal).length() < 1.0e-4, "{p:?}");
        }
    }

    #[test]
    fn halfspace_any_depth() {
        let hs = HalfSpace::new(Vector::Y);
        let pose = Pose::from_translation(Vector::new(0.0, 0.01, 0.0));
        check(&hs, &pose, Vector::new(3.0, 0.51, -2.0), 0.5, Vector::Y);
        check(
            &hs,
            &pose,
            Vector::new(3.0, -99.99, -2.0),
            -100.0,
            Vector::Y,
        );
        assert!(signed_distance(&hs, &pose, Vector::new(0.0, 2.0, 0.0), 1.0).is_none());
    }

    #[test]
    fn heightfield_slope() {
        // A plane y = 0.5 x sampled on a 5x5 grid over [-2, 2]^2; heights_zx[(row=z, col=x)].
        let n = 5;
        let mut heights = Array2::zeros(n, n);
        for i in 0..n {
            for j in 0..n {
                heights[(i, j)] = 0.5 * (j as Real - 2.0);
            }
        }
        let hf = HeightField::new(heights, Vector::new(4.0, 1.0, 4.0));
        let pose = Pose::IDENTITY;
        let normal = Vector::new(-0.5, 1.0, 0.0).normalize();
        // A point straight above the surface at x = 0.5: surface y = 0.25.
        let p = Vector::new(0.5, 1.25, 0.3);
        let expect = (p.y - 0.25) * normal.y;
        check(&hf, &pose, p, expect, normal);
        // Below the surface and deep: inside at any depth.
        let p = Vector::new(0.5, -3.75, 0.3);
        let s = signed_distance(&hf, &pose, p, 0.1).expect("inside");
        assert!((s.distance + 4.0 * normal.y).abs() < EPS, "{}", s.distance);
        // Outside the footprint and far: nothing.
        assert!(signed_distance(&hf, &pose, Vector::new(10.0, 0.0, 0.0), 1.0).is_none());
    }

    #[test]
    fn compound_is_the_union() {
        let parts = vec![
            (
                Pose::from_translation(Vector::new(-1.0, 0.0, 0.0)),
                SharedShape::cuboid(0.5, 0.5, 0.5),
            ),
            (
                Pose::from_translation(Vector::new(1.0, 0.0, 0.0)),
                SharedShape::ball(0.5),
            ),
        ];
        let c = Compound::new(parts);
        let id = Pose::IDENTITY;
        check(&c, &id, Vector::new(1.0, 0.7, 0.0), 0.2, Vector::Y);
        check(&c, &id, Vector::new(-1.0, 0.4, 0.0), -0.1, Vector::Y);
        check(&c, &id, Vector::new(0.0, 0.0, 0.0), 0.5, Vector::X);
    }

    #[test]
    fn closed_oriented_trimesh_is_solid() {
        let (v, t) = box_mesh(Vector::new(0.5, 0.5, 0.5));
        let tm = TriMesh::with_flags(v, t, TriMeshFlags::ORIENTED).expect("mesh");
        let id = Pose::IDENTITY;
        check(&tm, &id, Vector::new(0.0, 0.2, 0.0), -0.3, Vector::Y);
        check(&tm, &id, Vector::new(0.0, 0.0, 0.8), 0.3, Vector::Z);
        // Deeper than max_dist: still found through the inside test.
        let s = signed_distance(&tm, &id, Vector::new(0.0, 0.0, 0.05), 0.1).expect("inside");
        assert!((s.distance + 0.45).abs() < EPS);
        assert!((s.normal - Vector::Z).length() < 1e-4);
    }

    #[test]
    fn open_trimesh_is_one_sided() {
        // A single square in the plane y = 0 facing +y.
        let v = vec![
            Vector::new(-1.0, 0.0, -1.0),
            Vector::new(1.0, 0.0, -1.0),
            Vector::new(1.0, 0.0, 1.0),
            Vector::new(-1.0, 0.0, 1.0),
        ];
        let t = vec![[0, 2, 1], [0, 3, 2]];
        let tm = TriMesh::new(v, t).expect("mesh");
        let id = Pose::IDENTITY;
        check(&tm, &id, Vector::new(0.2, 0.3, 0.1), 0.3, Vector::Y);
        check(&tm, &id, Vector::new(0.2, -0.05, 0.1), -0.05, Vector::Y);
        // Past the edge: the distance to the edge, pointing away from it.
        check(
            &tm,
            &id,
            Vector::new(1.3, 0.4, 0.0),
            0.5,
            Vector::new(0.6, 0.8, 0.0),
        );
        // Behind the sheet but deeper than max_dist: not reported.
        assert!(signed_distance(&tm, &id, Vector::new(0.0, -0.5, 0.0), 0.2).is_none());
    }
}
