//! `leader-follower`: leader-follower formation control with rigid-body behaviour.
//!
//! A facade over the workspace: [`core`] is the paper's model and control laws (`no_std`),
//! [`sim`] the deterministic sampled-data simulator. See `README.md` and `ARCHITECTURE.md`.

pub use lf_core as core;
pub use lf_sim as sim;
