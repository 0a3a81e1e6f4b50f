//! `TetMesh::parse_gmsh` on arbitrary bytes (ASCII or binary MSH 4.1).
#![no_main]

use libfuzzer_sys::fuzz_target;

/// A panic inside a dependency that pliant only contained (its `Load` reason starts with
/// "malformed file: the ... parser ... panicked") is a finding: it must be prevented.
fn check(e: pliant::PliantError) {
    // Formatting the error must not panic either.
    let message = e.to_string();
    if let pliant::PliantError::Load { reason, .. } = &e {
        assert!(!reason.starts_with("malformed file: the"), "{message}");
    }
}

fuzz_target!(|data: &[u8]| {
    if let Err(e) = pliant::fem::TetMesh::parse_gmsh(data) {
        check(e);
    }
});
