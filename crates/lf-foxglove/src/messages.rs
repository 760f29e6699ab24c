//! The messages of a run's log: the plot channels' own types (protobuf through the SDK's
//! `#[derive(foxglove::Encode)]`, schemas embedded in the file), the list of channels, and the
//! conversions from `lf-core`'s types. Log time is simulation time, in whole nanoseconds.

use foxglove::Encode;
use foxglove::messages::Timestamp;
use serde::{Deserialize, Serialize};

/// A planar pose `[x, y, θ]` (m, m, rad), schema `pose2d.Pose2D`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct Pose2D {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
}

/// A body twist (m/s, m/s, rad/s), schema `twist2d.Twist2D`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct Twist2D {
    /// v_x, m/s.
    pub vx: f64,
    /// v_y, m/s.
    pub vy: f64,
    /// ω, rad/s.
    pub omega: f64,
}

/// `η` or `η*` (m, rad, rad).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct Eta {
    /// d, m.
    pub d: f64,
    /// α, rad.
    pub alpha: f64,
    /// θ_F, rad.
    pub theta_f: f64,
}

/// `e = η − η*` (m, rad, rad).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct EtaError {
    /// e_d, m.
    pub e_d: f64,
    /// e_α, rad.
    pub e_alpha: f64,
    /// e_θ, rad.
    pub e_theta: f64,
}

/// A follower's relative state, its reference and the error, schema
/// `followerformation.FollowerFormation` (`/{name}/formation`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct FollowerFormation {
    /// η from the measured poses.
    pub eta: Eta,
    /// η*.
    pub eta_ref: Eta,
    /// e, measured (what the law used).
    pub error: EtaError,
    /// e from the true poses (`metrics::true_error`).
    pub error_true: EtaError,
}

pub(crate) fn eta_error(e: &lf_core::Relative<f64>) -> EtaError {
    EtaError {
        e_d: e.distance,
        e_alpha: e.alpha,
        e_theta: e.theta_f,
    }
}

/// Wheel speeds (rad/s) and whether the limit scaled the twist, schema `wheels.Wheels`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct Wheels {
    /// ω₁ … ω₄, rad/s, eq. (14).
    pub speeds: [f64; 4],
    /// True when the twist was scaled down.
    pub saturated: bool,
}

/// One follower's edge in a sample, an entry of `/formation/edges`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct FormationEdge {
    /// The follower's name.
    pub robot: String,
    /// Its parent's name.
    pub follows: String,
    /// `e = η − η*` of its edge, measured poses.
    pub error: EtaError,
    /// The same from the true poses.
    pub error_true: EtaError,
    /// Its command held over `[t_k, t_{k+1})`.
    pub command: Twist2D,
    /// Its wheel speeds, rad/s.
    pub wheels: [f64; 4],
    /// Whether the wheel limit scaled its twist.
    pub saturated: bool,
}

/// Every follower's edge in one message, schema `formationedges.FormationEdges`: the Plot
/// panels pick one robot with a filter on a global variable,
/// `/formation/edges.edges[:]{robot==$robot}`, so one layout serves any formation.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct FormationEdges {
    /// In robot index order.
    pub edges: Vec<FormationEdge>,
}

/// The whole formation in a sample, schema `formationsummary.FormationSummary`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct FormationSummary {
    /// Largest `|e_d|` over the edges, m.
    pub worst_e_d: f64,
    /// Largest `|e_α|`, rad.
    pub worst_e_alpha: f64,
    /// Largest `|e_θ|`, rad.
    pub worst_e_theta: f64,
    /// The follower with the largest `|e_d|`.
    pub worst_robot: String,
    /// The closest two robots' distance, m (true poses).
    pub closest_m: f64,
    /// Those two robots.
    pub closest: [String; 2],
}

/// One constraint of the safety filter active in a sample: robot `robot`'s velocity held by
/// `neighbour` (decentralized), or the pair's joint constraint (centralized).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct SafetyConstraint {
    /// The robot.
    pub robot: String,
    /// The neighbour.
    pub neighbour: String,
    /// Their distance, m (measured poses: what the filter saw).
    pub distance_m: f64,
}

/// What the safety filter did in a sample, schema `safetyactive.SafetyActive`
/// (`/safety/active`, every sample of a run with `[safety]`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct SafetyActive {
    /// Robots whose twist it changed.
    pub filtered: u32,
    /// The constraints active at the filtered velocities.
    pub constraints: Vec<SafetyConstraint>,
    /// Deadlocks declared in this sample.
    pub deadlocks: u32,
    /// Robots keeping right to break a deadlock.
    pub keeping_right: Vec<String>,
}

/// The channel of [`SafetyActive`]: topic and schema name.
pub const SAFETY_CHANNEL: (&str, &str) = ("/safety/active", "safetyactive.SafetyActive");

/// Schema names as the SDK derives them (`lowercase.Name`).
const POSE2D: &str = "pose2d.Pose2D";
const TWIST2D: &str = "twist2d.Twist2D";
const WHEELS: &str = "wheels.Wheels";
const FOLLOWER_FORMATION: &str = "followerformation.FollowerFormation";

