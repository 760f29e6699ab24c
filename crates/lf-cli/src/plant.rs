//! `lf plant`: the emulated lab that `lf drive` is tested against (docs/real-robots.md,
//! "A dry run"): the scenario's robots moving in wall-clock time by their emulated servos,
//! each robot's servos on a pseudo-terminal, the measured poses sent as Vicon datagrams.

use crate::session::{Failure, Signals, positive_flag, span};
#[cfg(feature = "ros2")]
use lf_plant::Emulation;
use lf_plant::{Plant, PlantOptions};
use lf_sim::Scenario;
use std::io::Write;
use std::net::{SocketAddr, ToSocketAddrs};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct PlantArgs {
    /// Built-in scenario name or path to a scenario .toml file: the robots and their starts.
    scenario: String,
    /// Where to send the Vicon datagrams, HOST:PORT (where `lf drive --vicon` listens).
    #[arg(
        long,
        value_name = "HOST:PORT",
        required_unless_present = "ros2",
        conflicts_with = "ros2"
    )]
    vicon_to: Option<String>,
    /// The lab on the ROS 2 graph (node lf_plant): each robot a base taking its cmd_vel
    /// (--ros2-cmd), the poses published as --ros2-poses says (docs/ros2.md).
    #[arg(long, conflicts_with_all = ["missing", "cut", "capture"])]
    pub(crate) ros2: bool,
    #[command(flatten)]
    ros2_args: crate::ros2::Ros2Args,
    /// Vicon frames a second.
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 100.0,
        allow_negative_numbers = true
    )]
    rate: f64,
    /// Seed of the motion capture's noise.
    #[arg(long, value_name = "N", default_value_t = 0)]
    seed: u64,
    /// Send the true poses (no quantization, jitter, delay or dropouts).
    #[arg(long)]
    no_noise: bool,
    /// Run this long, s (default: until SIGINT or SIGTERM).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Write the true poses as the long CSV, a row per robot and Vicon frame.
    #[arg(long, value_name = "PATH")]
    csv: Option<PathBuf>,
    /// Append every byte each robot's bus receives to DIR/ROBOT.bin, and when it came to
    /// DIR/ROBOT.times (a line `UNIX_SECONDS BYTES` a read: the bytes received by then).
    #[arg(long, value_name = "DIR")]
    capture: Option<PathBuf>,
    /// A servo that does not exist, ROBOT:ID (a fault to test against).
    #[arg(long, value_name = "ROBOT:ID")]
    missing: Vec<String>,
    /// Close a robot's bus after S seconds, ROBOT=S (the port gone: a fault to test against).
    #[arg(long, value_name = "ROBOT=S")]
    cut: Vec<String>,
}

fn robot_index(scenario: &Scenario, name: &str, flag: &str) -> Result<usize, Failure> {
    scenario
        .names
        .iter()
        .position(|n| n == name)
        .ok_or_else(|| {
            Failure::Input(format!(
                "{flag}: '{name}' is not a robot of {} ({})",
                scenario.name(),
                scenario.names.join(", ")
            ))
        })
}

/// `lf plant --ros2`: the lab on the ROS 2 graph.
#[cfg(feature = "ros2")]
fn ros2_plant(args: &PlantArgs, scenario: &Scenario, emulation: &Emulation) -> Result<u8, Failure> {
    let flags = args.ros2_args.parse()?;
    let signals = Signals::register()?;
    let mut graph = flags.join("lf_plant")?;
    let mut lab = lf_ros2_node::Ros2Lab::open(
        &mut graph,
        &flags.poses,
        &flags.cmd,
        &scenario.names,
        &scenario.mocap_names,
        &flags.frame,
        scenario.drive,
    )
    .map_err(|e| Failure::Input(e.to_string()))?;
    println!("{}", flags.line(&graph));
    let _ = std::io::stdout().flush();
    let errors = lf_plant::emulate(scenario, emulation, &mut lab, &|| signals.interrupted())
        .map_err(|e| Failure::Run(format!("the plant failed: {e}")))?;
    println!(
        "cmd_vel           {} taken, {} dropped (not finite)",
        lab.taken, lab.dropped
    );
    print_errors(scenario, &errors);
    Ok(0)
}

