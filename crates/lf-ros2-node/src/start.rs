//! One clock for a run of several processes: the process driving the leader publishes the
//! run's start (tick 0, wall time) on `/lf/start` (`builtin_interfaces/Time`, reliable,
//! transient local: a process that joins later still gets it); the others wait for it, so
//! every process's trajectory time and duration agree.

use crate::graph::{Graph, LATCHED, Ros2Error};
use lf_ros2::msg::Time;
use ros2_client::Publisher;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// The topic of the run's start.
pub const TOPIC: &str = "/lf/start";

/// The type of its message.
pub const TYPE: &str = "builtin_interfaces/msg/Time";

/// How far ahead of its announcement a run starts: time for the other processes, already
/// waiting, to hear it before tick 0 (a process that hears it later skips the ticks past).
pub const AHEAD: Duration = Duration::from_millis(200);

/// Wall time as a ROS time.
pub fn to_time(at: SystemTime) -> Time {
    let since = at.duration_since(UNIX_EPOCH).unwrap_or_default();
    Time::from_nanos(u64::try_from(since.as_nanos()).unwrap_or(u64::MAX))
}

/// A ROS time as wall time.
pub fn from_time(t: Time) -> SystemTime {
    let secs = u64::try_from(t.sec).unwrap_or(0);
    UNIX_EPOCH + Duration::new(secs, t.nanosec.min(999_999_999))
}

/// The monotonic instant of wall time `at` (past or future).
pub fn instant_of(at: SystemTime) -> Instant {
    let (wall, now) = (SystemTime::now(), Instant::now());
    match at.duration_since(wall) {
        Ok(ahead) => now + ahead,
        Err(behind) => now.checked_sub(behind.duration()).unwrap_or(now),
    }
}

/// The writer of the run's start: it must live as long as the run (a process that joins
/// later reads the start from its history). Boxed: a publisher is large, an announcer rides
/// along in the caller's state.
pub struct Announcer {
    _writer: Box<Publisher<Time>>,
}

/// Publishes `at` as the run's start.
pub fn announce(graph: &mut Graph, at: SystemTime) -> Result<Announcer, Ros2Error> {
    let t = graph.topic(TOPIC, TYPE, &LATCHED)?;
    let failed = |e| Ros2Error(format!("{TOPIC}: cannot publish: {e:?}"));
    let writer = graph.node.create_publisher(&t, None).map_err(failed)?;
    writer
        .publish(to_time(at))
        .map_err(|e| Ros2Error(format!("{TOPIC}: cannot publish: {e:?}")))?;
    Ok(Announcer {
        _writer: Box::new(writer),
    })
}

/// Waits up to `within` for the run's start; `None` if none came or `stop()` said to end.
pub fn await_start(
    graph: &mut Graph,
    within: Duration,
    stop: &dyn Fn() -> bool,
) -> Result<Option<SystemTime>, Ros2Error> {
    let t = graph.topic(TOPIC, TYPE, &LATCHED)?;
    let reader = graph
        .node
        .create_subscription::<Time>(&t, None)
        .map_err(|e| Ros2Error(format!("{TOPIC}: cannot subscribe: {e:?}")))?;
    let deadline = Instant::now() + within;
    while Instant::now() < deadline && !stop() {
        if let Ok(Some((t, _))) = reader.take() {
            return Ok(Some(from_time(t)));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_start_goes_to_ros_time_and_back_and_to_its_instant() {
        let at = UNIX_EPOCH + Duration::new(1_765_000_000, 123_456_789);
        assert_eq!(from_time(to_time(at)), at);
        let soon = SystemTime::now() + Duration::from_millis(500);
        let i = instant_of(soon);
        let ahead = i.saturating_duration_since(Instant::now());
        assert!(ahead > Duration::from_millis(400) && ahead <= Duration::from_millis(500));
    }
}
