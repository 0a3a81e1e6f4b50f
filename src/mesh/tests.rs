use super::*;
use crate::math::{Matrix, Rotation};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-30)
}

/// Largest entry difference of two matrices divided by the largest entry of `b`.
fn mat_rel(a: Matrix, b: Matrix) -> f64 {
    let mut diff = 0.0f64;
    let mut scale = 0.0f64;
    for j in 0..3 {
        for i in 0..3 {
            diff = diff.max((a.col(j)[i] - b.col(j)[i]).abs() as f64);
            scale = scale.max(b.col(j)[i].abs() as f64);
        }
    }
    diff / scale
}

fn cuboid_analytic(h: Vector, density: Real) -> (f64, Matrix) {
    let (a, b, c) = (2.0 * h.x as f64, 2.0 * h.y as f64, 2.0 * h.z as f64);
    let m = density as f64 * a * b * c;
    let i = Matrix::from_diagonal(Vector::new(
        (m / 12.0 * (b * b + c * c)) as Real,
        (m / 12.0 * (a * a + c * c)) as Real,
        (m / 12.0 * (a * a + b * b)) as Real,
    ));
    (m, i)
}

fn unit_tetrahedron() -> (Vec<Vector>, Vec<[u32; 3]>) {
    (
        vec![Vector::ZERO, Vector::X, Vector::Y, Vector::Z],
        vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    )
}

#[test]
fn cuboid_mass_properties_match_analytic() {
    let h = Vector::new(0.3, 0.5, 0.7);
    let mp = TriMesh::cuboid(h).unwrap().mass_properties(700.0).unwrap();
    let (m, i) = cuboid_analytic(h, 700.0);
    assert!(rel(mp.volume as f64, 0.6 * 1.0 * 1.4) < 1e-5, "{mp:?}");
    assert!(rel(mp.mass as f64, m) < 1e-5);
    assert!(mp.center_of_mass.length() < 1e-6);
    assert!(mat_rel(mp.inertia, i) < 1e-5, "{:?} vs {:?}", mp.inertia, i);
    let pm = mp.principal_moments();
    assert!(pm.x <= pm.y && pm.y <= pm.z);
    assert!(rel(pm.z as f64, i.col(0)[0] as f64) < 1e-5);
    let rapier = mp.to_rapier();
    assert!(rel(rapier.mass() as f64, m) < 1e-5);
}

#[test]
fn subdivided_cuboid_has_the_same_mass_properties() {
    let h = Vector::new(0.2, 0.1, 0.4);
    let (m, i) = cuboid_analytic(h, 1.0);
    for n in [2, 5] {
        let mp = TriMesh::cuboid_subdivided(h, n)
            .unwrap()
            .mass_properties(1.0)
            .unwrap();
        assert!(rel(mp.mass as f64, m) < 1e-5);
        assert!(mat_rel(mp.inertia, i) < 1e-5);
        assert!(mp.center_of_mass.length() < 1e-6);
    }
}

#[test]
fn moved_cuboid_inertia_rotates_as_r_i_rt() {
    let h = Vector::new(0.3, 0.5, 0.7);
    let rot = Rotation::from_axis_angle(Vector::new(1.0, 2.0, 3.0).normalize(), 0.8);
    let t = Vector::new(1.5, -2.0, 0.7);
    let mesh = TriMesh::cuboid(h)
        .unwrap()
        .transformed(&Pose::from_parts(t, rot));
    let mp = mesh.mass_properties(2.0).unwrap();
    let (m, i0) = cuboid_analytic(h, 2.0);
    let r = Matrix::from_quat(rot);
    let expected = r * i0 * r.transpose();
    assert!(rel(mp.mass as f64, m) < 1e-5);
    assert!(
        (mp.center_of_mass - t).length() < 1e-5,
        "{:?}",
        mp.center_of_mass
    );
    assert!(mat_rel(mp.inertia, expected) < 1e-5);
    // Off-diagonal terms are really there.
    assert!(expected.col(1)[0].abs() > 1e-3);
    // The principal moments are invariant.
    let pm = mp.principal_moments();
    let d0 = [i0.col(0)[0], i0.col(1)[1], i0.col(2)[2]];
    let mut d0s = d0;
    d0s.sort_by(|a, b| a.total_cmp(b));
    for k in 0..3 {
        assert!(rel(pm[k] as f64, d0s[k] as f64) < 1e-5);
    }
    // And the principal frame reconstructs the tensor.
    let (moments, frame) = mp.principal_frame();
    let q = Matrix::from_quat(frame);
    let back = q * Matrix::from_diagonal(moments) * q.transpose();
    assert!(mat_rel(back, mp.inertia) < 1e-5);
}

