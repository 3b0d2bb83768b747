//! `qv_portrait_open` on arbitrary bytes, then a random call sequence on a player.
//! Run: RUSTC_BOOTSTRAP=1 cargo fuzz run portrait_open fuzz/corpus/portrait_open
#![no_main]

#[path = "../../tests/support/fuzz_harness.rs"]
mod fuzz_harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| fuzz_harness::run_case(data));
