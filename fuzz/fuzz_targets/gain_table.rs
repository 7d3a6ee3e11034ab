//! `cargo +nightly fuzz run gain_table` (docs/FUZZING.md).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| pidtune_fuzz::gain_table(data));
