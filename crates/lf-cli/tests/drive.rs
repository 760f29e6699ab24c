//! `lf drive` against `lf plant`, both as real processes in wall-clock time on loopback: the
//! formation held as `lf run` holds it, each safe stop asserted from the bytes the emulated
//! servos received and the exit code, and the log replayed bit for bit. Every wait is bounded.

use lf_drive::vicon;
use lf_dynamixel::parse_packet;
use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const LF: &str = env!("CARGO_BIN_EXE_lf");

fn pair() -> String {
    format!("{}/tests/data/drive_pair.toml", env!("CARGO_MANIFEST_DIR"))
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lf-drive-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

mod common;
use common::free_udp_port as free_port;

/// A running `lf plant`: its buses by robot.
struct Plant {
    child: Child,
    buses: Vec<(String, String)>,
    /// The rest of its output (its true errors), read as it comes.
    rest: Option<std::thread::JoinHandle<String>>,
}

impl Plant {
    fn start(scenario: &str, vicon_to: u16, extra: &[&str]) -> Self {
        let mut child = Command::new(LF)
            .args([
                "plant",
                scenario,
                "--vicon-to",
                &format!("127.0.0.1:{vicon_to}"),
            ])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let mut buses = Vec::new();
        let mut line = String::new();
        while out.read_line(&mut line).unwrap() > 0 {
            let words: Vec<&str> = line.split_whitespace().collect();
            match words.as_slice() {
                ["bus", robot, path] => buses.push((robot.to_string(), path.to_string())),
                ["vicon", _] => break,
                _ => {}
            }
            line.clear();
        }
        let rest = std::thread::spawn(move || {
            let mut all = String::new();
            let _ = std::io::Read::read_to_string(&mut out, &mut all);
            all
        });
        Self {
            child,
            buses,
            rest: Some(rest),
        }
    }

    /// The path of `robot`'s bus.
    fn bus_of(&self, robot: &str) -> String {
        self.buses
            .iter()
            .find(|(r, _)| r == robot)
            .map(|(_, p)| p.clone())
            .unwrap()
    }

    /// Ends it with SIGINT (as a user would): whether it exited 0, and the rest of its output.
    fn stop(mut self) -> (bool, String) {
        signal(self.child.id(), "-INT");
        let ok = self.child.wait().unwrap().success();
        let rest = self
            .rest
            .take()
            .map(|t| t.join().unwrap())
            .unwrap_or_default();
        (ok, rest)
    }

    fn bus_flags(&self) -> Vec<String> {
        self.buses
            .iter()
            .flat_map(|(r, p)| ["--bus".to_string(), format!("{r}={p}")])
            .collect()
    }
}

impl Drop for Plant {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn signal(pid: u32, sig: &str) {
    Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .unwrap();
}

fn drive(scenario: &str, vicon: u16, buses: &[String], extra: &[&str]) -> Command {
    let mut c = Command::new(LF);
    c.args(["drive", scenario, "--vicon", &format!("127.0.0.1:{vicon}")])
        .args(buses)
        .args(extra);
    c
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// The instruction packets a bus received: `(instruction, params)` of those to the
/// broadcast ID or any servo.
fn packets(capture: &Path) -> Vec<(u8, u8, Vec<u8>)> {
    let bytes = std::fs::read(capture).unwrap_or_default();
    let mut at = 0;
    let mut out = Vec::new();
    while let Ok((p, used)) = parse_packet(&bytes[at..]) {
        out.push((p.id, p.code, p.params.to_vec()));
        at += used;
    }
    out
}

/// The Moving Speed registers of every SYNC WRITE of Moving Speed, in order.
fn speeds(capture: &Path) -> Vec<Vec<u16>> {
    packets(capture)
        .into_iter()
        .filter(|(id, code, params)| *id == 0xFE && *code == 0x83 && params.first() == Some(&32))
        .map(|(_, _, p)| {
            p[2..]
                .chunks_exact(3)
                .map(|c| u16::from_le_bytes([c[1], c[2]]))
                .collect()
        })
        .collect()
}

/// Whether the last packets a bus received stop its servos: a zero-speed SYNC WRITE, then
/// Torque Enable 0 for every servo.
fn parked(capture: &Path) -> bool {
    let all = packets(capture);
    let last_speed = speeds(capture).last().cloned();
    let torque_off = all.last().is_some_and(|(id, code, p)| {
        *id == 0xFE
            && *code == 0x83
            && p.first() == Some(&24)
            && p[2..].chunks_exact(2).all(|c| c[1] == 0)
    });
    last_speed == Some(vec![0, 0, 0, 0]) && torque_off
}

/// [`parked`], given the plant up to 5 s to write what its bus received: it captures the
/// bytes as it reads them, so the last packets can land after the drive has exited.
fn parked_soon(capture: &Path) -> bool {
    let until = std::time::Instant::now() + Duration::from_secs(5);
    while !parked(capture) {
        if std::time::Instant::now() > until {
            return false;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    true
}

/// A `Duration` as `{:?}` prints it (`61.2ms`, `1.5s`, `800µs`), in seconds.
fn debug_secs(text: &str) -> Option<f64> {
    let split = text.find(|c: char| !(c.is_ascii_digit() || c == '.'))?;
    let (value, unit) = text.split_at(split);
    let scale = match unit {
        "s" => 1.0,
        "ms" => 1e-3,
        "µs" => 1e-6,
        "ns" => 1e-9,
        _ => return None,
    };
    value.parse::<f64>().ok().map(|v| v * scale)
}

fn number(line: &str, key: &str) -> f64 {
    line.split_whitespace()
        .find_map(|w| w.strip_prefix(&format!("{key}=")))
        .and_then(|v| v.parse().ok())
        .unwrap_or(f64::NAN)
}

/// The summary's line of what the Vicon receiver counted.
fn vicon_line(stdout: &str) -> &str {
    stdout
        .lines()
        .find(|l| l.starts_with("vicon ") && l.contains("datagrams"))
        .unwrap()
}

/// Sample `frame` of the pair as Tracker sends it, the robots where they start but the leader
/// at `leader_x`.
fn datagram(frame: u32, leader_x: f64) -> Vec<u8> {
    let mut d = Vec::new();
    vicon::encode(
        &mut d,
        frame,
        [
            ("leader", leader_x, -0.027, -0.3909),
            ("follower", 0.349, -0.297, -0.7115),
        ]
        .into_iter(),
    );
    d
}

/// A fake Tracker: sends frames of the pair at 100 Hz to `port` until `until` (frames
/// numbered from `first`), the robots where they start.
fn track(port: u16, first: u32, until: Duration) {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    let start = Instant::now();
    let mut f = first;
    while start.elapsed() < until {
        let _ = s.send_to(&datagram(f, 0.46), ("127.0.0.1", port));
        f += 1;
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn software_in_the_loop_holds_the_formation_as_lf_run_does_and_replays_bit_for_bit() {
    let d = dir("sil");
    let port = free_port();
    let plant = Plant::start(
        &pair(),
        port,
        &["--no-noise", "--capture", d.to_str().unwrap()],
    );
    let mcap = d.join("drive.mcap");
    let bag = d.join("bag");
    let _ = std::fs::remove_dir_all(&bag);
    let out = drive(
        &pair(),
        port,
        &plant.bus_flags(),
        &[
            "--mcap",
            mcap.to_str().unwrap(),
            "--ros2-bag",
            bag.to_str().unwrap(),
        ],
    )
    .output()
    .unwrap();
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{stdout}{stderr}");
    // Without --vicon-from, once: anyone who can reach the port steers the robots.
    assert_eq!(
        stderr
            .matches("datagrams from any sender on this port are taken as poses")
            .count(),
        1,
        "{stderr}"
    );
    let (stopped, _) = plant.stop();
    assert!(stopped);
    let timing = stdout.lines().find(|l| l.starts_with("timing: ")).unwrap();
    let ticks = number(timing, "ticks");
    // 12 s at 20 ms is 601 ticks; a loaded machine skips some (each miss skips at least one).
    assert!((450.0..=601.0).contains(&ticks), "{timing}");
    assert!(
        number(timing, "missed") >= 0.0,
        "the misses are reported: {timing}"
    );
    assert_eq!(number(timing, "stale_stops"), 0.0, "{timing}");
    assert!(number(timing, "latency_p50_us") > 0.0, "{timing}");
    // Both buses were commanded each tick the law ran, then parked.
    for robot in ["leader", "follower"] {
        let s = speeds(&d.join(format!("{robot}.bin")));
        assert!(
            s.len() as f64 >= ticks,
            "{robot}: {} speed packets",
            s.len()
        );
        assert!(
            parked_soon(&d.join(format!("{robot}.bin"))),
            "{robot} not parked"
        );
    }
    // Replay: the same controller on the logged poses gives the logged commands and bytes.
    let replay = Command::new(LF)
        .args(["replay", mcap.to_str().unwrap()])
        .output()
        .unwrap();
    let (r, re) = text(&replay);
    assert_eq!(replay.status.code(), Some(0), "{r}{re}");
    assert!(r.contains("max_twist_diff=0e0 max_register_diff=0"), "{r}");
    assert_eq!(number(&r.replace("replay: ", ""), "ticks"), ticks, "{r}");
    the_bag_is_the_logs(&mcap, &bag, 0.02);
}

/// The drive's ROS 2 bag holds, at every tick the law ran, each robot's measured pose and
/// command as the log's `/drive/control` has them, stamped with wall time `k T` apart.
fn the_bag_is_the_logs(mcap: &Path, bag: &Path, period_secs: f64) {
    use lf_ros2::msg::{PoseStamped, TwistStamped};
    use prost::Message as _;
    let log = std::fs::read(mcap).unwrap();
    let controls: Vec<lf_foxglove::DriveControl> = mcap::MessageStream::new(&log)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/drive/control")
        .map(|m| lf_foxglove::DriveControl::decode(&*m.data).unwrap())
        .collect();
    let bytes = std::fs::read(bag.join("bag_0.mcap")).unwrap();
    let mut poses: Vec<Vec<PoseStamped>> = vec![Vec::new(); 2];
    let mut commands: Vec<Vec<(u64, TwistStamped)>> = vec![Vec::new(); 2];
    for m in mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
    {
        let robot = ["leader", "follower"]
            .iter()
            .position(|r| m.channel.topic.starts_with(&format!("/{r}/")));
        match (robot, m.channel.topic.rsplit('/').next()) {
            (Some(i), Some("pose")) => poses[i].push(lf_ros2::cdr::decode(&m.data).unwrap()),
            (Some(i), Some("cmd_vel")) => {
                commands[i].push((m.log_time, lf_ros2::cdr::decode(&m.data).unwrap()))
            }
            _ => assert_eq!(m.channel.topic, "/tf"),
        }
    }
    for i in 0..2 {
        assert_eq!(commands[i].len(), controls.len());
        assert_eq!(poses[i].len(), controls.len());
        for ((c, (t, u)), p) in controls.iter().zip(&commands[i]).zip(&poses[i]) {
            let tw = &u.twist;
            assert_eq!(
                [tw.linear.x, tw.linear.y, tw.angular.z],
                c.commands[3 * i..3 * i + 3]
            );
            assert_eq!(
                [p.pose.position.x, p.pose.position.y],
                c.measured[3 * i..3 * i + 2]
            );
            let (sec, nanos) = (u.header.stamp.sec, u.header.stamp.nanosec);
            assert_eq!(
                u64::try_from(sec).unwrap() * 1_000_000_000 + u64::from(nanos),
                *t
            );
        }
        // Wall time (after 2020), tick k at k T after the first.
        let (first, last) = (&commands[i][0], commands[i].last().unwrap());
        assert!(first.0 > 1_577_836_800_000_000_000, "{}", first.0);
        let (k0, k1) = (controls[0].k, controls.last().unwrap().k);
        let span = (k1 - k0) as f64 * period_secs * 1e9;
        assert!(
            ((last.0 - first.0) as f64 - span).abs() < 1e3,
            "{} vs {span}",
            last.0 - first.0
        );
    }
}

#[test]
fn the_plants_true_errors_match_lf_run_within_the_derived_tolerances() {
    let port = free_port();
    let plant = Plant::start(&pair(), port, &["--no-noise"]);
    let out = drive(&pair(), port, &plant.bus_flags(), &[])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{:?}", text(&out));
    let (stopped, rest) = plant.stop();
    assert!(stopped);
    let plant = rest
        .lines()
        .find(|l| l.starts_with("true error follower -> leader"))
        .unwrap()
        .to_string();
    let run = Command::new(LF)
        .args(["run", &pair(), "--no-noise", "--no-mcap"])
        .output()
        .unwrap();
    let run = String::from_utf8_lossy(&run.stdout).into_owned();
    let fin = run.lines().find(|l| l.starts_with("final error")).unwrap();
    let value = |key: &str| {
        fin.split(&format!("{key} = "))
            .nth(1)
            .and_then(|v| v.split_whitespace().next())
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap()
    };
    // Tolerances, from what differs between the emulated lab and the simulator:
    // - wheel quantization: half a Moving Speed step, 470 rev/min / 1023 / 2 = 0.024 rad/s a
    //   wheel, is r · 0.024 = 0.66 mm/s of body speed and 0.0275 · 0.024 / (L + l) =
    //   4.4 mrad/s of turn, which the law holds at e = velocity error / k (k = 1/s): ≤ 0.7 mm
    //   and ≤ 4.4 mrad;
    // - pose age: the law sees poses up to a Vicon period (10 ms) plus transport old; the
    //   rigid pair turning at ω = 2π/20 s lags 0.314 · 0.012 = 3.8 mrad in α, none in d;
    // - the end: the plant's last frame is up to a Vicon period after the drive's last tick.
    // So 3 mm in e_d (4× 0.7 mm) and 20 mrad in the angles (2.4× 8.2 mrad).
    for (key, tol) in [("e_d", 0.003), ("e_alpha", 0.02), ("e_theta", 0.02)] {
        let got = number(&plant, key);
        let want = value(key);
        assert!(
            (got - want).abs() <= tol,
            "{key}: plant {got}, lf run {want} ({plant})"
        );
    }
}

#[test]
fn stale_motion_capture_stops_every_robot_and_ends_the_run() {
    let d = dir("stale");
    let (port, nobody) = (free_port(), free_port());
    // The plant sends its frames elsewhere: this test is the Tracker, and stops after 1 s.
    let plant = Plant::start(&pair(), nobody, &["--capture", d.to_str().unwrap()]);
    let tracker = std::thread::spawn(move || track(port, 1, Duration::from_millis(1000)));
    let out = drive(
        &pair(),
        port,
        &plant.bus_flags(),
        &["--stale-exit", "1", "--stale", "0.05"],
    )
    .output()
    .unwrap();
    tracker.join().unwrap();
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(1), "{stdout}{stderr}");
    assert!(stderr.contains("lf: stale motion capture:"), "{stderr}");
    // The age it gives is what stopped the robots: past --stale at the first stale tick.
    let age = stderr
        .split("the newest frame was ")
        .nth(1)
        .and_then(|rest| rest.split(" old at the first stale tick").next())
        .and_then(debug_secs)
        .unwrap_or_else(|| panic!("no age in {stderr}"));
    assert!((0.05..1.0).contains(&age), "{age} s: {stderr}");
    let timing = stdout.lines().find(|l| l.starts_with("timing: ")).unwrap();
    assert_eq!(number(timing, "stale_stops"), 1.0, "{timing}");
    // The wheels were commanded while frames came, then held at zero: every packet after the
    // first zero one is zero (held), and the bus is parked at the end.
    for robot in ["leader", "follower"] {
        let cap = d.join(format!("{robot}.bin"));
        let s = speeds(&cap);
        let first_zero = s.iter().position(|r| r == &vec![0, 0, 0, 0]).unwrap();
        assert!(first_zero > 10, "{robot}: commanded before the stop");
        assert!(
            s[first_zero..].iter().all(|r| r == &vec![0, 0, 0, 0]),
            "{robot}: not held"
        );
        // Held for about stale-exit (1 s = 50 ticks) after the stale threshold (0.06 s).
        assert!(
            s.len() - first_zero >= 45,
            "{robot}: held {} ticks",
            s.len() - first_zero
        );
        assert!(parked_soon(&cap));
    }
}

#[test]
fn with_resume_the_run_goes_on_when_fresh_frames_return() {
    let d = dir("resume");
    let (port, nobody) = (free_port(), free_port());
    let plant = Plant::start(&pair(), nobody, &["--capture", d.to_str().unwrap()]);
    let tracker = std::thread::spawn(move || {
        track(port, 1, Duration::from_millis(800));
        std::thread::sleep(Duration::from_millis(500));
        track(port, 200, Duration::from_millis(1500));
    });
    let out = drive(
        &pair(),
        port,
        &plant.bus_flags(),
        &["--resume", "--duration", "2.5", "--stale-exit", "2"],
    )
    .output()
    .unwrap();
    tracker.join().unwrap();
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{stdout}{stderr}");
    let timing = stdout.lines().find(|l| l.starts_with("timing: ")).unwrap();
    assert_eq!(number(timing, "stale_stops"), 1.0, "{timing}");
    let s = speeds(&d.join("follower.bin"));
    let zero = vec![0, 0, 0, 0];
    let first_zero = s.iter().position(|r| r == &zero).unwrap();
    assert!(
        s[first_zero..].iter().any(|r| r != &zero),
        "commanded again after the stop"
    );
}

#[test]
fn killed_outright_the_drive_leaves_a_log_that_reads_up_to_its_last_chunk() {
    // SIGKILL, 12 s in: no handler runs, no summary is written. The log closes a chunk every
    // 10 s of run time, so the first 10 s (500 ticks at 20 ms, fewer on a loaded machine,
    // whose misses skip ticks) read back whole.
    let d = dir("kill9");
    let port = free_port();
    let plant = Plant::start(&pair(), port, &[]);
    let mcap = d.join("killed.mcap");
    let child = drive(
        &pair(),
        port,
        &plant.bus_flags(),
        &["--mcap", mcap.to_str().unwrap(), "--duration", "30"],
    )
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    std::thread::sleep(Duration::from_millis(12_000));
    signal(child.id(), "-KILL");
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), None, "killed by a signal");
    let bytes = std::fs::read(&mcap).unwrap();
    let mut ticks = Vec::new();
    let mut cut = false;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        match m {
            Ok(m) if m.channel.topic == "/drive/timing" => ticks.push(m.log_time),
            Ok(_) => {}
            Err(_) => {
                cut = true;
                break;
            }
        }
    }
    assert!(
        cut || mcap::Summary::read(&bytes).unwrap().is_none(),
        "the log was cut"
    );
    // The ticks up to the first chunk's end, in order.
    assert!(ticks.len() >= 300, "{} ticks read back", ticks.len());
    assert!(ticks.windows(2).all(|w| w[0] < w[1]));
    assert!(
        *ticks.last().unwrap() >= 9_000_000_000,
        "{:?}",
        ticks.last()
    );
}

fn interrupted_by(sig: &str, code: i32) {
    let d = dir(&format!("signal{code}"));
    let port = free_port();
    let plant = Plant::start(&pair(), port, &["--capture", d.to_str().unwrap()]);
    let child = drive(&pair(), port, &plant.bus_flags(), &[])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    signal(child.id(), sig);
    let out = child.wait_with_output().unwrap();
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(code), "{stdout}{stderr}");
    assert!(
        stdout.lines().any(|l| l.starts_with("timing: ")),
        "the summary is printed"
    );
    for robot in ["leader", "follower"] {
        let cap = d.join(format!("{robot}.bin"));
        assert!(
            speeds(&cap).iter().any(|r| r != &vec![0, 0, 0, 0]),
            "{robot} was driven"
        );
        assert!(
            parked_soon(&cap),
            "{robot}: zero speed and torque off at the end"
        );
    }
}

#[test]
fn sigint_parks_every_robot_and_exits_130() {
    interrupted_by("-INT", 130);
}

#[test]
fn sigterm_parks_every_robot_and_exits_143() {
    interrupted_by("-TERM", 143);
}

#[test]
fn a_link_that_fails_stops_the_others_and_names_robot_and_port() {
    let d = dir("cut");
    let port = free_port();
    let plant = Plant::start(
        &pair(),
        port,
        &["--capture", d.to_str().unwrap(), "--cut", "follower=1.0"],
    );
    let follower_port = plant.bus_of("follower");
    let out = drive(&pair(), port, &plant.bus_flags(), &[])
        .output()
        .unwrap();
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(1), "{stdout}{stderr}");
    assert!(
        stderr.contains(&format!(
            "lf: robot 'follower': its link {follower_port} failed"
        )),
        "{stderr}"
    );
    assert!(parked_soon(&d.join("leader.bin")), "the leader is parked");
}

#[test]
fn a_servo_that_does_not_answer_refuses_the_start_before_any_wheel_turns() {
    let d = dir("missing");
    let port = free_port();
    let plant = Plant::start(
        &pair(),
        port,
        &["--capture", d.to_str().unwrap(), "--missing", "follower:3"],
    );
    let follower_port = plant.bus_of("follower");
    let out = drive(&pair(), port, &plant.bus_flags(), &[])
        .output()
        .unwrap();
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(1), "{stdout}{stderr}");
    assert!(
        stderr.contains(&format!(
            "lf: robot 'follower' on {follower_port}: servo ID 3 does not answer PING"
        )),
        "{stderr}"
    );
    for robot in ["leader", "follower"] {
        assert!(
            speeds(&d.join(format!("{robot}.bin"))).is_empty(),
            "{robot}: a wheel was commanded"
        );
    }
}

