//! Writes the measured poses of experiment 1 (noise on, seed 0, 60 s at 117 ms: 513 samples)
//! that the Cortex-M3 firmware embeds as its input, as CSV at full precision:
//!
//!     cargo run --release --example firmware_poses > firmware/data/experiment1_measured.csv
//!
//! `tests/firmware.rs` checks that the committed file equals a fresh run, so it cannot drift
//! from the simulator.
use leader_follower::sim::{Scenario, simulate};
use std::fmt::Write as _;

/// The table as CSV text: a comment, a header, one row a sample.
pub fn csv() -> String {
    let s = Scenario::builtin("experiment1")
        .expect("built-in")
        .expect("valid");
    let run = simulate(&s, 0);
    let mut out = String::from(
        "# experiment1, noise on, seed 0: measured poses of the leader and the follower\nk,x_l,y_l,theta_l,x_f,y_f,theta_f\n",
    );
    for (k, f) in run.samples().enumerate() {
        let [l, fo] = [f.measured[0], f.measured[1]];
        let _ = writeln!(
            out,
            "{k},{:?},{:?},{:?},{:?},{:?},{:?}",
            l.x, l.y, l.theta, fo.x, fo.y, fo.theta
        );
    }
    out
}

#[allow(dead_code)]
fn main() {
    print!("{}", csv());
}
