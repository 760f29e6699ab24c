//! `lf-plant`: the emulated lab `lf drive` is tested against. The robots of a scenario move in
//! wall-clock time by their wheels; each robot's four AX-12W servos are emulated on a
//! pseudo-terminal of their own (Protocol 1.0, status return level 2, wheel mode, torque);
//! an emulated Vicon Tracker sends the measured poses as UDP Object Stream datagrams. Nothing
//! here is on the real-time loop's side: `lf-drive` does not depend on it.
//!
//! - [`servo`]: one AX-12W's control table and answers;
//! - [`bus`]: a robot's servos on a pseudo-terminal;
//! - [`plant`]: the robots, their integration ([`emulate`], for any [`Lab`]), the Vicon
//!   datagrams, the true errors.

pub mod bus;
pub mod plant;
pub mod servo;

pub use bus::Bus;
pub use plant::{EdgeError, Emulation, Lab, Plant, PlantOptions, emulate};
pub use servo::Servo;
