//! Mesh tests: validation, generators and loaders.

use crate::error::PliantError;
use crate::fem::kernel::signed_volume;
use crate::fem::*;
use crate::math::{Real, Vector};
use crate::mesh::TriMesh;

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
        Err(PliantError::UnknownId {
            path: "<ele>".into(),
            line: 2,
            element: "tetrahedron",
            element_id: 1,
            target: "point",
            id: "6".into(),
            valid: "the points of <node> are numbered 1..=5".into(),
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
        Err(PliantError::UnknownId { ref id, .. }) if id == "16"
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
