//! Scenarios and runs: `Scenario`, `simulate`, `simulate_many` (rayon, GIL released).

use lf_sim::{PairSample, Run, Scenario, ScenarioFile, Summary};
use numpy::IntoPyArray;
use numpy::ndarray::{Array1, Array2, Array3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A validated scenario: the paper's experiments by name, or any TOML scenario file.
#[pyclass(name = "Scenario", module = "leader_follower._native", frozen)]
#[derive(Clone)]
pub struct PyScenario {
    pub(crate) inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// Loads a built-in scenario by name (see `builtin_scenarios()`) or a `.toml` file by path.
    /// Raises ValueError naming the file, line and field of a bad value.
    #[staticmethod]
    fn load(name_or_path: &str) -> PyResult<Self> {
        Scenario::load(name_or_path)
            .map(|inner| Self { inner })
            .map_err(value_error)
    }

    /// Parses a scenario from TOML text; `origin` names it in error messages (`<text>` when
    /// empty).
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<text>"))]
    fn from_toml(text: &str, origin: &str) -> PyResult<Self> {
        let origin = if origin.is_empty() { "<text>" } else { origin };
        Scenario::from_toml(text, origin)
            .map(|inner| Self { inner })
            .map_err(value_error)
    }

    /// The scenario as TOML (the file format of `scenarios/`).
    fn to_toml(&self) -> String {
        self.inner.file.to_toml()
    }

    /// A copy with overrides applied and validated, e.g. `with_overrides(k_d=0.5, d_bar=0.4)`.
    #[pyo3(signature = (**overrides))]
    fn with_overrides(&self, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let inner = configure(&self.inner, true, None, None, overrides, false)?;
        Ok(Self { inner })
    }

    /// Short name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_string()
    }

    /// The robots' names in index order (`leader` first).
    #[getter]
    fn names(&self) -> Vec<String> {
        self.inner.names.clone()
    }

    /// Control period T, s.
    #[getter]
    fn period(&self) -> f64 {
        self.inner.period_secs
    }

    /// Simulated time, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration_secs
    }

    /// Number of samples `k` with `k T <= duration`.
    #[getter]
    fn sample_count(&self) -> usize {
        self.inner.sample_count()
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, period={}, duration={}, samples={})",
            self.inner.name(),
            self.inner.period_secs,
            self.inner.duration_secs,
            self.inner.sample_count()
        )
    }
}

/// The built-in scenarios as `(name, description)` pairs.
#[pyfunction]
pub fn builtin_scenarios() -> Vec<(String, String)> {
    lf_sim::BUILTIN
        .iter()
        .map(|(name, src)| {
            let description = ScenarioFile::from_toml(src)
                .map(|f| f.description)
                .unwrap_or_default();
            ((*name).to_string(), description)
        })
        .collect()
}

/// A Python value as TOML, for an override; `key` names it in errors.
pub(crate) fn to_toml(obj: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(obj.extract()?));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(obj.extract()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(obj.extract()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| value_error(format!("override {key}: keys must be strings")))?;
            let v = to_toml(&v, key)?;
            table.insert(k, v);
        }
        return Ok(toml::Value::Table(table));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() || obj.hasattr("tolist")? {
        let items = if obj.hasattr("tolist")? {
            obj.call_method0("tolist")?
        } else {
            obj.clone()
        };
        if items.is_instance_of::<PyList>() || items.is_instance_of::<PyTuple>() {
            let mut out = Vec::new();
            for item in items.try_iter()? {
                out.push(to_toml(&item?, key)?);
            }
            return Ok(toml::Value::Array(out));
        }
        return to_toml(&items, key);
    }
    Err(value_error(format!(
        "override {key}: cannot use a value of type {}",
        obj.get_type().name()?
    )))
}

