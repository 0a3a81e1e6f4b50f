//! Render data of a FEM body: its boundary surface ([`FemBody::surface`]) and [`Skin`], a finer
//! render mesh embedded in the tets, whose vertices follow the body by barycentric weights.

use super::FemBody;
use crate::error::{PliantError, Result};
use crate::math::{Real, Vector};
use crate::mesh::{vertex_normals_into, TriMesh};

/// The boundary surface of a FEM body: the tet faces no other tet shares, over the vertices
/// they use ([`FemBody::surface`]).
#[derive(Clone, Copy, Debug)]
pub struct FemSurface<'a> {
    /// The body's vertices on the boundary, in increasing order.
    pub vertices: &'a [u32],
    /// The boundary triangles, outward wound, as indices into `vertices`.
    pub triangles: &'a [[u32; 3]],
}

impl FemBody {
    /// The boundary surface: its vertices (indices into [`FemBody::positions`]) and its
    /// triangles renumbered into them, for a renderer that draws the surface alone (the
    /// interior vertices are not drawn).
    pub fn surface(&self) -> FemSurface<'_> {
        FemSurface {
            vertices: &self.rest.surface_vertices,
            triangles: &self.rest.surface_triangles,
        }
    }

    /// The surface vertices' positions (m), in the order of [`FemSurface::vertices`], into
    /// `out` (its buffer reused).
    pub fn surface_positions_into(&self, out: &mut Vec<Vector>) {
        let x = self.positions();
        out.clear();
        out.extend(self.rest.surface_vertices.iter().map(|&i| x[i as usize]));
    }

    /// Area-weighted normals of the surface vertices, in the order of
    /// [`FemSurface::vertices`], into `out`; `positions` is scratch for the surface positions
    /// (both buffers reused).
    pub fn surface_normals_into(&self, positions: &mut Vec<Vector>, out: &mut Vec<Vector>) {
        self.surface_positions_into(positions);
        vertex_normals_into(positions, &self.rest.surface_triangles, out);
    }
}

/// A render mesh embedded in a FEM body's tets: each render vertex keeps the tet it lies in
/// and its barycentric weights there, so it follows the body as the body deforms (linear
/// skinning by the tets; exact for rigid motion and affine deformation of a tet).
///
/// Build it with the body at rest (the weights are computed against the body's positions at
/// that time). A render vertex outside every tet (a render surface slightly larger than the
/// tet mesh) is bound to the tet it is least outside of and extrapolated;
/// [`Skin::max_outside`] reports how far. Cost per frame: 4 multiply-adds per render vertex
/// for the positions, one pass over the render triangles for the normals.
#[derive(Clone, Debug, PartialEq)]
pub struct Skin {
    tet: Vec<u32>,
    weights: Vec<[Real; 4]>,
    triangles: Vec<[u32; 3]>,
    max_outside: Real,
}

/// Barycentric coordinates of `p` in the tet `x` (all in `[0, 1]` inside).
fn barycentric(x: [Vector; 4], p: Vector) -> Option<[Real; 4]> {
    let (e1, e2, e3) = (x[1] - x[0], x[2] - x[0], x[3] - x[0]);
    let det = e1.dot(e2.cross(e3));
    if det.abs() <= Real::EPSILON * e1.length() * e2.length() * e3.length() {
        return None;
    }
    let d = p - x[0];
    let b1 = d.dot(e2.cross(e3)) / det;
    let b2 = e1.dot(d.cross(e3)) / det;
    let b3 = e1.dot(e2.cross(d)) / det;
    Some([1.0 - b1 - b2 - b3, b1, b2, b3])
}

