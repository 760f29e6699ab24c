//! Every committed fuzz input replayed through its target's body on the stable toolchain, as
//! part of `cargo test`: what the fuzzers found (`fuzz/corpus/<target>`, and the shipped
//! scenarios for the TOML target) stays found. Each body asserts its own invariants
//! (`fuzz/bodies/<target>.rs`) and panics where one does not hold, so a regression fails here
//! with the input's path. Fuzzing proper, which makes new inputs, is `bash scripts/fuzz.sh`
//! (nightly and cargo-fuzz).
#![allow(missing_docs)] // the bodies' modules, shared with the fuzz targets

use std::path::{Path, PathBuf};

#[path = "../fuzz/bodies/common.rs"]
mod common;
#[path = "../fuzz/bodies/follower_law.rs"]
mod follower_law;
#[path = "../fuzz/bodies/formation_step.rs"]
mod formation_step;
#[path = "../fuzz/bodies/leader_law.rs"]
mod leader_law;
#[path = "../fuzz/bodies/link_frames.rs"]
mod link_frames;
#[path = "../fuzz/bodies/scenario_toml.rs"]
mod scenario_toml;
#[path = "../fuzz/bodies/status_parser.rs"]
mod status_parser;
#[path = "../fuzz/bodies/vicon_datagram.rs"]
mod vicon_datagram;
#[path = "../fuzz/bodies/vicon_stream.rs"]
mod vicon_stream;

/// A fuzz target: its name, its body, and the folders it is seeded from besides its corpus.
type Target = (&'static str, fn(&[u8]), &'static [&'static str]);

/// Every target of `fuzz/Cargo.toml`.
const TARGETS: [Target; 8] = [
    ("follower_law", follower_law::run, &[]),
    ("formation_step", formation_step::run, &[]),
    ("leader_law", leader_law::run, &[]),
    ("link_frames", link_frames::run, &[]),
    ("scenario_toml", scenario_toml::run, &["scenarios"]),
    ("status_parser", status_parser::run, &[]),
    ("vicon_datagram", vicon_datagram::run, &[]),
    ("vicon_stream", vicon_stream::run, &[]),
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut all: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.expect("a readable entry").path())
        .filter(|p| p.is_file())
        .collect();
    all.sort();
    all
}

#[test]
fn every_target_of_the_fuzz_crate_is_replayed() {
    let manifest =
        std::fs::read_to_string(root().join("fuzz/Cargo.toml")).expect("fuzz/Cargo.toml");
    let mut bins: Vec<&str> = manifest
        .lines()
        .filter_map(|l| l.strip_prefix("name = \""))
        .filter_map(|l| l.strip_suffix('"'))
        .filter(|n| *n != "lf-fuzz")
        .collect();
    bins.sort_unstable();
    let replayed: Vec<&str> = TARGETS.iter().map(|t| t.0).collect();
    assert_eq!(bins, replayed);
}

#[test]
fn every_committed_fuzz_input_replays_through_its_target() {
    for (name, run, seeds) in TARGETS {
        let corpus = files(&root().join("fuzz/corpus").join(name));
        assert!(!corpus.is_empty(), "{name}: no committed inputs");
        let seeded = seeds.iter().flat_map(|d| files(&root().join(d)));
        for path in corpus.iter().cloned().chain(seeded) {
            let data = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let outcome = std::panic::catch_unwind(|| run(&data));
            assert!(
                outcome.is_ok(),
                "{name}: {} fails its target",
                path.display()
            );
        }
    }
}