#[test]
fn icosphere_approaches_the_sphere() {
    let r = 0.4f64;
    let v_exact = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let i_exact = 0.4 * v_exact * r * r; // density 1
    let mut prev = (f64::INFINITY, f64::INFINITY);
    for s in 1..=5 {
        let mesh = TriMesh::icosphere(r as Real, s).unwrap();
        for p in mesh.positions() {
            assert!((p.length() as f64 - r).abs() < 1e-6);
        }
        let mp = mesh.mass_properties(1.0).unwrap();
        let ev = rel(mp.volume as f64, v_exact);
        let ei = (0..3)
            .map(|k| rel(mp.inertia.col(k)[k] as f64, i_exact))
            .fold(0.0, f64::max);
        // Inscribed: always a bit low.
        assert!((mp.volume as f64) < v_exact);
        assert!(ev < prev.0 && ei < prev.1, "s = {s}: {ev} {ei} vs {prev:?}");
        prev = (ev, ei);
        if s == 4 {
            assert!(ev < 0.01 && ei < 0.01, "s = 4: volume {ev}, inertia {ei}");
        }
        assert!(mp.center_of_mass.length() < 1e-6);
        let off = [
            mp.inertia.col(1)[0],
            mp.inertia.col(2)[0],
            mp.inertia.col(2)[1],
        ];
        for o in off {
            assert!((o.abs() as f64) < 1e-5 * i_exact);
        }
    }
}

#[test]
fn asymmetric_body_matches_its_analytic_values() {
    let mesh = TriMesh::asymmetric_body();
    mesh.is_closed().unwrap();
    let mp = mesh.mass_properties(1.0).unwrap();
    let exact = TriMesh::asymmetric_body_analytic();
    assert!(rel(mp.volume as f64, exact.volume as f64) < 1e-5);
    assert!(rel(mp.mass as f64, exact.mass as f64) < 1e-5);
    assert!((mp.center_of_mass - exact.center_of_mass).length() < 1e-5 * 0.5);
    assert!(
        mat_rel(mp.inertia, exact.inertia) < 1e-5,
        "{mp:?}\n{exact:?}"
    );
    // It is really asymmetric: the centre of mass is off-centre and all products of inertia
    // are non-zero.
    assert!(exact.center_of_mass.abs().min_element() > 0.01);
    let scale = exact.inertia.col(0)[0].abs();
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        assert!(exact.inertia.col(j)[i].abs() > 0.02 * scale, "I[{i}][{j}]");
    }
    let (lo, hi) = mesh.aabb();
    assert!((hi - lo - Vector::new(0.5, 0.4, 0.42)).abs().max_element() < 1e-6);
    // Mass scales with density.
    let heavy = mesh.mass_properties(1000.0).unwrap();
    assert!(rel(heavy.mass as f64, 1000.0 * exact.mass as f64) < 1e-5);
}

