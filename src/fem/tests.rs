//! Kernel and mesh tests: forces against finite differences and hand-computed values, the SVD
//! form against the Green form, validation, generators and loaders.

use super::kernel::{deformation_gradient, signed_volume, tet_energy, tet_forces, TetRest};
use super::*;
use crate::error::PliantError;
use crate::math::{rotation_svd, Matrix, Real, Rotation, Vector};
use crate::mesh::TriMesh;

/// A small deterministic generator (xorshift64*), uniform in [-1, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> Real {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let r = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((r >> 40) as f64 / (1u64 << 23) as f64 - 1.0) as Real
    }
    fn vec(&mut self) -> Vector {
        Vector::new(self.next(), self.next(), self.next())
    }
}

fn classic(model: Model) -> Material {
    Material::from_lame(20000.0, 5000.0)
        .unwrap()
        .with_model(model)
}

fn mat_norm(m: Matrix) -> Real {
    (m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared()).sqrt()
}

fn unit_tet() -> [Vector; 4] {
    [Vector::ZERO, Vector::X, Vector::Y, Vector::Z]
}

#[test]
fn lame_from_young_poisson_matches_the_classic_house() {
    let m = Material::from_young_poisson(14000.0, 0.4).unwrap();
    assert!((m.lambda - 20000.0).abs() < 0.05, "{}", m.lambda);
    assert!((m.mu - 5000.0).abs() < 0.01, "{}", m.mu);
    let back = Material::from_lame(20000.0, 5000.0).unwrap();
    assert!((back.young_modulus() - 14000.0).abs() < 0.01);
    assert!((back.poisson_ratio() - 0.4).abs() < 1e-6);
    assert!(matches!(
        Material::from_young_poisson(1.0, 0.5),
        Err(PliantError::BadParameter {
            name: "poisson_ratio",
            ..
        })
    ));
    assert!(matches!(
        Material::from_lame(1.0, 0.0),
        Err(PliantError::BadParameter { name: "mu", .. })
    ));
}

#[test]
fn zero_force_and_energy_at_rest_and_under_rotation_for_every_material() {
    let rest_x = [
        Vector::new(0.1, 0.0, -0.2),
        Vector::new(1.0, 0.2, 0.0),
        Vector::new(0.0, 0.9, 0.3),
        Vector::new(0.2, 0.1, 1.1),
    ];
    let rest = TetRest::new(rest_x).unwrap();
    let rot = Rotation::from_axis_angle(Vector::new(1.0, -2.0, 0.5).normalize(), 1.3);
    for model in Model::ALL {
        let m = classic(model);
        let (f, e) = tet_forces(&m, rest_x, &rest);
        assert!(e.abs() < 1e-6, "{model:?}: energy {e}");
        // Forces scale with lambda V ~ 3000 N: 0.02 N is f32 round-off of F = I (1e-7 relative).
        assert!(f.iter().all(|f| f.length() < 0.02), "{model:?}: {f:?}");
        // A rigid rotation plus translation stores no energy either.
        let moved = rest_x.map(|p| rot * p + Vector::new(3.0, -1.0, 2.0));
        let (f, e) = tet_forces(&m, moved, &rest);
        assert!(e.abs() < 1e-2, "{model:?}: rotated energy {e}");
        assert!(
            f.iter().all(|f| f.length() < 0.5),
            "{model:?}: rotated {f:?}"
        );
    }
}

/// A random deformed tet whose principal stretches lie in `[lo, hi]`.
fn random_case(rng: &mut Rng, lo: Real, hi: Real) -> ([Vector; 4], TetRest, [Vector; 4]) {
    loop {
        let rest_x = [
            rng.vec() * 0.15,
            Vector::X + rng.vec() * 0.15,
            Vector::Y + rng.vec() * 0.15,
            Vector::Z + rng.vec() * 0.15,
        ];
        let Some(rest) = TetRest::new(rest_x) else {
            continue;
        };
        let x = rest_x.map(|p| p + rng.vec() * 0.3);
        let s = rotation_svd(deformation_gradient(x, &rest)).sigma;
        if s.min_element() >= lo && s.max_element() <= hi {
            return (rest_x, rest, x);
        }
    }
}