#[test]
fn malformed_and_old_datagrams_are_counted_and_dropped_whole() {
    let (port, nobody) = (free_port(), free_port());
    let plant = Plant::start(&pair(), nobody, &[]);
    let sender = std::thread::spawn(move || {
        let s = UdpSocket::bind("127.0.0.1:0").unwrap();
        let send = |d: &[u8]| {
            let _ = s.send_to(d, ("127.0.0.1", port));
        };
        let good = |f: u32| datagram(f, 0.46);
        let start = Instant::now();
        let mut f = 10;
        while start.elapsed() < Duration::from_millis(1500) {
            send(&good(f));
            if f == 20 {
                send(&good(f)[..40]); // short
                let mut wrong = good(f + 1);
                wrong[6] = 70; // an object of 70 bytes
                send(&wrong);
                let mut nan = good(f + 1);
                let x = 5 + 75 + 3 + vicon::NAME_LEN;
                nan[x..x + 8].copy_from_slice(&f64::NAN.to_le_bytes());
                send(&nan);
                let mut stranger = Vec::new();
                vicon::encode(
                    &mut stranger,
                    f + 1,
                    [("leader", 0.0, 0.0, 0.0), ("wand", 0.0, 0.0, 0.0)].into_iter(),
                );
                send(&stranger);
                send(&good(5)); // older than the newest used
            }
            f += 1;
            std::thread::sleep(Duration::from_millis(10));
        }
    });
    let out = drive(&pair(), port, &plant.bus_flags(), &["--duration", "1.0"])
        .output()
        .unwrap();
    sender.join().unwrap();
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{stdout}{stderr}");
    let counts = vicon_line(&stdout);
    assert!(
        counts.contains("dropped: 4 malformed, 0 from other sources, 1 old"),
        "{counts}"
    );
}

