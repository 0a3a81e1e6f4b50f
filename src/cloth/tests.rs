//! Unit tests of the cloth's rest data, solver loops and builder validation.

use rapier3d::glamx::DVec3;

use super::reference;
use super::solve;
use super::workspace::Workspace;
use super::*;
use crate::error::PliantError;
use crate::math::{Real, Vector};
use crate::mesh::TriMesh;
use crate::world::World;

fn classic() -> Cloth {
    ClothBuilder::classic(0.0).build().expect("classic cloth")
}

#[test]
fn classic_grid_has_the_classic_counts() {
    let c = classic();
    assert_eq!(c.positions().len(), 441);
    assert_eq!(c.triangles().len(), 800);
    assert_eq!(c.rest().springs().len(), 1240);
    assert_eq!(c.rest().num_stretch_springs(), 1240);
    let pinned: Vec<u32> = c.pins().iter().map(|p| p.vertex).collect();
    assert_eq!(pinned, vec![0, 20]);
    // Vertices 0 and 20 are the two ends of one edge of the square.
    assert_eq!(c.positions()[0], Vector::new(-5.0, 0.0, -5.0));
    assert_eq!(c.positions()[20], Vector::new(5.0, 0.0, -5.0));
    let mut lengths: Vec<Real> = c.rest().springs().iter().map(|s| s.rest_length).collect();
    lengths.sort_by(Real::total_cmp);
    lengths.dedup_by(|a, b| (*a - *b).abs() < 1e-5);
    assert_eq!(lengths.len(), 2);
    assert!((lengths[0] - 0.5).abs() < 1e-6);
    assert!((lengths[1] - 0.70710677).abs() < 1e-6);
    assert_eq!(c.inverse_masses()[0], 0.0);
    assert_eq!(c.inverse_masses()[1], 1.0);
    // Triangles face up (dv x du = +y for the classic layout).
    let [a, b, cc] = c.triangles()[0].map(|v| c.positions()[v as usize]);
    assert!((b - a).cross(cc - a).y > 0.0);
}

#[test]
fn bending_springs_cross_every_interior_edge() {
    // 3 x 3 grid: 8 triangles, 16 unique edges, 8 interior edges -> 8 bend springs, minus those
    // whose opposite vertices are already joined (none in this layout).
    let c = ClothBuilder::grid(Vector::ZERO, Vector::X, Vector::Z, 3, 3)
        .bending(true)
        .build()
        .unwrap();
    let bends = c
        .rest()
        .springs()
        .iter()
        .filter(|s| s.kind == SpringKind::Bend)
        .count();
    assert_eq!(c.rest().num_stretch_springs(), 16);
    assert_eq!(bends, 8);
}

/// A state of the classic cloth with non-trivial positions and velocities.
fn perturbed() -> (Cloth, Vec<DVec3>, Vec<DVec3>) {
    let mut c = classic();
    for (i, x) in c.positions_mut().iter_mut().enumerate() {
        let t = i as Real * 0.37;
        *x += Vector::new(
            0.05 * t.sin(),
            0.1 * (1.3 * t).cos(),
            0.04 * (0.7 * t).sin(),
        );
    }
    let h = 1.0 / 30.0;
    let x: Vec<DVec3> = c.positions().iter().map(|p| p.as_dvec3()).collect();
    let x_tilde: Vec<DVec3> = c
        .positions()
        .iter()
        .enumerate()
        .map(|(i, p)| (*p + Vector::new(0.0, -0.02, 0.01) * (i % 7) as Real * h).as_dvec3())
        .collect();
    (c, x, x_tilde)
}

