//! `TriMesh::parse_obj` on arbitrary text: `Ok` or a typed error, never a panic.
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
    if let Ok(text) = std::str::from_utf8(data) {
        if let Err(e) = pliant::mesh::TriMesh::parse_obj(text) {
            check(e);
        }
    }
});
