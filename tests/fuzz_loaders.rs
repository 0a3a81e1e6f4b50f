//! Deterministic fuzz-style tests of the mesh loaders (OBJ, TetGen, Gmsh): a seeded mutator
//! over the valid seed files of `fuzz/corpus/` (bit flips, byte insertions and deletions,
//! numbers replaced with huge or odd ones, lines duplicated, deleted or swapped, truncation).
//! Every input must give `Ok` or a typed error, never a panic (caught here to name the input)
//! and never a panic contained inside the loader (its message would say "panicked"); and no
//! input may make the loader allocate more than [`MAX_BYTES`], in one allocation or in total
//! (a counting global allocator watches).
//!
//! The same loaders are fuzzed with coverage guidance by `fuzz/` (cargo-fuzz); this file
//! runs in the normal test suite, in a few seconds.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::Ordering;

use pliant::fem::TetMesh;
use pliant::mesh::TriMesh;
use pliant::PliantError;

/// The bound on the largest single allocation and on the peak of live heap bytes while one
/// input is parsed.
const MAX_BYTES: usize = 64 << 20;
/// Mutated inputs per seed file.
const CASES_PER_SEED: usize = 20_000;

#[path = "support/alloc.rs"]
mod alloc;
use alloc::{Rng, LARGEST, LIVE, PEAK, SERIAL};

const NUMBERS: &[&str] = &[
    "1000000000000",
    "1e18",
    "1000000000000000000",
    "18446744073709551615",
    "18446744073709551616",
    "4294967295",
    "4294967296",
    "2147483648",
    "99999999999999999999999999",
    "-1",
    "-9223372036854775808",
    "0",
    "3e38",
    "-3e38",
    "1e39",
    "nan",
    "inf",
    "1e-45",
];
const BYTES: &[u8] = b"0123456789 -+.e\n\r\t#$/%";

/// One mutation of `data`.
fn mutate_once(rng: &mut Rng, data: &mut Vec<u8>) {
    let len = data.len();
    match rng.below(9) {
        // Flip a bit.
        0 if len > 0 => {
            let i = rng.below(len);
            data[i] ^= 1 << rng.below(8);
        }
        // Insert a byte, often one that matters to these formats.
        1 => {
            let b = if rng.below(2) == 0 {
                BYTES[rng.below(BYTES.len())]
            } else {
                rng.next() as u8
            };
            data.insert(rng.below(len + 1), b);
        }
        // Delete a few bytes.
        2 if len > 0 => {
            let i = rng.below(len);
            let n = (1 + rng.below(4)).min(len - i);
            data.drain(i..i + n);
        }
        // Replace a run of digits with a huge or odd number.
        3 | 4 => {
            let digits: Vec<usize> = (0..len).filter(|&i| data[i].is_ascii_digit()).collect();
            if digits.is_empty() {
                return;
            }
            let mut start = digits[rng.below(digits.len())];
            while start > 0 && data[start - 1].is_ascii_digit() {
                start -= 1;
            }
            let mut end = start;
            while end < len && data[end].is_ascii_digit() {
                end += 1;
            }
            let number = NUMBERS[rng.below(NUMBERS.len())].as_bytes();
            data.splice(start..end, number.iter().copied());
        }
        // Duplicate, delete or swap lines.
        5..=7 => {
            let mut lines: Vec<Vec<u8>> = data.split(|&c| c == b'\n').map(<[u8]>::to_vec).collect();
            let n = lines.len();
            let i = rng.below(n);
            match rng.below(3) {
                0 => {
                    let copy = lines[i].clone();
                    lines.insert(rng.below(n + 1), copy);
                }
                1 if n > 1 => {
                    lines.remove(i);
                }
                _ => lines.swap(i, rng.below(n)),
            }
            *data = lines.join(&b'\n');
        }
        // Truncate.
        _ if len > 0 => data.truncate(rng.below(len)),
        _ => {}
    }
}

/// Outcome counts of one loader's run.
#[derive(Default, Debug)]
struct Tally {
    ok: usize,
    err: usize,
    count_mismatch: usize,
    unknown_id: usize,
    largest: usize,
    peak: usize,
}