#[test]
fn forces_are_minus_the_energy_gradient_for_every_material() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let h = 1.0e-3;
    for model in Model::ALL {
        let m = classic(model);
        let mut worst: Real = 0.0;
        for _ in 0..20 {
            // Above the inversion clamp, where the stress is the energy's gradient.
            let (_, rest, x) = random_case(&mut rng, 0.4, 1.8);
            let (f, _) = tet_forces(&m, x, &rest);
            let scale = f.iter().map(|f| f.length_squared()).sum::<Real>().sqrt();
            let mut err2 = 0.0;
            for corner in 0..4 {
                for axis in 0..3 {
                    let mut xp = x;
                    let mut xm = x;
                    xp[corner][axis] += h;
                    xm[corner][axis] -= h;
                    let fd = -(tet_energy(&m, xp, &rest) - tet_energy(&m, xm, &rest)) / (2.0 * h);
                    err2 += (fd - f[corner][axis]).powi(2);
                }
            }
            worst = worst.max(err2.sqrt() / scale);
        }
        assert!(worst < 1e-3, "{model:?}: relative error {worst}");
    }
}

#[test]
fn internal_forces_sum_to_zero() {
    let mut rng = Rng(42);
    for model in Model::ALL {
        let m = classic(model);
        for _ in 0..20 {
            let (_, rest, x) = random_case(&mut rng, 0.35, 2.0);
            let (f, _) = tet_forces(&m, x, &rest);
            let sum = f[0] + f[1] + f[2] + f[3];
            let scale = f.iter().map(|f| f.length()).fold(0.0, Real::max);
            assert!(
                sum.length() <= 1e-5 * scale,
                "{model:?}: {sum:?} of {scale}"
            );
            // Nor a net torque about the origin (the stress is rotation invariant).
            let torque: Vector = (0..4).map(|i| x[i].cross(f[i])).sum();
            assert!(
                torque.length() <= 1e-4 * scale,
                "{model:?}: torque {torque:?}"
            );
        }
    }
}

#[test]
fn single_tet_golden_case() {
    // Unit right tet (V = 1/6), stretched by 1.2 along x: F = diag(1.2, 1, 1).
    // G = diag(0.22, 0, 0), tr G = 0.22, S = diag(2 mu 0.22 + 0.22 lambda, 0.22 lambda, 0.22 lambda)
    // = diag(6600, 4400, 4400); P = F S = diag(7920, 4400, 4400); [f1 f2 f3] = -P / 6.
    let rest = TetRest::new(unit_tet()).unwrap();
    assert!((rest.volume - 1.0 / 6.0).abs() < 1e-7);
    let x = [
        Vector::ZERO,
        Vector::new(1.2, 0.0, 0.0),
        Vector::Y,
        Vector::Z,
    ];
    for model in Model::ALL {
        let (f, e) = tet_forces(&classic(model), x, &rest);
        let expect = [
            Vector::new(1320.0, 733.333, 733.333),
            Vector::new(-1320.0, 0.0, 0.0),
            Vector::new(0.0, -733.333, 0.0),
            Vector::new(0.0, 0.0, -733.333),
        ];
        let tol = if model == Model::StVkGreen || model == Model::StVk {
            0.01
        } else {
            Real::INFINITY
        };
        if tol.is_finite() {
            for i in 0..4 {
                assert!(
                    (f[i] - expect[i]).length() < tol,
                    "{model:?} f{i} = {:?}",
                    f[i]
                );
            }
            // psi = mu G:G + lambda/2 tr(G)^2 = 5000 * 0.0484 + 10000 * 0.0484 = 726; E = V psi.
            assert!((e - 121.0).abs() < 1e-3, "{model:?} energy {e}");
        }
    }
    // Neo-Hookean, by hand: J = 1.2, P11 = mu (1.2 - 1/1.2) + lambda ln(1.2) / 1.2,
    // P22 = P33 = lambda ln 1.2 (mu (1 - 1) = 0).
    let (f, _) = tet_forces(&classic(Model::NeoHookean), x, &rest);
    let l: Real = 1.2f32.ln();
    let p11 = 5000.0 * (1.2 - 1.0 / 1.2) + 20000.0 * l / 1.2;
    let p22 = 20000.0 * l;
    assert!((f[1].x + p11 / 6.0).abs() < 0.05, "{:?}", f[1]);
    assert!((f[2].y + p22 / 6.0).abs() < 0.05, "{:?}", f[2]);
    // Corotated: P11 = 2 mu 0.2 + lambda (J - 1) = 2000 + 4000, P22 = lambda (J - 1) 1.2 = 4800.
    let (f, _) = tet_forces(&classic(Model::Corotated), x, &rest);
    assert!((f[1].x + 6000.0 / 6.0).abs() < 0.05, "{:?}", f[1]);
    assert!((f[2].y + 4800.0 / 6.0).abs() < 0.05, "{:?}", f[2]);
}

