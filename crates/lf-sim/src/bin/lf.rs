//! `lf`: list and run leader-follower scenarios, writing CSV and Foxglove-ready MCAP logs.

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use lf_sim::{
    BUILTIN, CsvWriter, Frame, LongCsvWriter, McapLog, ParentTwistFile, RunOptions, Scenario,
    ScenarioFile, SimError, Simulator, Summarizer, sweep as sweeps,
};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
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
    Run(RunArgs),
    /// Run a scenario over a grid of parameters × seeds; one CSV row of metrics per run.
    Sweep(SweepArgs),
}

#[derive(clap::Args)]
struct SweepArgs {
    /// Built-in scenario name (see `lf list`) or path to a scenario .toml file.
    scenario: String,
    /// A parameter and its values, `FIELD=V1,V2,...` (the override names of Python's
    /// `lf.simulate`, or `section__field`); several --set make their Cartesian product, the
    /// first varying slowest. Values are TOML (`0.4`, `[0.1, 0.1, 0.02]`, `marching`).
    #[arg(long = "set", value_name = "FIELD=V1,V2,...")]
    set: Vec<String>,
    /// Seeds, `A..B` (from A up to B, B excluded) or one number.
    #[arg(long, value_name = "A..B", default_value = "0..1")]
    seeds: String,
    /// Measure the true poses (no quantization, jitter, delay or dropouts).
    #[arg(long)]
    no_noise: bool,
    /// Simulated time, s (default: the scenario's).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Control period T, s (default: the scenario's).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    period: Option<f64>,
    /// Where to write the CSV (default: standard output).
    #[arg(long, value_name = "FILE.csv")]
    out: Option<PathBuf>,
}

#[derive(clap::Args)]
struct RunArgs {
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
    /// MCAP log path (default: NAME.mcap in the current directory, NAME the scenario's name).
    #[arg(long, value_name = "PATH")]
    mcap: Option<PathBuf>,
    /// Also write the samples as CSV: a row per sample for two robots, a row per robot and
    /// sample for a formation (the columns: README, "The `lf` tool").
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
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = lf_sim::live::DEFAULT_ADDR)]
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

/// The CSV of a run in the layout it asked for.
enum Csv {
    Wide(CsvWriter<BufWriter<File>>),
    Long(LongCsvWriter<BufWriter<File>>),
}

impl Csv {
    fn write(&mut self, f: &Frame<'_>) -> std::io::Result<()> {
        match self {
            Csv::Wide(c) => f.pair().map_or(Ok(()), |s| c.write(&s)),
            Csv::Long(c) => c.write(f),
        }
    }

    fn finish(self) -> std::io::Result<()> {
        match self {
            Csv::Wide(c) => c.finish(),
            Csv::Long(c) => c.finish(),
        }
    }
}

/// Why `lf` failed: bad input, including an output path that cannot be created (exit 2), or
/// a failure while writing (exit 1).
enum Failure {
    Input(String),
    Run(String),
}

impl From<SimError> for Failure {
    fn from(e: SimError) -> Self {
        if e.is_input() {
            Failure::Input(e.to_string())
        } else {
            Failure::Run(e.to_string())
        }
    }
}

fn positive_flag(name: &str, v: Option<f64>, allow_zero: bool) -> Result<Option<f64>, Failure> {
    match v {
        Some(x) if !x.is_finite() || x < 0.0 || (!allow_zero && x == 0.0) => {
            Err(Failure::Input(format!(
                "--{name} must be {} and finite (got {x})",
                if allow_zero {
                    "non-negative"
                } else {
                    "positive"
                }
            )))
        }
        other => Ok(other),
    }
}

fn create(path: &Path) -> Result<BufWriter<File>, Failure> {
    File::create(path)
        .map(BufWriter::new)
        .map_err(|e| Failure::Input(format!("cannot create {}: {e}", path.display())))
}

fn csv_name(args: &RunArgs) -> String {
    args.csv
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_default()
}

/// A bar on stderr for runs long enough to wait for (indicatif hides it off a terminal).
fn progress_bar(samples: usize) -> ProgressBar {
    if samples < 100_000 {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(samples as u64);
    if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} samples, {eta} left") {
        bar.set_style(style);
    }
    bar
}

/// Exit codes beyond 0 and 1: a run ended by SIGINT or SIGTERM (128 + the signal).
const EXIT_SIGINT: u8 = 130;
const EXIT_SIGTERM: u8 = 143;

