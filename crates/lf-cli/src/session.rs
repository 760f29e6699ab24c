//! What every command that runs a formation shares, whatever its clock: bad input against a
//! failed run, the signals that end a run cleanly, the progress bar, the run's files (CSV and
//! the Foxglove log, opened before the first sample so that a bad path is bad input), and the
//! report at the end. `lf run` drives them with simulated time.

use indicatif::{ProgressBar, ProgressStyle};
use lf_foxglove::live::Status;
use lf_foxglove::{Live, LiveOptions, McapLog};
use lf_sim::{
    CsvWriter, LongCsvWriter, ParentTwistFile, Sample, Scenario, ScenarioError, Stop, Summary,
};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

/// Why a command failed: bad input, including an output path that cannot be created (exit 2),
/// or a failure while running or writing (exit 1).
pub enum Failure {
    Input(String),
    Run(String),
}

impl From<ScenarioError> for Failure {
    fn from(e: ScenarioError) -> Self {
        if e.is_input() {
            Failure::Input(e.to_string())
        } else {
            Failure::Run(e.to_string())
        }
    }
}

/// The exit code of a run ended by SIGINT or SIGTERM (128 + the signal), `lf run`'s as
/// `lf drive`'s.
pub use lf_drive::exit_code_of;

/// A flag that must be positive (or, with `allow_zero`, non-negative) and finite.
pub fn positive_flag(name: &str, v: Option<f64>, allow_zero: bool) -> Result<Option<f64>, Failure> {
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

/// The longest span the real-time loop's clocks take, s (136 years: any longer is a typo).
pub const MAX_SPAN_SECS: u64 = 1 << 32;

/// `secs` (already checked finite and not negative) as a span of the real-time loop; `what`
/// names it in the refusal (a flag, `--stale`, or a scenario field).
pub fn span(what: &str, secs: f64) -> Result<Duration, Failure> {
    Duration::try_from_secs_f64(secs)
        .ok()
        .filter(|d| d.as_secs() <= MAX_SPAN_SECS)
        .ok_or_else(|| {
            Failure::Input(format!(
                "{what} {secs:e} s: too long for the real-time loop (at most {MAX_SPAN_SECS} s)"
            ))
        })
}

/// Creates an output file; a path that cannot be created is bad input.
pub fn create(path: &Path) -> Result<BufWriter<File>, Failure> {
    File::create(path)
        .map(BufWriter::new)
        .map_err(|e| Failure::Input(format!("cannot create {}: {e}", path.display())))
}

/// A bar on stderr for work long enough to wait for (`count ≥ from`; indicatif hides it off a
/// terminal), counting `unit`s.
pub fn progress_bar(count: usize, from: usize, unit: &str) -> ProgressBar {
    if count < from {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(count as u64);
    if let Ok(style) =
        ProgressStyle::with_template(&format!("{{bar:40}} {{pos}}/{{len}} {unit}, {{eta}} left"))
    {
        bar.set_style(style);
    }
    bar
}

/// SIGINT and SIGTERM, caught: a run checks [`Signals::interrupted`] between samples and ends
/// cleanly (files finished, summary printed) instead of dying mid-write.
pub struct Signals(Arc<AtomicUsize>);

impl Signals {
    /// Catches SIGINT and SIGTERM from now on.
    pub fn register() -> Result<Self, Failure> {
        let caught = Arc::new(AtomicUsize::new(0));
        for s in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            signal_hook::flag::register_usize(s, Arc::clone(&caught), s as usize)
                .map_err(|e| Failure::Run(format!("cannot handle signals: {e}")))?;
        }
        Ok(Self(caught))
    }

    /// Whether a signal has come.
    pub fn interrupted(&self) -> bool {
        self.0.load(Ordering::Relaxed) != 0
    }

    /// The signal that came, by name.
    pub fn caught(&self) -> Option<&'static str> {
        match self.0.load(Ordering::Relaxed) {
            0 => None,
            s if s == signal_hook::consts::SIGINT as usize => Some("SIGINT"),
            _ => Some("SIGTERM"),
        }
    }

    /// Forgets the signal that came (it was handled).
    pub fn clear(&self) {
        self.0.store(0, Ordering::Relaxed);
    }
}

/// The CSV of a run in the layout it asked for.
enum Csv {
    Wide(CsvWriter<BufWriter<File>>),
    Long(LongCsvWriter<BufWriter<File>>),
}