#[test]
fn svd_stvk_equals_green_stvk_on_random_f_with_positive_determinant() {
    let mut rng = Rng(7);
    let green = classic(Model::StVkGreen);
    // Without the clamp the two forms agree for every det F > 0.
    let mut svd = classic(Model::StVk);
    svd.inversion_threshold = 0.0;
    let clamped = classic(Model::StVk);
    let (mut n, mut n_clamped) = (0, 0);
    while n < 500 {
        let f = Matrix::IDENTITY + Matrix::from_cols(rng.vec(), rng.vec(), rng.vec()) * 0.6;
        if f.determinant() <= 0.0 {
            continue;
        }
        n += 1;
        let (pg, eg) = green.stress_and_energy(f);
        let (ps, es) = svd.stress_and_energy(f);
        let rel = mat_norm(ps - pg) / mat_norm(pg);
        assert!(rel < 1e-5, "P differs by {rel} at {f:?}");
        assert!(
            (es - eg).abs() <= 1e-5 * eg.abs().max(1e-3),
            "psi {es} vs {eg}"
        );
        // With the default clamp they agree wherever every stretch is above it.
        if rotation_svd(f).sigma.min_element() > clamped.inversion_threshold {
            n_clamped += 1;
            let rel = mat_norm(clamped.stress(f) - pg) / mat_norm(pg);
            assert!(rel < 1e-5, "clamped P differs by {rel}");
        }
    }
    assert!(n_clamped > 100, "{n_clamped} samples above the clamp");
}

#[test]
fn closed_forms_equal_the_principal_stretch_forms() {
    let mut rng = Rng(11);
    let mut checked = [0usize; 3];
    for _ in 0..2000 {
        let f = Matrix::IDENTITY + Matrix::from_cols(rng.vec(), rng.vec(), rng.vec()) * 0.6;
        let models = [Model::StVk, Model::NeoHookean, Model::Corotated];
        for (k, model) in models.into_iter().enumerate() {
            let m = classic(model);
            let Some((p, psi)) = m.closed_form(f) else {
                continue;
            };
            checked[k] += 1;
            // The closed form is only used where the clamp does not act.
            assert!(rotation_svd(f).sigma.min_element() > m.inversion_threshold);
            let (ps, psis) = m.stress_and_energy_of_svd(&rotation_svd(f));
            let rel = mat_norm(p - ps) / mat_norm(ps).max(1.0);
            assert!(rel < 1e-5, "{model:?}: P differs by {rel}");
            assert!(
                (psi - psis).abs() <= 1e-5 * psis.abs().max(1.0),
                "{model:?}: {psi} vs {psis}"
            );
        }
    }
    assert!(checked.iter().all(|&n| n > 500), "{checked:?}");
    // Corotated at rest and rotated: no stress, no energy (the polar rotation is exact there).
    let m = classic(Model::Corotated);
    assert_eq!(m.closed_form(Matrix::IDENTITY), Some((Matrix::ZERO, 0.0)));
    for _ in 0..100 {
        let axis = rng.vec().normalize_or(Vector::X);
        let r = Matrix::from_axis_angle(axis, 3.0 * rng.vec().x);
        let (p, psi) = m.closed_form(r).expect("a rotation is well conditioned");
        // f32: R's entries round at ~6e-8, so P at ~1e-6 of lambda + 2 mu.
        let scale = m.lambda + 2.0 * m.mu;
        assert!(
            mat_norm(p) < 1e-5 * scale && psi.abs() < 1e-6,
            "{p:?} {psi}"
        );
    }
}

