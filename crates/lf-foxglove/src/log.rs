//! The log of a run through the official Foxglove SDK (the `foxglove` crate): `/tf` and
//! `/scene` as Foxglove's own typed messages ([`crate::scene`]), the plot channels as small
//! structs the SDK encodes as protobuf ([`crate::messages`]), and the scenario with its seed as
//! metadata. Log time is simulation time.
//!
//! One [`McapLog`] owns one SDK [`Context`]: its channels go to an MCAP file, to a live
//! WebSocket server for the Foxglove app ([`crate::live`]), or to both, message for message.
//!
//! Why protobuf for the plot channels too: they are most of a log's messages (six a robot a
//! sample), so JSON there would keep most of the cost the SDK removes from `/tf` and `/scene`
//! (BENCHMARKS.md, "Logs"); the Plot panel reads protobuf fields by the same paths.

use crate::error::LogError;
use crate::live::{Live, LiveOptions};
use crate::messages::{
    FollowerFormation, FormationEdge, FormationEdges, FormationSummary, PLOT_CHANNEL_ROBOTS,
    Pose2D, SAFETY_CHANNEL, SafetyActive, SafetyConstraint, Twist2D, Wheels, eta, eta_error, nanos,
    pose2d, twist,
};
use crate::scene;
use foxglove::messages::{FrameTransforms, SceneUpdate};
use foxglove::{
    ChannelBuilder, Context, Encode, McapWriter, McapWriterHandle, PartialMetadata, RawChannel,
    SinkId,
};
use lf_sim::{Closest, Run, Sample, Scenario, Summary, desired_pose, true_errors};
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::marker::PhantomData;
use std::sync::{Arc, OnceLock};

fn out(e: impl std::fmt::Display) -> LogError {
    LogError::Write(format!("MCAP: {e}"))
}

/// One robot's plot channels.
struct RobotChannels {
    command: Typed<Twist2D>,
    wheels: Typed<Wheels>,
    truth: Typed<Pose2D>,
    measured: Typed<Pose2D>,
    /// `target` for the leader.
    target: Option<Typed<Pose2D>>,
    /// `formation` and `desired` for a follower.
    follower: Option<(Typed<FollowerFormation>, Typed<Pose2D>)>,
}

impl RobotChannels {
    /// The plot channels of the first [`PLOT_CHANNEL_ROBOTS`] robots, in index order.
    fn of(ctx: &Arc<Context>, scenario: &Scenario) -> Vec<Self> {
        scenario
            .names
            .iter()
            .enumerate()
            .take(PLOT_CHANNEL_ROBOTS)
            .map(|(i, name)| RobotChannels {
                command: channel(ctx, &format!("/{name}/command")),
                wheels: channel(ctx, &format!("/{name}/wheels")),
                truth: channel(ctx, &format!("/{name}/true")),
                measured: channel(ctx, &format!("/{name}/measured")),
                target: (i == 0).then(|| channel(ctx, &format!("/{name}/target"))),
                follower: (i > 0).then(|| {
                    (
                        channel(ctx, &format!("/{name}/formation")),
                        channel(ctx, &format!("/{name}/desired")),
                    )
                }),
            })
            .collect()
    }
}

/// `/formation/edges` with every follower and its parent named, the numbers filled in per
/// sample.
fn edge_messages(scenario: &Scenario) -> FormationEdges {
    let name = |i: usize| scenario.names.get(i).cloned().unwrap_or_default();
    FormationEdges {
        edges: scenario
            .edges
            .iter()
            .enumerate()
            .map(|(i, e)| FormationEdge {
                robot: name(i + 1),
                follows: name(e.parent()),
                ..FormationEdge::default()
            })
            .collect(),
    }
}

/// A channel added to a log by its user ([`McapLog::channel`]).
pub struct Extra<T>(Typed<T>);