impl Csv {
    fn write(&mut self, f: &Sample<'_>) -> std::io::Result<()> {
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

/// Where a run's samples go, as asked on the command line.
pub struct OutputPaths {
    /// The CSV, if any, and whether in the long layout.
    pub csv: Option<(PathBuf, bool)>,
    /// The MCAP, if any.
    pub mcap: Option<PathBuf>,
    /// The live view, if any.
    pub live: Option<LiveOptions>,
    /// The ROS 2 bag's directory, if any.
    pub ros2_bag: Option<PathBuf>,
}

/// A run's files and live view, open: every sample goes to each as it is made, so that a long
/// run needs no memory for its samples. After a failure of one, both are still finished, each
/// holding what it received.
pub struct Outputs {
    csv: Option<Csv>,
    /// `None` with neither an MCAP nor a live view: no message is built at all.
    log: Option<McapLog<BufWriter<File>>>,
    bag: Option<lf_ros2::RunBag>,
    csv_name: String,
    mcap_name: String,
}

impl Outputs {
    /// Opens every output before the run, so that a bad path fails fast as bad input.
    pub fn open(paths: &OutputPaths, scenario: &Scenario, seed: u64) -> Result<Self, Failure> {
        let display = |p: Option<&PathBuf>| p.map(|p| p.display().to_string()).unwrap_or_default();
        let csv_name = display(paths.csv.as_ref().map(|(p, _)| p));
        let mcap_name = display(paths.mcap.as_ref());
        let csv_failed = |e: std::io::Error| Failure::Run(format!("cannot write {csv_name}: {e}"));
        let csv = match &paths.csv {
            Some((path, true)) => Some(Csv::Long(
                LongCsvWriter::new(create(path)?, scenario).map_err(csv_failed)?,
            )),
            Some((path, false)) => Some(Csv::Wide(
                CsvWriter::new(create(path)?).map_err(csv_failed)?,
            )),
            None => None,
        };
        let file = match &paths.mcap {
            Some(path) => Some(create(path)?),
            None => None,
        };
        let log = if file.is_some() || paths.live.is_some() {
            Some(
                McapLog::new(file, paths.live.as_ref(), scenario, seed)
                    .map_err(|e| mcap_failure(&mcap_name, e))?,
            )
        } else {
            None
        };
        let bag = match &paths.ros2_bag {
            Some(dir) => Some(lf_ros2::RunBag::create(dir, scenario, lf_ros2::Clock::Run)?),
            None => None,
        };
        Ok(Self {
            csv,
            log,
            bag,
            csv_name,
            mcap_name,
        })
    }

    /// The live server, if the run has one.
    pub fn live(&self) -> Option<&Live> {
        self.log.as_ref().and_then(McapLog::live)
    }

    /// Writes one sample to the CSV and the log.
    pub fn write(&mut self, sample: &Sample<'_>) -> Result<(), Failure> {
        if let Some(c) = self.csv.as_mut() {
            c.write(sample).map_err(|e| self.csv_failure(e))?;
        }
        if let Some(b) = self.bag.as_mut() {
            b.write(sample)?;
        }
        match self.log.as_mut() {
            Some(log) => log
                .write(sample)
                .map_err(|e| mcap_failure(&self.mcap_name, e)),
            None => Ok(()),
        }
    }

    fn csv_failure(&self, e: std::io::Error) -> Failure {
        Failure::Run(format!("cannot write {}: {e}", self.csv_name))
    }

    /// Finishes both files (the MCAP with `summary` as metadata); returns the live server, if
    /// any, still serving.
    pub fn finish(self, summary: &Summary) -> (Result<(), Failure>, Option<Live>) {
        let Self {
            csv,
            log,
            bag,
            csv_name,
            mcap_name,
        } = self;
        let bag_done = bag.map_or(Ok(()), |b| b.finish().map(|_| ()).map_err(Failure::from));
        let csv_done = csv.map_or(Ok(()), |c| {
            c.finish()
                .map_err(|e| Failure::Run(format!("cannot write {csv_name}: {e}")))
        });
        let (mcap_done, server) = match log.map(|l| l.finish(summary)) {
            None => (Ok(()), None),
            Some(Ok((_, server))) => (Ok(()), server),
            Some(Err(e)) => (Err(mcap_failure(&mcap_name, e)), None),
        };
        (csv_done.and(mcap_done).and(bag_done), server)
    }
}

impl From<lf_foxglove::LogError> for Failure {
    fn from(e: lf_foxglove::LogError) -> Self {
        if e.is_input() {
            Failure::Input(e.to_string())
        } else {
            Failure::Run(e.to_string())
        }
    }
}

impl From<lf_ros2::BagError> for Failure {
    fn from(e: lf_ros2::BagError) -> Self {
        match e {
            lf_ros2::BagError::Input(m) => Failure::Input(format!("--ros2-bag: {m}")),
            lf_ros2::BagError::Write(m) => Failure::Run(format!("cannot write the ROS 2 bag {m}")),
        }
    }
}

fn mcap_failure(name: &str, e: lf_foxglove::LogError) -> Failure {
    if e.is_input() {
        Failure::Input(e.to_string())
    } else {
        Failure::Run(format!("cannot write {name}: {e}"))
    }
}

/// Prints where the live view is and, unless `no_wait`, waits for a viewer to subscribe.
pub fn announce_live(outputs: &Outputs, no_wait: bool, signals: &Signals) {
    if let Some(live) = outputs.live() {
        println!(
            "live              {} (Foxglove: Open connection > Foxglove WebSocket)",
            live.ws_url()
        );
        println!("open              {}", live.app_url());
        if !no_wait {
            eprintln!("lf: waiting for Foxglove to connect and subscribe (Ctrl-C to give up)");
            live.wait_for_client(&mut || signals.interrupted());
        }
    }
}

/// The report of a run: the scenario, how it ran, the summary, and where its files are.
pub fn print_report(
    scenario: &Scenario,
    seed: u64,
    summary: &Summary,
    verbose: bool,
    paths: &OutputPaths,
) -> Result<(), Failure> {
    println!(
        "scenario          {} ({})",
        scenario.name(),
        scenario.file.description
    );
    println!(
        "run               T = {} s, duration = {} s, noise {}, seed {seed}{}",
        scenario.period_secs,
        scenario.duration_secs,
        if scenario.noise.enabled { "on" } else { "off" },
        if scenario.parent_twist == ParentTwistFile::Estimated {
            ", parent twists estimated from measured poses"
        } else {
            ""
        }
    );
    let mut text = String::new();
    summary
        .write(&mut text, verbose)
        .map_err(|e| Failure::Run(e.to_string()))?;
    print!("{text}");
    if let Some((path, _)) = &paths.csv {
        println!("csv               {}", path.display());
    }
    if let Some(path) = &paths.mcap {
        println!("mcap              {}", path.display());
    }
    if let Some(dir) = &paths.ros2_bag {
        println!("ros2 bag          {}", dir.display());
    }
    Ok(())
}

/// Tells the live view's clients how the run ended and, unless a signal ended it, serves it
/// until Ctrl-C: viewers stay connected for as long as they look, also at a run the controller
/// stopped, and one that connects now still gets the scene.
pub fn serve_until_interrupted(
    server: Live,
    summary: &Summary,
    stop: Option<&Stop>,
    period_secs: f64,
    signals: &Signals,
) {
    let what = format!(
        "{} samples, t = 0 … {:.3} s",
        summary.samples,
        summary.samples.saturating_sub(1) as f64 * period_secs
    );
    server.publish_status(match (stop, summary.interrupted) {
        (Some(stop), _) => {
            Status::error(format!("the controller stopped the run: {stop} ({what})"))
        }
        (_, Some(signal)) => Status::warning(format!("interrupted by {signal} ({what})")),
        _ => Status::info(format!(
            "the run is over ({what}); lf serves it until Ctrl-C"
        )),
    });
    if summary.interrupted.is_none() {
        eprintln!("lf: the run is over; serving it until Ctrl-C");
        while !signals.interrupted() {
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        signals.clear();
    }
    server.stop();
}

/// The exit code of a finished run, with the line that says why it is not 0.
pub fn exit_code(summary: &Summary, stop: Option<&Stop>) -> u8 {
    if let Some(stop) = stop {
        eprintln!(
            "lf: {stop}; the logs hold the {} samples before it",
            summary.samples
        );
        return 1;
    }
    if let Some(signal) = summary.interrupted {
        eprintln!(
            "lf: interrupted by {signal}; the logs hold the {} samples run",
            summary.samples
        );
        return exit_code_of(signal);
    }
    0
}