/// The leader's x the law was given at every tick it ran, from a drive's log.
fn logged_leader_x(mcap: &std::path::Path) -> Vec<f64> {
    use prost::Message as _;
    let log = std::fs::read(mcap).unwrap();
    mcap::MessageStream::new(&log)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/drive/control")
        .map(|m| {
            lf_foxglove::DriveControl::decode(&*m.data)
                .unwrap()
                .measured[0]
        })
        .collect()
}

/// A 1-s drive of the pair while Tracker's stream runs from frame 20,000 on, 100 a second,
/// the leader at x = 0.46, and after each frame `f` the datagram `stray(f)` if any; returns
/// the summary's Vicon line and the leader's x at every tick the law ran (from the log).
fn drive_beside_a_stray(
    name: &str,
    first: Option<Vec<u8>>,
    stray: fn(u32) -> Option<Vec<u8>>,
) -> (String, Vec<f64>) {
    let (port, nobody) = (free_port(), free_port());
    let plant = Plant::start(&pair(), nobody, &[]);
    let mcap = dir(name).join(format!("{name}.mcap"));
    let sender = std::thread::spawn(move || {
        let s = UdpSocket::bind("127.0.0.1:0").unwrap();
        // The drive binds its port first, then brings up the bus and waits up to its
        // `--stale-exit` (2 s) for a frame: `first` is sent once the port is bound (a lost
        // one would fail the test, which counts its effect), before Tracker's first.
        if let Some(d) = first {
            wait_bound(port);
            let _ = s.send_to(&d, ("127.0.0.1", port));
        }
        let start = Instant::now();
        let mut f = 20_000;
        while start.elapsed() < Duration::from_millis(1500) {
            let _ = s.send_to(&datagram(f, 0.46), ("127.0.0.1", port));
            if let Some(d) = stray(f) {
                let _ = s.send_to(&d, ("127.0.0.1", port));
            }
            f += 1;
            std::thread::sleep(Duration::from_millis(10));
        }
    });
    let out = drive(
        &pair(),
        port,
        &plant.bus_flags(),
        &["--duration", "1.0", "--mcap", mcap.to_str().unwrap()],
    )
    .output()
    .unwrap();
    sender.join().unwrap();
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{stdout}{stderr}");
    let leader_x = logged_leader_x(&mcap);
    assert!(leader_x.len() > 10, "{} ticks the law ran", leader_x.len());
    (vicon_line(&stdout).to_string(), leader_x)
}