/// `lf plant`.
pub fn plant(args: &PlantArgs) -> Result<u8, Failure> {
    let scenario = Scenario::load(&args.scenario)?;
    let rate = positive_flag("rate", Some(args.rate), false)?.unwrap_or(100.0);
    let duration = match positive_flag("duration", args.duration, false)? {
        Some(d) => Some(span("--duration", d)?),
        None => None,
    };
    if args.ros2 {
        // Without DDS, main has handed the command to lf-ros2 before this.
        #[cfg(not(feature = "ros2"))]
        return Err(crate::ros2::hand_over());
        #[cfg(feature = "ros2")]
        return ros2_plant(
            args,
            &scenario,
            &Emulation {
                rate_hz: rate,
                seed: args.seed,
                noise: !args.no_noise,
                duration,
                csv: args.csv.clone(),
            },
        );
    }
    let spoken = args.vicon_to.as_deref().unwrap_or_default();
    let vicon_to: SocketAddr = spoken
        .to_socket_addrs()
        .ok()
        .and_then(|mut a| a.next())
        .ok_or_else(|| Failure::Input(format!("--vicon-to {spoken}: expected HOST:PORT")))?;
    lf_drive::ViconOptions::check_names(&scenario.mocap_names).map_err(Failure::Input)?;
    let mut missing = Vec::new();
    for m in &args.missing {
        let bad = || Failure::Input(format!("--missing {m}: expected ROBOT:ID with ID 0 to 253"));
        let (robot, id) = m.rsplit_once(':').ok_or_else(bad)?;
        let id: u8 = id.parse().ok().filter(|&i| i <= 253).ok_or_else(bad)?;
        missing.push((robot_index(&scenario, robot, "--missing")?, id));
    }
    let mut cut = Vec::new();
    for c in &args.cut {
        let bad = || Failure::Input(format!("--cut {c}: expected ROBOT=SECONDS"));
        let (robot, after) = c.split_once('=').ok_or_else(bad)?;
        let after: f64 = after
            .parse()
            .ok()
            .filter(|s: &f64| s.is_finite() && *s >= 0.0)
            .ok_or_else(bad)?;
        cut.push((
            robot_index(&scenario, robot, "--cut")?,
            span(&format!("--cut {robot}="), after)?,
        ));
    }
    if let Some(dir) = &args.capture {
        std::fs::create_dir_all(dir)
            .map_err(|e| Failure::Input(format!("--capture {}: {e}", dir.display())))?;
    }
    let options = PlantOptions {
        vicon_to,
        rate_hz: rate,
        seed: args.seed,
        noise: !args.no_noise,
        duration,
        csv: args.csv.clone(),
        capture: args.capture.clone(),
        missing,
        cut,
    };
    let signals = Signals::register()?;
    let mut plant = Plant::open(&scenario, options)
        .map_err(|e| Failure::Run(format!("cannot open the emulated buses: {e}")))?;
    for (name, path) in plant.buses() {
        println!("bus {name} {}", path.display());
    }
    println!("vicon {vicon_to}");
    let _ = std::io::stdout().flush();
    let errors = plant
        .run(&|| signals.interrupted())
        .map_err(|e| Failure::Run(format!("the plant failed: {e}")))?;
    print_errors(&scenario, &errors);
    Ok(0)
}

/// Each edge's true errors at the end and the worst of the last 2 s.
fn print_errors(scenario: &Scenario, errors: &[lf_plant::EdgeError]) {
    for e in errors {
        let name = scenario.names.get(e.robot).cloned().unwrap_or_default();
        let parent = scenario
            .parent(e.robot)
            .and_then(|p| scenario.names.get(p))
            .cloned()
            .unwrap_or_default();
        println!(
            "true error {name} -> {parent} e_d={:.6} e_alpha={:.6} e_theta={:.6} worst_2s e_d={:.6} e_alpha={:.6} e_theta={:.6}",
            e.last[0], e.last[1], e.last[2], e.worst[0], e.worst[1], e.worst[2]
        );
    }
}
