//! `TetMesh::parse_tetgen` on arbitrary text: the `.node` text, a line `%%`, the `.ele` text.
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
    let text = String::from_utf8_lossy(data);
    let (node, ele) = text.split_once("\n%%\n").unwrap_or((&text, ""));
    if let Err(e) = pliant::fem::TetMesh::parse_tetgen(node, ele) {
        check(e);
    }
});