/// Waits (up to 5 s) until a process has bound UDP `port` on loopback: until then a datagram
/// to it comes back as "port unreachable", which a connected socket reports on its next send.
/// The probes are one byte each, which the receiver drops as malformed.
fn wait_bound(port: u16) {
    let probe = UdpSocket::bind("127.0.0.1:0").unwrap();
    probe.connect(("127.0.0.1", port)).unwrap();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(5) {
        let _ = probe.send(&[0]);
        std::thread::sleep(Duration::from_millis(20));
        if probe.send(&[0]).is_ok() {
            return;
        }
    }
    panic!("nothing bound UDP port {port} within 5 s");
}

/// The poses too far from their robot's last, from the summary's `vicon` line `counts`.
fn too_far(counts: &str) -> u64 {
    counts
        .split(", ")
        .find_map(|p| p.strip_suffix(" poses too far from their robot's last; 0 Tracker restarts"))
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

#[test]
fn a_stray_old_frame_sent_again_and_again_never_reaches_the_law() {
    // After each of Tracker's frames, the same stray datagram of frame 7 with the leader 5 m
    // away: a jump back that never makes a restart.
    let (counts, leader_x) = drive_beside_a_stray("stray", None, |_| Some(datagram(7, 5.0)));
    assert!(counts.ends_with("; 0 Tracker restarts"), "{counts}");
    assert!(leader_x.iter().all(|&x| x == 0.46), "{leader_x:?}");
}

#[test]
fn a_stray_next_frame_with_the_leader_metres_off_never_reaches_the_law() {
    // From Tracker's 21st frame, right after each of its frames a stray datagram of the next
    // frame's number with the leader 5 m away: newer than the newest used, so only the
    // leader's motion limits can tell it is no robot's pose.
    let (counts, leader_x) = drive_beside_a_stray("teleport", None, |f| {
        (f >= 20_020).then(|| datagram(f + 1, 5.0))
    });
    let far = too_far(&counts);
    // One a frame: ~100 in the drive's second.
    assert!(far >= 50, "{counts}");
    assert!(leader_x.iter().all(|&x| x == 0.46), "{leader_x:?}");
}

#[test]
fn a_stray_frame_before_tracker_s_first_never_reaches_the_law() {
    // Before Tracker's first frame, one stray datagram numbered a few frames ahead with the
    // leader 5 m away: its poses are held as the robots' first, not used; Tracker's frames up
    // to its number are old, the next replaces the leader's stray pose, and the one after
    // agrees with it: the first frame the law gets is Tracker's.
    let (counts, leader_x) = drive_beside_a_stray("first", Some(datagram(20_005, 5.0)), |_| None);
    let far = too_far(&counts);
    assert!(far >= 1, "{counts}");
    assert!(leader_x.iter().all(|&x| x == 0.46), "{leader_x:?}");
}

#[test]
fn datagrams_from_another_source_are_dropped_with_vicon_from() {
    let (port, nobody) = (free_port(), free_port());
    let plant = Plant::start(&pair(), nobody, &[]);
    let tracker = std::thread::spawn(move || track(port, 1, Duration::from_millis(1500)));
    // Frames come from 127.0.0.1; only 127.0.0.2 is accepted: no frame is ever used.
    let out = drive(
        &pair(),
        port,
        &plant.bus_flags(),
        &["--vicon-from", "127.0.0.2", "--stale-exit", "0.5"],
    )
    .output()
    .unwrap();
    tracker.join().unwrap();
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(1), "{stdout}{stderr}");
    assert!(
        stderr.contains("no complete motion-capture frame"),
        "{stderr}"
    );
    let counts = vicon_line(&stdout);
    assert!(!counts.contains(" 0 from other sources"), "{counts}");
}

