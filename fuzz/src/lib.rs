//! The harnesses behind the fuzz targets in `fuzz_targets/` (docs/RELIABILITY.md, "Fuzzing").
//!
//! Each target is one line that hands libFuzzer's bytes to a function here, so that the same
//! function also runs in the seed generator (`tests/seed_corpus.rs`) and can replay a crash
//! outside libFuzzer. A harness returns normally for any input; a panic is a finding: either
//! the code under test panicked, or a property asserted here failed.

pub mod decode;
pub mod engine;
pub mod seeds;
pub mod state;
pub mod store;
pub mod team;

#[cfg(feature = "parsers")]
pub mod parsers;
