//! The firmware on the robot's chip, both boards: QEMU runs `firmware/` (experiment 1's 513
//! samples in `f32`) on the Cortex-M3 (`lm3s6965evb`, soft float) and on the Cortex-M4F
//! (`netduinoplus2`, hardware FPU) through `scripts/firmware.sh`, and every byte each put on
//! the servo bus is decoded, checked and compared with the host's `f64` computation from the
//! same measured poses; the two boards' bytes are compared with each other.
//!
//! Needs `qemu-system-arm` and the `thumbv7m-none-eabi` and `thumbv7em-none-eabihf` targets
//! (`scripts/check.sh` installs them and sets `LF_REQUIRE_QEMU=1`, so CI fails rather than
//! skips without them).

#[path = "../examples/firmware_poses.rs"]
mod firmware_poses;

use leader_follower::core::{
    AX12W_NO_LOAD_SPEED, Circle, Drive, Edge, EdgeState, Follower, Formation, FormationTree, Gains,
    Leader, LeaderGains, Mecanum, ParentTwist, Pose, SampleInput, SampleOutput, Saturated,
    Trajectory, Twist,
};
use lf_dynamixel::{Mount, WheelServos, parse_packet};
use std::path::PathBuf;
use std::process::{Command, Stdio};

/// Twists from the chip (`f32`) against the host (`f64`), m/s and rad/s. Derived: inputs
/// rounded to f32 carry 6e-8 relative error (positions ≤ 1.2 m: 7e-8 m; headings up to 19 rad
/// after three laps: 1.1e-6 rad; t up to 60 s: 3.6e-6 s, 1.1e-6 rad of the reference's phase);
/// the laws rotate twists of at most 0.35 m/s by those angles (4e-7), divide by d ≥ 0.29 m
/// (×3.4) and add about a hundred f32 roundings of 6e-8 × 0.35 (2e-6): about 5e-6 in all.
/// The tolerance keeps a factor 4 on that.
const TWIST_TOL: f64 = 2e-5;
/// Moving Speed registers may differ by one step where the f64 speed lies within the f32
/// error (about 2e-5 · 78 rad/s per m/s = 1.6e-3 rad/s) of a rounding boundary (steps of
/// 0.048 rad/s).
const REGISTER_TOL_STEPS: i32 = 1;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn have(program: &str) -> bool {
    Command::new(program)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn poses() -> Vec<[f64; 6]> {
    std::fs::read_to_string(root().join("firmware/data/experiment1_measured.csv"))
        .expect("the firmware's pose table")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('k'))
        .map(|l| {
            let v: Vec<f64> = l.split(',').skip(1).map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3], v[4], v[5]]
        })
        .collect()
}

#[test]
fn the_table_the_firmware_embeds_is_the_simulators() {
    let committed = std::fs::read_to_string(root().join("firmware/data/experiment1_measured.csv"))
        .expect("the firmware's pose table");
    assert_eq!(
        committed,
        firmware_poses::csv(),
        "regenerate: cargo run --release --example firmware_poses > firmware/data/experiment1_measured.csv"
    );
}

/// The host's f64 commands for one sample of measured poses, as the firmware computes them.
struct Host {
    leader: Leader<f64>,
    edges: [Edge<f64>; 1],
    drive: Drive<f64>,
    path: Circle<f64>,
    servos: [WheelServos<f64>; 2],
}

impl Host {
    fn new() -> Self {
        let mirrored = [
            Mount::Mirrored,
            Mount::Direct,
            Mount::Mirrored,
            Mount::Direct,
        ];
        let follower = Follower::new(Gains::paper(), 0.05).unwrap();
        Host {
            leader: Leader::new(LeaderGains::paper()),
            edges: [Edge::new(
                0,
                follower,
                Formation::rigid_body(0.35, 0.0).unwrap(),
            )],
            drive: Drive::new(Mecanum::paper(), Some(AX12W_NO_LOAD_SPEED)).unwrap(),
            path: Circle::paper(),
            servos: [
                WheelServos::new([1, 2, 3, 4], mirrored, [1.0; 4], AX12W_NO_LOAD_SPEED).unwrap(),
                WheelServos::new([5, 6, 7, 8], mirrored, [1.0; 4], AX12W_NO_LOAD_SPEED).unwrap(),
            ],
        }
    }

