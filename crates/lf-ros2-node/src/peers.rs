//! One process a robot (`--only`): the twist a follower here feeds forward of a parent driven
//! by another process, heard on that parent's own command topic (what its process sent);
//! where that goes silent, estimated from the parent's poses (said once).

use crate::graph::{Graph, RELIABLE, Ros2Error};
use lf_drive::{Heard, Peers};
use lf_ros2::msg::{Twist, TwistStamped};
use lf_ros2::topics::{CmdKind, CmdSpec};
use ros2_client::Subscription;
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

/// How long a parent's process may be unheard at the start before it counts as silent.
pub const GRACE: Duration = Duration::from_secs(1);

enum Reader {
    Twist(Subscription<Twist>),
    Stamped(Subscription<TwistStamped>),
}

/// A parent driven elsewhere.
struct Parent {
    robot: usize,
    topic: String,
    reader: Reader,
    newest: Option<(Twist, Instant)>,
    said: bool,
}

/// The parents' twists heard.
pub struct HeardTwists {
    parents: Mutex<Vec<Parent>>,
    robots: usize,
    names: Vec<String>,
    /// A twist older than this is not fed forward.
    fresh: Duration,
    first: Mutex<Option<Instant>>,
}

impl HeardTwists {
    /// Listens to the command topic (`cmd`) of every robot not `driven` here that a driven robot
    /// follows (`parents[i]`: robot `i`'s parent); a twist older than `fresh` counts as silent.
    pub fn open(
        graph: &mut Graph,
        cmd: &CmdSpec,
        names: &[String],
        parents: &[Option<usize>],
        driven: &[bool],
        fresh: Duration,
    ) -> Result<Self, Ros2Error> {
        let mut wanted: Vec<usize> = parents
            .iter()
            .zip(driven)
            .filter_map(|(p, &d)| p.filter(|&p| d && !driven.get(p).copied().unwrap_or(true)))
            .collect();
        wanted.sort_unstable();
        wanted.dedup();
        let mut out = Vec::with_capacity(wanted.len());
        for robot in wanted {
            let name = names.get(robot).cloned().unwrap_or_default();
            let topic = cmd
                .topics(std::slice::from_ref(&name))
                .map_err(Ros2Error)?
                .remove(0);
            let t = graph.topic(&topic, cmd.ros_type(), &RELIABLE)?;
            let failed = |e| Ros2Error(format!("{topic}: cannot subscribe: {e:?}"));
            let node = &mut graph.node;
            let reader = match cmd.kind {
                CmdKind::Twist => {
                    Reader::Twist(node.create_subscription(&t, None).map_err(failed)?)
                }
                CmdKind::Stamped => {
                    Reader::Stamped(node.create_subscription(&t, None).map_err(failed)?)
                }
            };
            out.push(Parent {
                robot,
                topic,
                reader,
                newest: None,
                said: false,
            });
        }
        Ok(Self {
            parents: Mutex::new(out),
            robots: names.len(),
            names: names.to_vec(),
            fresh,
            first: Mutex::new(None),
        })
    }

    /// The topics listened to.
    pub fn topics(&self) -> Vec<String> {
        let parents = self.parents.lock().unwrap_or_else(PoisonError::into_inner);
        parents.iter().map(|p| p.topic.clone()).collect()
    }
}

impl Peers for HeardTwists {
    fn heard(&self, now: Instant, out: &mut [Heard]) {
        out.iter_mut()
            .take(self.robots)
            .for_each(|h| *h = Heard::Here);
        let first = *self
            .first
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .get_or_insert(now);
        let mut parents = self.parents.lock().unwrap_or_else(PoisonError::into_inner);
        for p in parents.iter_mut() {
            match &p.reader {
                Reader::Twist(s) => {
                    while let Ok(Some((m, _))) = s.take() {
                        p.newest = Some((m, now));
                    }
                }
                Reader::Stamped(s) => {
                    while let Ok(Some((m, _))) = s.take() {
                        p.newest = Some((m.twist, now));
                    }
                }
            }
            let fresh = p
                .newest
                .filter(|(_, at)| now.saturating_duration_since(*at) <= self.fresh);
            let heard = match fresh {
                Some((m, _)) => {
                    Heard::Twist(lf_core::Twist::new(m.linear.x, m.linear.y, m.angular.z))
                }
                None => {
                    let waited = now.saturating_duration_since(first) > GRACE;
                    if !p.said && (p.newest.is_some() || waited) {
                        p.said = true;
                        // Once, on the loop's thread: a line to whoever runs the process.
                        eprintln!(
                            "lf: robot '{}': nothing heard on {} for {:?}; its followers here feed forward its twist estimated from its poses",
                            self.names.get(p.robot).map_or("", String::as_str),
                            p.topic,
                            self.fresh
                        );
                    }
                    Heard::Silent
                }
            };
            if let Some(slot) = out.get_mut(p.robot) {
                *slot = heard;
            }
        }
    }
}
