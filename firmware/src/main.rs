//! The paper's experiment 1 on the robot's chip: a Cortex-M3 (QEMU's `lm3s6965evb`, the class
//! of the robots' LPC1768: no FPU) or a Cortex-M4F (QEMU's `netduinoplus2`, an STM32F405 with a
//! single-precision FPU), by the build target (`board.rs`). For each of the 513 samples, the
//! measured poses of both robots (the host simulator's, embedded as an `f32` table), the
//! leader law, the follower law, both saturations and wheel speeds through `lf-core`'s
//! formation tree (N = 2), and both robots' SYNC WRITE packets (`lf-dynamixel`) on the first
//! UART, the servo bus. The second carries telemetry for the host test (each sample's two
//! twists); semihosting prints the measured cost and exits.
//!
//! Instructions are counted with SysTick under `-icount shift=0` (QEMU's clock then advances
//! one nanosecond per instruction), the ticks-to-instructions ratio calibrated at start on a
//! loop of a known instruction count.
#![no_std]
#![no_main]

mod board;

use board::{PC_LINK, SERVO_BUS, Say, elapsed, fail, known_loop, now, say, uart_write};
use core::ptr::{read_volatile, write_volatile};
use cortex_m_rt::entry;
use cortex_m_semihosting::debug;
use lf_core::{
    AX12W_NO_LOAD_SPEED, Circle, Drive, Edge, EdgeState, Follower, Formation, FormationTree, Gains,
    Leader, LeaderGains, Mecanum, ParentTwist, Pose, SampleInput, SampleOutput, Saturated,
    Trajectory, Twist,
};
use lf_dynamixel::{Mount, WHEEL_PACKET_LEN, WheelServos};

include!(concat!(env!("OUT_DIR"), "/poses.rs"));

const SAMPLES: usize = POSES.len();
const PERIOD_SECS: f32 = 0.117;

unsafe extern "C" {
    static __vector_table: u32;
    static _stack_start: u32;
    static _stack_end: u32;
    static __erodata: u32;
    static __sdata: u32;
    static __edata: u32;
}

const PAINT: u32 = 0xA5A5_A5A5;

fn addr_of(sym: &u32) -> usize {
    sym as *const u32 as usize
}

/// Fills the unused stack with a pattern, up to just below the current stack pointer.
fn paint_stack() {
    // SAFETY: the linker's stack bounds; writes stay below the live frame.
    unsafe {
        let sp = cortex_m::register::msp::read() as usize;
        let mut p = addr_of(&_stack_end);
        while p + 64 < sp {
            write_volatile(p as *mut u32, PAINT);
            p += 4;
        }
    }
}

/// Bytes of stack ever used: from the top down to the lowest word no longer painted.
fn stack_high_water() -> usize {
    // SAFETY: reads within the linker's stack bounds.
    unsafe {
        let (bottom, top) = (addr_of(&_stack_end), addr_of(&_stack_start));
        let mut p = bottom;
        while p < top && read_volatile(p as *const u32) == PAINT {
            p += 4;
        }
        top - p
    }
}

/// The sample times, kept out of the stack so that its high-water mark is the control path's.
static mut TICKS: [u32; SAMPLES] = [0; SAMPLES];

/// Both robots' servos: the leader's IDs 1-4, the follower's 5-8 (one bus stands for both
/// robots' here), mounted as the paper's.
fn servos() -> [WheelServos<f32>; 2] {
    let mirrored = [
        Mount::Mirrored,
        Mount::Direct,
        Mount::Mirrored,
        Mount::Direct,
    ];
    let no_load = AX12W_NO_LOAD_SPEED as f32;
    let servos = [
        WheelServos::new([1, 2, 3, 4], mirrored, [1.0; 4], no_load),
        WheelServos::new([5, 6, 7, 8], mirrored, [1.0; 4], no_load),
    ];
    let (Ok(leader), Ok(follower)) = (servos[0], servos[1]) else {
        fail("servo configuration")
    };
    [leader, follower]
}