#[test]
fn the_laws_too_close_stop_parks_every_robot_and_exits_1() {
    let d = dir("close");
    let scenario = format!("{}/tests/data/drive_close.toml", env!("CARGO_MANIFEST_DIR"));
    let port = free_port();
    let csv = d.join("plant.csv");
    let plant = Plant::start(
        &scenario,
        port,
        &[
            "--no-noise",
            "--capture",
            d.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
            "--duration",
            "20",
        ],
    );
    let out = drive(&scenario, port, &plant.bus_flags(), &[])
        .output()
        .unwrap();
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(1), "{stdout}{stderr}");
    assert!(
        stderr.contains("closer than")
            && stderr.contains("every robot sent zero speed and torque off"),
        "{stderr}"
    );
    for robot in ["leader", "follower"] {
        assert!(
            parked_soon(&d.join(format!("{robot}.bin"))),
            "{robot} parked"
        );
    }
    // The plant's CSV holds the true poses, a row per robot and Vicon frame: the follower
    // came closer to the leader than where it started (0.16 m) before the stop.
    assert!(plant.stop().0);
    let rows = std::fs::read_to_string(&csv).unwrap();
    let mut lines = rows.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,robot,follows,x,y,theta,d,alpha,e_d,e_alpha,e_theta,vx,vy,w"
    );
    let closest = lines
        .filter(|l| l.contains(",follower,"))
        .filter_map(|l| l.split(',').nth(6)?.parse::<f64>().ok())
        .fold(f64::INFINITY, f64::min);
    assert!(closest < 0.12, "closest {closest} m");
}

