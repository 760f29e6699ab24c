//! Where poses come from and where commands go, as the flags say them: `KIND:TOPIC`, with
//! `{robot}` in a per-robot topic standing for the robot's mocap name (poses) or its name
//! (commands).

use crate::is_topic_name;

/// The placeholder for a robot's name in a topic.
pub const ROBOT: &str = "{robot}";

/// How poses arrive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseKind {
    /// `geometry_msgs/PoseStamped`, one topic a robot (vrpn_mocap, mocap4r2).
    Pose,
    /// `tf2_msgs/TFMessage` on one topic: transforms from the world frame to each robot.
    Tf,
    /// `motion_capture_tracking_interfaces/NamedPoseArray` on one topic (Crazyswarm2).
    Named,
}

/// Where poses come from: `pose:TOPIC`, `tf:TOPIC` or `named:TOPIC`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PoseSpec {
    /// The message.
    pub kind: PoseKind,
    /// The topic; for `pose:`, a template with `{robot}`.
    pub topic: String,
}

/// How commands leave.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CmdKind {
    /// `geometry_msgs/Twist`.
    Twist,
    /// `geometry_msgs/TwistStamped`: stamped now, `frame_id` the robot's name.
    Stamped,
}

/// Where each robot's command goes: `twist:TOPIC` or `twist_stamped:TOPIC`, `{robot}` in it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CmdSpec {
    /// The message.
    pub kind: CmdKind,
    /// The topic template.
    pub topic: String,
}

/// `KIND:TOPIC` as `(KIND, TOPIC)`, the topic checked once `{robot}` is a name.
fn split<'a>(flag: &str, text: &'a str) -> Result<(&'a str, &'a str), String> {
    let (kind, topic) = text
        .split_once(':')
        .ok_or_else(|| format!("{flag} {text}: expected KIND:TOPIC"))?;
    if !is_topic_name(&topic.replace(ROBOT, "r")) {
        return Err(format!(
            "{flag} {text}: '{topic}' is not an absolute ROS 2 topic name (/ and then tokens of letters, digits and _, {ROBOT} standing for a robot)"
        ));
    }
    Ok((kind, topic))
}

/// `template` with `{robot}` replaced by `name`.
pub fn for_robot(template: &str, name: &str) -> String {
    template.replace(ROBOT, name)
}

/// Each robot's topic from `template` (`names` in robot index order): they must differ, and be
/// topic names.
fn per_robot(flag: &str, template: &str, names: &[String]) -> Result<Vec<String>, String> {
    if names.len() > 1 && !template.contains(ROBOT) {
        return Err(format!(
            "{flag}: {template} is one topic for every robot; put {ROBOT} in it"
        ));
    }
    let topics: Vec<String> = names.iter().map(|n| for_robot(template, n)).collect();
    if let Some((n, t)) = names.iter().zip(&topics).find(|(_, t)| !is_topic_name(t)) {
        return Err(format!(
            "{flag}: robot '{n}' makes {t}, not a ROS 2 topic name (map the robot to a name of letters, digits and _ in the scenario's [mocap] names)"
        ));
    }
    Ok(topics)
}

impl PoseSpec {
    /// vrpn_mocap's topics.
    pub const DEFAULT: &'static str = "pose:/vrpn_mocap/{robot}/pose";

    /// Parses `--ros2-poses`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let (kind, topic) = split("--ros2-poses", text)?;
        let kind = match kind {
            "pose" => PoseKind::Pose,
            "tf" => PoseKind::Tf,
            "named" => PoseKind::Named,
            other => {
                return Err(format!(
                    "--ros2-poses {text}: '{other}' is not a pose source (pose:TOPIC, tf:TOPIC or named:TOPIC)"
                ));
            }
        };
        if kind != PoseKind::Pose && topic.contains(ROBOT) {
            return Err(format!(
                "--ros2-poses {text}: a {} source is one topic for every robot, without {ROBOT}",
                if kind == PoseKind::Tf { "tf" } else { "named" }
            ));
        }
        Ok(Self {
            kind,
            topic: topic.to_string(),
        })
    }

    /// The topics to read (`names`: the robots' mocap names): one a robot for `pose:`, one
    /// for `tf:` and `named:`.
    pub fn topics(&self, names: &[String]) -> Result<Vec<String>, String> {
        match self.kind {
            PoseKind::Pose => per_robot("--ros2-poses", &self.topic, names),
            PoseKind::Tf | PoseKind::Named => Ok(vec![self.topic.clone()]),
        }
    }

    /// The ROS type of its messages.
    pub fn ros_type(&self) -> &'static str {
        match self.kind {
            PoseKind::Pose => "geometry_msgs/msg/PoseStamped",
            PoseKind::Tf => "tf2_msgs/msg/TFMessage",
            PoseKind::Named => "motion_capture_tracking_interfaces/msg/NamedPoseArray",
        }
    }
}