/// The scenario after the keyword arguments of `simulate`.
pub fn configure(
    base: &Scenario,
    noise: bool,
    duration: Option<f64>,
    period: Option<f64>,
    overrides: Option<&Bound<'_, PyDict>>,
    set_noise: bool,
) -> PyResult<Scenario> {
    for (name, v) in [("duration", duration), ("period", period)] {
        if let Some(x) = v
            && (!x.is_finite() || x < 0.0 || (name == "period" && x == 0.0))
        {
            return Err(value_error(format!(
                "{name} must be positive and finite (got {x})"
            )));
        }
    }
    let mut options = lf_sim::RunOptions {
        duration,
        period,
        noise: !set_noise || noise,
        ..lf_sim::RunOptions::default()
    };
    if let Some(d) = overrides {
        for (k, v) in d.iter() {
            let k: String = k.extract()?;
            let value = to_toml(&v, &k)?;
            options.overrides.push((k, value));
        }
    }
    base.configured(&options).map_err(value_error)
}

/// The scenario a run asks for: `scenario` as given, then the keyword arguments.
fn prepare(
    scenario: &Bound<'_, PyAny>,
    noise: bool,
    duration: Option<f64>,
    period: Option<f64>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<Scenario> {
    configure(
        &base_scenario(scenario)?,
        noise,
        duration,
        period,
        overrides,
        true,
    )
}

/// A built-in name, a path (str or os.PathLike) or a `Scenario`.
pub(crate) fn base_scenario(scenario: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    if let Ok(s) = scenario.cast::<PyScenario>() {
        return Ok(s.get().inner.clone());
    }
    let text: String = if scenario.is_instance_of::<PyString>() {
        scenario.extract()?
    } else if scenario.hasattr("__fspath__")? {
        scenario.call_method0("__fspath__")?.extract()?
    } else {
        return Err(value_error(format!(
            "scenario: expected a built-in name, a .toml path or a Scenario, got {}",
            scenario.get_type().name()?
        )));
    };
    Scenario::load(&text).map_err(value_error)
}

fn rows<T, const C: usize>(samples: &[T], f: impl Fn(&T) -> [f64; C]) -> Array2<f64> {
    let mut flat = Vec::with_capacity(samples.len() * C);
    for s in samples {
        flat.extend_from_slice(&f(s));
    }
    Array2::from_shape_vec((samples.len(), C), flat).unwrap_or_else(|_| Array2::zeros((0, C)))
}

type Column = (&'static str, fn(&PairSample) -> [f64; 3]);

/// The (N, 3) arrays of a run, by name.
pub(crate) const COLUMNS3: [Column; 11] = [
    ("leader", |s| s.leader.to_array()),
    ("follower", |s| s.follower.to_array()),
    ("measured_leader", |s| s.measured_leader.to_array()),
    ("measured_follower", |s| s.measured_follower.to_array()),
    ("leader_target", |s| s.leader_target.to_array()),
    ("eta", |s| s.eta.to_array()),
    ("eta_ref", |s| s.eta_ref.to_array()),
    ("errors", |s| s.error.to_array()),
    ("u_leader", |s| s.u_leader.to_array()),
    ("u_follower", |s| s.u_follower.to_array()),
    ("follower_desired", |s| {
        lf_sim::desired_follower(s).to_array()
    }),
];

/// A JSON value as the Python object `json.loads` would give, without the text round trip.
fn to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) => {
            let items = items
                .iter()
                .map(|x| to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(map) => {
            let d = PyDict::new(py);
            for (k, x) in map {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

fn summary_dict<'py>(py: Python<'py>, run: &Run) -> PyResult<Bound<'py, PyAny>> {
    to_py(py, &Summary::of(run).to_json())
}

/// A (samples, per, C) array from a flat sample-major list of `per` items a sample.
fn per_robot<T, const C: usize>(
    items: &[T],
    samples: usize,
    per: usize,
    f: impl Fn(&T) -> [f64; C],
) -> Array3<f64> {
    let mut flat = Vec::with_capacity(samples * per * C);
    for x in items.iter().take(samples * per) {
        flat.extend_from_slice(&f(x));
    }
    Array3::from_shape_vec((samples, per, C), flat)
        .unwrap_or_else(|_| Array3::zeros((samples, per, C)))
}

/// A finished run, held natively: its small fields at once, each array (and the summary and
/// the scenario's TOML) built when Python first asks for it. Building all of them costs more
/// than the run itself (experiment 1: ~240 µs of arrays, true errors and metrics against a
/// ~100 µs run), so a call that reads two arrays pays for two.
#[pyclass(name = "NativeRun", module = "leader_follower._native", frozen)]
pub struct NativeRun {
    run: Run,
    /// The pair's per-sample view, built once for the pair's named arrays.
    samples: std::sync::OnceLock<Vec<PairSample>>,
}

impl NativeRun {
    pub(crate) fn new(run: Run) -> Self {
        Self {
            run,
            samples: std::sync::OnceLock::new(),
        }
    }

    fn pair_samples(&self) -> &[PairSample] {
        self.samples.get_or_init(|| self.run.pair_samples())
    }
}

/// The arrays `NativeRun::array` builds, by name (docs/python.md).
const ARRAYS: [&str; 30] = [
    "t",
    "poses",
    "measured",
    "twists",
    "wheels",
    "saturated",
    "edge_eta",
    "edge_eta_ref",
    "edge_errors",
    "edge_errors_true",
    "desired",
    "leader_target",
    "leader",
    "follower",
    "measured_leader",
    "measured_follower",
    "eta",
    "eta_ref",
    "errors",
    "u_leader",
    "u_follower",
    "follower_desired",
    "wheels_leader",
    "wheels_follower",
    "summary",
    "scenario_toml",
    "name",
    "seed",
    "footprint",
    "stop",
];

#[pymethods]
impl NativeRun {
    /// Short name of the scenario.
    #[getter]
    fn name(&self) -> &str {
        self.run.scenario.name()
    }

    /// The motion capture's seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.run.seed
    }

    /// The robots' names in index order (`leader` first).
    #[getter]
    fn names(&self) -> Vec<String> {
        self.run.scenario.names.clone()
    }

    /// Each robot's parent's name, `""` for the leader.
    #[getter]
    fn follows(&self) -> Vec<String> {
        let names = &self.run.scenario.names;
        (0..self.run.robots())
            .map(|i| {
                self.run
                    .scenario
                    .parent(i)
                    .and_then(|p| names.get(p).cloned())
                    .unwrap_or_default()
            })
            .collect()
    }

    /// The robots' wheel footprint (m).
    #[getter]
    fn footprint(&self) -> (f64, f64) {
        let [a, b] = self.run.scenario.footprint();
        (a, b)
    }

    /// Why the run ended early, or None.
    #[getter]
    fn stop(&self) -> Option<String> {
        self.run.stop.as_ref().map(|x| x.to_string())
    }

    /// Samples in the run.
    fn __len__(&self) -> usize {
        self.run.len()
    }

    /// Writes the run as a ROS 2 bag in the new directory `dir`, as `lf run --ros2-bag`
    /// does (ValueError if it cannot be one, OSError if writing fails); the GIL released.
    fn write_ros2_bag(&self, py: Python<'_>, dir: std::path::PathBuf) -> PyResult<()> {
        let run = &self.run;
        py.detach(|| -> Result<(), lf_ros2::BagError> {
            let mut bag = lf_ros2::RunBag::create(&dir, &run.scenario, lf_ros2::Clock::Run)?;
            for sample in run.samples() {
                bag.write(&sample)?;
            }
            bag.finish().map(|_| ())
        })
        .map_err(|e| bag_error(&e))
    }

    /// One of the run's arrays by name (the fields of `Run`, before their
    /// renaming; `"summary"` the CLI's metrics as a dict, `"scenario_toml"` the scenario),
    /// built anew on each call: the Python classes keep what they asked for.
    fn array<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let run = &self.run;
        let (s, n) = (run.len(), run.robots());
        let m = n - 1;
        Ok(match name {
            "t" => Array1::from_vec(run.t.clone()).into_pyarray(py).into_any(),
            "poses" => per_robot(&run.truth, s, n, |p| p.to_array())
                .into_pyarray(py)
                .into_any(),
            "measured" => per_robot(&run.measured, s, n, |p| p.to_array())
                .into_pyarray(py)
                .into_any(),
            "twists" => per_robot(&run.commands, s, n, |u| u.twist.to_array())
                .into_pyarray(py)
                .into_any(),
            "wheels" => per_robot(&run.commands, s, n, |u| u.wheels)
                .into_pyarray(py)
                .into_any(),
            "saturated" => {
                let saturated: Vec<bool> = run.commands.iter().map(|u| u.acted).collect();
                Array2::from_shape_vec((s, n), saturated)
                    .map_err(value_error)?
                    .into_pyarray(py)
                    .into_any()
            }
            "edge_eta" => per_robot(&run.edges, s, m, |e| e.relative.to_array())
                .into_pyarray(py)
                .into_any(),
            "edge_eta_ref" => per_robot(&run.edges, s, m, |e| e.reference.eta.to_array())
                .into_pyarray(py)
                .into_any(),
            "edge_errors" => per_robot(&run.edges, s, m, |e| e.error.to_array())
                .into_pyarray(py)
                .into_any(),
            "edge_errors_true" => Array3::from_shape_vec((s, m, 3), true_edge_errors(run))
                .map_err(value_error)?
                .into_pyarray(py)
                .into_any(),
            "desired" => Array3::from_shape_vec((s, m, 3), desired_poses(run))
                .map_err(value_error)?
                .into_pyarray(py)
                .into_any(),
            "leader_target" => rows(&run.targets, |p| p.to_array())
                .into_pyarray(py)
                .into_any(),
            "summary" => summary_dict(py, run)?,
            "scenario_toml" => PyString::new(py, &run.scenario.file.to_toml()).into_any(),
            "name" => PyString::new(py, self.name()).into_any(),
            "seed" => self.seed().into_pyobject(py)?.into_any(),
            "footprint" => self.footprint().into_pyobject(py)?.into_any(),
            "stop" => self.stop().into_pyobject(py)?.into_any(),
            other if ARRAYS.contains(&other) => self.pair_array(py, other)?,
            other => {
                return Err(value_error(format!(
                    "no array '{other}' (one of {})",
                    ARRAYS.join(", ")
                )));
            }
        })
    }
}

impl NativeRun {
    /// One of the pair's named arrays (`leader`, `u_follower`, `wheels_leader`, …).
    fn pair_array<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let n = self.run.robots();
        if n != 2 {
            return Err(value_error(format!(
                "array '{name}' is the pair's, and this run has {n} robots"
            )));
        }
        let samples = self.pair_samples();
        Ok(match name {
            "wheels_leader" => rows(samples, |x| x.wheels_leader)
                .into_pyarray(py)
                .into_any(),
            "wheels_follower" => rows(samples, |x| x.wheels_follower)
                .into_pyarray(py)
                .into_any(),
            _ => {
                let f = COLUMNS3
                    .iter()
                    .find(|(c, _)| *c == name)
                    .map(|(_, f)| *f)
                    .ok_or_else(|| value_error(format!("no array '{name}'")))?;
                rows(samples, f).into_pyarray(py).into_any()
            }
        })
    }
}

