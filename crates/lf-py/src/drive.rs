//! `lf.drive` underneath: a real-time run whose frames Python pushes (from any system
//! libmotioncapture supports) into the same loop as `lf drive`'s (`lf_drive::run`).

use crate::runs::{base_scenario, value_error};
use lf_core::Pose;
use lf_drive::{CommandSink, DriveOptions, Ending, LinkPathError, PoseSlot};
use lf_foxglove::{DriveLog, McapLog};
use lf_sim::Scenario;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// A real-time run being prepared: its scenario, its robots' links brought up, the frame
/// slot Python feeds with `offer`. `run` runs it once. Use `lf.drive`, which feeds it from a
/// libmotioncapture object in a thread of its own.
#[pyclass(name = "DriveSession", module = "leader_follower._native")]
pub struct DriveSession {
    scenario: Scenario,
    slot: Arc<PoseSlot>,
    robots: std::sync::Mutex<Option<Vec<Box<dyn CommandSink>>>>,
    guards: DriveOptions,
    /// Each robot's link, robot index order.
    links: Vec<String>,
    mcap: Option<String>,
}

#[pymethods]
impl DriveSession {
    /// Checks the scenario and the links (`bus`: robot name → serial port, one per robot),
    /// opens every link and brings its servos up (PING each, wheel mode, torque on). Raises
    /// ValueError for bad arguments, RuntimeError for a link or servo that fails (no wheel
    /// has been commanded then).
    #[new]
    #[pyo3(signature = (scenario, *, bus, period = None, duration = None, stale = None, stale_exit = 2.0, resume = false, mcap = None, baud = 1_000_000), text_signature = "(scenario, *, bus, period=None, duration=None, stale=None, stale_exit=2.0, resume=False, mcap=None, baud=1000000)")]
    #[allow(clippy::too_many_arguments)]
    fn new(
        scenario: &Bound<'_, PyAny>,
        bus: BTreeMap<String, String>,
        period: Option<f64>,
        duration: Option<f64>,
        stale: Option<f64>,
        stale_exit: f64,
        resume: bool,
        mcap: Option<std::path::PathBuf>,
        baud: u32,
    ) -> PyResult<Self> {
        let base = base_scenario(scenario)?;
        let scenario = crate::runs::configure(&base, true, duration, period, None, false)?;
        // A span the loop's clocks take: positive, finite, at most 2³² s (136 years).
        let positive = |name: &str, v: f64| match Duration::try_from_secs_f64(v) {
            Ok(d) if v > 0.0 && d.as_secs() <= 1 << 32 => Ok(d),
            _ => Err(value_error(format!(
                "{name} must be positive, finite and at most 2**32 s (got {v})"
            ))),
        };
        let mut guards = DriveOptions::for_period(positive("period", scenario.period_secs)?);
        if let Some(s) = stale {
            guards.stale = positive("stale", s)?;
        }
        guards.stale_exit = positive("stale_exit", stale_exit)?;
        guards.resume = resume;
        let pairs: Vec<(String, String)> = bus.into_iter().collect();
        let paths = lf_drive::link_paths(&pairs, &scenario.names).map_err(|e| {
            value_error(match e {
                LinkPathError::Unknown(k) => format!(
                    "bus: '{}' is not a robot of {} ({})",
                    pairs[k].0,
                    scenario.name(),
                    scenario.names.join(", ")
                ),
                LinkPathError::Twice(robot) => format!("bus: '{robot}' is given two links"),
                LinkPathError::Missing(robots) => format!(
                    "bus: no link for {} (every robot needs one)",
                    robots.join(", ")
                ),
            })
        })?;
        lf_drive::ViconOptions::check_names(&scenario.mocap_names).map_err(value_error)?;
        let mcap = mcap.map(|p| p.display().to_string());
        let robots =
            lf_drive::open_robots(&scenario, &paths, baud).map_err(PyRuntimeError::new_err)?;
        Ok(Self {
            slot: Arc::new(PoseSlot::new(scenario.robots()).with_motion(scenario.motion)),
            scenario,
            robots: std::sync::Mutex::new(Some(robots)),
            guards,
            links: paths,
            mcap,
        })
    }

