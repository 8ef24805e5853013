#![no_main]
// The logic lives in octobatch_fuzz::text, which the replay test (tests/replay.rs) runs as well.
libfuzzer_sys::fuzz_target!(|data: &[u8]| octobatch_fuzz::text(data));