/// `lf drive` on a scenario with `[safety]` runs the simulator's filter (the same Controller):
/// the two followers that cross behind their leader (4.95 cm apart under `lf run
/// --no-safety`, checked here) are kept apart in the emulated lab too. From the true poses
/// the plant integrated (its CSV): never closer than the separation less 2 mm, though the
/// loop sees poses up to a Vicon period plus transport old (at the 0.6 m/s they close at,
/// 7 mm, inside the default margin of 15.6 mm the filter keeps); and the drive's summary has
/// the `safety:` line.
#[test]
fn the_real_time_loop_keeps_the_crossing_robots_apart_with_the_same_filter() {
    let scenario = format!("{}/tests/data/drive_cross.toml", env!("CARGO_MANIFEST_DIR"));
    let bare = Command::new(LF)
        .args(["run", &scenario, "--no-safety", "--no-mcap"])
        .output()
        .unwrap();
    let bare = String::from_utf8_lossy(&bare.stdout).into_owned();
    let line = bare
        .lines()
        .find(|l| l.starts_with("closest approach"))
        .unwrap();
    let touching: f64 = line.split_whitespace().nth(2).unwrap().parse().unwrap();
    assert!(touching < 0.06, "the crossing is real: {line}");

    let d = dir("safety");
    let csv = d.join("plant.csv");
    let port = free_port();
    let plant = Plant::start(
        &scenario,
        port,
        &["--no-noise", "--csv", csv.to_str().unwrap()],
    );
    let out = drive(&scenario, port, &plant.bus_flags(), &[])
        .output()
        .unwrap();
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{stdout}{stderr}");
    let (stopped, _) = plant.stop();
    assert!(stopped);
    assert!(
        stdout.lines().any(|l| l.starts_with("safety: active in ")),
        "{stdout}"
    );
    // The plant's true poses, a row per robot and frame: the two followers' distance per frame.
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut rows = text.lines();
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (t, robot, x, y) = (col("t"), col("robot"), col("x"), col("y"));
    let mut at: std::collections::BTreeMap<String, [Option<[f64; 2]>; 2]> = Default::default();
    for row in rows {
        let f: Vec<&str> = row.split(',').collect();
        let slot = match f[robot] {
            "left" => 0,
            "right" => 1,
            _ => continue,
        };
        at.entry(f[t].to_string()).or_default()[slot] =
            Some([f[x].parse().unwrap(), f[y].parse().unwrap()]);
    }
    let gaps: Vec<f64> = at
        .values()
        .filter_map(|[a, b]| Some((a.as_ref()?, b.as_ref()?)))
        .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
        .collect();
    assert!(gaps.len() > 200, "{} frames", gaps.len());
    let closest = gaps.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        closest >= 0.3 - 0.002,
        "closest approach in the lab {closest}"
    );
    // Not vacuous: they did come to the barrier.
    assert!(closest < 0.34, "they never met: {closest}");
}
