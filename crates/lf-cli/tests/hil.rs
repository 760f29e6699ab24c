//! Hardware in the loop: `scripts/hil.sh` runs `lf plant`, one emulated chip per robot (QEMU,
//! the firmware's `chip` binary, on each board: the Cortex-M3 and the Cortex-M4F) and
//! `lf drive` talking to the chips, in wall-clock time. The formation is held as with the
//! servos straight on the PC's links, and a chip whose PC goes silent stops its wheels on its
//! own, timed from the bytes on its servo bus.
//!
//! Needs `qemu-system-arm` and the `thumbv7m-none-eabi` and `thumbv7em-none-eabihf` targets
//! (`scripts/check.sh` installs them and sets `LF_REQUIRE_QEMU=1`, so CI fails rather than
//! skips without them).

use lf_dynamixel::parse_packet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

mod common;

const LF: &str = env!("CARGO_BIN_EXE_lf");
/// The period of the scenario (drive_pair.toml), s.
const PERIOD: f64 = 0.02;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn pair() -> String {
    format!("{}/tests/data/drive_pair.toml", env!("CARGO_MANIFEST_DIR"))
}

/// Whether QEMU is here; without it the test is skipped, unless CI requires it.
fn have_qemu() -> bool {
    let ok = Command::new("qemu-system-arm")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        assert!(
            std::env::var_os("LF_REQUIRE_QEMU").is_none(),
            "LF_REQUIRE_QEMU is set but qemu-system-arm is missing"
        );
        eprintln!("SKIPPED: qemu-system-arm is not installed (scripts/check.sh installs it)");
    }
    ok
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lf-hil-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `bash scripts/hil.sh SCENARIO --board BOARD ARGS…` with this build's `lf`: its `hil:` line.
fn hil(board: &str, args: &[&str]) -> String {
    let out = Command::new("bash")
        .arg(root().join("scripts/hil.sh"))
        .arg(pair())
        .args(["--board", board])
        .args(args)
        .env("LF_BIN", LF)
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "hil.sh failed:\n{stdout}\n{stderr}");
    let lines: Vec<&str> = stdout.lines().filter(|l| l.starts_with("hil: ")).collect();
    assert_eq!(lines.len(), 1, "exactly one hil: line\n{stdout}");
    lines[0].to_string()
}

fn field(line: &str, key: &str) -> f64 {
    line.split_whitespace()
        .find_map(|w| w.strip_prefix(&format!("{key}=")))
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no {key} in {line}"))
}

/// The direct-bus run: `lf plant` and `lf drive` with each robot's servos on its link; the
/// follower's worst true errors over the last 2 s as `[e_d mm, e_alpha, e_theta]`.
fn direct() -> [f64; 3] {
    let port = common::free_udp_port();
    let mut plant = Command::new(LF)
        .args(["plant", &pair(), "--no-noise", "--vicon-to"])
        .arg(format!("127.0.0.1:{port}"))
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::{BufRead, BufReader, Read};
    let mut out = BufReader::new(plant.stdout.take().unwrap());
    let mut buses = Vec::new();
    let mut line = String::new();
    while out.read_line(&mut line).unwrap() > 0 {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["bus", robot, path] => buses.extend(["--bus".to_string(), format!("{robot}={path}")]),
            ["vicon", _] => break,
            _ => {}
        }
        line.clear();
    }
    let drive = Command::new(LF)
        .args(["drive", &pair(), "--vicon", &format!("127.0.0.1:{port}")])
        .args(&buses)
        .output()
        .unwrap();
    assert_eq!(drive.status.code(), Some(0), "{drive:?}");
    Command::new("kill")
        .args(["-INT", &plant.id().to_string()])
        .status()
        .unwrap();
    let mut rest = String::new();
    out.read_to_string(&mut rest).unwrap();
    assert!(plant.wait().unwrap().success());
    let l = rest
        .lines()
        .find(|l| l.starts_with("true error follower -> leader"))
        .unwrap();
    let worst = l.split("worst_2s").nth(1).unwrap();
    let v = |k: &str| field(worst, k).abs();
    [v("e_d") * 1e3, v("e_alpha"), v("e_theta")]
}