impl Skin {
    /// Embeds the render mesh `positions` / `triangles` (world coordinates, the body at rest)
    /// in `body`.
    ///
    /// # Errors
    /// [`PliantError::Empty`] for no render vertices; [`PliantError::NonFinite`] for a
    /// non-finite render vertex; [`PliantError::BadIndex`] for a triangle naming a missing
    /// vertex.
    pub fn new(body: &FemBody, positions: &[Vector], triangles: Vec<[u32; 3]>) -> Result<Skin> {
        if positions.is_empty() {
            return Err(PliantError::Empty {
                what: "render mesh",
            });
        }
        if let Some(index) = positions.iter().position(|p| !p.is_finite()) {
            return Err(PliantError::NonFinite {
                what: "render vertex",
                index,
            });
        }
        let count = positions.len();
        for (index, t) in triangles.iter().enumerate() {
            if let Some(&v) = t.iter().find(|&&v| v as usize >= count) {
                return Err(PliantError::BadIndex {
                    element: "render triangle",
                    index,
                    vertex: v as usize,
                    count,
                });
            }
        }
        let x = body.positions();
        let tets: Vec<[Vector; 4]> = body
            .tets()
            .iter()
            .map(|t| t.map(|i| x[i as usize]))
            .collect();
        let mut skin = Skin {
            tet: Vec::with_capacity(count),
            weights: Vec::with_capacity(count),
            triangles,
            max_outside: 0.0,
        };
        for &p in positions {
            // The tet whose smallest barycentric coordinate is largest: the one containing p
            // (smallest >= 0), or the one p is least outside of.
            let mut best: Option<(Real, usize, [Real; 4])> = None;
            for (k, t) in tets.iter().enumerate() {
                let Some(w) = barycentric(*t, p) else {
                    continue;
                };
                let low = w.iter().copied().fold(Real::MAX, Real::min);
                if best.is_none_or(|(b, ..)| low > b) {
                    best = Some((low, k, w));
                    if low >= 0.0 {
                        break;
                    }
                }
            }
            let (low, k, w) = best.ok_or(PliantError::Degenerate {
                element: "tetrahedron",
                index: 0,
                reason: "every tet of the body is flat: nothing to embed in",
            })?;
            if low < 0.0 {
                // Distance outside the face opposite the most negative weight: the weight times
                // the tet's height over that face (6 V / (2 A)).
                let t = tets[k];
                let i = (0..4).min_by(|&a, &b| w[a].total_cmp(&w[b])).unwrap_or(0);
                let f = [0, 1, 2, 3].map(|j| t[(i + j) % 4]);
                let (e1, e2, e3) = (f[1] - f[0], f[2] - f[0], f[3] - f[0]);
                let height = e1.dot(e2.cross(e3)).abs() / (f[2] - f[1]).cross(f[3] - f[1]).length();
                skin.max_outside = skin.max_outside.max(-low * height);
            }
            skin.tet.push(k as u32);
            skin.weights.push(w);
        }
        Ok(skin)
    }

    /// [`Skin::new`] with the vertices and triangles of `mesh`.
    ///
    /// # Errors
    /// As [`Skin::new`].
    pub fn from_mesh(body: &FemBody, mesh: &TriMesh) -> Result<Skin> {
        Skin::new(body, mesh.positions(), mesh.triangles().to_vec())
    }

    /// Number of render vertices.
    pub fn num_vertices(&self) -> usize {
        self.tet.len()
    }

    /// The render triangles.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// How far outside its tet the worst render vertex lay at build time (m, approximately):
    /// `0` when every render vertex is inside the tet mesh.
    pub fn max_outside(&self) -> Real {
        self.max_outside
    }

    /// The render vertices' positions for the body as it is now, into `out` (buffer reused).
    ///
    /// # Panics
    /// If `body` is not the body (or a body of the same tet mesh) the skin was built for.
    pub fn positions_into(&self, body: &FemBody, out: &mut Vec<Vector>) {
        let x = body.positions();
        let tets = body.tets();
        out.clear();
        out.extend(self.tet.iter().zip(&self.weights).map(|(&k, w)| {
            let t = tets[k as usize];
            x[t[0] as usize] * w[0]
                + x[t[1] as usize] * w[1]
                + x[t[2] as usize] * w[2]
                + x[t[3] as usize] * w[3]
        }));
    }

