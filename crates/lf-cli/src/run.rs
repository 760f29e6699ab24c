//! `lf run`: one scenario in simulated time, streamed to its files and summary.

use crate::session::{
    Failure, OutputPaths, Outputs, Signals, announce_live, exit_code, positive_flag, print_report,
    progress_bar, serve_until_interrupted,
};
use lf_foxglove::LiveOptions;
use lf_sim::{RunOptions, Scenario, Simulator, Stop, Summarizer, Summary};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct RunArgs {
    /// Built-in scenario name (see `lf list`) or path to a scenario .toml file.
    scenario: String,
    /// Simulated time, s (default: the scenario's).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Control period T, s (default: the scenario's, the paper's 0.117 s).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    period: Option<f64>,
    /// Seed of the measurement noise.
    #[arg(long, value_name = "N", default_value_t = 0)]
    seed: u64,
    /// Measure the true poses (no quantization, jitter, delay or dropouts).
    #[arg(long)]
    no_noise: bool,
    /// Run without the scenario's safety filter between robots (`[safety]`), to see what it
    /// prevents.
    #[arg(long)]
    no_safety: bool,
    /// MCAP log path (default: NAME.mcap in the current directory, NAME the scenario's name).
    #[arg(long, value_name = "PATH")]
    mcap: Option<PathBuf>,
    /// Also write the samples as CSV: a row per sample for two robots, a row per robot and
    /// sample for a formation (the columns: docs/scenarios.md, "CSV").
    #[arg(long, value_name = "PATH")]
    csv: Option<PathBuf>,
    /// The CSV layout: `wide` (a row per sample, two robots only) or `long` (a row per robot
    /// and sample, any run).
    #[arg(long, value_enum, value_name = "FORMAT")]
    csv_format: Option<CsvFormat>,
    /// What each follower feeds forward as its parent's twist: the parent's command
    /// (`commanded`, shared commands) or a finite difference of its measured poses
    /// (`estimated`, no communication). Default: the scenario's (`parent_twist`).
    #[arg(long, value_enum, value_name = "SOURCE")]
    parent_twist: Option<TwistSource>,
    /// List every edge of a formation in the summary, not only the slowest few.
    #[arg(long)]
    verbose: bool,
    /// Show the run live in the Foxglove app: serve the log's channels on a WebSocket at
    /// ADDR (default 127.0.0.1:8765; 0.0.0.0:PORT for other machines), print the link that
    /// opens the app on it, wait for the app to subscribe, run at --speed, then keep serving
    /// until Ctrl-C. The MCAP is still written (see --no-mcap).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = lf_foxglove::live::DEFAULT_ADDR)]
    live: Option<String>,
    /// With --live: simulated seconds per second (1 = real time, 0.5 half speed), or `max`
    /// for as fast as it runs.
    #[arg(long, value_name = "X|max", default_value = "1", requires = "live")]
    speed: String,
    /// With --live: start at once instead of waiting for a client to subscribe (a viewer
    /// that connects later sees the run from then on).
    #[arg(long, requires = "live")]
    no_wait: bool,
    /// Write no MCAP log (with --live: only watch).
    #[arg(long, conflicts_with = "mcap")]
    no_mcap: bool,
    /// Also write the run as a ROS 2 bag (rosbag2, MCAP storage) in the new directory DIR:
    /// `/tf`, each robot's `/<robot>/pose` and `/<robot>/cmd_vel` (docs/ros2.md).
    #[arg(long, value_name = "DIR")]
    ros2_bag: Option<PathBuf>,
}

#[derive(Clone, Copy, PartialEq, clap::ValueEnum)]
enum CsvFormat {
    Wide,
    Long,
}

#[derive(Clone, Copy, PartialEq, clap::ValueEnum)]
enum TwistSource {
    Commanded,
    Estimated,
}

/// The scenario as the flags configure it.
fn configure(args: &RunArgs) -> Result<Scenario, Failure> {
    let mut options = RunOptions {
        duration: positive_flag("duration", args.duration, true)?,
        period: positive_flag("period", args.period, false)?,
        noise: !args.no_noise,
        ..RunOptions::default()
    };
    if let Some(source) = args.parent_twist {
        let name = match source {
            TwistSource::Estimated => "estimated",
            TwistSource::Commanded => "commanded",
        };
        options
            .overrides
            .push(("parent_twist".into(), toml::Value::String(name.into())));
    }
    if args.no_safety {
        options
            .overrides
            .push(("safety".into(), toml::Value::Boolean(false)));
    }
    Ok(Scenario::load(&args.scenario)?.configured(&options)?)
}

