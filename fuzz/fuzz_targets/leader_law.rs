//! The `leader_law` target: `fuzz/bodies/leader_law.rs` (what it holds is said there) on every input
//! libFuzzer makes; `tests/fuzz_corpus.rs` replays the committed corpus through the same body.
#![no_main]
#[path = "../bodies/common.rs"]
mod common;
#[path = "../bodies/leader_law.rs"]
mod body;

libfuzzer_sys::fuzz_target!(|data: &[u8]| body::run(data));