#[test]
fn generators_are_closed_with_expected_counts() {
    let c = TriMesh::cuboid(Vector::new(1.0, 2.0, 3.0)).unwrap();
    assert_eq!((c.num_vertices(), c.num_triangles()), (8, 12));
    c.is_closed().unwrap();
    for n in 1..=4u32 {
        let m = TriMesh::cuboid_subdivided(Vector::splat(0.5), n).unwrap();
        let n = n as usize;
        assert_eq!(m.num_vertices(), 6 * n * n + 2);
        assert_eq!(m.num_triangles(), 12 * n * n);
        m.is_closed().unwrap();
        m.validate().unwrap();
    }
    for s in 0..=4u32 {
        let m = TriMesh::icosphere(1.0, s).unwrap();
        assert_eq!(m.num_vertices(), 10 * 4usize.pow(s) + 2);
        assert_eq!(m.num_triangles(), 20 * 4usize.pow(s));
        m.is_closed().unwrap();
        m.validate().unwrap();
    }
    let b = TriMesh::asymmetric_body();
    b.is_closed().unwrap();
    b.validate().unwrap();
    // Euler characteristic of a sphere-like surface: V - E + F = 2.
    for m in [&c, &b] {
        let e = m.unique_edges().len() as i64;
        assert_eq!(m.num_vertices() as i64 - e + m.num_triangles() as i64, 2);
    }
}

#[test]
fn generator_parameters_are_checked() {
    assert!(matches!(
        TriMesh::cuboid(Vector::new(1.0, 0.0, 1.0)),
        Err(PliantError::BadParameter {
            name: "half_extents",
            ..
        })
    ));
    assert!(matches!(
        TriMesh::cuboid(Vector::new(1.0, Real::NAN, 1.0)),
        Err(PliantError::BadParameter { .. })
    ));
    assert!(matches!(
        TriMesh::cuboid_subdivided(Vector::ONE, 0),
        Err(PliantError::BadParameter { name: "n", .. })
    ));
    assert!(matches!(
        TriMesh::icosphere(-1.0, 2),
        Err(PliantError::BadParameter { name: "radius", .. })
    ));
    assert!(matches!(
        TriMesh::icosphere(1.0, 9),
        Err(PliantError::BadParameter {
            name: "subdivisions",
            ..
        })
    ));
}

#[test]
fn validation_names_the_bad_element() {
    let (p, t) = unit_tetrahedron();
    TriMesh::new(p.clone(), t.clone()).unwrap();

    assert_eq!(
        TriMesh::new(vec![], t.clone()),
        Err(PliantError::Empty {
            what: "triangle mesh vertex list"
        })
    );
    assert_eq!(
        TriMesh::new(p.clone(), vec![]),
        Err(PliantError::Empty {
            what: "triangle mesh triangle list"
        })
    );

    let mut nan = p.clone();
    nan[2].y = Real::NAN;
    assert_eq!(
        TriMesh::new(nan, t.clone()),
        Err(PliantError::NonFinite {
            what: "vertex",
            index: 2
        })
    );
    let mut inf = p.clone();
    inf[3].z = Real::INFINITY;
    assert!(matches!(
        TriMesh::new(inf, t.clone()),
        Err(PliantError::NonFinite { index: 3, .. })
    ));

    let mut bad = t.clone();
    bad[2] = [0, 3, 7];
    assert_eq!(
        TriMesh::new(p.clone(), bad),
        Err(PliantError::BadIndex {
            element: "triangle",
            index: 2,
            vertex: 7,
            count: 4
        })
    );

    let mut repeated = t.clone();
    repeated[1] = [0, 1, 1];
    assert_eq!(
        TriMesh::new(p.clone(), repeated),
        Err(PliantError::Degenerate {
            element: "triangle",
            index: 1,
            reason: "repeated vertex"
        })
    );

    // Vertex 4 lies on the segment 0-1: triangle [0, 1, 4] has zero area.
    let mut collinear = p.clone();
    collinear.push(Vector::new(0.5, 0.0, 0.0));
    let mut zero = t.clone();
    zero.push([0, 1, 4]);
    assert_eq!(
        TriMesh::new(collinear, zero),
        Err(PliantError::Degenerate {
            element: "triangle",
            index: 4,
            reason: "zero area"
        })
    );

    // Editing through positions_mut is caught by validate.
    let mut mesh = TriMesh::new(p, t).unwrap();
    mesh.positions_mut()[1] = Vector::ZERO;
    assert!(matches!(
        mesh.validate(),
        Err(PliantError::Degenerate { .. })
    ));
}

