//! The ROS 2 messages the controller reads and writes, as serde structs whose field order is
//! the wire order of their `.msg` definitions (CDR serializes fields in declaration order),
//! each with its type name and its definition as `ros2msg` text (a bag's schema).

use serde::{Deserialize, Serialize};

/// A ROS 2 message type: its name and its `.msg` definition.
pub trait Message: Serialize {
    /// `pkg/msg/Type`.
    const TYPE: &'static str;
    /// Its `.msg` text, then each dependency after a line of 80 `=` and `MSG: pkg/Type`, as
    /// rosbag2 and Foxglove store a schema (`ros2msg`).
    const DEFINITION: &'static str;
}

/// `builtin_interfaces/Time`: seconds and nanoseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds within the second, `< 10⁹`.
    pub nanosec: u32,
}

impl Time {
    /// A time of `nanos` nanoseconds (from 0, or since the epoch), saturating at the range of
    /// `sec`.
    pub fn from_nanos(nanos: u64) -> Self {
        Self {
            sec: i32::try_from(nanos / 1_000_000_000).unwrap_or(i32::MAX),
            nanosec: (nanos % 1_000_000_000) as u32,
        }
    }
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// When.
    pub stamp: Time,
    /// The frame the data is in.
    pub frame_id: String,
}

/// `geometry_msgs/Vector3` (and `Point`, the same layout).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self::yaw(0.0)
    }
}

impl Quaternion {
    /// The rotation by `theta` (rad) about z: `(0, 0, sin(θ/2), cos(θ/2))`.
    pub fn yaw(theta: f64) -> Self {
        let (s, c) = (0.5 * theta).sin_cos();
        Self {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }

    /// Its heading about z, `atan2(2(wz + xy), 1 − 2(y² + z²))` (rad).
    pub fn heading(&self) -> f64 {
        let (x, y, z, w) = (self.x, self.y, self.z, self.w);
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }
}

/// `geometry_msgs/Pose`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// `geometry_msgs/Point`.
    pub position: Vector3,
    /// Its orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// A planar pose `(x, y, θ)` on the floor (z = 0).
    pub fn planar(p: &lf_core::Pose<f64>) -> Self {
        Self {
            position: Vector3 {
                x: p.x,
                y: p.y,
                z: 0.0,
            },
            orientation: Quaternion::yaw(p.theta),
        }
    }
}

/// `geometry_msgs/PoseStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The pose in that frame.
    pub pose: Pose,
}

/// `geometry_msgs/Twist`: in a robot's body frame for its `cmd_vel` (REP 103: x forward, y
/// left, angular.z counter-clockwise; m/s, rad/s).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// m/s.
    pub linear: Vector3,
    /// rad/s.
    pub angular: Vector3,
}

impl Twist {
    /// The paper's body twist `(v_x, v_y, ω)`.
    pub fn body(u: &lf_core::Twist<f64>) -> Self {
        Self {
            linear: Vector3 {
                x: u.vx,
                y: u.vy,
                z: 0.0,
            },
            angular: Vector3 {
                x: 0.0,
                y: 0.0,
                z: u.omega,
            },
        }
    }
}

/// `geometry_msgs/TwistStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistStamped {
    /// Stamp and frame (the robot's).
    pub header: Header,
    /// The twist.
    pub twist: Twist,
}

/// `geometry_msgs/Transform`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Where the child frame's origin is in the parent's.
    pub translation: Vector3,
    /// Its rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/TransformStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and the parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child's pose in the parent.
    pub transform: Transform,
}

/// `tf2_msgs/TFMessage`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TFMessage {
    /// Every transform of the message.
    pub transforms: Vec<TransformStamped>,
}

/// `motion_capture_tracking_interfaces/NamedPose` (Crazyswarm2's motion capture node): a
/// rigid body's name and pose.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct NamedPose {
    /// The rigid body's name.
    pub name: String,
    /// Its pose in the header's frame.
    pub pose: Pose,
}

/// `motion_capture_tracking_interfaces/NamedPoseArray`: every tracked body of one frame.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct NamedPoseArray {
    /// When, and the frame the poses are in.
    pub header: Header,
    /// Each body's pose.
    pub poses: Vec<NamedPose>,
}

/// `diagnostic_msgs/KeyValue`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct KeyValue {
    /// The figure's name.
    pub key: String,
    /// Its value, as text.
    pub value: String,
}

