//! The run summary: final errors and settling times of the true formation error (with the
//! measured error the law used beside them, and the measurement noise it carried), the
//! Theorem 2 and Corollary 4 residuals, the closest approach, wheel-speed peaks. In four
//! parts: the geometry of the true errors ([`geometry`]), the summary's types
//! ([`summary`]), the [`Summarizer`] that makes one sample at a time (its noise reservoir in
//! [`reservoir`]), and the summary's outputs, text and JSON ([`report`]).

mod geometry;
mod report;
mod reservoir;
mod summarizer;
mod summary;

pub use geometry::{desired_follower, desired_pose, follower_in_leader_frame, true_errors};
pub use lf_core::true_error;
pub use reservoir::{NOISE_RESERVOIR, NoiseSeen};
pub use summarizer::Summarizer;
pub use summary::{Approach, EdgeSummary, Poses, SETTLING_TOLERANCE, SafetySeen, Summary, Worst};
