//! The `lf` command: list, run and sweep leader-follower scenarios, writing CSV and
//! Foxglove-ready MCAP logs; drive real robots and run the emulated lab. The terminal is this
//! crate's: arguments, progress bars, signals and exit codes (0 success, 1 a run that stopped
//! or an output that failed, 2 bad input, 130 / 143 signals).
//!
//! Two binaries run [`main`]: `lf`, and `lf-ros2`, which is `lf` with ROS 2 over DDS (the
//! `ros2` feature). An `lf` without it hands `lf drive --ros2` and `lf plant --ros2` to the
//! `lf-ros2` beside it.

mod drive;
mod plant;
mod replay;
mod ros2;
mod run;
mod session;
mod sweep;

use clap::{Parser, Subcommand};
use lf_sim::{BUILTIN, ScenarioFile};
use session::Failure;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "lf",
    version,
    about = "Leader-follower formation control with rigid-body behaviour (IFAC 2018)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the built-in scenarios.
    List,
    /// Run a scenario (a built-in name or a .toml file), write its logs and print a summary.
    Run(run::RunArgs),
    /// Run a scenario over a grid of parameters × seeds; one CSV row of metrics per run.
    Sweep(sweep::SweepArgs),
    /// Drive real robots in real time: Vicon frames or ROS 2 mocap topics in, each robot's
    /// servo link, chip or cmd_vel out.
    Drive(drive::DriveArgs),
    /// The emulated lab: the robots of a scenario on emulated servos, seen by an emulated Vicon
    /// (or, with --ros2, bases on cmd_vel and mocap topics).
    Plant(plant::PlantArgs),
    /// Recompute every tick of an `lf drive` log and print the largest differences.
    Replay(replay::ReplayArgs),
}

/// `lf list`: each built-in scenario with its description.
fn list() -> Result<u8, Failure> {
    for (name, source) in BUILTIN {
        let description = ScenarioFile::from_toml(source)
            .map(|f| f.description)
            .unwrap_or_default();
        println!("{name:<14} {description}");
    }
    Ok(0)
}

/// The command line, run: what `lf` and `lf-ros2` do.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        // Before anything is opened: lf-ros2 starts the command afresh.
        #[cfg(not(feature = "ros2"))]
        Command::Drive(args) if args.ros2 => Err(ros2::hand_over()),
        #[cfg(not(feature = "ros2"))]
        Command::Plant(args) if args.ros2 => Err(ros2::hand_over()),
        Command::List => list(),
        Command::Run(args) => run::run(args),
        Command::Sweep(args) => sweep::sweep(args),
        Command::Drive(args) => drive::drive(args),
        Command::Plant(args) => plant::plant(args),
        Command::Replay(args) => replay::replay(args),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(Failure::Input(m)) => {
            eprintln!("lf: {m}");
            ExitCode::from(2)
        }
        Err(Failure::Run(m)) => {
            eprintln!("lf: {m}");
            ExitCode::from(1)
        }
    }
}