#[test]
fn objective_gradient_matches_finite_differences() {
    let (c, x, x_tilde) = perturbed();
    let (k, h, g) = (8000.0, 1.0 / 30.0, DVec3::new(0.0, -9.8, 0.0));
    let rest = c.rest();
    let w = c.inverse_masses();
    let objective = reference::Objective {
        rest,
        k,
        k_bend: 0.0,
        x_tilde: &x_tilde,
        inv_mass: w,
        h,
        gravity: g,
    };
    let grad = objective.gradient(&x);
    let eps = 1e-6;
    for &i in &[1usize, 21, 220, 440] {
        for axis in 0..3 {
            let mut xp = x.clone();
            let mut xm = x.clone();
            xp[i][axis] += eps;
            xm[i][axis] -= eps;
            let fd = (objective.value(&xp) - objective.value(&xm)) / (2.0 * eps);
            let scale = grad[i].length().max(1.0);
            assert!(
                (fd - grad[i][axis]).abs() < 1e-5 * scale,
                "vertex {i} axis {axis}: fd {fd} vs {}",
                grad[i][axis]
            );
        }
    }
    // The f32 gather (the solver's own gradient) agrees with the f64 one.
    let mut ws = Workspace::default();
    ws.resize(x.len(), rest.inc_other.len());
    solve::prepare_implicit(
        rest,
        &mut ws,
        w,
        k as Real,
        0.0,
        h as Real,
        DiagonalHessian::Classic,
    );
    for i in 0..x.len() {
        ws.x_tilde[i] = x_tilde[i].as_vec3();
        ws.delta[i] = (x[i] - x_tilde[i]).as_vec3();
    }
    solve::prepare_tilde(&mut ws);
    let r32 = solve::residual(rest, &mut ws, h as Real, g.as_vec3());
    let r64 = grad.iter().map(|v| v.length_squared()).sum::<f64>().sqrt();
    assert!(
        ((r32 - r64) / r64).abs() < 1e-4,
        "f32 residual {r32} vs f64 {r64}"
    );
}

fn one_step(mut c: Cloth, solver: ClothSolver) -> Cloth {
    c.params.solver = solver;
    let mut w = World::new();
    w.physics.gravity = Vector::new(0.0, -9.8, 0.0);
    w.physics.integration_parameters.dt = 1.0 / 30.0;
    let h = w.effects.insert(c);
    w.step();
    w.effects.remove(h).unwrap()
}

/// The classic cloth after 15 frames of swinging.
fn swinging() -> Cloth {
    let mut w = World::new();
    w.physics.gravity = Vector::new(0.0, -9.8, 0.0);
    w.physics.integration_parameters.dt = 1.0 / 30.0;
    let h = w.effects.insert(classic());
    for _ in 0..15 {
        w.step();
    }
    w.effects.remove(h).unwrap()
}

fn max_error(a: &[Vector], b: &[Vector]) -> Real {
    a.iter()
        .zip(b)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0, Real::max)
}

#[test]
fn implicit_solvers_converge_to_the_f64_newton_reference() {
    let c = swinging();
    let g = Vector::new(0.0, -9.8, 0.0);
    let reference = c.reference_positions(1.0 / 30.0, g, 1e-12);
    // The reference is a minimum: its f64 gradient is tiny.
    let cheb = one_step(
        c.clone(),
        ClothSolver::Implicit {
            iterations: 200,
            chebyshev: Some(Chebyshev::default()),
            hessian: DiagonalHessian::Classic,
        },
    );
    let e_cheb = max_error(cheb.positions(), &reference);
    assert!(
        e_cheb < 1e-4,
        "Chebyshev 200 iterations: max error {e_cheb} m"
    );
    assert!(cheb.report().relative_residual < 1e-3);
    let mut last = Real::INFINITY;
    for its in [8, 32, 128, 512] {
        let plain = one_step(
            c.clone(),
            ClothSolver::Implicit {
                iterations: its,
                chebyshev: None,
                hessian: DiagonalHessian::Degree,
            },
        );
        let e = max_error(plain.positions(), &reference);
        assert!(
            e < last,
            "plain error must fall with iterations: {e} after {last}"
        );
        last = e;
    }
    assert!(last < 1e-3, "plain 512 iterations: {last} m");
}