#[entry]
fn main() -> ! {
    paint_stack();
    let mut cp = cortex_m::Peripherals::take().unwrap_or_else(|| fail("no peripherals"));
    board::start(&mut cp.SYST, 0x00FF_FFFF);

    let calibration = Calibration::measure();

    let leader = Leader::new(LeaderGains::<f32>::paper());
    let gains = Gains::<f32>::paper();
    let follower = Follower::new(gains, 0.05).unwrap_or_else(|_| fail("follower"));
    let formation = Formation::rigid_body(0.35_f32, 0.0).unwrap_or_else(|_| fail("formation"));
    let edges = [Edge::new(0, follower, formation)];
    let tree = FormationTree::new(&edges).unwrap_or_else(|_| fail("tree"));
    let drive = Drive::new(Mecanum::<f32>::paper(), Some(AX12W_NO_LOAD_SPEED as f32))
        .unwrap_or_else(|_| fail("drive"));
    let path = Circle::<f32>::paper();
    let [leader_servos, follower_servos] = servos();

    let mut buf = [0u8; 64];
    for s in [&leader_servos, &follower_servos] {
        let (a, b) = s.setup(&mut buf).unwrap_or_else(|_| fail("setup packets"));
        uart_write(SERVO_BUS, buf.get(..a + b).unwrap_or_default());
    }

    let still = Saturated {
        twist: Twist::new(0.0, 0.0, 0.0),
        wheels: [0.0; 4],
        scale: 1.0,
        acted: false,
    };
    let mut commands = [still; 2];
    let mut states = [EdgeState::default()];
    let mut packet = [0u8; WHEEL_PACKET_LEN];
    for (k, row) in POSES.iter().enumerate() {
        let start = now();
        let measured = [
            Pose::new(row[0], row[1], row[2]),
            Pose::new(row[3], row[4], row[5]),
        ];
        let t = k as f32 * PERIOD_SECS;
        let target = path.sample(t);
        if tree
            .step(
                &SampleInput {
                    leader: &leader,
                    drive: &drive,
                    t,
                    target: &target,
                    measured: &measured,
                    parent_twist: ParentTwist::Commanded,
                },
                SampleOutput {
                    commands: &mut commands,
                    states: &mut states,
                },
            )
            .is_err()
        {
            fail("the controller refused a sample");
        }
        for (s, u) in [&leader_servos, &follower_servos].iter().zip(&commands) {
            match s.sync_write(&u.wheels, &mut packet) {
                Ok((n, _)) => uart_write(SERVO_BUS, packet.get(..n).unwrap_or_default()),
                Err(_) => fail("a wheel packet"),
            }
        }
        let ticks = elapsed(start, now());
        // SAFETY: the only access to TICKS, on the only thread.
        unsafe {
            if let Some(slot) = (*core::ptr::addr_of_mut!(TICKS)).get_mut(k) {
                *slot = ticks;
            }
        }
        telemetry(k, &commands);
    }

    // SAFETY: the loop above is done with TICKS.
    let ticks = unsafe { &mut *core::ptr::addr_of_mut!(TICKS) };
    report(ticks, &calibration);
    if option_env!("LF_FIRMWARE_PIECES").is_some() {
        pieces(
            &leader,
            &follower,
            &drive,
            &path,
            &leader_servos,
            &calibration,
        );
    }
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::wfi();
    }
}

/// Telemetry for the host test, outside the timed part: `k`, then both robots' twists as
/// little-endian `f32`.
fn telemetry(k: usize, commands: &[Saturated<f32>; 2]) {
    uart_write(PC_LINK, &(k as u16).to_le_bytes());
    for u in commands {
        for v in u.twist.to_array() {
            uart_write(PC_LINK, &v.to_le_bytes());
        }
    }
}

/// SysTick ticks to instructions: the ticks a loop of a known instruction count took.
struct Calibration {
    instructions: u32,
    ticks: u32,
}

impl Calibration {
    fn measure() -> Self {
        const LOOPS: u32 = 100_000;
        let t0 = now();
        known_loop(LOOPS);
        Self {
            instructions: 2 * LOOPS,
            ticks: elapsed(t0, now()).max(1),
        }
    }

    /// The instructions `ticks` stand for.
    fn instructions(&self, ticks: u32) -> u32 {
        (u64::from(ticks) * u64::from(self.instructions) / u64::from(self.ticks)) as u32
    }
}

