//! The emulated lab in wall-clock time: the robots start at the scenario's initial poses and
//! move by their wheels, integrated every millisecond (exact for the twist held over it, eq. (1));
//! each robot's wheels are its emulated servos' Moving Speed through the model of
//! `WheelServos`, the body twist eq. (14)'s least-squares inverse. Measured poses (the
//! simulator's motion-capture model) go out as Vicon datagrams at a rate.

use crate::bus::Bus;
use lf_clock::Ticks;
use lf_core::{EdgeState, Pose, Saturated, Trajectory, Twist};
use lf_dynamixel::WheelServos;
use lf_sim::{LongCsvWriter, MotionCapture, Sample, Scenario, true_error};
use lf_vicon as vicon;
use std::collections::VecDeque;
use std::fs::File;
use std::io::{self, BufWriter};
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// The physics step.
pub const STEP: Duration = Duration::from_millis(1);

/// How long before the end the worst errors are taken over.
pub const WORST_WINDOW_SECS: f64 = 2.0;

/// What the lab is asked.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantOptions {
    /// Where the Vicon datagrams go.
    pub vicon_to: SocketAddr,
    /// Vicon frames a second.
    pub rate_hz: f64,
    /// The motion capture's noise seed.
    pub seed: u64,
    /// The scenario's motion-capture noise, or the true poses.
    pub noise: bool,
    /// Wall-clock run time; `None` runs until stopped.
    pub duration: Option<Duration>,
    /// The true poses as the long CSV, a row per robot and Vicon frame.
    pub csv: Option<PathBuf>,
    /// A folder where every byte each robot's bus receives is appended to `NAME.bin`.
    pub capture: Option<PathBuf>,
    /// Servos that do not exist: `(robot, servo ID)`.
    pub missing: Vec<(usize, u8)>,
    /// Buses cut (the port gone) after a time: `(robot, after)`.
    pub cut: Vec<(usize, Duration)>,
}

/// One edge's true error at the end and the worst over the last [`WORST_WINDOW_SECS`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeError {
    /// The follower's index.
    pub robot: usize,
    /// `e_true` at the end (m, rad, rad).
    pub last: [f64; 3],
    /// The largest `|e_true|` per component over the window.
    pub worst: [f64; 3],
}

/// The lab, its buses open.
pub struct Plant<'a> {
    scenario: &'a Scenario,
    options: PlantOptions,
    buses: Vec<Option<Bus>>,
    servos: WheelServos<f64>,
    socket: UdpSocket,
    datagram: Vec<u8>,
}

impl<'a> Plant<'a> {
    /// Opens every robot's bus (a pseudo-terminal each) and the Vicon socket.
    pub fn open(scenario: &'a Scenario, options: PlantOptions) -> io::Result<Self> {
        let servos = WheelServos::<f64>::paper();
        let mut buses = Vec::with_capacity(scenario.robots());
        for (i, name) in scenario.names.iter().enumerate() {
            let ids: Vec<u8> = servos
                .ids()
                .into_iter()
                .filter(|id| !options.missing.contains(&(i, *id)))
                .collect();
            let capture = options
                .capture
                .as_ref()
                .map(|d| d.join(format!("{name}.bin")));
            buses.push(Some(Bus::open(&ids, capture.as_deref())?));
        }
        let bind: SocketAddr = if options.vicon_to.is_ipv4() {
            "0.0.0.0:0"
        } else {
            "[::]:0"
        }
        .parse()
        .map_err(io::Error::other)?;
        let socket = UdpSocket::bind(bind)?;
        Ok(Self {
            scenario,
            options,
            buses,
            servos,
            socket,
            datagram: Vec::with_capacity(8 + 75 * scenario.robots()),
        })
    }

    /// Each robot's name and its bus's path.
    pub fn buses(&self) -> Vec<(String, PathBuf)> {
        self.scenario
            .names
            .iter()
            .zip(&self.buses)
            .filter_map(|(n, b)| b.as_ref().map(|b| (n.clone(), b.path().to_path_buf())))
            .collect()
    }