/// The SDK's MCAP writer on `ctx` into `sink`, with the scenario, its seed, period and
/// footprint as the `scenario` metadata record.
fn open_mcap<W: Write + Seek + Send + 'static>(
    ctx: &Arc<Context>,
    sink: W,
    failed: Arc<OnceLock<String>>,
    scenario: &Scenario,
    seed: u64,
    chunks: Chunks,
) -> Result<McapWriterHandle<Checked<W>>, LogError> {
    let channels =
        4 + usize::from(scenario.safety.is_some()) + 6 * scenario.robots().min(PLOT_CHANNEL_ROBOTS);
    let chunk = match chunks {
        Chunks::BySize => chunk_size(channels),
        Chunks::ByTime => REAL_TIME_CHUNK_SIZE,
    };
    let options = mcap::WriteOptions::new()
        // zstd level 1 on the calling thread: the default level and worker threads cost more
        // than the encoding itself (BENCHMARKS.md).
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(chunk))
        .compression_threads(0)
        .compression_level(1);
    let handle = McapWriter::with_options(options)
        .context(ctx)
        .create(Checked {
            inner: sink,
            failed,
        })
        .map_err(out)?;
    let meta = BTreeMap::from([
        ("toml".to_string(), scenario.file.to_toml()),
        ("seed".to_string(), seed.to_string()),
        (
            "period_secs".to_string(),
            format!("{:?}", scenario.period_secs),
        ),
        (
            "footprint".to_string(),
            format!("{:?}", scenario.footprint()),
        ),
        (
            "writer".to_string(),
            concat!("lf-foxglove ", env!("CARGO_PKG_VERSION")).to_string(),
        ),
    ]);
    handle.write_metadata("scenario", meta).map_err(out)?;
    Ok(handle)
}

/// The file the MCAP sink writes into, remembering the first error it returned: the SDK's
/// sinks log a failed write as a warning and go on, so the log asks this after every sample
/// and reports the file's error itself (a full disk: exit 1 with the file's name).
struct Checked<W> {
    inner: W,
    failed: Arc<OnceLock<String>>,
}

impl<W> Checked<W> {
    fn check<T>(&self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r {
            let _ = self.failed.set(e.to_string());
        }
        r
    }
}

impl<W: Write> Write for Checked<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.inner.write(buf);
        self.check(r)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.inner.flush();
        self.check(r)
    }
}

impl<W: Seek> Seek for Checked<W> {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        let r = self.inner.seek(pos);
        self.check(r)
    }
}

/// The log of a run being written one sample at a time, to an MCAP file (streamed, so that a
/// long run needs no memory for its messages), to a live view, or to both.
pub struct McapLog<W: Write + Seek + Send + 'static> {
    // The handle is declared before the context: it must close (and so unregister) first.
    mcap: Option<McapWriterHandle<Checked<W>>>,
    failed: Arc<OnceLock<String>>,
    live: Option<Live>,
    _context: Arc<Context>,
    tf: Typed<FrameTransforms>,
    scene: Typed<SceneUpdate>,
    edges: Typed<FormationEdges>,
    formation: Typed<FormationSummary>,
    /// `/safety/active`, with `[safety]` only (every other log keeps its channels).
    safety: Option<Typed<SafetyActive>>,
    /// The encoding buffer, reused by every message.
    buf: Vec<u8>,
    robots: Vec<RobotChannels>,
    closest: Closest,
    edge_defs: Vec<lf_core::Edge<f64>>,
    /// The sample's true errors, one an edge (a buffer reused from sample to sample).
    truths: Vec<lf_core::Relative<f64>>,
    names: Vec<String>,
    parents: Vec<usize>,
    /// `/tf` of the last sample: the frame ids are made once, the poses replaced each sample.
    transforms: FrameTransforms,
    /// `/formation/edges` of the last sample, likewise.
    edge_msgs: FormationEdges,
    /// The scene at `t = 0` (reference path and bodies), sent again to every live client
    /// that subscribes to `/scene` after the start.
    static_scene: SceneUpdate,
    /// The true poses of the last scene update, where the next trail segments start.
    previous: Vec<lf_core::Pose<f64>>,
    /// Frames written so far.
    count: usize,
    /// Frames between scene updates, [`scene_stride`].
    scene_stride: usize,
    /// Frames between chunk closes, [`flush_stride`].
    flush_stride: usize,
}