/// The run's figures on the semihosting console: the sample count, instructions per sample
/// (median and max of `ticks`, SysTick ticks turned into instructions by the calibration),
/// flash and the stack's high-water mark.
fn report(ticks: &mut [u32], calibration: &Calibration) {
    // Insertion sort: 513 values, no allocator.
    for i in 1..ticks.len() {
        let mut j = i;
        while j > 0 && ticks[j - 1] > ticks[j] {
            ticks.swap(j - 1, j);
            j -= 1;
        }
    }
    let median = calibration.instructions(ticks[ticks.len() / 2]);
    let max = calibration.instructions(ticks[ticks.len() - 1]);
    // SAFETY: addresses of linker symbols only.
    // Flash from its start (the vector table: 0 on the M3, 0x0800_0000 on the M4F).
    let (code, data) = unsafe {
        (
            addr_of(&__erodata) - addr_of(&__vector_table),
            addr_of(&__edata) - addr_of(&__sdata),
        )
    };
    let table = core::mem::size_of_val(&POSES);
    use Say::{Num, Text};
    say(&[Text("board: "), Text(board::NAME)]);
    say(&[Text("samples: "), Num(SAMPLES)]);
    say(&[
        Text("instructions per sample: median "),
        Num(median as usize),
        Text(", max "),
        Num(max as usize),
    ]);
    say(&[
        Text("calibration: "),
        Num(calibration.instructions as usize),
        Text(" instructions in "),
        Num(calibration.ticks as usize),
        Text(" SysTick ticks"),
    ]);
    say(&[
        Text("flash: "),
        Num(code + data),
        Text(" bytes ("),
        Num(code + data - table),
        Text(" without the "),
        Num(table),
        Text("-byte pose table)"),
    ]);
    say(&[
        Text("stack: high-water mark "),
        Num(stack_high_water()),
        Text(" bytes"),
    ]);
}

/// Calls of each piece in `pieces`, on as many samples' inputs.
const PIECE_CALLS: usize = 100;

/// Where a sample's instructions go: each piece of it timed alone over `PIECE_CALLS` samples'
/// inputs, less the cost of the same loop around nothing. Built in only when the build's
/// environment has `LF_FIRMWARE_PIECES` (`LF_FIRMWARE_PIECES=1 bash scripts/firmware.sh`),
/// so the shipped binary and its figures are the same without it.
fn pieces(
    leader: &Leader<f32>,
    follower: &Follower<f32>,
    drive: &Drive<f32>,
    path: &Circle<f32>,
    servos: &WheelServos<f32>,
    calibration: &Calibration,
) {
    let per_call = |ticks: u32| calibration.instructions(ticks) as usize / PIECE_CALLS;
    use core::hint::black_box;
    let formation = Formation::rigid_body(0.35_f32, 0.0).unwrap_or_else(|_| fail("formation"));
    let time = |f: &mut dyn FnMut(&[f32; 6], f32)| {
        let start = now();
        for (k, row) in POSES.iter().take(PIECE_CALLS).enumerate() {
            f(black_box(row), black_box(k as f32 * PERIOD_SECS));
        }
        elapsed(start, now())
    };
    let empty = time(&mut |row, t| {
        black_box((row, t));
    });
    let mut packet = [0u8; WHEEL_PACKET_LEN];
    let pose = |r: &[f32; 6], i: usize| Pose::new(r[i], r[i + 1], r[i + 2]);
    let twist = Twist::new(0.1_f32, 0.02, 0.3);
    let show = |name: &str, ticks: u32| {
        say(&[
            Say::Text("piece: "),
            Say::Text(name),
            Say::Text(" "),
            Say::Num(per_call(ticks.saturating_sub(empty))),
        ]);
    };
    show(
        "sincos",
        time(&mut |r, _| {
            black_box(lf_core::kernels::sincos(r[2]));
        }),
    );
    show(
        "atan2f",
        time(&mut |r, _| {
            black_box(libm::atan2f(r[1], r[0]));
        }),
    );
    show(
        "circle_reference",
        time(&mut |_, t| {
            black_box(path.sample(t));
        }),
    );
    show(
        "leader_law",
        time(&mut |r, t| {
            black_box(leader.control(&pose(r, 0), &path.sample(t)).ok());
        }),
    );
    show(
        "follower_law_and_its_reference",
        time(&mut |r, t| {
            let reference = formation.reference(t, r[2], 0.3);
            black_box(
                follower
                    .control(&pose(r, 0), &pose(r, 3), &twist, &reference)
                    .ok(),
            );
        }),
    );
    show(
        "saturation_and_wheels",
        time(&mut |r, _| {
            black_box(drive.apply(&Twist::new(r[0] * 0.3, r[1] * 0.3, r[2])).ok());
        }),
    );
    show(
        "registers_and_packet",
        time(&mut |r, _| {
            let wheels = [r[0] * 9.0, r[1] * 9.0, -r[0] * 9.0, r[4] * 9.0];
            black_box(servos.sync_write(&wheels, &mut packet).ok());
        }),
    );
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    fail("panic")
}