fn run(args: &RunArgs) -> Result<u8, Failure> {
    let duration = positive_flag("duration", args.duration, true)?;
    let period = positive_flag("period", args.period, false)?;
    let base = Scenario::load(&args.scenario)?;
    let mut options = RunOptions {
        duration,
        period,
        noise: !args.no_noise,
        ..RunOptions::default()
    };
    if let Some(source) = args.parent_twist {
        let name = if source == TwistSource::Estimated {
            "estimated"
        } else {
            "commanded"
        };
        options
            .overrides
            .push(("parent_twist".into(), toml::Value::String(name.into())));
    }
    let scenario = base.configured(&options)?;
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
    // Open both outputs before running, so that a bad path fails fast as bad input; then
    // stream: each sample goes to the files and the summary as it is made, so a long run
    // needs no memory for its samples and shows a progress bar.
    let mcap = (!args.no_mcap).then(|| {
        args.mcap
            .clone()
            .unwrap_or_else(|| PathBuf::from(format!("{}.mcap", scenario.name())))
    });
    let mcap_name = mcap
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    let live = match &args.live {
        Some(addr) => Some(lf_sim::LiveOptions::parse(addr, &args.speed)?),
        None => None,
    };
    let csv_failed =
        |e: std::io::Error| Failure::Run(format!("cannot write {}: {e}", csv_name(args)));
    let mut csv = match args.csv.as_deref() {
        Some(path) if long => Some(Csv::Long(
            LongCsvWriter::new(create(path)?, &scenario).map_err(csv_failed)?,
        )),
        Some(path) => Some(Csv::Wide(
            CsvWriter::new(create(path)?).map_err(csv_failed)?,
        )),
        None => None,
    };
    let file = match &mcap {
        Some(path) => Some(create(path)?),
        None => None,
    };
    let mcap_failed = |e: SimError| {
        if e.is_input() {
            Failure::Input(e.to_string())
        } else {
            Failure::Run(format!("cannot write {mcap_name}: {e}"))
        }
    };
    let mut log = McapLog::new(file, live.as_ref(), &scenario, args.seed).map_err(mcap_failed)?;
    let mut sim = Simulator::new(&scenario, args.seed);
    let mut summarizer = Summarizer::new(&scenario);
    let bar = progress_bar(sim.sample_count());
    // SIGINT and SIGTERM end the run after the sample in progress: both files are finished
    // (the MCAP with its summary section, marked interrupted), the summary printed.
    let signal = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    for s in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_usize(s, std::sync::Arc::clone(&signal), s as usize)
            .map_err(|e| Failure::Run(format!("cannot handle signals: {e}")))?;
    }
    let interrupted = || signal.load(std::sync::atomic::Ordering::Relaxed) != 0;
    if let Some(live) = log.live() {
        println!(
            "live              {} (Foxglove: Open connection > Foxglove WebSocket)",
            live.ws_url()
        );
        println!("open              {}", live.app_url());
        if !args.no_wait {
            eprintln!("lf: waiting for Foxglove to connect and subscribe (Ctrl-C to give up)");
            live.wait_for_client(&mut || interrupted());
        }
    }
    let (mut stop, mut failure) = (None, None);
    while let Some(step) = sim.step() {
        // A signal (also one while waiting for a viewer) ends the run before the next sample.
        if interrupted() {
            break;
        }
        let frame = match step {
            Ok(frame) => frame,
            Err(s) => {
                stop = Some(s);
                break;
            }
        };
        if let Some(live) = log.live()
            && !live.pace(frame.t, &mut || interrupted())
        {
            break;
        }
        summarizer.push(&frame);
        let written = csv
            .as_mut()
            .map_or(Ok(()), |c| c.write(&frame))
            .map_err(csv_failed)
            .and_then(|()| log.write(&frame).map_err(mcap_failed));
        if let Err(e) = written {
            failure = Some(e);
            break;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    // Finish both files even after a failure of one of them: each holds what it received.
    let mut summary = summarizer.finish(stop.clone());
    let caught = signal.load(std::sync::atomic::Ordering::Relaxed);
    summary.interrupted = match caught {
        0 => None,
        s if s == signal_hook::consts::SIGINT as usize => Some("SIGINT"),
        _ => Some("SIGTERM"),
    };
    let csv_done = csv.map_or(Ok(()), |c| c.finish().map_err(csv_failed));
    let (mcap_done, server) = match log.finish(&summary) {
        Ok((_, server)) => (Ok(()), server),
        Err(e) => (Err(mcap_failed(e)), None),
    };
    if let Some(f) = failure {
        return Err(f);
    }
    csv_done?;
    mcap_done?;

    println!(
        "scenario          {} ({})",
        scenario.name(),
        scenario.file.description
    );
    println!(
        "run               T = {} s, duration = {} s, noise {}, seed {}{}",
        scenario.period_secs,
        scenario.duration_secs,
        if scenario.noise.enabled { "on" } else { "off" },
        args.seed,
        if scenario.parent_twist == ParentTwistFile::Estimated {
            ", parent twists estimated from measured poses"
        } else {
            ""
        }
    );
    let mut text = String::new();
    summary
        .write(&mut text, args.verbose)
        .map_err(|e| Failure::Run(e.to_string()))?;
    print!("{text}");
    if let Some(path) = &args.csv {
        println!("csv               {}", path.display());
    }
    if let Some(path) = &mcap {
        println!("mcap              {}", path.display());
    }
    if let Some(server) = server {
        use lf_sim::live::Status;
        let what = format!(
            "{} samples, t = 0 … {:.3} s",
            summary.samples,
            summary.samples.saturating_sub(1) as f64 * scenario.period_secs
        );
        server.publish_status(match (&stop, summary.interrupted) {
            (Some(stop), _) => {
                Status::error(format!("the controller stopped the run: {stop} ({what})"))
            }
            (_, Some(signal)) => Status::warning(format!("interrupted by {signal} ({what})")),
            _ => Status::info(format!(
                "the run is over ({what}); lf serves it until Ctrl-C"
            )),
        });
        // Serve until Ctrl-C: connected viewers stay connected for as long as they look, also
        // at a run the controller stopped, and one that connects now still gets the scene.
        if summary.interrupted.is_none() {
            eprintln!("lf: the run is over; serving it until Ctrl-C");
            while !interrupted() {
                std::thread::sleep(std::time::Duration::from_millis(50));
            }
            signal.store(0, std::sync::atomic::Ordering::Relaxed);
        }
        server.stop();
    }
    if let Some(stop) = stop {
        eprintln!(
            "lf: {stop}; the logs hold the {} samples before it",
            summary.samples
        );
        return Ok(1);
    }
    if let Some(signal) = summary.interrupted {
        eprintln!(
            "lf: interrupted by {signal}; the logs hold the {} samples run",
            summary.samples
        );
        return Ok(if signal == "SIGINT" {
            EXIT_SIGINT
        } else {
            EXIT_SIGTERM
        });
    }
    Ok(0)
}

/// One `--set` value: TOML where it parses as a value, else a bare string (`marching`).
fn toml_value(token: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {token}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(token.to_string()))
}

