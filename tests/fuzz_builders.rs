//! Deterministic fuzz-style test of the builders fed arbitrary parameters (the decoder of
//! `tests/support/builder_cases.rs`, shared with the cargo-fuzz target `fuzz/builders`): every
//! case must give `Ok` or a typed error, never a panic (caught here to name the case), and
//! must not allocate more than [`MAX_BYTES`] at once or at peak; the cases that build with
//! small counts are stepped for one frame beside a dynamic rapier box, which must stay finite.

use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

#[path = "support/alloc.rs"]
mod alloc;
#[path = "support/builder_cases.rs"]
mod builder_cases;

use alloc::{measure, Rng, SERIAL};
use builder_cases::{run, Source, KINDS};

/// The bound on the largest single allocation and on the peak of live heap bytes of one case.
const MAX_BYTES: usize = 64 << 20;
/// Cases run.
const CASES: u64 = 40_000;

impl Source for Rng {
    fn byte(&mut self) -> u8 {
        (self.next() >> 56) as u8
    }
}

#[derive(Default, Debug)]
struct Tally {
    ok: usize,
    err: usize,
    stepped: usize,
}

#[test]
fn builders_fed_arbitrary_parameters_give_ok_or_typed_errors() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let start = Instant::now();
    let mut tallies: BTreeMap<&str, Tally> = BTreeMap::new();
    let (mut largest, mut peak) = (0, 0);
    // `PLIANT_FUZZ_CASE=N` reruns case N alone (to debug a finding).
    let only: Option<u64> = std::env::var("PLIANT_FUZZ_CASE")
        .ok()
        .and_then(|v| v.parse().ok());
    for case in 0..CASES {
        if only.is_some_and(|n| n != case) {
            continue;
        }
        let seed = 0x9e37_79b9_7f4a_7c15 ^ case.wrapping_mul(0xd1b5_4a32_d192_ed03);
        let (outcome, big, high) = measure(|| catch_unwind(AssertUnwindSafe(|| run(Rng(seed)))));
        let outcome = outcome.unwrap_or_else(|_| panic!("case {case} (seed {seed:#x}) panicked"));
        assert!(
            big < MAX_BYTES && high < MAX_BYTES,
            "case {case} (seed {seed:#x}, {}) allocated {big} bytes at once, peak {high}",
            outcome.kind
        );
        largest = largest.max(big);
        peak = peak.max(high);
        let t = tallies.entry(outcome.kind).or_default();
        match outcome.result {
            Ok(()) => t.ok += 1,
            Err(_) => t.err += 1,
        }
        t.stepped += outcome.stepped as usize;
    }
    println!(
        "{CASES} cases in {:.1} s, largest allocation {largest} bytes, peak {peak} bytes",
        start.elapsed().as_secs_f64()
    );
    for (kind, t) in &tallies {
        println!("{kind}: {t:?}");
    }
    if only.is_some() {
        return;
    }
    // Every builder is reached, both ways, and the effects are stepped.
    for kind in KINDS {
        let t = &tallies[kind];
        assert!(t.ok > 0 && t.err > 0, "{kind}: {t:?}");
    }
    for kind in [
        "ImpulseBody",
        "ShapeMatchBody",
        "FemBody",
        "Cloth",
        "ShallowWater",
    ] {
        assert!(tallies[kind].stepped > 0, "{kind} never stepped");
    }
}
