//! The paper's kinematic and relative model and its control laws (González-Sierra et al.,
//! IFAC 2018), `no_std`, allocation-free and panic-free, generic over `f32` and `f64`.
//!
//! Modules follow the paper's equations: [`Pose`] and [`Twist`] with eq. (1) in `types` and
//! `model`; the relative model (2)-(5) and the closed-form `B⁻¹` in `model`; the follower law
//! (6)-(7) in `follower`; Theorem 2 and Corollary 4 in `reference`; the leader's tracking law
//! in `leader` over the paths of `trajectory`; mecanum wheels, eq. (14), in `mecanum`; N robots
//! in a formation tree (docs/formations.md, the paper's future work) in `tree`.
#![no_std]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing,
        clippy::unreachable
    )
)]

#[cfg(test)]
extern crate std;

mod angle;
#[cfg(target_arch = "x86_64")]
pub mod avx2;
pub mod batch;
mod error;
mod follower;
pub mod kernels;
pub mod lanes;
mod leader;
mod levels;
mod mecanum;
mod model;
mod reference;
pub mod safety;
mod trajectory;
mod tree;
pub mod trig;
mod types;

pub use angle::{wrap_angle, wrap_angle_lanes};
pub use error::Error;
pub use follower::{Follower, FollowerStep, Gains};
pub use leader::{Leader, LeaderGains};
pub use levels::level_room;
pub use mecanum::{AX12W_NO_LOAD_SPEED, Drive, Mecanum, Saturated, WheelSpeeds};
pub use model::{Geometry, a_matrix, b_inverse, b_matrix, relative, relative_rate, rotation};
pub use reference::{Formation, FormationKind, Profile, Reference, rigid_body_offset, true_error};
pub use trajectory::{Circle, FigureEight, Line, Path, Trajectory, TrajectorySample};
pub use tree::{
    Edge, EdgeState, FormationTree, LaneRoom, ParentTwist, RobotError, SampleInput, SampleOutput,
    twist_estimate,
};
pub use types::{Pose, Real, Relative, Twist, WorldVelocity};
