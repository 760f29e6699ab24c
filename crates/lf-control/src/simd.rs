//! The instruction set the sample's lanes run at, chosen at run time: every measured heading's
//! `(sin θ, cos θ)` and, at AVX2, the walk down the tree level by level, each depth's followers
//! in lanes (`lf_core::FormationTree::step_lanes`), four robots at a time, in two SSE2
//! registers on any x86-64 (the baseline, which walks robot after robot) or in one AVX
//! register where the processor has it (`lf_core::avx2`); and, for the simulator, every
//! robot's pose advanced by its command ([`advance`]). Formations of fewer than [`LANES_FROM`]
//! robots (the paper's pair) run one robot at a time. Every level computes the same bits (the
//! same IEEE operations lane by lane, no fused multiply-add on any of them), so the level
//! changes the time a sample takes and nothing else.
//!
//! The level is the widest this processor has, unless `LF_SIMD` (`baseline` or `avx2`) names
//! another at start-up or [`force`] does later; tests force each level to hold the bits equal.

use lf_core::lanes::{F64x4, Kernel};
use lf_core::{
    Error, FormationTree, LaneRoom, Pose, RobotError, SampleInput, SampleOutput, Saturated, Twist,
};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU8, Ordering};

/// An instruction set the lanes can run at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Level {
    /// x86-64's SSE2, or any other processor's baseline: two `f64` a register.
    Baseline,
    /// x86-64's AVX2: four `f64` a register.
    Avx2,
}

impl Level {
    /// Every level, narrowest first.
    pub const ALL: [Level; 2] = [Level::Baseline, Level::Avx2];

    /// Its name, as `LF_SIMD` takes it.
    pub fn name(self) -> &'static str {
        match self {
            Level::Baseline => "baseline",
            Level::Avx2 => "avx2",
        }
    }

    /// Whether this processor can run it.
    pub fn available(self) -> bool {
        match self {
            Level::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Level::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            Level::Avx2 => false,
        }
    }

    /// The widest level this processor can run.
    pub fn widest() -> Level {
        Level::ALL
            .into_iter()
            .rfind(|l| l.available())
            .unwrap_or(Level::Baseline)
    }

    /// The level named `name` (`baseline`, `avx2`), if this processor can run it.
    pub fn parse(name: &str) -> Result<Level, String> {
        let level = Level::ALL
            .into_iter()
            .find(|l| l.name() == name.trim().to_ascii_lowercase())
            .ok_or_else(|| format!("LF_SIMD={name:?} is not one of baseline, avx2"))?;
        if level.available() {
            Ok(level)
        } else {
            Err(format!("LF_SIMD={name:?}: this processor has no {name}"))
        }
    }
}

/// 0: not forced; otherwise 1 + the forced level's index in `Level::ALL`.
static FORCED: AtomicU8 = AtomicU8::new(0);

/// The level samples run at now.
pub fn level() -> Level {
    match FORCED.load(Ordering::Relaxed) {
        0 => from_environment(),
        k => Level::ALL
            .get(usize::from(k) - 1)
            .copied()
            .unwrap_or(Level::Baseline),
    }
}

/// Runs later samples at `level` (`None`: back to `LF_SIMD` or the widest); refuses a level
/// this processor cannot run.
pub fn force(level: Option<Level>) -> Result<(), String> {
    let code = match level {
        None => 0,
        Some(l) if !l.available() => return Err(format!("this processor has no {}", l.name())),
        Some(l) => Level::ALL
            .iter()
            .position(|&a| a == l)
            .map_or(0, |i| i as u8 + 1),
    };
    FORCED.store(code, Ordering::Relaxed);
    Ok(())
}

/// `LF_SIMD`'s level if it names one this processor has, else the widest; read once. A value
/// that names none is reported once on stderr and ignored (a sample cannot fail for it).
fn from_environment() -> Level {
    static LEVEL: OnceLock<Level> = OnceLock::new();
    *LEVEL.get_or_init(|| match std::env::var("LF_SIMD") {
        Err(_) => Level::widest(),
        Ok(name) => Level::parse(&name).unwrap_or_else(|e| {
            eprintln!("lf: {e}; running at {}", Level::widest().name());
            Level::widest()
        }),
    })
}

/// Robots from which a sample runs in lanes. Below, one robot at a time is faster: the pair
/// (experiment 1, 513 samples) took 211.5 µs in lanes against 187 µs without, a tree of 10
/// robots 2 % longer, one of 100 5 % shorter (BENCHMARKS.md, "Lanes chosen at run time").
/// Either way the same bits.
pub const LANES_FROM: usize = 16;

