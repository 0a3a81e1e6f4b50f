//! Area-weighted vertex normals, for render data that is refreshed every frame.

use crate::math::{Real, Vector};

/// Area-weighted vertex normals of a triangle mesh, into `out` (resized to `positions.len()`,
/// its buffer reused: no allocation once it has the size).
///
/// Each vertex gets the normalised sum of the cross products `(b - a) x (c - a)` of its
/// triangles (twice their areas, oriented by the winding); a vertex no triangle uses, or whose
/// triangles cancel, gets `+y`. Indices out of range are skipped. Cost: one pass over the
/// triangles and one over the vertices.
pub fn vertex_normals_into(positions: &[Vector], triangles: &[[u32; 3]], out: &mut Vec<Vector>) {
    out.clear();
    out.resize(positions.len(), Vector::ZERO);
    let n = positions.len();
    for t in triangles {
        let [a, b, c] = t.map(|i| i as usize);
        if a >= n || b >= n || c >= n {
            continue;
        }
        let w = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        out[a] += w;
        out[b] += w;
        out[c] += w;
    }
    for v in out.iter_mut() {
        let l = v.length();
        *v = if l > Real::MIN_POSITIVE && l.is_finite() {
            *v / l
        } else {
            Vector::Y
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::TriMesh;

    #[test]
    fn normals_of_a_sphere_point_outwards_and_the_buffer_is_reused() {
        let m = TriMesh::icosphere(2.0, 3).unwrap();
        let mut out = Vec::new();
        vertex_normals_into(m.positions(), m.triangles(), &mut out);
        let worst = m
            .positions()
            .iter()
            .zip(&out)
            .map(|(p, n)| p.normalize().dot(*n))
            .fold(1.0, Real::min);
        assert!(worst > 0.995, "worst alignment {worst}");
        let (ptr, cap) = (out.as_ptr(), out.capacity());
        vertex_normals_into(m.positions(), m.triangles(), &mut out);
        assert_eq!((out.as_ptr(), out.capacity()), (ptr, cap));
    }

    #[test]
    fn a_flat_sheet_has_its_winding_normal_and_unused_vertices_get_up() {
        let m = TriMesh::grid(Vector::ZERO, Vector::X, Vector::Z, 3, 3).unwrap();
        let mut positions = m.positions().to_vec();
        positions.push(Vector::splat(9.0)); // used by no triangle
        let mut out = Vec::new();
        vertex_normals_into(&positions, m.triangles(), &mut out);
        // The grid faces dv x du = Z x X = +Y.
        assert!(out[..9].iter().all(|n| (*n - Vector::Y).length() < 1e-6));
        assert_eq!(out[9], Vector::Y);
    }
}