#[test]
fn inverted_element_is_pushed_back_by_the_svd_models_but_not_by_green_stvk() {
    // The unit tet with its apex pushed through the base: x3 = (0, 0, -0.5).
    let rest = TetRest::new(unit_tet()).unwrap();
    let x = [
        Vector::ZERO,
        Vector::X,
        Vector::Y,
        Vector::new(0.0, 0.0, -0.5),
    ];
    for model in [Model::StVk, Model::NeoHookean, Model::Corotated] {
        let (f, _) = tet_forces(&classic(model), x, &rest);
        assert!(
            f[3].z > 0.0,
            "{model:?} pushes the apex back up: {:?}",
            f[3]
        );
        assert!(f[3].is_finite());
    }
    // Green StVK's energy is even in the apex height: it pushes towards the mirrored rest state.
    let (f, _) = tet_forces(&classic(Model::StVkGreen), x, &rest);
    assert!(
        f[3].z < 0.0,
        "Green StVK pushes the apex further down: {:?}",
        f[3]
    );
    // Flat: all SVD models still give a finite, restoring force.
    let flat = [
        Vector::ZERO,
        Vector::X,
        Vector::Y,
        Vector::new(0.2, 0.2, 0.0),
    ];
    for model in [Model::StVk, Model::NeoHookean, Model::Corotated] {
        let (f, e) = tet_forces(&classic(model), flat, &rest);
        assert!(
            f.iter().all(|f| f.is_finite()) && e.is_finite(),
            "{model:?}"
        );
        assert!(f[3].z > 0.0, "{model:?}: {:?}", f[3]);
    }
}

#[test]
fn body_gather_matches_finite_differences_of_the_total_energy() {
    let mesh = TetMesh::cuboid(Vector::new(0.5, 0.4, 0.3), [2, 2, 2]).unwrap();
    let mut rng = Rng(99);
    for model in Model::ALL {
        let mut body = FemBody::builder(mesh.clone())
            .material(classic(model))
            .build()
            .unwrap();
        for p in body.positions_mut() {
            *p += rng.vec() * 0.04;
        }
        let (f, _) = body.elastic_forces();
        let scale = f.iter().map(|f| f.length_squared()).sum::<Real>().sqrt();
        let h = 1.0e-3;
        let mut err2 = 0.0;
        for i in [0usize, 5, 13, 26] {
            for (axis, &fa) in f[i].to_array().iter().enumerate() {
                body.positions_mut()[i][axis] += h;
                let ep = body.elastic_energy();
                body.positions_mut()[i][axis] -= 2.0 * h;
                let em = body.elastic_energy();
                body.positions_mut()[i][axis] += h;
                err2 += (-(ep - em) / (2.0 * h) - fa).powi(2);
            }
        }
        // Only 12 of the 81 components are checked: compare to their share of the norm.
        let checked: Real = [0usize, 5, 13, 26]
            .iter()
            .map(|&i| f[i].length_squared())
            .sum::<Real>()
            .sqrt();
        assert!(
            err2.sqrt() < 2e-3 * checked.max(1e-3 * scale),
            "{model:?}: {} vs {checked}",
            err2.sqrt()
        );
        let total: Vector = f.iter().copied().sum();
        assert!(
            total.length() < 1e-4 * scale,
            "{model:?}: net force {total:?}"
        );
    }
}

// ------------------------------------------------------------------------------------------
// Meshes