/// Splits `V1,V2,...` at the commas outside brackets and braces.
fn values(list: &str) -> Vec<&str> {
    let (mut out, mut depth, mut start) = (Vec::new(), 0_i32, 0);
    for (i, c) in list.char_indices() {
        match c {
            '[' | '{' => depth += 1,
            ']' | '}' => depth -= 1,
            ',' if depth == 0 => {
                out.push(list[start..i].trim());
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(list[start..].trim());
    out
}

fn seeds(spec: &str) -> Result<Vec<u64>, Failure> {
    let bad = || {
        Failure::Input(format!(
            "--seeds {spec}: expected A..B with 0 <= A < B, or one seed"
        ))
    };
    match spec.split_once("..") {
        Some((a, b)) => {
            let (a, b): (u64, u64) = (
                a.trim().parse().map_err(|_| bad())?,
                b.trim().parse().map_err(|_| bad())?,
            );
            if a >= b {
                return Err(bad());
            }
            Ok((a..b).collect())
        }
        None => Ok(vec![spec.trim().parse().map_err(|_| bad())?]),
    }
}

/// A CSV field: as it is, or quoted (RFC 4180) when it holds a comma, a quote or a newline.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

fn sweep(args: &SweepArgs) -> Result<u8, Failure> {
    use std::io::Write as _;
    let duration = positive_flag("duration", args.duration, true)?;
    let period = positive_flag("period", args.period, false)?;
    let base = Scenario::load(&args.scenario)?;
    let mut grid: Vec<(String, Vec<String>)> = Vec::new();
    for set in &args.set {
        let Some((field, list)) = set.split_once('=') else {
            return Err(Failure::Input(format!(
                "--set {set}: expected FIELD=V1,V2,..."
            )));
        };
        let vals: Vec<String> = values(list).into_iter().map(str::to_string).collect();
        if field.trim().is_empty() || vals.iter().any(String::is_empty) {
            return Err(Failure::Input(format!(
                "--set {set}: a field and at least one value"
            )));
        }
        grid.push((field.trim().to_string(), vals));
    }
    let seeds = seeds(&args.seeds)?;
    // The Cartesian product, the first --set varying slowest; every point validated first.
    let mut points: Vec<Vec<usize>> = vec![Vec::new()];
    for (_, vals) in &grid {
        points = points
            .into_iter()
            .flat_map(|p| {
                (0..vals.len()).map(move |i| {
                    let mut q = p.clone();
                    q.push(i);
                    q
                })
            })
            .collect();
    }
    let mut scenarios = Vec::with_capacity(points.len());
    for (index, point) in points.iter().enumerate() {
        let overrides: Vec<(String, toml::Value)> = grid
            .iter()
            .zip(point)
            .map(|((field, vals), &i)| (field.clone(), toml_value(&vals[i])))
            .collect();
        let options = RunOptions {
            overrides,
            duration,
            period,
            noise: !args.no_noise,
        };
        let described: Vec<String> = grid
            .iter()
            .zip(point)
            .map(|((field, vals), &i)| format!("{field}={}", vals[i]))
            .collect();
        scenarios.push(base.configured(&options).map_err(|e| {
            Failure::Input(format!("point {index} ({}): {e}", described.join(", ")))
        })?);
    }
    let mut out: Box<dyn std::io::Write> = match &args.out {
        Some(path) => Box::new(create(path)?),
        None => Box::new(std::io::stdout().lock()),
    };
    let write_failed = |e: std::io::Error| Failure::Run(format!("cannot write the sweep: {e}"));
    let runs: Vec<(usize, u64)> = (0..scenarios.len())
        .flat_map(|p| seeds.iter().map(move |&s| (p, s)))
        .collect();
    let pair = base.robots() == 2;
    let bar = if runs.len() >= 1_000 {
        let bar = ProgressBar::new(runs.len() as u64);
        if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {eta} left") {
            bar.set_style(style);
        }
        bar
    } else {
        ProgressBar::hidden()
    };
    let mut header_done = false;
    for chunk in runs.chunks(2_048) {
        let kept = sweeps::sweep(&scenarios, chunk, &[]);
        let summaries: Vec<&lf_sim::Summary> = kept.iter().flatten().map(|k| &k.summary).collect();
        let columns = sweeps::metric_columns(&summaries, pair);
        if !header_done {
            let mut head = vec!["point".to_string()];
            head.extend(grid.iter().map(|(f, _)| csv_field(f)));
            head.push("seed".into());
            head.extend(columns.iter().map(|(n, _)| (*n).to_string()));
            head.push("stop".into());
            writeln!(out, "{}", head.join(",")).map_err(write_failed)?;
            header_done = true;
        }
        for (row, &(p, seed)) in chunk.iter().enumerate() {
            let mut fields = vec![p.to_string()];
            fields.extend(
                grid.iter()
                    .zip(&points[p])
                    .map(|((_, vals), &i)| csv_field(&vals[i])),
            );
            fields.push(seed.to_string());
            for (_, values) in &columns {
                let v = values[row];
                fields.push(if v.is_nan() {
                    String::new()
                } else {
                    format!("{v:?}")
                });
            }
            let stop = summaries[row]
                .stop
                .as_ref()
                .map(|s| s.to_string())
                .unwrap_or_default();
            fields.push(csv_field(&stop));
            writeln!(out, "{}", fields.join(",")).map_err(write_failed)?;
        }
        bar.inc(chunk.len() as u64);
    }
    bar.finish_and_clear();
    out.flush().map_err(write_failed)?;
    if let Some(path) = &args.out {
        eprintln!(
            "lf: {} runs ({} points × {} seeds) in {}",
            runs.len(),
            scenarios.len(),
            seeds.len(),
            path.display()
        );
    }
    Ok(0)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::List => {
            for (name, source) in BUILTIN {
                let description = ScenarioFile::from_toml(source)
                    .map(|f| f.description)
                    .unwrap_or_default();
                println!("{name:<14} {description}");
            }
            Ok(0)
        }
        Command::Run(args) => run(args),
        Command::Sweep(args) => sweep(args),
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