    /// The motion capture's name of each robot, in robot index order.
    #[getter]
    fn mocap_names(&self) -> Vec<String> {
        self.scenario.mocap_names.clone()
    }

    /// The poses `(robot index, x, y, theta)` (m, m, rad) of frame number `frame`, just
    /// arrived; returns whether they completed a frame the loop can use (a robot's first
    /// pose is held until its next agrees with it, so the first frame is used at the second).
    fn offer(&self, frame: u32, poses: Vec<(usize, f64, f64, f64)>) -> bool {
        let poses = poses
            .into_iter()
            .filter(|(_, x, y, t)| x.is_finite() && y.is_finite() && t.is_finite())
            .map(|(i, x, y, t)| (i, Pose::new(x, y, t)));
        self.slot.offer(u64::from(frame), poses, Instant::now())
    }

    /// Runs the loop (the GIL released) until the duration ends, a stop, or SIGINT; every
    /// robot is sent zero speed and torque off at the end. Returns a dict: `ending`,
    /// `message`, `exit_code` (as `lf drive`'s), `summary` (the text of `lf drive`'s
    /// summary), `timing` (its `timing:` line) and `counts` (what the frame slot counted).
    fn run<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let mut robots = self
            .robots
            .lock()
            .map_err(|_| PyRuntimeError::new_err("this session failed before"))?
            .take()
            .ok_or_else(|| PyRuntimeError::new_err("this session has run already"))?;
        let file = match &self.mcap {
            Some(p) => Some(
                File::create(p)
                    .map(BufWriter::new)
                    .map_err(|e| value_error(format!("cannot create {p}: {e}")))?,
            ),
            None => None,
        };
        let log = match file {
            Some(f) => Some(
                McapLog::with_chunks(
                    Some(f),
                    None,
                    &self.scenario,
                    0,
                    lf_foxglove::Chunks::ByTime,
                )
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?,
            ),
            None => None,
        };
        let mut out = DriveLog::new(&self.scenario, log);
        // SIGINT (Ctrl-C) and SIGTERM stop the loop; Python's own handler, chained, raises
        // KeyboardInterrupt once the call returns.
        let caught = Arc::new(AtomicUsize::new(0));
        let mut ids = Vec::new();
        for s in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            if let Ok(id) = signal_hook::flag::register_usize(s, Arc::clone(&caught), s as usize) {
                ids.push(id);
            }
        }
        let (scenario, slot, guards) = (&self.scenario, &self.slot, &self.guards);
        let report = py.detach(|| {
            lf_drive::run(scenario, &**slot, &mut robots, guards, &mut out, &|| {
                caught.load(Ordering::Relaxed) != 0
            })
        });
        for id in ids {
            signal_hook::low_level::unregister(id);
        }
        let signal = match caught.load(Ordering::Relaxed) {
            0 => None,
            s if s == signal_hook::consts::SIGINT as usize => Some("SIGINT"),
            _ => Some("SIGTERM"),
        };
        let stop = match &report.ending {
            Ending::Refused(s) => Some(s.clone()),
            _ => None,
        };
        let (summary, failure) = out.finish(stop, signal);
        let awaited = format!(
            "is the motion capture streaming, with bodies named {}?",
            scenario.mocap_names.join(", ")
        );
        let context = lf_drive::EndingContext {
            scenario,
            links: &self.links,
            awaited: &awaited,
            stale_exit: guards.stale_exit,
            signal,
            parked: lf_drive::PARKED_SERVOS,
        };
        let ending = &report.ending;
        let (message, code) = (ending.message(&context), ending.exit_code(signal));
        let d = PyDict::new(py);
        d.set_item("ending", ending.name())?;
        d.set_item("message", message.unwrap_or_default())?;
        d.set_item("exit_code", code)?;
        let mut text = String::new();
        summary
            .write(&mut text, true)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        d.set_item("summary", text)?;
        d.set_item("timing", report.timing.line())?;
        let counts = PyDict::new(py);
        for (k, v) in report.counts.named() {
            counts.set_item(k, v)?;
        }
        d.set_item("counts", counts)?;
        d.set_item("log_error", failure)?;
        Ok(d)
    }
}