    /// Runs until the duration ends or `stop()`; returns every edge's true errors.
    pub fn run(&mut self, stop: &dyn Fn() -> bool) -> io::Result<Vec<EdgeError>> {
        let o = &self.options;
        let emulation = Emulation {
            rate_hz: o.rate_hz,
            seed: o.seed,
            noise: o.noise,
            duration: o.duration,
            csv: o.csv.clone(),
        };
        let scenario = self.scenario;
        emulate(scenario, &emulation, self, stop)
    }
}

impl Lab for Plant<'_> {
    fn held(&mut self, elapsed: Duration, held: &mut [Saturated<f64>]) {
        for &(robot, after) in &self.options.cut {
            if elapsed >= after
                && let Some(slot) = self.buses.get_mut(robot)
            {
                slot.take();
            }
        }
        let base = *self.scenario.drive.base();
        for (bus, u) in self.buses.iter().zip(held.iter_mut()) {
            let registers = bus
                .as_ref()
                .map_or(vec![0; 4], |b| b.turning(&self.servos.ids()));
            let mut wheels = [0.0; 4];
            for (w, (i, r)) in wheels.iter_mut().zip(registers.iter().enumerate()) {
                *w = self.servos.speed(i, *r);
            }
            let twist: Twist<f64> = base.twist(&wheels);
            *u = Saturated {
                twist,
                wheels,
                scale: 1.0,
                acted: false,
            };
        }
    }

    fn publish(&mut self, frame: u32, measured: &[Pose<f64>]) {
        vicon::encode(
            &mut self.datagram,
            frame,
            // Each body by its motion capture name, as the lab's Tracker names it.
            self.scenario
                .mocap_names
                .iter()
                .zip(measured)
                .map(|(name, p)| (name.as_str(), p.x, p.y, p.theta)),
        );
        let _ = self.socket.send_to(&self.datagram, self.options.vicon_to);
    }
}

/// What moves the emulated robots and what sees them: the serial lab's servos and Vicon
/// ([`Plant`]), or another middleware's (`lf plant --ros2`).
pub trait Lab {
    /// Each robot's twist as its wheels hold it now (`elapsed` since the start), into `held`
    /// (robot index order); held over the next physics step.
    fn held(&mut self, elapsed: Duration, held: &mut [Saturated<f64>]);
    /// Publishes frame `frame` (numbered from 1) of the measured poses.
    fn publish(&mut self, frame: u32, measured: &[Pose<f64>]);
}

/// How a lab runs: its mocap's rate and noise, its duration, its CSV.
#[derive(Debug, Clone, PartialEq)]
pub struct Emulation {
    /// Mocap frames a second.
    pub rate_hz: f64,
    /// The motion capture's noise seed.
    pub seed: u64,
    /// The scenario's motion-capture noise, or the true poses.
    pub noise: bool,
    /// Wall-clock run time; `None` runs until stopped.
    pub duration: Option<Duration>,
    /// The true poses as the long CSV, a row per robot and mocap frame.
    pub csv: Option<PathBuf>,
}