#[test]
fn inverted_tets_are_reoriented_and_bad_tets_rejected() {
    let x = vec![Vector::ZERO, Vector::X, Vector::Y, Vector::Z, Vector::ONE];
    let mesh = TetMesh::new(x.clone(), vec![[0, 1, 2, 3], [0, 2, 1, 3]]).unwrap();
    assert_eq!(mesh.reoriented(), 1);
    for i in 0..2 {
        assert!(signed_volume(mesh.tet_positions(i)) > 0.0);
    }
    assert_eq!(
        TetMesh::new(x.clone(), vec![[0, 1, 2, 3], [0, 1, 2, 7]]),
        Err(PliantError::BadIndex {
            element: "tetrahedron",
            index: 1,
            vertex: 7,
            count: 5
        })
    );
    assert_eq!(
        TetMesh::new(x.clone(), vec![[0, 1, 1, 3]]),
        Err(PliantError::Degenerate {
            element: "tetrahedron",
            index: 0,
            reason: "repeated vertex"
        })
    );
    // Four coplanar points.
    let flat = vec![
        Vector::ZERO,
        Vector::X,
        Vector::Y,
        Vector::new(1.0, 1.0, 0.0),
    ];
    assert_eq!(
        TetMesh::new(flat, vec![[0, 1, 2, 3]]),
        Err(PliantError::Degenerate {
            element: "tetrahedron",
            index: 0,
            reason: "zero volume"
        })
    );
    let mut nan = x.clone();
    nan[2].y = Real::NAN;
    assert_eq!(
        TetMesh::new(nan, vec![[0, 1, 2, 3]]),
        Err(PliantError::NonFinite {
            what: "vertex",
            index: 2
        })
    );
    assert!(matches!(
        TetMesh::new(x, vec![]),
        Err(PliantError::Empty { .. })
    ));
    // A sliver (thickness 1e-4 of its size) is accepted.
    let sliver = vec![
        Vector::ZERO,
        Vector::X,
        Vector::Y,
        Vector::new(0.3, 0.3, 1e-4),
    ];
    assert!(TetMesh::new(sliver, vec![[0, 1, 2, 3]]).is_ok());
}

fn assert_closed_surface(mesh: &TetMesh) {
    let (surface, _) = mesh.surface().unwrap();
    surface.is_closed().unwrap();
    let v = surface.mass_properties(1.0).unwrap().volume;
    assert!(
        (v - mesh.volume()).abs() < 1e-3 * mesh.volume(),
        "{v} vs {}",
        mesh.volume()
    );
}

#[test]
fn cuboid_generator_counts_volume_and_closed_boundary() {
    let mesh = TetMesh::cuboid(Vector::new(0.5, 0.4, 0.5), [10, 8, 10]).unwrap();
    assert_eq!(mesh.num_vertices(), 11 * 9 * 11);
    assert_eq!(mesh.num_tets(), 6 * 800);
    assert!(
        mesh.rest_data().is_ok(),
        "every tet positive after orientation"
    );
    assert!((mesh.volume() - 0.8).abs() < 1e-5, "{}", mesh.volume());
    // Boundary: 2 triangles per boundary quad.
    assert_eq!(
        mesh.boundary_triangles().len(),
        2 * 2 * (10 * 8 + 10 * 10 + 8 * 10)
    );
    assert_closed_surface(&mesh);
}

#[test]
fn house_generator_is_the_classic_size() {
    let house = TetMesh::house();
    assert_eq!(house.num_vertices(), 357);
    assert_eq!(house.num_tets(), 1404);
    assert!((house.volume() - 35.64).abs() < 1e-3, "{}", house.volume());
    let (lo, hi) = house.aabb();
    assert!((lo - Vector::new(-1.8, 0.0, -1.5)).length() < 1e-5);
    assert!((hi - Vector::new(1.8, 4.2, 1.5)).length() < 1e-5);
    assert_closed_surface(&house);
}