/// The formation through the chips holds as it does with the servos straight on the PC's
/// links. Tolerances: the direct-bus run agrees with `lf run` to 3 mm and 20 mrad
/// (`tests/drive.rs`, derived there from half a Moving Speed step and the pose's age); the chip
/// adds its `f32` registers (one step, 0.048 rad/s, where the `f64` speed lies within `f32`'s
/// rounding of a boundary: under 0.1 mm over the 2 s window at r = 0.05 m) and its latency (the
/// frame through QEMU and the servo packet back, 1–3 ms of a 20 ms period: at the follower's
/// settled speed of ~0.2 m/s and ~0.3 rad/s, under 0.6 mm and 1 mrad). So the two runs' worst
/// errors over the last 2 s agree within the same 3 mm and 20 mrad. The M4F's chip computes
/// the same `f32` bits as the M3's (tests/firmware.rs), only faster, so the same bounds hold.
fn the_formation_holds_through(board: &str) {
    if !have_qemu() {
        return;
    }
    let line = hil(board, &["--no-noise"]);
    assert!(line.contains(&format!("board={board} ")), "{line}");
    assert_eq!(field(&line, "robots"), 2.0, "{line}");
    assert_eq!(field(&line, "chips"), 2.0, "{line}");
    // The chip's work a frame: decode, saturate, registers, packet (4,500 measured on the M3,
    // 1,400 on the M4F); a figure far off means the count is broken, not slow.
    let instructions = field(&line, "instr_per_frame_median");
    assert!((1_000.0..20_000.0).contains(&instructions), "{line}");
    let chips = [
        field(&line, "worst_true_e_d_mm"),
        field(&line, "worst_true_e_alpha"),
        field(&line, "worst_true_e_theta"),
    ];
    let servos = direct();
    for ((c, s), (name, tol)) in
        chips
            .iter()
            .zip(servos)
            .zip([("e_d mm", 3.0), ("e_alpha", 0.02), ("e_theta", 0.02)])
    {
        assert!(
            (c - s).abs() <= tol,
            "{name}: through the chips {c}, servos straight {s} (tolerance {tol})\n{line}"
        );
    }
}

/// Every instruction packet on a bus capture with the offset just past it.
fn packets_with_ends(capture: &Path) -> Vec<(usize, u8, Vec<u8>)> {
    let bytes = std::fs::read(capture).unwrap();
    let mut at = 0;
    let mut out = Vec::new();
    while at < bytes.len() {
        match parse_packet(&bytes[at..]) {
            Ok((p, used)) => {
                at += used;
                out.push((at, p.code, p.params.to_vec()));
            }
            Err(_) => at += 1,
        }
    }
    out
}

/// When the byte at `offset` had arrived, from the capture's `.times` lines.
fn arrival(times: &[(f64, usize)], offset: usize) -> f64 {
    times
        .iter()
        .find(|(_, total)| *total >= offset)
        .map(|(t, _)| *t)
        .unwrap()
}

/// The PC's link goes (lf drive killed: it sends nothing more, not even a stop); each chip's
/// watchdog zeroes its wheels 3 periods after its last frame. Timed from the servo bus: the
/// zero packet arrives at least 3 periods (less the chip's 0.25 ms wake) after the last
/// moving one, and within 3 periods plus 100 ms: the chip checks every 0.25 ms, and its packet
/// crosses QEMU's and the plant's threads, which a loaded 2-core machine can hold up for tens
/// of milliseconds.
fn each_chip_stops_its_wheels_itself_when_the_pc_goes_silent(board: &str) {
    if !have_qemu() {
        return;
    }
    let d = dir(&format!("cut-{board}"));
    let keep = d.to_str().unwrap();
    let line = hil(board, &["--no-noise", "--cut-pc", "3", "--keep", keep]);
    assert_eq!(field(&line, "chips"), 2.0, "{line}");
    for robot in ["leader", "follower"] {
        let capture = d.join(format!("bus/{robot}.bin"));
        let times: Vec<(f64, usize)> = std::fs::read_to_string(capture.with_extension("times"))
            .unwrap()
            .lines()
            .map(|l| {
                let (t, n) = l.split_once(' ').unwrap();
                (t.parse().unwrap(), n.parse().unwrap())
            })
            .collect();
        // Moving Speed SYNC WRITEs (address 32, 2 bytes a servo): moving or all zero.
        let speeds: Vec<(usize, bool)> = packets_with_ends(&capture)
            .into_iter()
            .filter(|(_, code, p)| *code == 0x83 && p.first() == Some(&32))
            .map(|(end, _, p)| {
                let moving = p[2..].chunks(3).any(|c| c[1] != 0 || c[2] != 0);
                (end, moving)
            })
            .collect();
        let last_moving = speeds.iter().rposition(|(_, m)| *m).unwrap();
        let (zero_end, moving) = *speeds
            .get(last_moving + 1)
            .unwrap_or_else(|| panic!("{robot}: no packet after the last moving one"));
        assert!(!moving);
        assert!(
            speeds[last_moving + 1..].iter().all(|(_, m)| !m),
            "{robot}: the wheels moved again"
        );
        let gap = arrival(&times, zero_end) - arrival(&times, speeds[last_moving].0);
        assert!(
            (3.0 * PERIOD - 0.001..=3.0 * PERIOD + 0.1).contains(&gap),
            "{robot}: the chip zeroed its wheels {gap:.4} s after its last frame (3 periods: {:.3} s)",
            3.0 * PERIOD
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn through_m3_chips_the_formation_holds_as_with_the_servos_on_the_pcs_links() {
    the_formation_holds_through("m3");
}

#[test]
fn through_m4f_chips_the_formation_holds_as_with_the_servos_on_the_pcs_links() {
    the_formation_holds_through("m4f");
}

#[test]
fn when_the_pc_goes_silent_each_m3_chip_stops_its_wheels_itself_within_three_periods() {
    each_chip_stops_its_wheels_itself_when_the_pc_goes_silent("m3");
}

#[test]
fn when_the_pc_goes_silent_each_m4f_chip_stops_its_wheels_itself_within_three_periods() {
    each_chip_stops_its_wheels_itself_when_the_pc_goes_silent("m4f");
}
