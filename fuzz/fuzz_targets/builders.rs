//! Every builder fed arbitrary parameters (the decoder shared with the normal suite's
//! `tests/fuzz_builders.rs`): `Ok` or a typed error, never a panic; what builds with small
//! counts is stepped for two frames beside a dynamic rapier box, which must stay finite.
#![no_main]

use libfuzzer_sys::arbitrary::Unstructured;
use libfuzzer_sys::fuzz_target;

#[path = "../../tests/support/builder_cases.rs"]
mod builder_cases;

/// libFuzzer's bytes, read through `arbitrary`.
struct Bytes<'a>(Unstructured<'a>);

impl builder_cases::Source for Bytes<'_> {
    fn byte(&mut self) -> u8 {
        self.0.arbitrary().unwrap_or(0)
    }
}

fuzz_target!(|data: &[u8]| {
    builder_cases::run(Bytes(Unstructured::new(data)));
});