/// Every follower's true error, sample-major, flat: (samples, N − 1, 3).
fn true_edge_errors(run: &Run) -> Vec<f64> {
    let mut flat = Vec::with_capacity(run.len() * run.robots().saturating_sub(1) * 3);
    let mut truths = Vec::new();
    for f in run.samples() {
        lf_sim::true_errors(&run.scenario.edges, &f, &mut truths);
        for e in &truths {
            flat.extend_from_slice(&e.to_array());
        }
    }
    flat
}

/// Where every follower's edge wants it, from its parent's true pose: (samples, N − 1, 3).
fn desired_poses(run: &Run) -> Vec<f64> {
    let parents: Vec<usize> = run.scenario.edges.iter().map(|e| e.parent()).collect();
    let mut desired = Vec::with_capacity(run.len() * parents.len() * 3);
    for f in run.samples() {
        for (e, &p) in f.edges.iter().zip(&parents) {
            let parent = f.truth.get(p).copied().unwrap_or_default();
            desired.extend_from_slice(&lf_sim::desired_pose(&parent, &e.reference.eta).to_array());
        }
    }
    desired
}

/// Runs a scenario (a built-in name, a `.toml` path or a `Scenario`) and returns the run as a
/// `NativeRun`, whose `array(name)` builds each of its arrays on demand: `t` (N), `leader`,
/// `follower`, `measured_leader`, `measured_follower`, `leader_target`, `follower_desired`,
/// `eta`, `eta_ref`, `errors`, `u_leader`, `u_follower` (N, 3), `wheels_leader`,
/// `wheels_follower` (N, 4) of the pair, the formation's arrays of any N, `saturated`, with
/// `summary` (the CLI's metrics) and `scenario_toml`.
/// Overrides (e.g. `k_d`, `d_bar`, `alpha_bar`, `mode`, `sigma_xy`, or `noise__quantum`)
/// change the scenario first; a bad one raises ValueError.
#[pyfunction]
#[pyo3(signature = (scenario, *, noise = true, seed = 0, duration = None, period = None, overrides = None))]
pub fn simulate<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    noise: bool,
    seed: u64,
    duration: Option<f64>,
    period: Option<f64>,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<NativeRun> {
    let s = prepare(scenario, noise, duration, period, overrides)?;
    let run = py.detach(|| lf_sim::simulate(&s, seed));
    Ok(NativeRun::new(run))
}