/// Simulated time after which the log closes its chunk and flushes it to the file, s: a
/// process killed outright (SIGKILL, power loss) loses at most this much of the log (or one
/// chunk, 1 MiB of uncompressed messages for a pair, if that comes first).
pub const FLUSH_INTERVAL_SECS: f64 = 10.0;

/// Frames between chunk closes for a control period ([`FLUSH_INTERVAL_SECS`]).
pub fn flush_stride(period_secs: f64) -> usize {
    ((FLUSH_INTERVAL_SECS / period_secs).floor() as usize).max(1)
}

/// Frames between `/scene` updates: at most every 50 ms of simulated time (every sample at the
/// paper's 117 ms), and for large formations at most every `N` × 0.5 ms (every 0.5 s at
/// 1,000 robots), so that the scene grows by at most about 2,000 robot entities a simulated
/// second.
pub fn scene_stride(period_secs: f64, robots: usize) -> usize {
    let interval = 0.05_f64.max(0.0005 * robots as f64);
    ((interval / period_secs).ceil() as usize).max(1)
}

/// Uncompressed bytes a chunk holds before it is closed: the MCAP default (1 MiB), or 16 KiB
/// per channel for many channels. The writer keeps every chunk's index, one offset per channel
/// in it, until the summary is written; larger chunks keep that memory small (1,000 robots:
/// 10 MB chunks, about 1 MB of index a simulated minute instead of 13 MB, BENCHMARKS.md).
pub fn chunk_size(channels: usize) -> u64 {
    mcap::WriteOptions::DEFAULT_CHUNK_SIZE.max(16 * 1024 * channels as u64)
}

/// When the log closes a chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Chunks {
    /// At [`chunk_size`] uncompressed bytes, or every [`FLUSH_INTERVAL_SECS`] of run time:
    /// a simulation's log.
    BySize,
    /// Every [`FLUSH_INTERVAL_SECS`] of run time (or at [`REAL_TIME_CHUNK_SIZE`]): a real-time
    /// run's log, which may run for hours. The writer keeps each chunk's index (an offset per
    /// channel in it) until the summary at the end: at a chunk a second its memory would grow
    /// by some 100 kB a minute for ten robots; at one per 10 s, by a tenth of that.
    ByTime,
}

/// A real-time log's largest chunk, uncompressed bytes: well past 10 s of any run's messages
/// at 100 Hz for ten robots (about 12 MB), so its chunks close on time.
pub const REAL_TIME_CHUNK_SIZE: u64 = 64 << 20;

/// A channel of `T` (one of the SDK's messages or a derived one) with the SDK's schema and
/// encoding, which encodes into the log's buffer. The SDK's own `Channel<T>` encodes each
/// message into a fresh 256 KiB `SmallVec` that checks its capacity byte by byte: 14 % of
/// the writer's instructions for experiment 1 (callgrind), gone with a reused `Vec`.
struct Typed<T> {
    raw: Arc<RawChannel>,
    _message: PhantomData<fn(&T)>,
}

impl<T: Encode> Typed<T> {
    fn new(ctx: &Arc<Context>, topic: &str) -> Self {
        Self {
            raw: ChannelBuilder::new(topic)
                .context(ctx)
                .build::<T>()
                .into_inner(),
            _message: PhantomData,
        }
    }

    /// Logs `message` at `ns` to every sink.
    fn log(&self, buf: &mut Vec<u8>, message: &T, ns: u64) {
        self.log_to(buf, message, ns, None);
    }

    /// Logs `message` at `ns` to every sink, or to `sink` only.
    fn log_to(&self, buf: &mut Vec<u8>, message: &T, ns: u64, sink: Option<SinkId>) {
        if !self.raw.has_sinks() {
            return;
        }
        buf.clear();
        // A Vec grows as needed: encoding into it cannot run out of room.
        if message.encode(buf).is_ok() {
            self.raw
                .log_with_meta_to_sink(buf, PartialMetadata::with_log_time(ns), sink);
        }
    }
}

