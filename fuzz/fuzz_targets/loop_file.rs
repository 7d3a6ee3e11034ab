//! `cargo +nightly fuzz run loop_file` (docs/FUZZING.md).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| pidtune_fuzz::loop_file(data));