/// `diagnostic_msgs/DiagnosticStatus`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// [`DiagnosticStatus::OK`], [`DiagnosticStatus::WARN`], [`DiagnosticStatus::ERROR`] or
    /// [`DiagnosticStatus::STALE`].
    pub level: u8,
    /// What is reported on (`lf_drive: timing`).
    pub name: String,
    /// One line for a person.
    pub message: String,
    /// The hardware it is about.
    pub hardware_id: String,
    /// Its figures.
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// All is well.
    pub const OK: u8 = 0;
    /// Worth a look.
    pub const WARN: u8 = 1;
    /// Something is wrong.
    pub const ERROR: u8 = 2;
    /// No news.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/DiagnosticArray`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// When.
    pub header: Header,
    /// One status a thing reported on.
    pub status: Vec<DiagnosticStatus>,
}

macro_rules! definition {
    ($own:expr $(, $dep:expr)*) => {
        concat!($own $(, "\n", "================================================================================", "\n", $dep)*)
    };
}

// Each dependency's block of a schema, written once: `MSG: pkg/Type`, then its fields.
macro_rules! time_block {
    () => {
        "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec"
    };
}
macro_rules! header_block {
    () => {
        "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id"
    };
}
macro_rules! vector3_block {
    () => {
        "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z"
    };
}
macro_rules! point_block {
    () => {
        "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z"
    };
}
macro_rules! quaternion_block {
    () => {
        "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w"
    };
}
macro_rules! twist_fields {
    () => {
        "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular"
    };
}

impl Message for PoseStamped {
    const TYPE: &'static str = "geometry_msgs/msg/PoseStamped";
    const DEFINITION: &'static str = definition!(
        "std_msgs/Header header\ngeometry_msgs/Pose pose",
        header_block!(),
        time_block!(),
        "MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation",
        point_block!(),
        quaternion_block!()
    );
}

impl Message for TwistStamped {
    const TYPE: &'static str = "geometry_msgs/msg/TwistStamped";
    const DEFINITION: &'static str = definition!(
        "std_msgs/Header header\ngeometry_msgs/Twist twist",
        header_block!(),
        time_block!(),
        concat!("MSG: geometry_msgs/Twist\n", twist_fields!()),
        vector3_block!()
    );
}

impl Message for Twist {
    const TYPE: &'static str = "geometry_msgs/msg/Twist";
    const DEFINITION: &'static str = definition!(twist_fields!(), vector3_block!());
}

impl Message for TFMessage {
    const TYPE: &'static str = "tf2_msgs/msg/TFMessage";
    const DEFINITION: &'static str = definition!(
        "geometry_msgs/TransformStamped[] transforms",
        "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform",
        header_block!(),
        time_block!(),
        "MSG: geometry_msgs/Transform\ngeometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation",
        vector3_block!(),
        quaternion_block!()
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    const RULE: &str =
        "================================================================================";
    const TIME: &str = "int32 sec\nuint32 nanosec";
    const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id";
    const VECTOR3: &str = "float64 x\nfloat64 y\nfloat64 z";
    const QUATERNION: &str = "float64 x\nfloat64 y\nfloat64 z\nfloat64 w";

    #[test]
    fn the_definitions_are_the_fields_and_their_dependencies() {
        // Each dependency block: the rule, `MSG: pkg/Type`, its fields.
        let blocks: Vec<&str> = TFMessage::DEFINITION.split(RULE).collect();
        assert_eq!(blocks[0], "geometry_msgs/TransformStamped[] transforms\n");
        assert!(blocks[1].starts_with("\nMSG: geometry_msgs/TransformStamped\n"));
        for (block, fields) in [(3, TIME), (5, VECTOR3), (6, QUATERNION)] {
            assert!(
                blocks[block].trim_end().ends_with(fields),
                "{}",
                blocks[block]
            );
        }
        assert!(blocks[2].trim_end().ends_with(HEADER));
        assert_eq!(PoseStamped::DEFINITION.split(RULE).count(), 6);
    }

    #[test]
    fn a_yaw_quaternion_gives_its_heading_back() {
        for theta in [0.0, 0.3, -1.2, 3.0, -3.1] {
            let q = Quaternion::yaw(theta);
            assert!((q.heading() - theta).abs() < 1e-15, "{theta}");
            assert!((q.z * q.z + q.w * q.w - 1.0).abs() < 1e-15);
        }
        assert_eq!(
            Time::from_nanos(1_500_000_001),
            Time {
                sec: 1,
                nanosec: 500_000_001
            }
        );
    }
}