impl std::fmt::Display for PoseSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kind = match self.kind {
            PoseKind::Pose => "pose",
            PoseKind::Tf => "tf",
            PoseKind::Named => "named",
        };
        write!(f, "{kind}:{}", self.topic)
    }
}

impl CmdSpec {
    /// A base's cmd_vel.
    pub const DEFAULT: &'static str = "twist:/{robot}/cmd_vel";

    /// Parses `--ros2-cmd`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let (kind, topic) = split("--ros2-cmd", text)?;
        let kind = match kind {
            "twist" => CmdKind::Twist,
            "twist_stamped" => CmdKind::Stamped,
            other => {
                return Err(format!(
                    "--ros2-cmd {text}: '{other}' is not a command sink (twist:TOPIC or twist_stamped:TOPIC)"
                ));
            }
        };
        Ok(Self {
            kind,
            topic: topic.to_string(),
        })
    }

    /// Each robot's command topic (`names`: the robots' names).
    pub fn topics(&self, names: &[String]) -> Result<Vec<String>, String> {
        per_robot("--ros2-cmd", &self.topic, names)
    }

    /// The ROS type of its messages.
    pub fn ros_type(&self) -> &'static str {
        match self.kind {
            CmdKind::Twist => "geometry_msgs/msg/Twist",
            CmdKind::Stamped => "geometry_msgs/msg/TwistStamped",
        }
    }
}

impl std::fmt::Display for CmdSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kind = match self.kind {
            CmdKind::Twist => "twist",
            CmdKind::Stamped => "twist_stamped",
        };
        write!(f, "{kind}:{}", self.topic)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: &[&str]) -> Vec<String> {
        n.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn the_defaults_make_one_topic_a_robot() {
        let poses = PoseSpec::parse(PoseSpec::DEFAULT).unwrap();
        assert_eq!(
            poses.topics(&names(&["leader", "f1"])).unwrap(),
            ["/vrpn_mocap/leader/pose", "/vrpn_mocap/f1/pose"]
        );
        let cmd = CmdSpec::parse(CmdSpec::DEFAULT).unwrap();
        assert_eq!(
            cmd.topics(&names(&["leader"])).unwrap(),
            ["/leader/cmd_vel"]
        );
        assert_eq!(poses.to_string(), PoseSpec::DEFAULT);
        assert_eq!(cmd.to_string(), CmdSpec::DEFAULT);
    }

    #[test]
    fn bad_specs_are_refused_with_the_reason() {
        for (text, says) in [
            ("/tf", "KIND:TOPIC"),
            ("odom:/tf", "not a pose source"),
            ("pose:tf", "not an absolute"),
            ("tf:/{robot}/tf", "without {robot}"),
        ] {
            let e = PoseSpec::parse(text).unwrap_err();
            assert!(e.contains(says), "{text}: {e}");
        }
        let shared = PoseSpec::parse("pose:/mocap").unwrap();
        assert!(
            shared
                .topics(&names(&["a", "b"]))
                .unwrap_err()
                .contains("put {robot}")
        );
        let e = CmdSpec::parse("twist:/{robot}/cmd_vel")
            .unwrap()
            .topics(&names(&["a-b"]))
            .unwrap_err();
        assert!(e.contains("'a-b'"), "{e}");
        assert!(CmdSpec::parse("velocity:/x").is_err());
    }
}