/// Runs `load` on `CASES_PER_SEED` mutations of every seed (1 to 4 mutations stacked), plus
/// the seeds themselves, which must load.
fn fuzz(
    name: &str,
    seeds: &[&[u8]],
    seed: u64,
    load: impl Fn(&[u8]) -> Result<(), PliantError>,
) -> Tally {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rng = Rng(seed);
    let mut tally = Tally::default();
    for (s, original) in seeds.iter().enumerate() {
        if let Err(e) = load(original) {
            panic!("{name}: seed {s} does not load: {e}");
        }
        for case in 0..CASES_PER_SEED {
            let mut data = original.to_vec();
            for _ in 0..1 + rng.below(4) {
                mutate_once(&mut rng, &mut data);
            }
            let base = LIVE.load(Ordering::Relaxed);
            PEAK.store(base, Ordering::Relaxed);
            LARGEST.store(0, Ordering::Relaxed);
            let result = catch_unwind(AssertUnwindSafe(|| load(&data)));
            let largest = LARGEST.load(Ordering::Relaxed);
            let peak = PEAK.load(Ordering::Relaxed) - base;
            let shown = String::from_utf8_lossy(&data[..data.len().min(600)]).into_owned();
            assert!(
                largest < MAX_BYTES && peak < MAX_BYTES,
                "{name}: seed {s} case {case} allocated {largest} bytes at once, peak {peak}: {shown:?}"
            );
            tally.largest = tally.largest.max(largest);
            tally.peak = tally.peak.max(peak);
            match result {
                Err(_) => panic!("{name}: seed {s} case {case} panicked on {shown:?}"),
                Ok(Ok(())) => tally.ok += 1,
                Ok(Err(e)) => {
                    let message = e.to_string();
                    let contained = matches!(&e, PliantError::Load { reason, .. }
                        if reason.starts_with("malformed file: the"));
                    assert!(
                        !contained,
                        "{name}: seed {s} case {case}: a panic was contained, not prevented: \
                         {message} on {shown:?}"
                    );
                    tally.err += 1;
                    match e {
                        PliantError::CountMismatch { .. } => tally.count_mismatch += 1,
                        PliantError::UnknownId { .. } => tally.unknown_id += 1,
                        _ => {}
                    }
                }
            }
        }
    }
    println!("{name}: {tally:?}");
    assert_eq!(tally.ok + tally.err, seeds.len() * CASES_PER_SEED);
    // The mutator keeps some inputs valid and breaks most: both paths are exercised.
    assert!(
        tally.ok > 0 && tally.err > tally.ok / 2,
        "{name}: {tally:?}"
    );
    tally
}

fn load_obj(data: &[u8]) -> Result<(), PliantError> {
    match std::str::from_utf8(data) {
        Ok(text) => TriMesh::parse_obj(text).map(|_| ()),
        Err(_) => Ok(()),
    }
}

/// A TetGen pair in one input: the `.node` text, a line `%%`, the `.ele` text (as in
/// `fuzz/fuzz_targets/tetgen.rs`).
fn load_tetgen(data: &[u8]) -> Result<(), PliantError> {
    let text = String::from_utf8_lossy(data);
    let (node, ele) = text.split_once("\n%%\n").unwrap_or((&text, ""));
    TetMesh::parse_tetgen(node, ele).map(|_| ())
}

fn load_gmsh(data: &[u8]) -> Result<(), PliantError> {
    TetMesh::parse_gmsh(data).map(|_| ())
}

const OBJ_SEEDS: &[&[u8]] = &[
    include_bytes!("../fuzz/corpus/obj/cube_quads.obj"),
    include_bytes!("../fuzz/corpus/obj/tetra_relative.obj"),
];
const TETGEN_SEEDS: &[&[u8]] = &[
    include_bytes!("../fuzz/corpus/tetgen/cube_5tets"),
    include_bytes!("../fuzz/corpus/tetgen/two_tets_0based"),
];
const GMSH_SEEDS: &[&[u8]] = &[
    include_bytes!("../fuzz/corpus/gmsh/cube_sparse_ascii.msh"),
    include_bytes!("../fuzz/corpus/gmsh/cube_dense_binary.msh"),
];

#[test]
fn mutated_obj_files_give_ok_or_typed_errors() {
    fuzz("obj", OBJ_SEEDS, 0x9e37_79b9_7f4a_7c15, load_obj);
}