    fn sample(&self, k: usize, row: &[f64; 6]) -> ([Twist<f64>; 2], [[u16; 4]; 2]) {
        let still = Saturated {
            twist: Twist::default(),
            wheels: [0.0; 4],
            scale: 1.0,
            acted: false,
        };
        let (mut commands, mut states) = ([still; 2], [EdgeState::default()]);
        let measured = [
            Pose::new(row[0], row[1], row[2]),
            Pose::new(row[3], row[4], row[5]),
        ];
        let t = k as f64 * 0.117;
        FormationTree::new(&self.edges)
            .unwrap()
            .step(
                &SampleInput {
                    leader: &self.leader,
                    drive: &self.drive,
                    t,
                    target: &self.path.sample(t),
                    measured: &measured,
                    parent_twist: ParentTwist::Commanded,
                },
                SampleOutput {
                    commands: &mut commands,
                    states: &mut states,
                },
            )
            .unwrap();
        let registers = [0, 1].map(|r| self.servos[r].registers(&commands[r].wheels).unwrap());
        ([commands[0].twist, commands[1].twist], registers)
    }
}

fn signed(register: u16) -> i32 {
    let steps = i32::from(register & 1023);
    if register & 1024 != 0 { -steps } else { steps }
}

/// What one board's run gave: its figures (stdout), the servo bus and the telemetry.
struct Run {
    stdout: String,
    bus: Vec<u8>,
    telemetry: Vec<u8>,
}

