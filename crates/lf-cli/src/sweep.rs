//! `lf sweep`: a scenario over a grid of parameters × seeds, one CSV row of metrics per run,
//! streamed: the grid's points are validated first, then the runs go in chunks, so memory is
//! bounded by the grid and a chunk whatever the number of seeds.

use crate::session::{Failure, create, positive_flag, progress_bar};
use lf_sim::sweep::{metric_columns, sweep as run_chunk};
use lf_sim::{RunOptions, Scenario, Summary};
use std::io::Write;
use std::path::PathBuf;

/// The most points (scenarios) a grid may have: each is validated and kept for the sweep
/// (about a kilobyte each for a pair).
pub const MAX_POINTS: u64 = 100_000;

/// Runs per chunk: simulated in parallel, then written.
const CHUNK: usize = 2_048;

#[derive(clap::Args)]
pub struct SweepArgs {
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

/// `A..B` (B excluded) or one seed, as a range.
fn seeds(spec: &str) -> Result<std::ops::Range<u64>, Failure> {
    let bad = || {
        Failure::Input(format!(
            "--seeds {spec}: expected A..B with 0 <= A < B, or one seed"
        ))
    };
    let number = |s: &str| s.trim().parse::<u64>().map_err(|_| bad());
    match spec.split_once("..") {
        Some((a, b)) => {
            let (a, b) = (number(a)?, number(b)?);
            if a >= b {
                return Err(bad());
            }
            Ok(a..b)
        }
        None => {
            let s = number(spec)?;
            Ok(s..s.checked_add(1).ok_or_else(bad)?)
        }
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

/// The `--set` flags as fields and their values, each field once.
fn grid(sets: &[String]) -> Result<Vec<(String, Vec<String>)>, Failure> {
    let mut grid: Vec<(String, Vec<String>)> = Vec::new();
    for set in sets {
        let Some((field, list)) = set.split_once('=') else {
            return Err(Failure::Input(format!(
                "--set {set}: expected FIELD=V1,V2,..."
            )));
        };
        let vals: Vec<String> = values(list).into_iter().map(str::to_string).collect();
        let field = field.trim();
        if field.is_empty() || vals.iter().any(String::is_empty) {
            return Err(Failure::Input(format!(
                "--set {set}: a field and at least one value"
            )));
        }
        if grid.iter().any(|(f, _)| f == field) {
            return Err(Failure::Input(format!(
                "--set {field} is given twice: list all its values in one --set {field}=V1,V2,..."
            )));
        }
        grid.push((field.to_string(), vals));
    }
    Ok(grid)
}

/// The grid's points, the first field varying slowest, as an index into each field's values;
/// refused before anything is allocated when more than [`MAX_POINTS`].
fn points(grid: &[(String, Vec<String>)]) -> Result<Vec<Vec<usize>>, Failure> {
    let count = grid
        .iter()
        .try_fold(1_u64, |n, (_, vals)| n.checked_mul(vals.len() as u64))
        .filter(|&n| n <= MAX_POINTS);
    if count.is_none() {
        let sizes: Vec<String> = grid.iter().map(|(_, v)| v.len().to_string()).collect();
        return Err(Failure::Input(format!(
            "--set: the grid has {} points, more than a sweep takes ({MAX_POINTS}); sweep it in parts",
            sizes.join(" × ")
        )));
    }
    let mut points: Vec<Vec<usize>> = vec![Vec::new()];
    for (_, vals) in grid {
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
    Ok(points)
}

/// Every point of the grid as a validated scenario; the error names the point.
fn scenarios(
    base: &Scenario,
    grid: &[(String, Vec<String>)],
    points: &[Vec<usize>],
    options: &RunOptions,
) -> Result<Vec<Scenario>, Failure> {
    let mut scenarios = Vec::with_capacity(points.len());
    for (index, point) in points.iter().enumerate() {
        let chosen = || {
            grid.iter()
                .zip(point)
                .map(|((field, vals), &i)| (field, &vals[i]))
        };
        let overrides = chosen()
            .map(|(field, v)| (field.clone(), toml_value(v)))
            .collect();
        let options = RunOptions {
            overrides,
            ..options.clone()
        };
        let described: Vec<String> = chosen().map(|(f, v)| format!("{f}={v}")).collect();
        scenarios.push(base.configured(&options).map_err(|e| {
            Failure::Input(format!("point {index} ({}): {e}", described.join(", ")))
        })?);
    }
    Ok(scenarios)
}

/// One chunk of the sweep's CSV: a row per run, `point`, the parameters, `seed`, the metric
/// columns, `stop`.
struct Table<'a> {
    grid: &'a [(String, Vec<String>)],
    points: &'a [Vec<usize>],
    runs: &'a [(usize, u64)],
    summaries: &'a [&'a Summary],
    pair: bool,
}

impl Table<'_> {
    /// Writes the rows, after the header if `header`.
    fn write(&self, out: &mut dyn Write, header: bool) -> std::io::Result<()> {
        let columns = metric_columns(self.summaries, self.pair);
        if header {
            let mut head = vec!["point".to_string()];
            head.extend(self.grid.iter().map(|(f, _)| csv_field(f)));
            head.push("seed".into());
            head.extend(columns.iter().map(|(n, _)| (*n).to_string()));
            head.push("stop".into());
            writeln!(out, "{}", head.join(","))?;
        }
        for (row, (&(p, seed), summary)) in self.runs.iter().zip(self.summaries).enumerate() {
            let mut fields = vec![p.to_string()];
            if let Some(point) = self.points.get(p) {
                fields.extend(
                    self.grid
                        .iter()
                        .zip(point)
                        .map(|((_, vals), &i)| csv_field(&vals[i])),
                );
            }
            fields.push(seed.to_string());
            for (_, values) in &columns {
                let v = values[row];
                fields.push(if v.is_nan() {
                    String::new()
                } else {
                    format!("{v:?}")
                });
            }
            let stop = summary
                .stop
                .as_ref()
                .map(|s| s.to_string())
                .unwrap_or_default();
            fields.push(csv_field(&stop));
            writeln!(out, "{}", fields.join(","))?;
        }
        Ok(())
    }
}

/// `lf sweep`.
pub fn sweep(args: &SweepArgs) -> Result<u8, Failure> {
    let options = RunOptions {
        overrides: Vec::new(),
        duration: positive_flag("duration", args.duration, true)?,
        period: positive_flag("period", args.period, false)?,
        noise: !args.no_noise,
    };
    let base = Scenario::load(&args.scenario)?;
    let grid = grid(&args.set)?;
    let seeds = seeds(&args.seeds)?;
    let points = points(&grid)?;
    let scenarios = scenarios(&base, &grid, &points, &options)?;
    let mut out: Box<dyn Write> = match &args.out {
        Some(path) => Box::new(create(path)?),
        None => Box::new(std::io::stdout().lock()),
    };
    let write_failed = |e: std::io::Error| Failure::Run(format!("cannot write the sweep: {e}"));
    let seed_count = seeds.end - seeds.start;
    let total = (scenarios.len() as u64).saturating_mul(seed_count);
    let bar = progress_bar(usize::try_from(total).unwrap_or(usize::MAX), 1_000, "runs");
    // (point, seed) in order, the first --set varying slowest and the seed fastest, made lazily.
    let mut runs = (0..scenarios.len()).flat_map(|p| seeds.clone().map(move |s| (p, s)));
    let pair = base.robots() == 2;
    let mut header_done = false;
    let mut chunk = Vec::with_capacity(CHUNK);
    loop {
        chunk.clear();
        chunk.extend(runs.by_ref().take(CHUNK));
        if chunk.is_empty() {
            break;
        }
        let kept = run_chunk(&scenarios, &chunk, &[]);
        let summaries: Vec<&Summary> = kept.iter().flatten().map(|k| &k.summary).collect();
        let table = Table {
            grid: &grid,
            points: &points,
            runs: &chunk,
            summaries: &summaries,
            pair,
        };
        table.write(&mut out, !header_done).map_err(write_failed)?;
        header_done = true;
        bar.inc(chunk.len() as u64);
    }
    bar.finish_and_clear();
    out.flush().map_err(write_failed)?;
    if let Some(path) = &args.out {
        eprintln!(
            "lf: {total} runs ({} points × {seed_count} seeds) in {}",
            scenarios.len(),
            path.display()
        );
    }
    Ok(0)
}