/// Runs `lab` until the duration ends or `stop()`: the robots start at the scenario's initial
/// poses and move by the twists the lab holds, integrated every [`STEP`]; measured poses go
/// out at the rate. Returns every edge's true errors.
pub fn emulate(
    s: &Scenario,
    options: &Emulation,
    lab: &mut dyn Lab,
    stop: &dyn Fn() -> bool,
) -> io::Result<Vec<EdgeError>> {
    let n = s.robots();
    let mut truth = s.starts.clone();
    let mut measured = vec![Pose::default(); n];
    let mut noise = s.noise;
    noise.enabled = options.noise && noise.enabled;
    let mut capture = MotionCapture::new(noise, n, options.seed);
    let mut csv = match &options.csv {
        Some(p) => Some(LongCsvWriter::new(BufWriter::new(File::create(p)?), s)?),
        None => None,
    };
    let mut commands = vec![lf_sim::STILL; n];
    let mut edges = vec![EdgeState::default(); n.saturating_sub(1)];
    let mut window: VecDeque<(f64, Vec<[f64; 3]>)> = VecDeque::new();
    let frame_every = Duration::from_secs_f64(1.0 / options.rate_hz.max(1e-3));
    let clock = Ticks::start(STEP);
    let start = Instant::now();
    let (mut last, mut next_frame, mut frame_number) = (start, start, 1_u32);
    let mut k = 0_u64;
    loop {
        let now = clock.sleep_until(k, stop);
        k = clock.next_after(now);
        let elapsed = now.saturating_duration_since(start);
        if stop() || options.duration.is_some_and(|d| elapsed >= d) {
            break;
        }
        // Integrate the twist held since the last step over the time it was held.
        let dt = now.saturating_duration_since(last).as_secs_f64();
        last = now;
        for (pose, u) in truth.iter_mut().zip(&commands) {
            *pose = pose.advance(&u.twist, dt);
        }
        lab.held(elapsed, &mut commands);
        if now < next_frame {
            continue;
        }
        next_frame += frame_every;
        capture.measure(&truth, &mut measured);
        lab.publish(frame_number, &measured);
        frame_number = frame_number.wrapping_add(1);
        let t = elapsed.as_secs_f64();
        let errors = true_state(s, &truth, &commands, t, &mut edges);
        window.push_back((t, errors));
        while window
            .front()
            .is_some_and(|(t0, _)| t - t0 > WORST_WINDOW_SECS)
        {
            window.pop_front();
        }
        if let Some(w) = csv.as_mut() {
            let frame = Sample {
                t,
                truth: &truth,
                measured: &measured,
                target: s.path.sample(t).pose,
                commands: &commands,
                edges: &edges,
                safety: Default::default(),
            };
            w.write(&frame)?;
        }
    }
    if let Some(w) = csv {
        w.finish()?;
    }
    Ok(worst(&window, n))
}

/// Every edge's state from the true poses (η, η*, `e_true`); returns the errors.
fn true_state(
    s: &Scenario,
    truth: &[Pose<f64>],
    commands: &[Saturated<f64>],
    t: f64,
    edges: &mut [EdgeState<f64>],
) -> Vec<[f64; 3]> {
    let mut out = Vec::with_capacity(edges.len());
    for (i, (edge, state)) in s.edges.iter().zip(edges.iter_mut()).enumerate() {
        let p = edge.parent();
        let (Some(parent), Some(child)) = (truth.get(p), truth.get(i + 1)) else {
            continue;
        };
        let omega = commands.get(p).map_or(0.0, |u| u.twist.omega);
        let e = true_error(edge.formation(), parent, child, omega, t);
        let reference = edge.formation().reference(t, parent.theta, omega);
        state.error = e;
        state.reference = reference;
        state.relative = lf_core::Relative::new(
            e.distance + reference.eta.distance,
            e.alpha + reference.eta.alpha,
            child.theta,
        );
        out.push([e.distance, e.alpha, e.theta_f]);
    }
    out
}

fn worst(window: &VecDeque<(f64, Vec<[f64; 3]>)>, n: usize) -> Vec<EdgeError> {
    (1..n)
        .map(|robot| {
            let mut worst = [0.0_f64; 3];
            for (_, errors) in window {
                if let Some(e) = errors.get(robot - 1) {
                    for (w, v) in worst.iter_mut().zip(e) {
                        *w = w.max(v.abs());
                    }
                }
            }
            let last = window
                .back()
                .and_then(|(_, e)| e.get(robot - 1).copied())
                .unwrap_or([f64::NAN; 3]);
            EdgeError { robot, last, worst }
        })
        .collect()
}