/// `bash scripts/firmware.sh --board BOARD`: the build and the run in QEMU (the script bounds
/// it to 120 s).
fn run_board(board: &str) -> Option<Run> {
    if !have("qemu-system-arm") {
        assert!(
            std::env::var_os("LF_REQUIRE_QEMU").is_none(),
            "LF_REQUIRE_QEMU is set but qemu-system-arm is missing"
        );
        eprintln!("SKIPPED: qemu-system-arm is not installed (scripts/check.sh installs it)");
        return None;
    }
    // A folder of each call's own: two tests run the M3 at once.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let out =
        std::env::temp_dir().join(format!("lf-firmware-{board}-{}-{call}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let run = Command::new("bash")
        .arg(root().join("scripts/firmware.sh"))
        .args(["--board", board, "--out"])
        .arg(&out)
        .env_remove("CARGO_TARGET_DIR")
        .output()
        .expect("bash runs");
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(
        run.status.success(),
        "the firmware failed on {board}: {stdout}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    eprintln!("{stdout}");
    let read = |name: &str| std::fs::read(out.join(name)).unwrap();
    let run = Run {
        stdout,
        bus: read("uart0.bin"),
        telemetry: read("uart1.bin"),
    };
    let _ = std::fs::remove_dir_all(&out);
    Some(run)
}

fn figure(stdout: &str, prefix: &str) -> Vec<usize> {
    let line = stdout
        .lines()
        .find(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no line '{prefix}' in:\n{stdout}"));
    line.split(|c: char| !c.is_ascii_digit())
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().unwrap())
        .collect()
}

/// The limits a board's run is held to: instructions per sample (median and max, counted under
/// `-icount`, so deterministic: a regression check, not a timing), flash and stack.
struct Limits {
    instructions: usize,
    flash: usize,
    stack: usize,
}

/// The Cortex-M3: 20,169 instructions a sample in soft float (BENCHMARKS.md), held under
/// 21,000; flash within the LPC1768-class budget of 32 KB.
const M3: Limits = Limits {
    instructions: 21_000,
    flash: 32 * 1024,
    stack: 2 * 1024,
};
/// The Cortex-M4F: 2,892 with the FPU at opt-level 3, held under the 4,000 aimed at.
const M4F: Limits = Limits {
    instructions: 4_000,
    flash: 64 * 1024,
    stack: 2 * 1024,
};

#[test]
fn the_firmware_on_a_cortex_m3_sends_the_hosts_commands() {
    if let Some(run) = run_board("m3") {
        check_against_host(&run, &M3);
    }
}

#[test]
fn the_firmware_on_a_cortex_m4f_sends_the_hosts_commands_byte_for_byte_as_the_m3() {
    let (Some(m4f), Some(m3)) = (run_board("m4f"), run_board("m3")) else {
        return;
    };
    check_against_host(&m4f, &M4F);
    // The same control code in f32, soft float on one and the FPU on the other: IEEE single
    // precision either way, and no fused multiply-add (Rust does not contract a * b + c), so
    // every register and every twist is the same bit for bit.
    assert!(m4f.bus == m3.bus, "the boards' servo buses differ");
    assert!(m4f.telemetry == m3.telemetry, "the boards' twists differ");
}

/// One board's run against the host's f64 computation, packet by packet, within `limits`.
fn check_against_host(run: &Run, limits: &Limits) {
    let (stdout, bus, telemetry) = (&run.stdout, &run.bus, &run.telemetry);
    let poses = poses();
    assert_eq!(figure(stdout, "samples:"), [poses.len()]);
    let instructions = figure(stdout, "instructions per sample:");
    let (flash, stack) = (figure(stdout, "flash:")[0], figure(stdout, "stack:")[0]);
    // Reported, and within the chip's means (targets and figures: BENCHMARKS.md); a count
    // under 1,000 would mean the count is broken.
    assert!(
        instructions[0] > 1_000
            && instructions[0] <= instructions[1]
            && instructions[1] <= limits.instructions,
        "{instructions:?} (at most {})",
        limits.instructions
    );
    assert!(flash <= limits.flash, "flash {flash} bytes");
    assert!(stack <= limits.stack, "stack {stack} bytes");

    // The servo bus: 4 setup packets (wheel mode, torque on, for each robot), then one SYNC
    // WRITE of Moving Speed per robot and sample; every checksum checked by the parser.
    let mut packets = Vec::new();
    let mut at = 0;
    while at < bus.len() {
        let (p, used) = parse_packet(&bus[at..]).unwrap_or_else(|e| panic!("at byte {at}: {e}"));
        assert_eq!(used, p.params.len() + 6, "junk on the bus at byte {at}");
        packets.push((p.id, p.code, p.params.to_vec()));
        at += used;
    }
    assert_eq!(packets.len(), 4 + 2 * poses.len());
    for (id, code, params) in &packets[..4] {
        assert_eq!((*id, *code), (0xFE, 0x83));
        assert!(
            params[0] == 6 || params[0] == 24,
            "setup address {}",
            params[0]
        );
    }
    assert_eq!(telemetry.len(), poses.len() * 26);

    let host = Host::new();
    let (mut worst_twist, mut worst_steps, mut differing) = (0.0_f64, 0, 0);
    for (k, row) in poses.iter().enumerate() {
        let (twists, registers) = host.sample(k, row);
        for robot in 0..2 {
            let (id, code, params) = &packets[4 + 2 * k + robot];
            assert_eq!((*id, *code, params[0], params[1]), (0xFE, 0x83, 32, 2));
            for wheel in 0..4 {
                let e = &params[2 + 3 * wheel..5 + 3 * wheel];
                assert_eq!(e[0], (4 * robot + wheel + 1) as u8, "servo ID");
                let chip = u16::from_le_bytes([e[1], e[2]]);
                let steps = (signed(chip) - signed(registers[robot][wheel])).abs();
                worst_steps = worst_steps.max(steps);
                differing += usize::from(steps > 0);
            }
        }
        let frame = &telemetry[26 * k..26 * (k + 1)];
        assert_eq!(u16::from_le_bytes([frame[0], frame[1]]) as usize, k);
        for (i, value) in frame[2..].chunks_exact(4).enumerate() {
            let chip = f64::from(f32::from_le_bytes(value.try_into().unwrap()));
            let host = twists[i / 3].to_array()[i % 3];
            worst_twist = worst_twist.max((chip - host).abs());
        }
    }
    eprintln!(
        "f32 chip vs f64 host over {} samples: worst twist difference {worst_twist:e}, worst register difference {worst_steps} step(s) ({differing} of {} registers differ)",
        poses.len(),
        8 * poses.len()
    );
    assert!(worst_twist < TWIST_TOL, "twists differ by {worst_twist:e}");
    assert!(
        worst_steps <= REGISTER_TOL_STEPS,
        "registers differ by {worst_steps} steps"
    );
}
