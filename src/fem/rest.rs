//! Rest data of a [`super::FemBody`], built once: topology, `D_m⁻¹`, volumes, masses, the
//! incidence lists of the gather loops, the boundary surface and the stable-substep estimate.

use super::kernel::TetRest;
use super::material::Material;
use super::tet_mesh::{boundary_of, compact_surface, TetMesh, TET_FACES};
use crate::error::Result;
use crate::math::Real;
use crate::mesh::Mass;

/// Rest data: topology, `D_m⁻¹`, volumes, masses and the incidence lists of the gather loops.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct FemRest {
    pub tets: Vec<[u32; 4]>,
    pub rest: Vec<TetRest>,
    /// For vertex `i`, `incidence[start[i]..start[i + 1]]` are `4 tet + corner`.
    pub start: Vec<u32>,
    pub incidence: Vec<u32>,
    pub masses: Vec<Real>,
    pub inv_mass: Vec<Real>,
    pub total_mass: Real,
    pub rest_volume: Real,
    pub boundary: Vec<[u32; 3]>,
    /// The boundary's vertices in increasing order, and its triangles renumbered into them.
    pub surface_vertices: Vec<u32>,
    pub surface_triangles: Vec<[u32; 3]>,
    /// Rest bounding-box diagonal (m).
    pub size: Real,
    pub stable_dt: Real,
    /// The P-wave modulus `stable_dt` was estimated for (Pa).
    pub stable_modulus: Real,
}

impl FemRest {
    /// The rest data of `mesh` (placed in the world, every vertex used by a tet) with the
    /// vertex masses `mass` gives.
    ///
    /// # Errors
    /// [`TetMesh::rest_data`]'s and [`Mass::vertex_masses`]'s.
    pub(super) fn new(mesh: &TetMesh, mass: Mass, material: &Material) -> Result<FemRest> {
        let n = mesh.num_vertices();
        let rest = mesh.rest_data()?;
        let tets = mesh.tets().to_vec();
        // Lumped volume per vertex.
        let mut lumped: Vec<Real> = vec![0.0; n];
        for (t, r) in tets.iter().zip(&rest) {
            for &v in t {
                lumped[v as usize] += r.volume / 4.0;
            }
        }
        let rest_volume = mesh.volume();
        let masses = mass.vertex_masses(&lumped, rest_volume)?;
        let inv_mass = masses.iter().map(|m| 1.0 / m).collect();
        let total_mass = masses.iter().sum();
        crate::validate::check_mass("FEM body", total_mass)?;
        let (start, incidence) = incidence_of(&tets, n);
        let (lo, hi) = mesh.aabb();
        let stable_dt = stable_dt_estimate(mesh, &rest, &masses, &lumped, material);
        if !(stable_dt.is_finite() && stable_dt > 0.0) {
            return Err(crate::PliantError::BadParameter {
                name: "stable substep",
                value: stable_dt,
                expected: "> 0 s (a tet too thin, or a material too stiff for its mass, to step)",
            });
        }
        let boundary = boundary_of(&tets);
        let (surface_vertices, surface_triangles) = compact_surface(&boundary, n);
        Ok(FemRest {
            boundary,
            surface_vertices,
            surface_triangles,
            tets,
            rest,
            start,
            incidence,
            masses,
            inv_mass,
            total_mass,
            rest_volume,
            size: (hi - lo).length(),
            stable_dt,
            stable_modulus: material.p_wave_modulus(),
        })
    }
}

/// Incidence lists (CSR), in tet order per vertex: for vertex `i`,
/// `incidence[start[i]..start[i + 1]]` are `4 tet + corner` of the tets that use it.
fn incidence_of(tets: &[[u32; 4]], n: usize) -> (Vec<u32>, Vec<u32>) {
    let mut count = vec![0u32; n + 1];
    for t in tets {
        for &v in t {
            count[v as usize + 1] += 1;
        }
    }
    for i in 0..n {
        count[i + 1] += count[i];
    }
    let start = count.clone();
    let mut fill = count;
    let mut incidence = vec![0u32; start[n] as usize];
    for (ti, t) in tets.iter().enumerate() {
        for (c, &v) in t.iter().enumerate() {
            let slot = &mut fill[v as usize];
            incidence[*slot as usize] = (4 * ti + c) as u32;
            *slot += 1;
        }
    }
    (start, incidence)
}

/// A CFL-type estimate of the largest stable explicit substep (s): the smallest, over tets, of
/// the tet's smallest height divided by the P-wave speed `sqrt((lambda + 2 mu) / rho)`, with
/// `rho` the lighter corner's mass over its lumped volume.
fn stable_dt_estimate(
    mesh: &TetMesh,
    rest: &[TetRest],
    masses: &[Real],
    lumped: &[Real],
    material: &Material,
) -> Real {
    let mut best = Real::INFINITY;
    for (i, (t, r)) in mesh.tets().iter().zip(rest).enumerate() {
        let x = mesh.tet_positions(i);
        let mut max_area: Real = 0.0;
        for f in TET_FACES {
            let a = 0.5 * (x[f[1]] - x[f[0]]).cross(x[f[2]] - x[f[0]]).length();
            max_area = max_area.max(a);
        }
        let height = 3.0 * r.volume / max_area;
        let rho = t
            .iter()
            .map(|&v| masses[v as usize] / lumped[v as usize])
            .fold(Real::INFINITY, Real::min);
        let c = (material.p_wave_modulus() / rho).sqrt();
        best = best.min(height / c);
    }
    best
}