/// The channels of a two-robot log: topic and schema name. A formation logs the same per
/// robot, `/{name}/…` (see [`robot_channels`]). Every channel is protobuf.
pub const CHANNELS: [(&str, &str); 15] = [
    ("/tf", "foxglove.FrameTransforms"),
    ("/scene", "foxglove.SceneUpdate"),
    ("/formation/edges", "formationedges.FormationEdges"),
    ("/formation/summary", "formationsummary.FormationSummary"),
    ("/leader/command", TWIST2D),
    ("/leader/wheels", WHEELS),
    ("/leader/true", POSE2D),
    ("/leader/measured", POSE2D),
    ("/leader/target", POSE2D),
    ("/follower/command", TWIST2D),
    ("/follower/wheels", WHEELS),
    ("/follower/true", POSE2D),
    ("/follower/measured", POSE2D),
    ("/follower/formation", FOLLOWER_FORMATION),
    ("/follower/desired", POSE2D),
];

/// Robots whose own plot channels a log carries (in index order): a 1,000-robot log with all
/// 6,000 of them would be mostly plot channels nobody opens. Every robot is on `/tf`, `/scene`
/// and `/formation/edges` whatever the size.
pub const PLOT_CHANNEL_ROBOTS: usize = 100;

/// Every channel's topic by what it holds, a robot's with `{robot}` for its name: the one list
/// a reader of the log looks topics up in (Python's `read_mcap`, through `MCAP_TOPICS`).
pub const TOPICS: [(&str, &str); 11] = [
    ("tf", "/tf"),
    ("scene", "/scene"),
    ("edges", "/formation/edges"),
    ("summary", "/formation/summary"),
    ("command", "/{robot}/command"),
    ("wheels", "/{robot}/wheels"),
    ("true", "/{robot}/true"),
    ("measured", "/{robot}/measured"),
    ("target", "/{robot}/target"),
    ("formation", "/{robot}/formation"),
    ("desired", "/{robot}/desired"),
];

/// The topic of `what` (a key of [`TOPICS`]) for robot `name`.
pub fn topic(what: &str, name: &str) -> String {
    TOPICS
        .iter()
        .find(|(k, _)| *k == what)
        .map_or_else(String::new, |(_, t)| t.replace("{robot}", name))
}

/// The plot channels of one robot: `/{name}/command`, `wheels`, `true`, `measured`, and
/// `target` for the leader or `formation` and `desired` for a follower.
pub fn robot_channels(name: &str, leader: bool) -> Vec<(String, &'static str)> {
    let mut c = vec![
        (topic("command", name), TWIST2D),
        (topic("wheels", name), WHEELS),
        (topic("true", name), POSE2D),
        (topic("measured", name), POSE2D),
    ];
    if leader {
        c.push((topic("target", name), POSE2D));
    } else {
        c.push((topic("formation", name), FOLLOWER_FORMATION));
        c.push((topic("desired", name), POSE2D));
    }
    c
}

