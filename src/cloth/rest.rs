//! Rest data of a cloth, built once: springs from the mesh's unique edges (and optional bending
//! springs across shared edges), rest lengths, per-vertex masses and the vertex-to-spring
//! incidence lists the gather loops walk.

use std::collections::HashMap;

use crate::error::{PliantError, Result};
use crate::math::{Real, Vector};
use crate::mesh::TriMesh;

/// Rest lengths at most this fraction of the mesh's bounding-box diagonal are zero-length
/// springs, a build error.
pub const DEGENERATE_SPRING_RATIO: Real = 1.0e-6;

/// Which family a spring belongs to, and so which stiffness it uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SpringKind {
    /// A mesh edge: resists stretching and compression in the surface
    /// ([`ClothParameters::stiffness`](super::ClothParameters::stiffness)).
    Stretch,
    /// Between the two vertices opposite a shared edge: resists folding
    /// ([`ClothParameters::bending_stiffness`](super::ClothParameters::bending_stiffness)).
    Bend,
}

/// One spring between vertices `a < b`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Spring {
    /// First vertex (the smaller index).
    pub a: u32,
    /// Second vertex.
    pub b: u32,
    /// Rest length (m), the vertices' distance in the rest mesh.
    pub rest_length: Real,
    /// Stretch or bend.
    pub kind: SpringKind,
}

/// Topology and rest state of a cloth (immutable after building).
///
/// The incidence lists are stored vertex-major (compressed rows): the springs of vertex `i` are
/// slots `offsets[i]..offsets[i + 1]`, each with the other vertex, the rest length and the
/// spring's family. The gather loops read them in order, so a vertex's sum is always taken in the
/// same order whatever the thread count.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ClothRest {
    pub(super) rest_positions: Vec<Vector>,
    pub(super) triangles: Vec<[u32; 3]>,
    pub(super) springs: Vec<Spring>,
    pub(super) masses: Vec<Real>,
    pub(super) offsets: Vec<u32>,
    pub(super) inc_other: Vec<u32>,
    pub(super) inc_rest: Vec<Real>,
    /// The spring of each slot, and whether the slot's vertex is the spring's `a` end.
    pub(super) inc_spring: Vec<u32>,
    pub(super) inc_is_a: Vec<bool>,
    /// Stretch springs per vertex.
    pub(super) stretch_degree: Vec<u32>,
    /// Bend springs per vertex.
    pub(super) bend_degree: Vec<u32>,
}

impl ClothRest {
    /// Builds the springs of `mesh`: one stretch spring per unique edge, plus, with `bending`,
    /// one bend spring between the opposite vertices of every edge shared by exactly two
    /// triangles (unless those vertices are already joined).
    ///
    /// # Errors
    /// [`PliantError::Degenerate`] (`element: "spring"`) for a spring whose rest length is at
    /// most [`DEGENERATE_SPRING_RATIO`] times the mesh's bounding-box diagonal. The masses
    /// (one per vertex, positive) come checked from [`Mass`](crate::mesh::Mass).
    pub(super) fn new(mesh: &TriMesh, bending: bool, masses: Vec<Real>) -> Result<Self> {
        let n = mesh.num_vertices();
        debug_assert_eq!(masses.len(), n, "checked by Mass::vertex_masses");
        let x = mesh.positions();
        let (lo, hi) = mesh.aabb();
        let min_len = DEGENERATE_SPRING_RATIO * (hi - lo).length();
        let mut springs: Vec<Spring> = mesh
            .unique_edges()
            .into_iter()
            .map(|[a, b]| Spring {
                a,
                b,
                rest_length: (x[a as usize] - x[b as usize]).length(),
                kind: SpringKind::Stretch,
            })
            .collect();
        if bending {
            let mut joined: std::collections::HashSet<[u32; 2]> =
                springs.iter().map(|s| [s.a, s.b]).collect();
            let mut opposite: HashMap<[u32; 2], Vec<u32>> = HashMap::new();
            for t in mesh.triangles() {
                for k in 0..3 {
                    let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                    opposite.entry([a.min(b), a.max(b)]).or_default().push(c);
                }
            }
            let mut edges: Vec<_> = opposite.into_iter().collect();
            edges.sort_unstable_by_key(|(e, _)| *e);
            for (_, opp) in edges {
                if let [c, d] = opp[..] {
                    let key = [c.min(d), c.max(d)];
                    if c != d && joined.insert(key) {
                        springs.push(Spring {
                            a: key[0],
                            b: key[1],
                            rest_length: (x[c as usize] - x[d as usize]).length(),
                            kind: SpringKind::Bend,
                        });
                    }
                }
            }
        }
        if let Some(index) = springs.iter().position(|s| s.rest_length <= min_len) {
            return Err(PliantError::Degenerate {
                element: "spring",
                index,
                reason: "zero rest length (its two vertices coincide)",
            });
        }

        // Incidence, vertex-major, each vertex's springs in spring order.
        let mut count = vec![0u32; n + 1];
        for s in &springs {
            count[s.a as usize + 1] += 1;
            count[s.b as usize + 1] += 1;
        }
        let mut offsets = count;
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        let slots = offsets[n] as usize;
        let mut fill = offsets.clone();
        let mut inc_other = vec![0u32; slots];
        let mut inc_rest = vec![0.0; slots];
        let mut inc_spring = vec![0u32; slots];
        let mut inc_is_a = vec![false; slots];
        let mut stretch_degree = vec![0u32; n];
        let mut bend_degree = vec![0u32; n];
        for (e, s) in springs.iter().enumerate() {
            for (v, o) in [(s.a, s.b), (s.b, s.a)] {
                let slot = fill[v as usize] as usize;
                fill[v as usize] += 1;
                inc_spring[slot] = e as u32;
                inc_is_a[slot] = v == s.a;
                inc_other[slot] = o;
                inc_rest[slot] = s.rest_length;
                match s.kind {
                    SpringKind::Stretch => stretch_degree[v as usize] += 1,
                    SpringKind::Bend => bend_degree[v as usize] += 1,
                }
            }
        }
        Ok(Self {
            rest_positions: x.to_vec(),
            triangles: mesh.triangles().to_vec(),
            springs,
            masses,
            offsets,
            inc_other,
            inc_rest,
            inc_spring,
            inc_is_a,
            stretch_degree,
            bend_degree,
        })
    }

    /// Number of vertices.
    pub fn num_vertices(&self) -> usize {
        self.masses.len()
    }

    /// The springs: stretch springs first (one per unique edge, sorted), then bend springs.
    pub fn springs(&self) -> &[Spring] {
        &self.springs
    }

    /// Number of stretch springs (unique mesh edges).
    pub fn num_stretch_springs(&self) -> usize {
        self.springs
            .iter()
            .filter(|s| s.kind == SpringKind::Stretch)
            .count()
    }

    /// The triangles (for display and export).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The rest positions (m).
    pub fn rest_positions(&self) -> &[Vector] {
        &self.rest_positions
    }

    /// Per-vertex masses (kg).
    pub fn masses(&self) -> &[Real] {
        &self.masses
    }

    /// Total mass (kg).
    pub fn total_mass(&self) -> Real {
        self.masses.iter().sum()
    }

    /// The incidence slots of vertex `i`.
    #[inline]
    pub(super) fn slots(&self, i: usize) -> std::ops::Range<usize> {
        self.offsets[i] as usize..self.offsets[i + 1] as usize
    }
}