/// The Chebyshev weight is carried from iteration to iteration (`omega_k` from `omega_{k-1}`):
/// it jumps from 1 to `2 / (2 - rho^2)`, then falls monotonically to the optimal SOR weight
/// `2 / (1 + sqrt(1 - rho^2))` and stays there (to 1e-5); a weight recomputed from a restart
/// every iteration would stay at 1 or `2 / (2 - rho^2)`.
#[test]
fn chebyshev_omega_persists_to_its_optimal_value() {
    for rho in [0.5f32, 0.9, 0.99] {
        let optimal = 2.0 / (1.0 + (1.0 - rho * rho).sqrt());
        let mut omega = 1.0;
        let mut seq = Vec::new();
        for k in 0..400 {
            omega = super::kernels::chebyshev_omega(k, omega, rho);
            seq.push(omega);
        }
        println!(
            "rho {rho}: omega 0..4 {:?}, omega 399 {}, optimal {optimal}",
            &seq[..4],
            seq[399]
        );
        assert_eq!(seq[0], 1.0);
        assert!((seq[1] - 2.0 / (2.0 - rho * rho)).abs() < 1e-6);
        assert!(seq[1] - optimal > 1e-3, "{seq:?}");
        assert!(
            seq[1..].windows(2).all(|w| w[1] <= w[0] + 1e-6),
            "falls monotonically"
        );
        assert!(
            (seq[399] - optimal).abs() < 1e-5,
            "{} vs {optimal}",
            seq[399]
        );
    }
}

#[test]
fn chebyshev_omega_persists_and_restarts_on_overestimated_rho() {
    let c = swinging();
    // A hopeless rho makes the accelerated iteration grow; the safeguard restarts and the
    // result still improves on the start.
    let bad = one_step(
        c.clone(),
        ClothSolver::Implicit {
            iterations: 64,
            chebyshev: Some(Chebyshev {
                rho: SpectralRadius::Fixed(0.99999),
                delay: 2,
            }),
            hessian: DiagonalHessian::Classic,
        },
    );
    assert!(bad.report().restarts > 0);
    assert!(bad.report().relative_residual < 1.0);
    // With a sound rho the carried weight accelerates: fewer restarts and a lower residual
    // than the same iterations without acceleration.
    let plain = one_step(
        c.clone(),
        ClothSolver::Implicit {
            iterations: 64,
            chebyshev: None,
            hessian: DiagonalHessian::Classic,
        },
    );
    let good = one_step(
        c.clone(),
        ClothSolver::Implicit {
            iterations: 64,
            chebyshev: Some(Chebyshev::default()),
            hessian: DiagonalHessian::Classic,
        },
    );
    println!(
        "64 iterations: plain residual {:.3e}, Chebyshev {:.3e} ({} restarts), hopeless rho {:.3e} ({} restarts)",
        plain.report().relative_residual,
        good.report().relative_residual,
        good.report().restarts,
        bad.report().relative_residual,
        bad.report().restarts
    );
    assert!(good.report().relative_residual < 0.5 * plain.report().relative_residual);
    assert!(bad.positions().iter().all(|p| p.is_finite()));
}

#[test]
fn pbd_stiffens_with_iterations_and_limits_strain() {
    let c = swinging();
    let pbd = |its: u32, limits: StrainLimits| {
        one_step(
            c.clone(),
            ClothSolver::Pbd {
                iterations: its,
                alpha: 0.2,
                strain_limits: limits,
            },
        )
        .edge_strain()
    };
    // Jacobi PBD converges slowly on a long hanging sheet: the apparent stiffness grows with
    // the iteration count (measured: max strain 0.129 / 0.105 / 0.051 after 32 / 512 / 8000).
    let (m32, _) = pbd(32, StrainLimits::default());
    let (m512, _) = pbd(512, StrainLimits::default());
    let (m8000, mean8000) = pbd(8000, StrainLimits::default());
    assert!(m32 > m512 && m512 > m8000, "{m32} {m512} {m8000}");
    assert!(m8000 < 0.06 && mean8000 < 3e-3, "{m8000} {mean8000}");
    // With a stretch limit of 10 % only edges beyond it are corrected.
    let limits = StrainLimits {
        compress: 0.5,
        stretch: 0.1,
    };
    let (lmax, lmean) = pbd(8000, limits);
    assert!(lmax < 0.105, "limited max strain {lmax}");
    assert!(
        lmean > mean8000,
        "edges inside the band are left alone: {lmean}"
    );
}