/// Simulation seconds as whole nanoseconds (MCAP log time).
pub fn nanos(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

/// A `foxglove.Timestamp` of simulation time `t ≥ 0`.
pub(crate) fn timestamp(t: f64) -> Timestamp {
    let ns = nanos(t);
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new_checked(sec, (ns % 1_000_000_000) as u32).unwrap_or(Timestamp::MAX)
}

pub(crate) fn pose2d(p: &lf_core::Pose<f64>) -> Pose2D {
    Pose2D {
        x: p.x,
        y: p.y,
        theta: p.theta,
    }
}

pub(crate) fn twist(u: &lf_core::Twist<f64>) -> Twist2D {
    Twist2D {
        vx: u.vx,
        vy: u.vy,
        omega: u.omega,
    }
}

pub(crate) fn eta(r: &lf_core::Relative<f64>) -> Eta {
    Eta {
        d: r.distance,
        alpha: r.alpha,
        theta_f: r.theta_f,
    }
}

/// One tick of the real-time loop, `/drive/timing` (every tick, also the stopped ones).
#[derive(Debug, Clone, Copy, Default, PartialEq, Encode)]
pub struct DriveTiming {
    /// The tick's index k (planned at `t0 + k T`).
    pub k: u64,
    /// The Vicon frame number used (0: none).
    pub frame: u32,
    /// Wake − planned, µs.
    pub lateness_us: f64,
    /// Wake → the last command byte handed to the OS, µs.
    pub latency_us: f64,
    /// Wake − arrival of the frame used, ms.
    pub pose_age_ms: f64,
    /// The tick's work ended after the next tick's planned time.
    pub missed: bool,
    /// The robots were held at zero speed (stale motion capture).
    pub stale: bool,
    /// What the pose source had dropped by this tick, each kind so far: malformed datagrams
    /// or poses, those of another sender (or frame), old ones (a stamp not newer), frames
    /// left incomplete, poses out of their robot's reach, poses stamped ahead of the clock.
    pub dropped_malformed: u64,
    /// See `dropped_malformed`.
    pub dropped_foreign: u64,
    /// See `dropped_malformed`.
    pub dropped_old: u64,
    /// See `dropped_malformed`.
    pub dropped_incomplete: u64,
    /// See `dropped_malformed`.
    pub dropped_implausible: u64,
    /// See `dropped_malformed`.
    pub dropped_future: u64,
}

// The drive's channels are read back (`lf replay`), so their types also decode: `prost`'s
// derive beside the SDK's, its tags the SDK's (field numbers in declaration order, repeated
// numbers unpacked), which a test holds to byte for byte.

/// What the law was given and gave at a tick, `/drive/control` (the ticks the law ran): enough
/// to recompute the tick bit for bit (`lf replay`).
#[derive(Debug, Clone, PartialEq, Encode, prost::Message)]
#[prost(skip_debug)]
pub struct DriveControl {
    /// The tick's index k; the law ran at trajectory time `k T`.
    #[prost(uint64, tag = "1")]
    pub k: u64,
    /// `k T`, s.
    #[prost(double, tag = "2")]
    pub t: f64,
    /// The measured poses, `x, y, θ` per robot in index order.
    #[prost(double, repeated, packed = "false", tag = "3")]
    pub measured: Vec<f64>,
    /// The saturated commands, `v_x, v_y, ω` per robot.
    #[prost(double, repeated, packed = "false", tag = "4")]
    pub commands: Vec<f64>,
}

/// The bytes one robot's link was sent at a tick.
#[derive(Debug, Clone, PartialEq, Encode, prost::Message)]
#[prost(skip_debug)]
pub struct LinkBytes {
    /// The robot.
    #[prost(string, tag = "1")]
    pub robot: String,
    /// The bytes, as written.
    #[prost(bytes = "bytes", tag = "2")]
    pub bytes: bytes::Bytes,
}

/// The bytes every link was sent at a tick, `/drive/links`.
#[derive(Debug, Clone, PartialEq, Encode, prost::Message)]
#[prost(skip_debug)]
pub struct DriveLinks {
    /// The tick's index k.
    #[prost(uint64, tag = "1")]
    pub k: u64,
    /// One entry a robot, in index order.
    #[prost(message, repeated, tag = "2")]
    pub links: Vec<LinkBytes>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The SDK's encoding of `m`, and `m` decoded back from it by `prost`'s derive.
    fn round_trip<M: Encode + prost::Message + Default>(m: &M) -> (Vec<u8>, M) {
        let mut sdk = Vec::new();
        assert!(Encode::encode(m, &mut sdk).is_ok());
        let back = M::decode(sdk.as_slice()).expect("decodes");
        (sdk, back)
    }

    #[test]
    fn the_pairs_channels_are_the_topics_of_its_two_robots() {
        let mut from_topics: Vec<(String, &str)> = CHANNELS[..4]
            .iter()
            .map(|(t, s)| (t.to_string(), *s))
            .collect();
        from_topics.extend(robot_channels("leader", true));
        from_topics.extend(robot_channels("follower", false));
        let listed: Vec<(String, &str)> =
            CHANNELS.iter().map(|(t, s)| (t.to_string(), *s)).collect();
        assert_eq!(from_topics, listed);
        for (what, t) in [
            ("tf", "/tf"),
            ("scene", "/scene"),
            ("edges", "/formation/edges"),
        ] {
            assert_eq!(topic(what, "x"), t);
        }
        assert_eq!(topic("nothing", "x"), "");
    }

    #[test]
    fn the_drive_channels_decode_as_the_sdk_encodes_them() {
        let control = DriveControl {
            k: 7,
            t: 0.819,
            measured: vec![0.46, -0.027, -0.3909, 0.349, -0.297, -0.7115],
            commands: vec![0.1, -0.2, 0.3, -1e-300, f64::MIN_POSITIVE, 4.0],
        };
        let (sdk, back) = round_trip(&control);
        assert_eq!(back, control);
        // The same tags: prost's own encoding is the SDK's, byte for byte.
        assert_eq!(prost::Message::encode_to_vec(&control), sdk);
        let links = DriveLinks {
            k: 7,
            links: vec![
                LinkBytes {
                    robot: "leader".into(),
                    bytes: bytes::Bytes::from_static(&[0xFF, 0xFF, 0xFE, 16, 0x83]),
                },
                LinkBytes {
                    robot: "follower".into(),
                    bytes: bytes::Bytes::from_static(&[0xFF, 0xFF, 0xFE, 7]),
                },
            ],
        };
        let (sdk, back) = round_trip(&links);
        assert_eq!(back, links);
        assert_eq!(prost::Message::encode_to_vec(&links), sdk);
        // A field at its default: the SDK writes it, prost leaves it out; both read it back.
        let empty = DriveLinks {
            k: 0,
            links: vec![LinkBytes::default()],
        };
        assert_eq!(round_trip(&empty).1, empty);
    }
}
