//! rosbag2 bags with MCAP storage, as `ros2 bag record -s mcap` writes them: a directory
//! holding one `.mcap` file (profile `ros2`, each topic's schema its `.msg` text as
//! `ros2msg`, messages CDR) and the `metadata.yaml` that `ros2 bag info` and rosbags read.

use crate::cdr::{self, CdrError};
use crate::msg::Message;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Why a bag could not be written.
#[derive(Debug)]
pub enum BagError {
    /// The directory or a name given cannot make a bag.
    Input(String),
    /// Writing failed.
    Write(String),
}

impl std::fmt::Display for BagError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BagError::Input(m) | BagError::Write(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for BagError {}

impl From<CdrError> for BagError {
    fn from(e: CdrError) -> Self {
        BagError::Write(e.to_string())
    }
}

fn write_error(what: &Path, e: impl std::fmt::Display) -> BagError {
    BagError::Write(format!("{}: {e}", what.display()))
}

/// A topic of a bag, made by [`Bag::topic`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Topic(usize);

#[derive(Debug)]
struct TopicInfo {
    name: String,
    type_name: &'static str,
    channel: u16,
    count: u64,
}

/// A bag being written: topics first, then messages in time order, then [`Bag::finish`].
pub struct Bag {
    dir: PathBuf,
    file: String,
    mcap: mcap::Writer<BufWriter<File>>,
    topics: Vec<TopicInfo>,
    buffer: Vec<u8>,
    first: Option<u64>,
    last: u64,
    count: u64,
}

/// Whether `name` is a ROS 2 topic name of absolute tokens: `/` and then tokens of ASCII
/// letters, digits and `_`, none starting with a digit, none empty.
pub fn is_topic_name(name: &str) -> bool {
    name.strip_prefix('/').is_some_and(|rest| {
        rest.split('/').all(|token| {
            token
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                && token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        })
    })
}

impl Bag {
    /// A new bag in directory `dir` (created; it must not exist, as `ros2 bag record -o`
    /// refuses one that does), its file `<dir name>_0.mcap`.
    pub fn create(dir: &Path) -> Result<Self, BagError> {
        if dir.exists() {
            return Err(BagError::Input(format!(
                "{}: already exists (a bag is a new directory)",
                dir.display()
            )));
        }
        // The file's name goes into metadata.yaml as a quoted string: no quote, backslash or
        // control character.
        let stem = dir
            .file_name()
            .and_then(|n| n.to_str())
            .filter(|n| {
                !n.is_empty() && !n.chars().any(|c| c == '"' || c == '\\' || c.is_control())
            })
            .ok_or_else(|| {
                BagError::Input(format!(
                    "{}: not a bag's directory name (no quote, backslash or control character)",
                    dir.display()
                ))
            })?;
        std::fs::create_dir_all(dir)
            .map_err(|e| BagError::Input(format!("{}: cannot create it: {e}", dir.display())))?;
        let file = format!("{stem}_0.mcap");
        let path = dir.join(&file);
        let out = File::create(&path).map_err(|e| write_error(&path, e))?;
        let mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("leader-follower ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .create(BufWriter::new(out))
            .map_err(|e| write_error(&path, e))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            file,
            mcap,
            topics: Vec::new(),
            buffer: Vec::with_capacity(256),
            first: None,
            last: 0,
            count: 0,
        })
    }

    /// A topic `name` of message type `M`.
    pub fn topic<M: Message>(&mut self, name: &str) -> Result<Topic, BagError> {
        if !is_topic_name(name) {
            return Err(BagError::Input(format!(
                "'{name}' cannot be a ROS 2 topic (tokens of letters, digits and _, none starting with a digit)"
            )));
        }
        let path = self.dir.join(&self.file);
        let schema = self
            .mcap
            .add_schema(M::TYPE, "ros2msg", M::DEFINITION.as_bytes())
            .map_err(|e| write_error(&path, e))?;
        let metadata = BTreeMap::from([("offered_qos_profiles".to_string(), "[]".to_string())]);
        let channel = self
            .mcap
            .add_channel(schema, name, "cdr", &metadata)
            .map_err(|e| write_error(&path, e))?;
        self.topics.push(TopicInfo {
            name: name.to_string(),
            type_name: M::TYPE,
            channel,
            count: 0,
        });
        Ok(Topic(self.topics.len() - 1))
    }

    /// `message` on `topic` at `time_ns` (nanoseconds: from 0 for a simulation, since the
    /// epoch for a drive), received and published then.
    pub fn write<M: Message>(
        &mut self,
        topic: Topic,
        time_ns: u64,
        message: &M,
    ) -> Result<(), BagError> {
        let Some(info) = self.topics.get_mut(topic.0) else {
            return Err(BagError::Input("a topic of another bag".into()));
        };
        cdr::encode(message, &mut self.buffer)?;
        let header = mcap::records::MessageHeader {
            channel_id: info.channel,
            sequence: u32::try_from(info.count).unwrap_or(u32::MAX),
            log_time: time_ns,
            publish_time: time_ns,
        };
        info.count += 1;
        self.count += 1;
        self.first.get_or_insert(time_ns);
        self.last = self.last.max(time_ns);
        let path = &self.dir;
        self.mcap
            .write_to_known_channel(&header, &self.buffer)
            .map_err(|e| write_error(path, e))
    }

    /// Closes the MCAP file and writes `metadata.yaml`.
    pub fn finish(mut self) -> Result<PathBuf, BagError> {
        let path = self.dir.join(&self.file);
        self.mcap.finish().map_err(|e| write_error(&path, e))?;
        let yaml = self.metadata();
        let meta = self.dir.join("metadata.yaml");
        File::create(&meta)
            .and_then(|mut f| f.write_all(yaml.as_bytes()))
            .map_err(|e| write_error(&meta, e))?;
        Ok(self.dir)
    }

    /// `metadata.yaml`, rosbag2's version 9 layout. Written by hand: a fixed layout of
    /// numbers and of names the bag has checked (topics, ROS types, the file's name quoted),
    /// for which a YAML library would add a dependency and nothing else.
    fn metadata(&self) -> String {
        let start = self.first.unwrap_or(0);
        let duration = self.last.saturating_sub(start);
        let mut y = String::new();
        y.push_str("rosbag2_bagfile_information:\n");
        y.push_str("  version: 9\n");
        y.push_str("  storage_identifier: mcap\n");
        y.push_str(&format!("  duration:\n    nanoseconds: {duration}\n"));
        y.push_str(&format!(
            "  starting_time:\n    nanoseconds_since_epoch: {start}\n"
        ));
        y.push_str(&format!("  message_count: {}\n", self.count));
        y.push_str("  topics_with_message_count:\n");
        for t in &self.topics {
            y.push_str("    - topic_metadata:\n");
            y.push_str(&format!("        name: {}\n", t.name));
            y.push_str(&format!("        type: {}\n", t.type_name));
            y.push_str("        serialization_format: cdr\n");
            y.push_str("        offered_qos_profiles: []\n");
            y.push_str("        type_description_hash: \"\"\n");
            y.push_str(&format!("      message_count: {}\n", t.count));
        }
        y.push_str("  compression_format: \"\"\n");
        y.push_str("  compression_mode: \"\"\n");
        y.push_str(&format!("  relative_file_paths:\n    - {:?}\n", self.file));
        y.push_str("  files:\n");
        y.push_str(&format!("    - path: {:?}\n", self.file));
        y.push_str(&format!(
            "      starting_time:\n        nanoseconds_since_epoch: {start}\n"
        ));
        y.push_str(&format!(
            "      duration:\n        nanoseconds: {duration}\n"
        ));
        y.push_str(&format!("      message_count: {}\n", self.count));
        y.push_str("  custom_data: ~\n");
        y.push_str("  ros_distro: jazzy\n");
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topic_names_are_ros_names() {
        for good in ["/tf", "/leader/cmd_vel", "/_a/b2"] {
            assert!(is_topic_name(good), "{good}");
        }
        for bad in [
            "tf",
            "/",
            "/a//b",
            "/2a/pose",
            "/a b/pose",
            "/a-b/pose",
            "/é/pose",
        ] {
            assert!(!is_topic_name(bad), "{bad}");
        }
    }
}