/// A bag's error as Python's: bad input a ValueError, a failed write an OSError.
fn bag_error(e: &lf_ros2::BagError) -> PyErr {
    match e {
        lf_ros2::BagError::Input(m) => value_error(format!("ros2_bag: {m}")),
        lf_ros2::BagError::Write(m) => {
            pyo3::exceptions::PyOSError::new_err(format!("cannot write the ROS 2 bag {m}"))
        }
    }
}

/// Runs a scenario as `simulate` does, and logs it through the Foxglove SDK: to an MCAP file
/// (`mcap`, the same bytes as `lf run --mcap`), to a live WebSocket server (`live`, `HOST:PORT`)
/// paced at `speed` (`"max"` or a factor of real time), or both. With `wait`, the live run
/// starts once a client has subscribed; `ready(ws_url, app_url)` is called when the server
/// listens. The GIL is released while it waits and paces; Ctrl-C (KeyboardInterrupt) stops it,
/// finishing the MCAP as an interrupted run's.
#[pyfunction]
#[pyo3(signature = (scenario, *, noise = true, seed = 0, duration = None, period = None, overrides = None, mcap = None, live = None, speed = "1", wait = true, ready = None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate_logged<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    noise: bool,
    seed: u64,
    duration: Option<f64>,
    period: Option<f64>,
    overrides: Option<&Bound<'py, PyDict>>,
    mcap: Option<std::path::PathBuf>,
    live: Option<String>,
    speed: &str,
    wait: bool,
    ready: Option<Bound<'py, PyAny>>,
) -> PyResult<NativeRun> {
    let s = prepare(scenario, noise, duration, period, overrides)?;
    let options = live
        .as_deref()
        .map(|addr| lf_foxglove::LiveOptions::parse(addr, speed))
        .transpose()
        .map_err(value_error)?;
    let file = match &mcap {
        Some(path) => Some(std::io::BufWriter::new(
            std::fs::File::create(path).map_err(|e| {
                PyValueError::new_err(format!("cannot create {}: {e}", path.display()))
            })?,
        )),
        None => None,
    };
    let failed = |e: lf_foxglove::LogError| match &mcap {
        Some(path) if !e.is_input() => {
            pyo3::exceptions::PyOSError::new_err(format!("cannot write {}: {e}", path.display()))
        }
        _ => value_error(e),
    };
    // The run first (microseconds to milliseconds), then its samples paced into the log: the
    // same samples as `simulate`, whatever the speed.
    let run = py.detach(|| lf_sim::simulate(&s, seed));
    let mut log = lf_foxglove::McapLog::new(file, options.as_ref(), &s, seed).map_err(failed)?;
    if let (Some(server), Some(ready)) = (log.live(), &ready) {
        ready.call1((server.ws_url(), server.app_url()))?;
    }
    let mut interrupt: Option<PyErr> = None;
    let mut stop = || {
        if interrupt.is_none()
            && let Err(e) = Python::attach(|py| py.check_signals())
        {
            interrupt = Some(e);
        }
        interrupt.is_some()
    };
    let mut summarizer = lf_sim::Summarizer::new(&s);
    let written = py.detach(|| -> Result<(), lf_foxglove::LogError> {
        if let Some(server) = log.live()
            && wait
            && !server.wait_for_client(&mut stop)
        {
            return Ok(());
        }
        for sample in run.samples() {
            if let Some(server) = log.live()
                && !server.pace(sample.t, &mut stop)
            {
                break;
            }
            summarizer.push(&sample);
            log.write(&sample)?;
            if stop() {
                break;
            }
        }
        Ok(())
    });
    let mut summary = summarizer.finish(if interrupt.is_none() {
        run.stop.clone()
    } else {
        None
    });
    if interrupt.is_some() {
        summary.interrupted = Some("SIGINT");
    }
    let finished = log.finish(&summary);
    written.map_err(failed)?;
    let (_, server) = finished.map_err(failed)?;
    if let Some(server) = server {
        py.detach(|| server.stop());
    }
    if let Some(e) = interrupt {
        return Err(e);
    }
    Ok(NativeRun::new(run))
}