#[test]
fn zero_length_spring_is_a_typed_error() {
    // Two triangles folded flat over the edge (0, 1): their far corners 2 and 3 coincide, so
    // the bend spring between them has zero length (the triangles themselves are fine).
    let p = vec![
        Vector::new(0.0, 0.0, 0.0),
        Vector::new(1.0, 0.0, 0.0),
        Vector::new(0.5, 0.0, 1.0),
        Vector::new(0.5, 0.0, 1.0),
    ];
    let t = vec![[0, 1, 2], [1, 0, 3]];
    let err = ClothBuilder::from_parts(p.clone(), t.clone())
        .bending(true)
        .build()
        .err();
    assert_eq!(
        err,
        Some(PliantError::Degenerate {
            element: "spring",
            index: 5,
            reason: "zero rest length (its two vertices coincide)",
        })
    );
    // Without bending springs the same mesh is fine.
    assert!(ClothBuilder::from_parts(p, t).build().is_ok());
}

#[test]
fn degenerate_triangle_and_bad_pins_are_typed_errors() {
    let p = vec![
        Vector::new(0.0, 0.0, 0.0),
        Vector::new(1.0, 0.0, 0.0),
        Vector::new(2.0, 0.0, 0.0),
        Vector::new(0.0, 0.0, 1.0),
    ];
    let err = ClothBuilder::from_parts(p.clone(), vec![[0, 3, 1], [0, 1, 2]])
        .build()
        .err();
    assert_eq!(
        err,
        Some(PliantError::Degenerate {
            element: "triangle",
            index: 1,
            reason: "zero area",
        })
    );
    let err = ClothBuilder::from_parts(p.clone(), vec![[0, 3, 1]])
        .pin(7)
        .build()
        .err();
    assert!(matches!(
        err,
        Some(PliantError::BadIndex {
            element: "pin",
            vertex: 7,
            ..
        })
    ));
    let err = ClothBuilder::from_parts(p.clone(), vec![[0, 3, 1]])
        .pin_at(1, Vector::NAN)
        .build()
        .err();
    assert!(matches!(err, Some(PliantError::NonFinite { .. })));
    let err = ClothBuilder::from_parts(p.clone(), vec![[0, 3, 1]])
        .vertex_mass(-1.0)
        .build()
        .err();
    assert!(matches!(err, Some(PliantError::NonPositiveMass { .. })));
    let err = ClothBuilder::from_parts(p, vec![[0, 3, 1]])
        .parameters(ClothParameters {
            solver: ClothSolver::Implicit {
                iterations: 8,
                chebyshev: Some(Chebyshev {
                    rho: SpectralRadius::Fixed(1.5),
                    delay: 2,
                }),
                hessian: DiagonalHessian::Classic,
            },
            ..Default::default()
        })
        .build()
        .err();
    assert!(matches!(
        err,
        Some(PliantError::BadParameter { name: "rho", .. })
    ));
}

#[test]
fn obj_mesh_builds_a_cloth() {
    let mesh = TriMesh::icosphere(1.0, 1).unwrap();
    let dir = std::env::temp_dir().join(format!("pliant-cloth-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sphere.obj");
    mesh.write_obj(&path).unwrap();
    let c = ClothBuilder::from_obj(&path).build().unwrap();
    assert_eq!(c.positions().len(), 42);
    assert_eq!(c.rest().springs().len(), 120);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn frame_meshes_draw_the_cloth_where_it_is() {
    use crate::mesh::MeshKind;
    use crate::world::Effect;
    let mut c = classic();
    c.positions_mut()[5].y = 1.5;
    let mut out = Vec::new();
    c.frame_meshes(&mut out);
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].kind, MeshKind::Body);
    assert_eq!(out[0].triangles.len(), 800);
    assert_eq!(out[0].positions[5].y, 1.5);
}