#[test]
fn mutated_tetgen_files_give_ok_or_typed_errors() {
    let t = fuzz("tetgen", TETGEN_SEEDS, 0xd1b5_4a32_d192_ed03, load_tetgen);
    // Line duplication and deletion hit the count checks.
    assert!(t.count_mismatch > 50, "{t:?}");
    assert!(t.unknown_id > 10, "{t:?}");
}

#[test]
fn mutated_gmsh_files_give_ok_or_typed_errors() {
    fuzz("gmsh", GMSH_SEEDS, 0x94d0_49bb_1331_11eb, load_gmsh);
}

/// Runs `f` with the allocation counters reset; returns its result and the largest single
/// allocation.
fn measured<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    LARGEST.store(0, Ordering::Relaxed);
    let out = f();
    (out, LARGEST.load(Ordering::Relaxed))
}

#[test]
fn tetgen_counts_are_claims_not_allocations() {
    let ele = "1 4 0\n1 1 2 3 4\n";
    let points = "1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n";
    // The reported findings: 1e12 aborted (12 TB requested), 1e18 and u64::MAX panicked.
    for count in [
        "1000000000000",
        "1000000000000000000",
        "18446744073709551615",
    ] {
        let node = format!("{count} 3 0 0\n{points}");
        let (r, largest) = measured(|| TetMesh::parse_tetgen(&node, ele));
        assert!(largest < 1 << 20, "{count}: {largest} bytes");
        match r {
            Err(PliantError::CountMismatch {
                what: "points",
                announced,
                found: 4,
                header_line: 1,
                line: 5,
                ..
            }) => assert_eq!(announced.to_string(), count),
            other => panic!("{count}: {other:?}"),
        }
    }
    // Past u64: a malformed header.
    let node = format!("18446744073709551616 3 0 0\n{points}");
    assert!(matches!(
        TetMesh::parse_tetgen(&node, ele),
        Err(PliantError::Load { .. })
    ));
    let e = TetMesh::parse_tetgen(&format!("1000000000000 3 0 0\n{points}"), ele).unwrap_err();
    assert_eq!(
        e.to_string(),
        "cannot load <node>: the header on line 1 announces 1000000000000 points, but the file \
         ends on line 5 after 4"
    );
}

#[test]
fn tetgen_lines_beyond_the_count_are_an_error_naming_the_line() {
    let node = "4 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n";
    // The header announces one tet, two follow (the second on line 4, after a comment).
    let ele = "1 4 0\n1 1 2 3 4\n# more\n2 1 2 4 3\n";
    let e = TetMesh::parse_tetgen(node, ele).unwrap_err();
    assert_eq!(
        e,
        PliantError::CountMismatch {
            path: "<ele>".into(),
            what: "tetrahedra",
            announced: 1,
            found: 2,
            header_line: 1,
            line: 4,
        }
    );
    assert_eq!(
        e.to_string(),
        "cannot load <ele>: line 4: one more than the 1 tetrahedra that the header on line 1 \
         announces"
    );
    // An extra point line.
    let e = TetMesh::parse_tetgen(&format!("{node}5 1 1 1\n"), "1 4 0\n1 1 2 3 4\n").unwrap_err();
    assert!(
        matches!(
            e,
            PliantError::CountMismatch {
                what: "points",
                line: 6,
                ..
            }
        ),
        "{e:?}"
    );
    // A missing tet line.
    let e = TetMesh::parse_tetgen(node, "2 4 0\n1 1 2 3 4\n").unwrap_err();
    assert!(
        matches!(
            e,
            PliantError::CountMismatch {
                what: "tetrahedra",
                announced: 2,
                found: 1,
                line: 2,
                ..
            }
        ),
        "{e:?}"
    );
    // A line with a field too many (an attribute the header does not announce).
    let e = TetMesh::parse_tetgen(node, "1 4 0\n1 1 2 3 4 9\n").unwrap_err();
    assert_eq!(
        e.to_string(),
        "cannot load <ele>: line 2: expected 5 fields (id, 4 point ids, 0 attributes), found 6"
    );
}