/// (runs, samples, C) from each run's sample-major items, NaN after a run that stopped early.
fn stack<T, const C: usize>(
    runs: &[Run],
    n: usize,
    items: impl Fn(&Run) -> Vec<T>,
    f: impl Fn(&T) -> [f64; C],
) -> Array3<f64> {
    let mut out = Array3::from_elem((runs.len(), n, C), f64::NAN);
    for (i, run) in runs.iter().enumerate() {
        for (k, s) in items(run).iter().enumerate() {
            for (c, v) in f(s).into_iter().enumerate() {
                if let Some(slot) = out.get_mut((i, k, c)) {
                    *slot = v;
                }
            }
        }
    }
    out
}

/// (runs, samples, per, C) from flat sample-major items, NaN after a run that stopped early.
fn stack_robots<T, const C: usize>(
    runs: &[Run],
    n: usize,
    per: usize,
    items: impl Fn(&Run) -> &[T],
    f: impl Fn(&T) -> [f64; C],
) -> numpy::ndarray::Array4<f64> {
    let mut out = numpy::ndarray::Array4::from_elem((runs.len(), n, per, C), f64::NAN);
    for (i, run) in runs.iter().enumerate() {
        for (j, x) in items(run).iter().enumerate() {
            for (c, v) in f(x).into_iter().enumerate() {
                if let Some(slot) = out.get_mut((i, j / per, j % per, c)) {
                    *slot = v;
                }
            }
        }
    }
    out
}