fn channel<T: Encode>(ctx: &Arc<Context>, topic: &str) -> Typed<T> {
    Typed::new(ctx, topic)
}

impl<W: Write + Seek + Send + 'static> McapLog<W> {
    /// Starts an MCAP log of a run of `scenario` with noise `seed`: the scenario as metadata,
    /// and the static scene at `t = 0`.
    pub fn create(sink: W, scenario: &Scenario, seed: u64) -> Result<Self, LogError> {
        Self::new(Some(sink), None, scenario, seed)
    }

    /// Starts a log into an MCAP file (`mcap`), a live WebSocket server (`live`; it waits for
    /// a client first if told to), or both. With neither, samples are only counted.
    pub fn new(
        mcap: Option<W>,
        live: Option<&LiveOptions>,
        scenario: &Scenario,
        seed: u64,
    ) -> Result<Self, LogError> {
        Self::with_chunks(mcap, live, scenario, seed, Chunks::BySize)
    }

    /// [`McapLog::new`] whose chunks close as `chunks` says.
    pub fn with_chunks(
        mcap: Option<W>,
        live: Option<&LiveOptions>,
        scenario: &Scenario,
        seed: u64,
        chunks: Chunks,
    ) -> Result<Self, LogError> {
        let ctx = Context::new();
        let failed = Arc::new(OnceLock::new());
        let mcap = match mcap {
            Some(sink) => Some(open_mcap(
                &ctx,
                sink,
                Arc::clone(&failed),
                scenario,
                seed,
                chunks,
            )?),
            None => None,
        };
        let tf = channel(&ctx, "/tf");
        let scene = channel(&ctx, "/scene");
        let edges = channel(&ctx, "/formation/edges");
        let formation = channel(&ctx, "/formation/summary");
        let safety = scenario
            .safety
            .is_some()
            .then(|| channel(&ctx, SAFETY_CHANNEL.0));
        let robots = RobotChannels::of(&ctx, scenario);
        let static_scene = scene::static_scene(scenario);
        let mut buf = Vec::with_capacity(1 << 16);
        scene.log(&mut buf, &static_scene, 0);
        let live = match live {
            Some(options) => Some(Live::start(&ctx, options, scenario)?),
            None => None,
        };
        let log = Self {
            mcap,
            failed,
            live,
            _context: ctx,
            tf,
            scene,
            edges,
            formation,
            safety,
            buf,
            robots,
            closest: Closest::default(),
            edge_defs: scenario.edges.clone(),
            truths: Vec::new(),
            names: scenario.names.clone(),
            parents: scenario.edges.iter().map(|e| e.parent()).collect(),
            transforms: scene::transforms(scenario),
            edge_msgs: edge_messages(scenario),
            static_scene,
            previous: Vec::new(),
            count: 0,
            scene_stride: scene_stride(scenario.period_secs, scenario.robots()),
            flush_stride: flush_stride(scenario.period_secs),
        };
        log.check()?;
        Ok(log)
    }

    /// A channel of its own on this log (to both sinks), e.g. a real-time loop's timing.
    pub fn channel<T: Encode>(&self, topic: &str) -> Extra<T> {
        Extra(channel(&self._context, topic))
    }

    /// Logs `message` on `channel` at time `t` (s).
    pub fn log<T: Encode>(&mut self, channel: &Extra<T>, message: &T, t: f64) {
        channel.0.log(&mut self.buf, message, nanos(t));
    }

    /// The live server, if the log has one.
    pub fn live(&self) -> Option<&Live> {
        self.live.as_ref()
    }

    fn check(&self) -> Result<(), LogError> {
        match self.failed.get() {
            Some(e) => Err(out(e)),
            None => Ok(()),
        }
    }

    /// Writes one sample on every channel (the caller paces a live view, [`Live::pace`]).
    pub fn write(&mut self, sample: &Sample<'_>) -> Result<(), LogError> {
        let t = sample.t;
        if let Some(live) = &self.live {
            for sink in live.new_scene_subscribers() {
                self.scene
                    .log_to(&mut self.buf, &self.static_scene, nanos(t), Some(sink));
            }
        }
        let parent_pose = |i: usize| {
            self.parents
                .get(i)
                .and_then(|&p| sample.truth.get(p))
                .copied()
                .unwrap_or_default()
        };
        let desired: Vec<lf_core::Pose<f64>> = sample
            .edges
            .iter()
            .enumerate()
            .map(|(i, e)| desired_pose(&parent_pose(i), &e.reference.eta))
            .collect();
        // The robots, the leader's reference, then every follower's desired pose.
        let poses = sample
            .truth
            .iter()
            .chain(std::iter::once(&sample.target))
            .chain(&desired);
        for (tf, pose) in self.transforms.transforms.iter_mut().zip(poses) {
            scene::set_transform(tf, t, pose);
        }
        self.tf.log(&mut self.buf, &self.transforms, nanos(t));
        // The scene at most every [`scene_stride`] samples: at 1 ms it would be 20 times the
        // data for nothing a viewer can see.
        if self.count.is_multiple_of(self.scene_stride) {
            self.write_scene(sample, &desired);
        }
        self.count += 1;
        let mut truths = std::mem::take(&mut self.truths);
        true_errors(&self.edge_defs, sample, &mut truths);
        self.write_formation(sample, &truths);
        self.write_safety(sample);
        let ns = nanos(t);
        for (i, ch) in self.robots.iter().enumerate() {
            let (Some(pose), Some(measured), Some(u)) = (
                sample.truth.get(i),
                sample.measured.get(i),
                sample.commands.get(i),
            ) else {
                break;
            };
            ch.command.log(&mut self.buf, &twist(&u.twist), ns);
            ch.wheels.log(
                &mut self.buf,
                &Wheels {
                    speeds: u.wheels,
                    saturated: u.acted,
                },
                ns,
            );
            ch.truth.log(&mut self.buf, &pose2d(pose), ns);
            ch.measured.log(&mut self.buf, &pose2d(measured), ns);
            if let Some(target) = &ch.target {
                target.log(&mut self.buf, &pose2d(&sample.target), ns);
            }
            if let (Some((formation, desired_ch)), Some(edge)) = (
                &ch.follower,
                i.checked_sub(1).and_then(|e| sample.edges.get(e)),
            ) {
                let truth = truths.get(i - 1).copied().unwrap_or_default();
                formation.log(
                    &mut self.buf,
                    &FollowerFormation {
                        eta: eta(&edge.relative),
                        eta_ref: eta(&edge.reference.eta),
                        error: eta_error(&edge.error),
                        error_true: eta_error(&truth),
                    },
                    ns,
                );
                let d = desired.get(i - 1).copied().unwrap_or_default();
                desired_ch.log(&mut self.buf, &pose2d(&d), ns);
            }
        }
        self.truths = truths;
        if let Some(live) = &self.live {
            live.broadcast_time(ns);
        }
        if self.count.is_multiple_of(self.flush_stride)
            && let Some(mcap) = &self.mcap
        {
            mcap.flush().map_err(out)?;
        }
        self.check()
    }

    fn write_safety(&mut self, sample: &Sample<'_>) {
        let Some(channel) = &self.safety else {
            return;
        };
        let name = |i: u32| self.names.get(i as usize).cloned().unwrap_or_default();
        let s = &sample.safety;
        let message = SafetyActive {
            filtered: s.filtered as u32,
            constraints: s
                .constraints
                .iter()
                .map(|c| {
                    let at = |i: u32| sample.measured.get(i as usize).copied().unwrap_or_default();
                    let (p, q) = (at(c.robot), at(c.neighbour));
                    SafetyConstraint {
                        robot: name(c.robot),
                        neighbour: name(c.neighbour),
                        distance_m: (p.x - q.x).hypot(p.y - q.y),
                    }
                })
                .collect(),
            deadlocks: s.deadlocks as u32,
            keeping_right: s.breaking.iter().map(|&i| name(i)).collect(),
        };
        channel.log(&mut self.buf, &message, nanos(sample.t));
    }

    fn write_formation(&mut self, sample: &Sample<'_>, truths: &[lf_core::Relative<f64>]) {
        let ns = nanos(sample.t);
        let mut worst = (0.0_f64, 0.0_f64, 0.0_f64, 0_usize);
        for (i, ((msg, edge), u)) in self
            .edge_msgs
            .edges
            .iter_mut()
            .zip(sample.edges)
            .zip(sample.commands.iter().skip(1))
            .enumerate()
        {
            let e = edge.error;
            if e.distance.abs() >= worst.0 {
                worst.0 = e.distance.abs();
                worst.3 = i + 1;
            }
            worst.1 = worst.1.max(e.alpha.abs());
            worst.2 = worst.2.max(e.theta_f.abs());
            msg.error = eta_error(&e);
            msg.error_true = eta_error(&truths.get(i).copied().unwrap_or_default());
            msg.command = twist(&u.twist);
            msg.wheels = u.wheels;
            msg.saturated = u.acted;
        }
        self.edges.log(&mut self.buf, &self.edge_msgs, ns);
        let name = |i: usize| self.names.get(i).cloned().unwrap_or_default();
        let (closest_m, a, b) = self
            .closest
            .closest(sample.truth)
            .unwrap_or((f64::NAN, 0, 0));
        self.formation.log(
            &mut self.buf,
            &FormationSummary {
                worst_e_d: worst.0,
                worst_e_alpha: worst.1,
                worst_e_theta: worst.2,
                worst_robot: name(worst.3),
                closest_m,
                closest: [name(a), name(b)],
            },
            ns,
        );
    }

    fn write_scene(&mut self, sample: &Sample<'_>, desired: &[lf_core::Pose<f64>]) {
        let mut update = scene::update(
            sample.t,
            &self.names,
            &self.parents,
            &self.previous,
            sample.truth,
            desired,
        );
        if self.safety.is_some() {
            update.entities.push(scene::safety_lines(
                sample.t,
                sample.safety.constraints,
                sample.truth,
            ));
        }
        self.scene.log(&mut self.buf, &update, nanos(sample.t));
        self.previous.clear();
        self.previous.extend_from_slice(sample.truth);
    }

    /// Writes the run's summary (with why it stopped, if it did) as metadata and finishes the
    /// file: summary section and footer, so that readers see a complete log. Returns the
    /// MCAP's sink, if the log had one. A live server stays up until the [`Live`] it returns
    /// is stopped or dropped.
    pub fn finish(self, summary: &Summary) -> Result<(Option<W>, Option<Live>), LogError> {
        let Self {
            mcap, failed, live, ..
        } = self;
        let sink = match mcap {
            Some(handle) => {
                let meta = BTreeMap::from([("json".to_string(), summary.to_json().to_string())]);
                handle.write_metadata("summary", meta).map_err(out)?;
                let written = handle.close().map_err(out)?;
                if let Some(e) = failed.get() {
                    return Err(out(e));
                }
                Some(written.inner)
            }
            None => None,
        };
        Ok((sink, live))
    }
}

/// Writes a finished run as MCAP into `sink`, finishes the file and returns the sink.
pub fn write_mcap<W: Write + Seek + Send + 'static>(sink: W, run: &Run) -> Result<W, LogError> {
    let mut log = McapLog::create(sink, &run.scenario, run.seed)?;
    for sample in run.samples() {
        log.write(&sample)?;
    }
    let (sink, _) = log.finish(&Summary::of(run))?;
    sink.ok_or_else(|| out("no sink"))
}

/// Messages in the log of `samples` samples of `robots` robots at `period_secs`: `/tf`,
/// `/formation/edges`, `/formation/summary` and each robot's plot channel once a sample,
/// `/scene` every [`scene_stride`] samples plus the static scene at `t = 0`; a run with
/// `[safety]` adds one a sample on `/safety/active`.
pub fn expected_message_count(samples: usize, period_secs: f64, robots: usize) -> usize {
    let plotted = robots.min(PLOT_CHANNEL_ROBOTS);
    let plot_channels = 6 * plotted - usize::from(plotted > 0);
    samples * (3 + plot_channels) + samples.div_ceil(scene_stride(period_secs, robots)) + 1
}