#[test]
fn tetgen_unknown_point_ids_are_reported_as_written() {
    let node1 = "4 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n";
    for (id, line) in [("5", 3), ("0", 3), ("-2", 3)] {
        let ele = format!("2 4 0\n1 1 2 3 4\n2 1 2 {id} 4\n");
        let e = TetMesh::parse_tetgen(node1, &ele).unwrap_err();
        assert_eq!(
            e,
            PliantError::UnknownId {
                path: "<ele>".into(),
                line,
                element: "tetrahedron",
                element_id: 2,
                target: "point",
                id: id.into(),
                valid: "the points of <node> are numbered 1..=4".into(),
            }
        );
        assert_eq!(
            e.to_string(),
            format!(
                "cannot load <ele>, line 3: tetrahedron 2 refers to point {id}, but the points \
                 of <node> are numbered 1..=4"
            )
        );
    }
    // 0-based: id 4 is one past the end.
    let node0 = "4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n";
    let e = TetMesh::parse_tetgen(node0, "1 4 0\n0 0 1 2 4\n").unwrap_err();
    assert!(
        e.to_string().ends_with(
            "tetrahedron 0 refers to point 4, but the points of <node> are numbered 0..=3"
        ),
        "{e}"
    );
}

const CUBE_MSH: &str = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n\
$Nodes\n1 8 1 15\n3 1 0 8\n1\n2\n3\n4\n5\n6\n7\n15\n\
0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n$EndNodes\n\
$Elements\n2 6 1 6\n2 1 2 1\n6 1 2 3\n3 1 4 5\n1 1 4 6 7\n2 2 1 4 6\n3 3 1 4 7\n4 5 1 6 7\n5 15 4 6 7\n$EndElements\n";

#[test]
fn gmsh_header_that_panicked_mshio_is_a_load_error() {
    // The reported finding: mshio unwraps the data size's parse (ParseIntError PosOverflow).
    let e = TetMesh::parse_gmsh(b"$MeshFormat\n4.1 0 4294967296\n$EndMeshFormat\n").unwrap_err();
    assert_eq!(
        e.to_string(),
        "cannot load <msh>: $MeshFormat header: data size `4294967296`, expected 4 or 8 (the \
         size of size_t in bytes)"
    );
    for header in [
        "4.1 0 99999999999999999999999",
        "4.1\n0\n99999999999999999999999",
        "4.1 1 3",
        "4.1 1 16",
    ] {
        let msh = format!("$MeshFormat\n{header}\n\x01\0\0\0\n$EndMeshFormat\n");
        let r = TetMesh::parse_gmsh(msh.as_bytes());
        assert!(
            matches!(&r, Err(PliantError::Load { reason, .. }) if reason.contains("data size")),
            "{header:?}: {r:?}"
        );
    }
    // A $Nodes section announcing 0 nodes (mshio computes `0 - 1` unchecked).
    let msh = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n0 0 1 1\n$EndNodes\n";
    let e = TetMesh::parse_gmsh(msh.as_bytes()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "cannot load <msh>: line 4: the $Nodes section announces 0 nodes"
    );
    // mshio's errors: where, not a hex dump of the rest of the file.
    let bad = CUBE_MSH.replace("0 1 1\n1 1 1", "0 1 1\n1 x 1");
    let e = TetMesh::parse_gmsh(bad.as_bytes()).unwrap_err();
    let m = e.to_string();
    assert!(
        m.starts_with("cannot load <msh>: line 22 (byte 120): cannot read the y coordinate"),
        "{m}"
    );
    assert!(m.contains("node section") && m.len() < 400, "{m}");
}