/// Runs one scenario for each seed, in parallel on all cores with the GIL released, and
/// returns the arrays of `simulate` stacked to (S, N, 3) or (S, N, 4) (runs that stopped early
/// are padded with NaN), `t` (N), `seeds`, and `summaries`: the summary of each run, in order.
#[pyfunction]
#[pyo3(signature = (scenario, *, seeds, noise = true, duration = None, period = None, overrides = None))]
pub fn simulate_many<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    seeds: Vec<u64>,
    noise: bool,
    duration: Option<f64>,
    period: Option<f64>,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let s = prepare(scenario, noise, duration, period, overrides)?;
    let runs: Vec<Run> = py.detach(|| lf_sim::simulate_many(&s, &seeds));
    let n = s.sample_count();
    let d = PyDict::new(py);
    d.set_item("name", s.name())?;
    d.set_item("scenario_toml", s.file.to_toml())?;
    d.set_item("seeds", Array1::from_vec(seeds.clone()).into_pyarray(py))?;
    let t = Array1::from_iter((0..n).map(|k| k as f64 * s.period_secs));
    d.set_item("t", t.into_pyarray(py))?;
    let robots = s.robots();
    d.set_item("names", s.names.clone())?;
    let mut arrays = vec!["poses", "twists", "edge_errors"];
    if robots == 2 {
        arrays.extend(COLUMNS3.iter().map(|(name, _)| *name));
        arrays.extend(["errors_true", "wheels_leader", "wheels_follower"]);
    }
    d.set_item("arrays", &arrays)?;
    d.set_item(
        "poses",
        stack_robots(&runs, n, robots, |r| &r.truth, |p| p.to_array()).into_pyarray(py),
    )?;
    d.set_item(
        "twists",
        stack_robots(&runs, n, robots, |r| &r.commands, |u| u.twist.to_array()).into_pyarray(py),
    )?;
    d.set_item(
        "edge_errors",
        stack_robots(&runs, n, robots - 1, |r| &r.edges, |e| e.error.to_array()).into_pyarray(py),
    )?;
    if robots == 2 {
        for (name, f) in COLUMNS3 {
            d.set_item(name, stack(&runs, n, Run::pair_samples, f).into_pyarray(py))?;
        }
        let first_true = |r: &Run| -> Vec<lf_core::Relative<f64>> {
            let mut truths = Vec::new();
            r.samples()
                .filter_map(|f| {
                    lf_sim::true_errors(&r.scenario.edges, &f, &mut truths);
                    truths.first().copied()
                })
                .collect()
        };
        d.set_item(
            "errors_true",
            stack(&runs, n, first_true, |e| e.to_array()).into_pyarray(py),
        )?;
        d.set_item(
            "wheels_leader",
            stack(&runs, n, Run::pair_samples, |x| x.wheels_leader).into_pyarray(py),
        )?;
        d.set_item(
            "wheels_follower",
            stack(&runs, n, Run::pair_samples, |x| x.wheels_follower).into_pyarray(py),
        )?;
    }
    let summaries: Vec<Summary> = runs.iter().map(Summary::of).collect();
    let dicts = summaries
        .iter()
        .map(|x| to_py(py, &x.to_json()))
        .collect::<PyResult<Vec<_>>>()?;
    d.set_item("summaries", PyList::new(py, dicts)?)?;
    let of_runs: Vec<(usize, u64)> = seeds.iter().map(|&seed| (0, seed)).collect();
    let refs: Vec<&Summary> = summaries.iter().collect();
    metric_table(&d, &of_runs, &refs, robots == 2)?;
    Ok(d)
}