#[test]
fn bad_parameters_between_steps_stop_the_cloth_with_the_reason() {
    let mut w = World::new();
    w.physics.integration_parameters.dt = 1.0 / 30.0;
    let h = w.effects.insert(classic());
    w.step();
    let before: Vec<Vector> = w.effects[h].positions().to_vec();
    w.effects.get_mut(h).unwrap().params.stiffness = -1.0;
    w.step();
    let c = &w.effects[h];
    match c.health() {
        crate::world::Health::Stopped { reason, step } => {
            assert!(reason.starts_with("bad parameters: "), "{reason}");
            assert!(reason.contains("stiffness"), "{reason}");
            assert_eq!(*step, 1);
        }
        other => panic!("expected a stop, got {other:?}"),
    }
    // Where the frame began, at rest; the stopped frame is not counted.
    assert_eq!(c.positions(), &before[..]);
    assert!(c.velocities().iter().all(|v| *v == Vector::ZERO));
    assert_eq!(c.steps(), 1);
    // A contact parameter is checked in the same place (the shared validation names it).
    let mut c = classic();
    c.params.contact.thickness = -0.1;
    let e = c.params.validate().unwrap_err();
    assert!(matches!(
        e,
        PliantError::BadParameter {
            name: "thickness",
            ..
        }
    ));
}

#[test]
fn mass_specifications() {
    // A total mass is shared equally, bit for bit `m / n`.
    let c = ClothBuilder::classic(0.0).total_mass(7.0).build().unwrap();
    assert!(c.masses().iter().all(|&m| m == 7.0 / 441.0));
    // An areal density: a third of each triangle's area per corner. The classic square is
    // 10 x 10 m, so 2 kg/m^2 is 200 kg; a corner with two triangles gets 2 * (0.125 / 3) * 2.
    let c = ClothBuilder::classic(0.0).density(2.0).build().unwrap();
    assert!((c.mass() - 200.0).abs() < 1e-3, "{}", c.mass());
    let corner = 2.0 * (0.5 * 0.5 / 2.0) / 3.0 * 2.0;
    assert!((c.masses()[0] - corner).abs() < 1e-6, "{}", c.masses()[0]);
    assert!((c.masses()[22] - 6.0 * 0.125 / 3.0 * 2.0).abs() < 1e-6);
    let c = ClothBuilder::classic(0.0)
        .mass(crate::mesh::Mass::PerVertex(0.5))
        .build()
        .unwrap();
    assert_eq!(c.mass(), 220.5);
    assert_eq!(c.inverse_masses()[1], 2.0);
    assert!(matches!(
        ClothBuilder::classic(0.0).density(-1.0).build().err(),
        Some(PliantError::NonPositiveMass { .. })
    ));
    assert!(matches!(
        ClothBuilder::classic(0.0)
            .masses(vec![1.0; 3])
            .build()
            .err(),
        Some(PliantError::BadParameter {
            name: "masses.len()",
            ..
        })
    ));
}

#[test]
fn pose_moves_the_mesh_and_its_pins() {
    use crate::math::{Pose, Rotation};
    let pose = Pose::from_parts(
        Vector::new(1.0, 2.0, 3.0),
        Rotation::from_rotation_y(std::f32::consts::FRAC_PI_2),
    );
    let plain = classic();
    let posed = ClothBuilder::classic(0.0).pose(pose).build().unwrap();
    for (a, b) in plain.positions().iter().zip(posed.positions()) {
        assert!((pose.transform_point(*a) - *b).length() < 1e-5);
    }
    assert_eq!(
        posed.pins()[0].target,
        PinTarget::Fixed(posed.positions()[0])
    );
    // Same rest lengths: the pose moves without deforming.
    for (a, b) in plain.rest().springs().iter().zip(posed.rest().springs()) {
        assert!((a.rest_length - b.rest_length).abs() < 1e-5);
    }
    let bad = Pose::from_parts(Vector::NAN, Rotation::IDENTITY);
    assert!(matches!(
        ClothBuilder::classic(0.0).pose(bad).build().err(),
        Some(PliantError::NonFinite { what: "pose", .. })
    ));
}

#[test]
fn grid_needs_two_by_two_vertices() {
    assert!(matches!(
        ClothBuilder::grid(Vector::ZERO, Vector::X, Vector::Z, 1, 5)
            .build()
            .err(),
        Some(PliantError::BadParameter {
            name: "grid size",
            ..
        })
    ));
    let m = TriMesh::grid(Vector::ZERO, Vector::X, Vector::Z, 3, 2).unwrap();
    assert_eq!((m.num_vertices(), m.triangles().len()), (6, 4));
}