#[test]
fn gmsh_counts_and_tags_are_checked() {
    assert_eq!(
        TetMesh::parse_gmsh(CUBE_MSH.as_bytes()).unwrap().num_tets(),
        5
    );
    // The node total says 9, the block holds 8.
    let bad = CUBE_MSH.replace("1 8 1 15\n", "1 9 1 15\n");
    assert_eq!(
        TetMesh::parse_gmsh(bad.as_bytes()).unwrap_err(),
        PliantError::CountMismatch {
            path: "<msh>".into(),
            what: "nodes in the $Nodes section",
            announced: 9,
            found: 8,
            header_line: 0,
            line: 0,
        }
    );
    // A repeated node tag (7 twice).
    let bad = CUBE_MSH.replace("6\n7\n15\n", "6\n7\n7\n");
    let e = TetMesh::parse_gmsh(bad.as_bytes()).unwrap_err();
    assert!(e.to_string().contains("a node tag is repeated"), "{e}");
    // A tag outside the header's range.
    let bad = CUBE_MSH.replace("6\n7\n15\n", "6\n7\n16\n");
    let e = TetMesh::parse_gmsh(bad.as_bytes()).unwrap_err();
    assert!(
        e.to_string()
            .contains("node tag 16 (block 1) is outside the range 1..=15"),
        "{e}"
    );
    // The element total.
    let bad = CUBE_MSH.replace("2 6 1 6\n", "2 7 1 6\n");
    assert!(matches!(
        TetMesh::parse_gmsh(bad.as_bytes()),
        Err(PliantError::CountMismatch {
            announced: 7,
            found: 6,
            ..
        })
    ));
    // A tet naming node 16: the tags as written.
    let bad = CUBE_MSH.replace("5 15 4 6 7", "5 16 4 6 7");
    let e = TetMesh::parse_gmsh(bad.as_bytes()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "cannot load <msh>: tetrahedron 5 refers to node 16, but no node has that tag (the \
         $Nodes section defines 8 nodes with tags in 1..=15)"
    );
    // The binary seed.
    let m = TetMesh::parse_gmsh(GMSH_SEEDS[1]).unwrap();
    assert_eq!((m.num_vertices(), m.num_tets()), (8, 5));
    assert!((m.volume() - 1.0).abs() < 1e-5, "{}", m.volume());
}

#[test]
fn obj_errors_name_the_line_and_index() {
    // One texture coordinate, three vertices, then the face on line 5.
    let head = "vt 0 0\nv 0 0 0\nv 1 0 0\nv 0 1 0\n";
    for (face, message) in [
        (
            "f 1 2 4",
            "line 5: face refers to vertex position 4, but the file defines 3",
        ),
        (
            "f 1 2 0",
            "line 5: face refers to vertex position 0, but indices start at 1",
        ),
        (
            "f -1 -2 -4",
            "line 5: face refers to vertex position -4, but 3 are defined before this line",
        ),
        (
            "f 1 2 -9223372036854775808",
            "line 5: face refers to vertex position -9223372036854775808",
        ),
        (
            "f 1/1 2/1 3/-3",
            "line 5: face refers to texture coordinate -3, but 1 are defined before this line",
        ),
        (
            "f 1 2 3/1/2/3",
            "line 5: face corner `3/1/2/3` has more than 3 indices",
        ),
    ] {
        let e = TriMesh::parse_obj(&format!("{head}{face}\n")).unwrap_err();
        let m = e.to_string();
        assert!(
            matches!(e, PliantError::Load { .. }) && m.contains(message),
            "{face}: {m}"
        );
    }
    let e = TriMesh::parse_obj("v 0 0 0\nv 1 0\n").unwrap_err();
    assert_eq!(
        e.to_string(),
        "cannot load <obj>: line 2: cannot read a vertex position (3 numbers) from `v 1 0`"
    );
    // The seeds parse, and the quad cube is a closed unit cube.
    let cube = TriMesh::parse_obj(std::str::from_utf8(OBJ_SEEDS[0]).unwrap()).unwrap();
    assert_eq!((cube.num_vertices(), cube.num_triangles()), (8, 12));
    let mp = cube.mass_properties(1.0).unwrap();
    assert!((mp.volume - 1.0).abs() < 1e-6, "{}", mp.volume);
    let tet = TriMesh::parse_obj(std::str::from_utf8(OBJ_SEEDS[1]).unwrap()).unwrap();
    assert!((tet.mass_properties(1.0).unwrap().volume - 1.0 / 6.0).abs() < 1e-6);
}

/// The reported OBJ finding: a triangle spanning ±3e38 is "zero area" because the bounding-box
/// diagonal is computed in f32 and overflows. The fix belongs in `validate` in
/// `src/mesh/mod.rs` (outside this change): compute `hi - lo` in f64.
#[test]
fn obj_triangle_near_f32_max_is_not_zero_area() {
    let text = "v -3e38 0 0\nv 3e38 0 0\nv 0 3e38 0\nf 1 2 3\n";
    let mesh = TriMesh::parse_obj(text).unwrap();
    assert_eq!(mesh.num_triangles(), 1);
}
