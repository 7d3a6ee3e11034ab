//! `cargo +nightly fuzz run wire` (docs/FUZZING.md).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| pidtune_fuzz::wire(data));