#[test]
fn tetgen_loader_reads_one_and_zero_based_ids_and_reports_bad_ones() {
    let node1 = "# a comment\n5 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n5 1 1 1 # last\n";
    // The second tet is given inverted.
    let ele1 = "2 4 0\n1 1 2 3 4\n2 2 4 3 5\n";
    let m1 = TetMesh::parse_tetgen(node1, ele1).unwrap();
    assert_eq!(m1.num_vertices(), 5);
    assert_eq!(m1.tets()[0], [0, 1, 2, 3]);
    let node0 = "5 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n4 1 1 1\n";
    let ele0 = "2 4 0\n0 0 1 2 3\n1 1 3 2 4\n";
    let m0 = TetMesh::parse_tetgen(node0, ele0).unwrap();
    assert_eq!(m0, m1);
    assert!((m1.volume() - (1.0 / 6.0 + 1.0 / 3.0)).abs() < 1e-6);
    // A tet naming point 6 of 5 (1-based).
    assert_eq!(
        TetMesh::parse_tetgen(node1, "1 4 0\n1 1 2 3 6\n"),
        Err(PliantError::BadIndex {
            element: "tetrahedron",
            index: 0,
            vertex: 5,
            count: 5
        })
    );
    assert!(matches!(
        TetMesh::parse_tetgen("2 3 0 0\n1 0 0 0\n3 1 0 0\n", ele1),
        Err(PliantError::Load { .. })
    ));
    // Round trip through files.
    let dir = std::env::temp_dir().join(format!("pliant-tetgen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let house = TetMesh::house();
    house.write_tetgen(dir.join("house")).unwrap();
    let back = TetMesh::load_tetgen(dir.join("house.ele")).unwrap();
    assert_eq!(back.tets(), house.tets());
    assert!(back
        .positions()
        .iter()
        .zip(house.positions())
        .all(|(a, b)| (*a - *b).length() < 1e-5));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn classic_house_file_transform_reorients_the_swapped_axes() {
    // The classic file is z-up: y and z are swapped on loading, a mirror that inverts every tet.
    let house = TetMesh::house();
    let swapped = house.map_positions(|p| Vector::new(p.x, p.z, p.y)).unwrap();
    assert_eq!(swapped.reoriented(), house.num_tets());
    assert!((swapped.volume() - house.volume()).abs() < 1e-3);
}

#[test]
fn gmsh_loader_reads_a_msh41_file() {
    // A unit cube as 5 tets, with a boundary triangle block that must be skipped, sparse tags.
    let msh = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n\
$Nodes\n1 8 1 15\n3 1 0 8\n1\n2\n3\n4\n5\n6\n7\n15\n\
0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n$EndNodes\n\
$Elements\n2 6 1 6\n2 1 2 1\n6 1 2 3\n3 1 4 5\n1 1 4 6 7\n2 2 1 4 6\n3 3 1 4 7\n4 5 1 6 7\n5 15 4 6 7\n$EndElements\n";
    let mesh = TetMesh::parse_gmsh(msh.as_bytes()).unwrap();
    assert_eq!(mesh.num_vertices(), 8);
    assert_eq!(mesh.num_tets(), 5);
    assert!((mesh.volume() - 1.0).abs() < 1e-5, "{}", mesh.volume());
    let bad = msh.replace("5 15 4 6 7", "5 16 4 6 7");
    assert!(matches!(
        TetMesh::parse_gmsh(bad.as_bytes()),
        Err(PliantError::BadIndex { vertex: 16, .. })
    ));
    assert!(matches!(
        TetMesh::parse_gmsh(b"garbage"),
        Err(PliantError::Load { .. })
    ));
}

#[test]
fn tetrahedralised_sphere_fills_the_surface() {
    let sphere = TriMesh::icosphere(1.0, 3).unwrap();
    let exact = sphere.mass_properties(1.0).unwrap().volume;
    let mesh = TetMesh::from_closed_surface(&sphere, 0.2).unwrap();
    assert!(
        (mesh.volume() - exact).abs() < 0.06 * exact,
        "{} vs {exact}",
        mesh.volume()
    );
    assert_closed_surface(&mesh);
    let (lo, hi) = mesh.aabb();
    assert!(lo.min_element() > -1.05 && hi.max_element() < 1.05);
    // Every tet is sound enough to simulate.
    assert!(mesh.rest_data().is_ok());
    let open = TriMesh::new(vec![Vector::ZERO, Vector::X, Vector::Y], vec![[0, 1, 2]]).unwrap();
    assert!(matches!(
        TetMesh::from_closed_surface(&open, 0.1),
        Err(PliantError::NotClosed(..))
    ));
    assert!(matches!(
        TetMesh::from_closed_surface(&sphere, 0.0),
        Err(PliantError::BadParameter {
            name: "cell_size",
            ..
        })
    ));
}