/// `tree.step_lanes` at the current [`level`], or from fewer than [`LANES_FROM`] robots
/// `tree.step_shaped`. Inlined into each of `Controller`'s two entry points (`step` and
/// `step_toward`, see `Controller::step_with`).
#[inline(always)]
pub(crate) fn step(
    tree: &FormationTree<'_, f64>,
    input: &SampleInput<'_, f64>,
    room: LaneRoom<'_>,
    output: SampleOutput<'_, f64>,
    shape: impl Fn(usize, &Pose<f64>, (f64, f64), Twist<f64>) -> Result<Twist<f64>, Error>,
) -> Result<(), RobotError> {
    if tree.robots() < LANES_FROM {
        return tree.step_shaped(input, output, shape);
    }
    step_at_level(tree, input, room, output, shape)
}

/// `step`'s lanes, out of line so that the pair's sample compiles as it did without them
/// (inlined, they moved the compiler's other inlining choices: +2 % instructions for
/// experiment 1).
#[inline(never)]
fn step_at_level(
    tree: &FormationTree<'_, f64>,
    input: &SampleInput<'_, f64>,
    room: LaneRoom<'_>,
    output: SampleOutput<'_, f64>,
    shape: impl Fn(usize, &Pose<f64>, (f64, f64), Twist<f64>) -> Result<Twist<f64>, Error>,
) -> Result<(), RobotError> {
    match level() {
        #[cfg(target_arch = "x86_64")]
        Level::Avx2 => {
            // A call into code compiled for more than the baseline (this, `run_at`'s and
            // `advance_at_level`'s are the three): lf-core's AVX2 kernels are `unsafe fn`s
            // whose caller promises AVX2.
            #[allow(unsafe_code)]
            // SAFETY: `level()` is `Avx2` only where `Level::available` found AVX2 on this
            // processor (`force` and `parse` refuse it otherwise, `widest` skips it).
            unsafe {
                lf_core::avx2::step_lanes(tree, input, room, output, shape)
            }
        }
        // In two-lane registers the walk is faster robot after robot than level by level.
        _ => {
            let room = LaneRoom {
                levels: None,
                ..room
            };
            tree.step_lanes::<F64x4>(input, room, output, shape)
        }
    }
}

/// `kernel` at the current [`level`]: over `F64x4` at the baseline, in one AVX register at AVX2
/// (`lf_core::avx2::run`). For any number of robots: the caller chooses when lanes pay.
pub fn run<K: Kernel>(kernel: K) -> K::Output {
    run_at(level(), kernel)
}

/// [`run`] at `level` (the baseline where this processor cannot run it): for tests that
/// compare the levels without forcing every other sample's.
pub fn run_at<K: Kernel>(level: Level, kernel: K) -> K::Output {
    let level = if level.available() {
        level
    } else {
        Level::Baseline
    };
    match level {
        #[cfg(target_arch = "x86_64")]
        Level::Avx2 => {
            #[allow(unsafe_code)]
            // SAFETY: as in `step`, `Avx2` only where this processor has it.
            unsafe {
                lf_core::avx2::run(kernel)
            }
        }
        _ => kernel.run::<F64x4>(),
    }
}

/// `lf_core::batch::advance` at the current [`level`] (from [`LANES_FROM`] robots; below,
/// `Pose::advance` one robot at a time): each pose advanced by its command's twist for `h`
/// seconds, eq. (1) integrated exactly (the simulator's step 4).
pub fn advance(poses: &mut [Pose<f64>], commands: &[Saturated<f64>], h: f64) {
    if poses.len() < LANES_FROM {
        for (pose, u) in poses.iter_mut().zip(commands) {
            *pose = pose.advance(&u.twist, h);
        }
        return;
    }
    advance_at_level(poses, commands, h);
}

/// `advance`'s lanes, out of line as `step_at_level` is.
#[inline(never)]
fn advance_at_level(poses: &mut [Pose<f64>], commands: &[Saturated<f64>], h: f64) {
    match level() {
        #[cfg(target_arch = "x86_64")]
        Level::Avx2 => {
            #[allow(unsafe_code)]
            // SAFETY: as in `step`, `Avx2` only where this processor has it.
            unsafe {
                lf_core::avx2::advance(poses, commands, h)
            }
        }
        _ => lf_core::batch::advance::<F64x4>(poses, commands, h),
    }
}