    /// Area-weighted normals of the render mesh for the body as it is now, into `out`;
    /// `positions` receives the render positions (both buffers reused).
    ///
    /// # Panics
    /// As [`Skin::positions_into`].
    pub fn normals_into(&self, body: &FemBody, positions: &mut Vec<Vector>, out: &mut Vec<Vector>) {
        self.positions_into(body, positions);
        vertex_normals_into(positions, &self.triangles, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::TetMesh;
    use crate::math::{Matrix, Rotation};

    fn block() -> FemBody {
        let mesh = TetMesh::cuboid(Vector::new(0.5, 0.3, 0.4), [4, 3, 3]).unwrap();
        FemBody::builder(mesh).build().unwrap()
    }

    /// A finer render sphere inside the block follows an affine deformation exactly (linear
    /// skinning reproduces affine maps), and its normals turn with a rotation.
    #[test]
    fn skinned_mesh_follows_affine_motion_exactly() {
        let mut body = block();
        let render = TriMesh::icosphere(0.28, 3).unwrap();
        let skin = Skin::from_mesh(&body, &render).unwrap();
        assert_eq!(skin.num_vertices(), render.num_vertices());
        assert_eq!(skin.max_outside(), 0.0);
        let rot = Rotation::from_axis_angle(Vector::new(1.0, 2.0, 0.5).normalize(), 0.7);
        let a = Matrix::from_quat(rot) * Matrix::from_diagonal(Vector::new(1.1, 0.9, 1.0));
        let shift = Vector::new(0.3, 1.0, -0.2);
        for x in body.positions_mut() {
            *x = a * *x + shift;
        }
        let (mut p, mut n) = (Vec::new(), Vec::new());
        skin.normals_into(&body, &mut p, &mut n);
        let worst = render
            .positions()
            .iter()
            .zip(&p)
            .map(|(r, q)| (a * *r + shift - *q).length())
            .fold(0.0, Real::max);
        println!("skinned sphere: worst position error {worst:.2e} m");
        assert!(worst < 1e-5, "{worst}");
        // Normals point away from the deformed sphere's centre.
        assert!(p
            .iter()
            .zip(&n)
            .all(|(q, n)| (*q - shift).normalize().dot(*n) > 0.9));
        // The same buffers, no new allocation.
        let cap = (p.capacity(), n.capacity());
        skin.normals_into(&body, &mut p, &mut n);
        assert_eq!((p.capacity(), n.capacity()), cap);
    }

    #[test]
    fn render_vertices_outside_are_extrapolated_and_reported() {
        let body = block();
        let render = TriMesh::cuboid(Vector::new(0.52, 0.3, 0.4)).unwrap();
        let skin = Skin::from_mesh(&body, &render).unwrap();
        let mut p = Vec::new();
        skin.positions_into(&body, &mut p);
        for (r, q) in render.positions().iter().zip(&p) {
            assert!((*r - *q).length() < 1e-5);
        }
        println!("max outside {:.4} m", skin.max_outside());
        // The render box is 2 cm wider than the tets on each side in x.
        assert!((skin.max_outside() - 0.02).abs() < 1e-4);
        assert!(matches!(
            Skin::new(&body, &[Vector::NAN], vec![]),
            Err(PliantError::NonFinite { .. })
        ));
        assert!(matches!(
            Skin::new(&body, &[Vector::ZERO], vec![[0, 0, 1]]),
            Err(PliantError::BadIndex { .. })
        ));
    }

    /// The surface lists the boundary vertices only, and its normals point outwards.
    #[test]
    fn surface_is_the_boundary_with_outward_normals() {
        let body = block();
        let s = body.surface();
        // A 5 x 4 x 4 vertex grid has 3 x 2 x 2 = 12 interior vertices.
        assert_eq!(s.vertices.len(), 80 - 12);
        assert!(s
            .triangles
            .iter()
            .all(|t| t.iter().all(|&v| (v as usize) < s.vertices.len())));
        let (mut p, mut n) = (Vec::new(), Vec::new());
        body.surface_normals_into(&mut p, &mut n);
        let c = body.center_of_mass();
        assert!(p.iter().zip(&n).all(|(q, n)| (*q - c).dot(*n) > 0.0));
    }
}