/// The metric table of runs `(point, seed)` with their summaries into `d`, as `lf.sweep`
/// reads it: `point`, `seed`, `metric_names` and one array per metric (the columns of `lf
/// sweep`, computed once, on the summaries), `stop`.
fn metric_table(
    d: &Bound<'_, PyDict>,
    runs: &[(usize, u64)],
    summaries: &[&Summary],
    pair: bool,
) -> PyResult<()> {
    let py = d.py();
    d.set_item(
        "point",
        Array1::from_iter(runs.iter().map(|(p, _)| *p as i64)).into_pyarray(py),
    )?;
    d.set_item(
        "seed",
        Array1::from_iter(runs.iter().map(|(_, s)| *s)).into_pyarray(py),
    )?;
    let columns = lf_sim::sweep::metric_columns(summaries, pair);
    d.set_item(
        "metric_names",
        columns.iter().map(|(n, _)| *n).collect::<Vec<_>>(),
    )?;
    for (name, values) in columns {
        d.set_item(name, Array1::from_vec(values).into_pyarray(py))?;
    }
    d.set_item(
        "stop",
        summaries
            .iter()
            .map(|k| k.stop.as_ref().map(|s| s.to_string()))
            .collect::<Vec<_>>(),
    )
}

/// The scenarios of a sweep: `scenario` (a name, a path or a `Scenario`) with each point's
/// overrides (a list of dicts) and the run options; every point validated before anything
/// runs. A bad point raises ValueError naming its index, its values and the field.
#[pyfunction]
#[pyo3(signature = (scenario, points, *, noise = true, duration = None, period = None))]
pub fn sweep_points(
    scenario: &Bound<'_, PyAny>,
    points: Vec<Bound<'_, PyDict>>,
    noise: bool,
    duration: Option<f64>,
    period: Option<f64>,
) -> PyResult<Vec<PyScenario>> {
    let base = base_scenario(scenario)?;
    let py = scenario.py();
    points
        .iter()
        .enumerate()
        .map(|(i, point)| {
            configure(&base, noise, duration, period, Some(point), true)
                .map(|inner| PyScenario { inner })
                .map_err(|e| {
                    let described: Vec<String> = point
                        .iter()
                        .map(|(k, v)| {
                            format!(
                                "{k}={}",
                                v.repr().map(|r| r.to_string()).unwrap_or_default()
                            )
                        })
                        .collect();
                    value_error(format!(
                        "point {i} ({}): {}",
                        described.join(", "),
                        e.value(py)
                    ))
                })
        })
        .collect()
}