/// Where the frames go: the CSV in its layout, the MCAP unless `--no-mcap`, the live view.
fn output_paths(args: &RunArgs, scenario: &Scenario) -> Result<OutputPaths, Failure> {
    let long = match args.csv_format {
        Some(CsvFormat::Long) => true,
        Some(CsvFormat::Wide) if scenario.robots() != 2 => {
            return Err(Failure::Input(format!(
                "--csv-format wide is the two-robot layout; {} has {} robots (use long)",
                scenario.name(),
                scenario.robots()
            )));
        }
        _ => scenario.robots() != 2,
    };
    let mcap = (!args.no_mcap).then(|| {
        args.mcap
            .clone()
            .unwrap_or_else(|| PathBuf::from(format!("{}.mcap", scenario.name())))
    });
    let live = match &args.live {
        Some(addr) => Some(LiveOptions::parse(addr, &args.speed)?),
        None => None,
    };
    Ok(OutputPaths {
        csv: args.csv.clone().map(|p| (p, long)),
        mcap,
        live,
        ros2_bag: args.ros2_bag.clone(),
    })
}

/// The sampled loop: every frame to the summary and the outputs until the duration ends, the
/// controller stops, an output fails or a signal comes (checked before each sample, which also
/// covers one that came while waiting for a viewer).
fn simulate(
    scenario: &Scenario,
    seed: u64,
    outputs: &mut Outputs,
    signals: &Signals,
) -> (Summary, Option<Stop>, Option<Failure>) {
    if scenario.robots() >= lf_sim::PIPELINE_ROBOTS && outputs.live().is_none() {
        return simulate_pipelined(scenario, seed, outputs, signals);
    }
    let mut summarizer = Summarizer::new(scenario);
    let mut sim = match Simulator::new(scenario, seed) {
        Ok(sim) => sim,
        Err(stop) => return (summarizer.finish(Some(stop.clone())), Some(stop), None),
    };
    let bar = progress_bar(sim.sample_count(), 100_000, "samples");
    let (mut stop, mut failure) = (None, None);
    while let Some(step) = sim.step() {
        if signals.interrupted() {
            break;
        }
        let frame = match step {
            Ok(frame) => frame,
            Err(s) => {
                stop = Some(s);
                break;
            }
        };
        if let Some(live) = outputs.live()
            && !live.pace(frame.t, &mut || signals.interrupted())
        {
            break;
        }
        summarizer.push(&frame);
        if let Err(e) = outputs.write(&frame) {
            failure = Some(e);
            break;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let mut summary = summarizer.finish(stop.clone());
    summary.interrupted = signals.caught();
    (summary, stop, failure)
}

/// [`simulate`] in two stages (`lf_sim::simulate_pipelined`): this thread steps the simulator;
/// a second one pushes each frame into the summary and writes it.
fn simulate_pipelined(
    scenario: &Scenario,
    seed: u64,
    outputs: &mut Outputs,
    signals: &Signals,
) -> (Summary, Option<Stop>, Option<Failure>) {
    let mut summarizer = Summarizer::new(scenario);
    let bar = progress_bar(scenario.sample_count(), 100_000, "samples");
    let consume = |frame: &lf_sim::Sample<'_>| {
        summarizer.push(frame);
        outputs.write(frame)
    };
    let proceed = || {
        bar.inc(1);
        !signals.interrupted()
    };
    let ended = lf_sim::simulate_pipelined(scenario, seed, consume, proceed);
    bar.finish_and_clear();
    let failure = if ended.panicked {
        Some(Failure::Run("the summary's thread panicked".into()))
    } else {
        ended.failure
    };
    let mut summary = summarizer.finish(ended.stop.clone());
    summary.interrupted = signals.caught();
    (summary, ended.stop, failure)
}

/// `lf run`: exit 0 when the duration ran, 1 when the controller stopped it, 130 / 143 on
/// SIGINT / SIGTERM.
pub fn run(args: &RunArgs) -> Result<u8, Failure> {
    let scenario = configure(args)?;
    let paths = output_paths(args, &scenario)?;
    let mut outputs = Outputs::open(&paths, &scenario, args.seed)?;
    let signals = Signals::register()?;
    announce_live(&outputs, args.no_wait, &signals);
    let (summary, stop, failure) = simulate(&scenario, args.seed, &mut outputs, &signals);
    let (finished, server) = outputs.finish(&summary);
    if let Some(f) = failure {
        return Err(f);
    }
    finished?;
    print_report(&scenario, args.seed, &summary, args.verbose, &paths)?;
    if let Some(server) = server {
        serve_until_interrupted(
            server,
            &summary,
            stop.as_ref(),
            scenario.period_secs,
            &signals,
        );
    }
    Ok(exit_code(&summary, stop.as_ref()))
}