#[test]
fn open_and_inconsistent_meshes_are_not_closed() {
    let (p, mut t) = unit_tetrahedron();
    // One face flipped: its edges run the same way as the neighbours'.
    let mut flipped = t.clone();
    flipped[3] = [1, 3, 2];
    let mesh = TriMesh::new(p.clone(), flipped).unwrap();
    assert!(matches!(mesh.is_closed(), Err(PliantError::NotClosed(..))));

    // One face missing: a hole.
    t.pop();
    let open = TriMesh::new(p, t).unwrap();
    assert!(matches!(open.is_closed(), Err(PliantError::NotClosed(..))));
    assert!(matches!(
        open.mass_properties(1.0),
        Err(PliantError::NotClosed(..))
    ));

    // A box with one triangle removed.
    let (p, mut t) = TriMesh::cuboid(Vector::ONE).unwrap().into_parts();
    let [a, b, _] = t.remove(5);
    let err = TriMesh::new(p, t).unwrap().is_closed().unwrap_err();
    // The reported edge belongs to the hole.
    match err {
        PliantError::NotClosed(x, y) => {
            assert!([a, b].contains(&x) || [a, b].contains(&y));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn inside_out_and_bad_density_are_errors() {
    let (p, t) = TriMesh::cuboid(Vector::ONE).unwrap().into_parts();
    let reversed: Vec<[u32; 3]> = t.iter().map(|&[a, b, c]| [a, c, b]).collect();
    let inside_out = TriMesh::new(p, reversed).unwrap();
    inside_out.is_closed().unwrap();
    assert!(matches!(
        inside_out.mass_properties(1.0),
        Err(PliantError::Degenerate {
            element: "triangle mesh",
            ..
        })
    ));
    let good = TriMesh::cuboid(Vector::ONE).unwrap();
    for d in [0.0, -1.0, Real::NAN, Real::INFINITY] {
        assert!(matches!(
            good.mass_properties(d),
            Err(PliantError::BadParameter {
                name: "density",
                ..
            })
        ));
    }
}

#[test]
fn scaling_keeps_the_mesh_outward() {
    let mesh = TriMesh::asymmetric_body();
    let v0 = mesh.mass_properties(1.0).unwrap().volume;
    let mirrored = mesh.scaled(Vector::new(-2.0, 1.0, 1.0)).unwrap();
    mirrored.is_closed().unwrap();
    let v1 = mirrored.mass_properties(1.0).unwrap().volume;
    assert!(rel(v1 as f64, 2.0 * v0 as f64) < 1e-5);
    assert!(matches!(
        mesh.scaled(Vector::new(1.0, 0.0, 1.0)),
        Err(PliantError::BadParameter { name: "scale", .. })
    ));
    let moved = mesh.translated(Vector::new(0.0, 3.0, 0.0));
    let (lo, _) = moved.aabb();
    assert!((lo.y - 2.8).abs() < 1e-6);
}

#[test]
fn normals_edges_and_area() {
    let sphere = TriMesh::icosphere(2.0, 3).unwrap();
    for (p, n) in sphere.positions().iter().zip(sphere.vertex_normals()) {
        assert!(p.normalize().dot(n) > 0.999);
    }
    let cube = TriMesh::cuboid(Vector::splat(0.5)).unwrap();
    let edges = cube.unique_edges();
    assert_eq!(edges.len(), 18);
    assert!(edges.windows(2).all(|w| w[0] < w[1]));
    assert!(edges.iter().all(|e| e[0] < e[1]));
    assert_eq!(edges, cube.clone().unique_edges());
    assert!(rel(cube.surface_area() as f64, 6.0) < 1e-6);
}

#[test]
fn rapier_colliders_from_a_mesh() {
    let mesh = TriMesh::cuboid(Vector::new(0.5, 0.3, 0.2)).unwrap();
    let collider = mesh.to_rapier_trimesh_collider().unwrap().build();
    let d = collider
        .shape()
        .distance_to_point(&Pose::IDENTITY, Vector::new(0.0, 0.1, 0.0), false);
    assert!((d + 0.2).abs() < 1e-5, "signed distance inside: {d}");
    let hull = mesh.to_convex_hull_collider().unwrap().build();
    let d = hull
        .shape()
        .distance_to_point(&Pose::IDENTITY, Vector::new(1.0, 0.0, 0.0), false);
    assert!((d - 0.5).abs() < 1e-5);
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("pliant-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn obj_round_trip() {
    let dir = temp_dir("mesh-obj");
    let path = dir.join("sphere.obj");
    let mesh = TriMesh::icosphere(0.37, 2)
        .unwrap()
        .translated(Vector::new(1.0, -2.0, 3.5));
    mesh.write_obj(&path).unwrap();
    let back = TriMesh::load_obj(&path).unwrap();
    assert_eq!(back.num_vertices(), mesh.num_vertices());
    assert_eq!(back.num_triangles(), mesh.num_triangles());
    // tobj numbers vertices in order of first use; compare triangle by triangle.
    for i in 0..mesh.num_triangles() {
        for (a, b) in mesh
            .triangle_positions(i)
            .iter()
            .zip(back.triangle_positions(i))
        {
            assert!((*a - b).abs().max_element() < 1e-6);
        }
    }
    back.is_closed().unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn obj_with_quads_groups_and_normals_stays_closed() {
    // A unit cube as six quads in two objects, with normals and texture coordinates per
    // corner: with a single index per corner the vertices would be split and the mesh open.
    let text = "\
v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
vn 0 0 -1\nvn 0 0 1\nvn 0 -1 0\nvn 0 1 0\nvn -1 0 0\nvn 1 0 0\n\
o first\n\
f 1/1/1 4/2/1 3/3/1 2/4/1\n\
f 5/1/2 6/2/2 7/3/2 8/4/2\n\
f 1/1/3 2/2/3 6/3/3 5/4/3\n\
o second\n\
f 4/1/4 8/2/4 7/3/4 3/4/4\n\
f 1/1/5 5/2/5 8/3/5 4/4/5\n\
f 2/1/6 3/2/6 7/3/6 6/4/6\n";
    let dir = temp_dir("mesh-obj-quads");
    let path = dir.join("cube.obj");
    std::fs::write(&path, text).unwrap();
    let mesh = TriMesh::load_obj(&path).unwrap();
    assert_eq!(mesh.num_triangles(), 12);
    mesh.is_closed().unwrap();
    let mp = mesh.mass_properties(1.0).unwrap();
    assert!(rel(mp.volume as f64, 1.0) < 1e-6);
    assert!((mp.center_of_mass - Vector::splat(0.5)).length() < 1e-6);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn obj_load_and_write_errors() {
    let missing = std::env::temp_dir().join("pliant-definitely-missing-dir/none.obj");
    assert!(matches!(
        TriMesh::load_obj(&missing),
        Err(PliantError::Load { .. })
    ));
    let cube = TriMesh::cuboid(Vector::ONE).unwrap();
    assert!(matches!(
        cube.write_obj(&missing),
        Err(PliantError::Write { .. })
    ));
    // A file without faces.
    let dir = temp_dir("mesh-obj-empty");
    let path = dir.join("points.obj");
    std::fs::write(&path, "v 0 0 0\nv 1 0 0\n").unwrap();
    assert!(matches!(
        TriMesh::load_obj(&path),
        Err(PliantError::Empty { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Grid sizes are checked before anything is allocated, with overflow-safe arithmetic.
#[test]
fn grid_sizes_are_capped() {
    let huge = TriMesh::grid(Vector::ZERO, Vector::X, Vector::Z, 65536, 65536);
    assert!(matches!(
        huge,
        Err(PliantError::BadParameter {
            name: "grid size",
            ..
        })
    ));
    assert!(TriMesh::grid(Vector::ZERO, Vector::X, Vector::Z, u32::MAX, u32::MAX).is_err());
    assert!(matches!(
        TriMesh::grid(Vector::ZERO, Vector::X * 1e37, Vector::Z, 100, 2),
        Err(PliantError::NonFinite { .. })
    ));
    assert!(TriMesh::grid(Vector::ZERO, Vector::X, Vector::Z, 2048, 2048).is_ok());
}