/// Runs a sweep: `runs` is a list of `(point, seed)` indexing `scenarios`, run in parallel
/// with the GIL released, keeping the summary metrics of each run and the arrays named in
/// `keep` only. Returns a dict: `point`, `seed`, one float64 array per metric column
/// (`metric_names`), `stop` (a reason or None per run) and, per kept array, a list of one
/// numpy array per run.
#[pyfunction]
#[pyo3(signature = (scenarios, runs, keep = Vec::new()))]
pub fn sweep<'py>(
    py: Python<'py>,
    scenarios: Vec<Bound<'py, PyScenario>>,
    runs: Vec<(usize, u64)>,
    keep: Vec<String>,
) -> PyResult<Bound<'py, PyDict>> {
    use lf_sim::sweep::{Array, sweep as run_sweep};
    let arrays = keep
        .iter()
        .map(|name| {
            Array::named(name).ok_or_else(|| {
                let names: Vec<&str> = Array::ALL.iter().map(|(n, _)| *n).collect();
                value_error(format!(
                    "keep: unknown array '{name}' (one of {}, or \"metrics\", or \"all\")",
                    names.join(", ")
                ))
            })
        })
        .collect::<PyResult<Vec<Array>>>()?;
    let points: Vec<Scenario> = scenarios.iter().map(|s| s.get().inner.clone()).collect();
    if let Some((p, _)) = runs.iter().find(|(p, _)| *p >= points.len()) {
        return Err(value_error(format!(
            "runs: point {p} of {} points",
            points.len()
        )));
    }
    let kept: Vec<lf_sim::sweep::Kept> = py.detach(|| {
        run_sweep(&points, &runs, &arrays)
            .into_iter()
            .flatten()
            .collect()
    });
    let pair = points.first().is_none_or(|s| s.robots() == 2);
    let summaries: Vec<&Summary> = kept.iter().map(|k| &k.summary).collect();
    let d = PyDict::new(py);
    metric_table(&d, &runs, &summaries, pair)?;
    for (a, array) in arrays.iter().enumerate() {
        let list = PyList::empty(py);
        for (k, &(p, _)) in kept.iter().zip(&runs) {
            let robots = points.get(p).map_or(2, Scenario::robots);
            let (per, c) = array.shape(robots);
            let flat = k.arrays.get(a).cloned().unwrap_or_default();
            let samples = flat.len() / (per * c).max(1);
            let squeeze = robots == 2 && per == 1 && *array != Array::Time;
            let value = if *array == Array::Time {
                Array1::from_vec(flat).into_pyarray(py).into_any()
            } else if squeeze {
                Array2::from_shape_vec((samples, c), flat)
                    .map_err(value_error)?
                    .into_pyarray(py)
                    .into_any()
            } else {
                Array3::from_shape_vec((samples, per, c), flat)
                    .map_err(value_error)?
                    .into_pyarray(py)
                    .into_any()
            };
            list.append(value)?;
        }
        d.set_item(array.name(), list)?;
    }
    Ok(d)
}
