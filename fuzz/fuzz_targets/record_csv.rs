//! `cargo +nightly fuzz run record_csv` (docs/FUZZING.md).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| pidtune_fuzz::record_csv(data));
