//! `Formation`: formations built in code (chain, wedge, lattice, or any tree from its edges),
//! each a `Scenario` that runs like a file and writes itself out with `to_toml()`.

use crate::runs::{PyScenario, to_toml, value_error};
use lf_sim::formations::{self, EdgeSpec, MARCHING_GAINS, RIGID_GAINS};
use lf_sim::{FormationFile, GainsFile, MAX_ROBOTS, ScenarioFile, TrajectoryFile};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

/// Builders of formations (docs/formations.md) as `Scenario`s: `Formation.chain`, `.wedge`, `.lattice`
/// and the general `Formation.from_edges`. Every follower starts at its place in the tree
/// (from the leader's starting pose) plus a fixed error pattern of up to `start_error`
/// `(metres, radians)`, so that the law has something to correct.
#[pyclass(name = "Formation", module = "leader_follower._native", frozen)]
pub struct PyFormation;

fn parse<T: serde::de::DeserializeOwned>(obj: &Bound<'_, PyAny>, key: &str) -> PyResult<T> {
    to_toml(obj, key)?
        .try_into()
        .map_err(|e: toml::de::Error| value_error(format!("{key}: {}", e.message())))
}

fn gains(obj: Option<&Bound<'_, PyAny>>, default: GainsFile) -> PyResult<GainsFile> {
    let Some(g) = obj else {
        return Ok(default);
    };
    if let Ok((k_d, k_alpha, k_theta)) = g.extract::<(f64, f64, f64)>() {
        return Ok(GainsFile {
            k_d,
            k_alpha,
            k_theta,
        });
    }
    parse(g, "gains")
}

/// An edge reference: a dict of the `formation` table (`{"mode": "rigid_body", "distance":
/// 0.4, "angle": 0.6}`) or a tuple `("rigid_body", d, angle)` / `("marching", d)`.
fn reference(obj: &Bound<'_, PyAny>) -> PyResult<FormationFile> {
    if let Ok(t) = obj.cast::<PyTuple>() {
        let mode: String = t.get_item(0)?.extract()?;
        return match (mode.as_str(), t.len()) {
            ("rigid_body", 3) => Ok(FormationFile::RigidBody {
                distance: t.get_item(1)?.extract()?,
                angle: t.get_item(2)?.extract()?,
            }),
            ("marching", 2) => Ok(FormationFile::Marching {
                distance: t.get_item(1)?.extract()?,
            }),
            _ => Err(value_error(format!(
                "reference: expected (\"rigid_body\", d, angle) or (\"marching\", d), got {t}"
            ))),
        };
    }
    parse(obj, "reference")
}

#[allow(clippy::too_many_arguments)]
fn build(
    name: &str,
    edges: &[EdgeSpec],
    trajectory: Option<&Bound<'_, PyAny>>,
    leader_pose: Option<[f64; 3]>,
    start_error: (f64, f64),
    period: f64,
    duration: f64,
    noise: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyScenario> {
    let trajectory: TrajectoryFile = match trajectory {
        Some(t) => parse(t, "trajectory")?,
        None => TrajectoryFile::default(),
    };
    let mut file: ScenarioFile = formations::from_edges(
        name,
        trajectory,
        leader_pose,
        edges,
        [start_error.0, start_error.1],
    )
    .map_err(value_error)?;
    file.period_secs = period;
    file.duration_secs = duration;
    if let Some(n) = noise {
        file.noise = parse(n.as_any(), "noise")?;
    }
    // A field error names the edge by its position in the list: `followers[i]` is `edges[i]`.
    file.validate()
        .map(|inner| PyScenario { inner })
        .map_err(value_error)
}

/// The size and numbers of a builder, checked before anything is allocated: `robots` (as the
/// builder counts them, `None` when the count overflows) within 2 ..= `MAX_ROBOTS`, `spacing`
/// positive and `angle` finite.
fn check_size(
    what: &str,
    robots: Option<usize>,
    given: &str,
    spacing: f64,
    angle: f64,
) -> PyResult<()> {
    match robots {
        Some(n) if n < 2 => {
            return Err(value_error(format!(
                "{what} needs 2 robots or more (got {given})"
            )));
        }
        Some(n) if n <= MAX_ROBOTS => {}
        _ => {
            return Err(value_error(format!(
                "{what} of at most {MAX_ROBOTS} robots, the leader included (got {given})"
            )));
        }
    }
    if !(spacing.is_finite() && spacing > 0.0) {
        return Err(value_error(format!(
            "spacing: must be positive and finite (got {spacing})"
        )));
    }
    if !angle.is_finite() {
        return Err(value_error(format!("angle: must be finite (got {angle})")));
    }
    Ok(())
}

#[pymethods]
impl PyFormation {
    /// `n` robots in a line, each following the one before it (`m1` the leader) at `spacing`
    /// m: `mode="marching"` (Corollary 4, trailing along world −x; default gains the paper's
    /// experiment 2) or `"rigid_body"` (Theorem 2, `alpha* = 0`; experiment 1's gains).
    /// `trajectory` is a `[leader.trajectory]` dict (default: the paper's circle), the leader
    /// starts where it starts unless `leader_pose` is given.
    #[staticmethod]
    #[pyo3(signature = (n, spacing = 0.3, mode = "marching", *, gains = None, trajectory = None, leader_pose = None, start_error = (0.03, 0.1), period = 0.117, duration = 60.0, noise = None, name = None), text_signature = "(n, spacing=0.3, mode='marching', *, gains=None, trajectory=None, leader_pose=None, start_error=(0.03, 0.1), period=0.117, duration=60.0, noise=None, name=None)")]
    #[allow(clippy::too_many_arguments)]
    fn chain(
        n: usize,
        spacing: f64,
        mode: &str,
        gains: Option<&Bound<'_, PyAny>>,
        trajectory: Option<&Bound<'_, PyAny>>,
        leader_pose: Option<[f64; 3]>,
        start_error: (f64, f64),
        period: f64,
        duration: f64,
        noise: Option<&Bound<'_, PyDict>>,
        name: Option<String>,
    ) -> PyResult<PyScenario> {
        let marching = match mode {
            "marching" => true,
            "rigid_body" => false,
            other => {
                return Err(value_error(format!(
                    "mode: '{other}' (a chain is 'marching' or 'rigid_body')"
                )));
            }
        };
        check_size("n: a chain", Some(n), &n.to_string(), spacing, 0.0)?;
        let g = self::gains(
            gains,
            if marching {
                MARCHING_GAINS
            } else {
                RIGID_GAINS
            },
        )?;
        let edges = formations::chain(n, spacing, marching, g);
        let name = name.unwrap_or_else(|| format!("chain{n}"));
        build(
            &name,
            &edges,
            trajectory,
            leader_pose,
            start_error,
            period,
            duration,
            noise,
        )
    }

    /// A V of `n` robots: `left1`, `right1`, `left2`, … , each following the one before it on
    /// its wing (the first the leader) with Theorem 2 at `spacing` m and `alpha* = ±angle`
    /// (left +). Default gains the paper's experiment 1; other arguments as in `chain`.
    #[staticmethod]
    #[pyo3(signature = (n, spacing = 0.4, angle = 0.6, *, gains = None, trajectory = None, leader_pose = None, start_error = (0.03, 0.1), period = 0.117, duration = 60.0, noise = None, name = None), text_signature = "(n, spacing=0.4, angle=0.6, *, gains=None, trajectory=None, leader_pose=None, start_error=(0.03, 0.1), period=0.117, duration=60.0, noise=None, name=None)")]
    #[allow(clippy::too_many_arguments)]
    fn wedge(
        n: usize,
        spacing: f64,
        angle: f64,
        gains: Option<&Bound<'_, PyAny>>,
        trajectory: Option<&Bound<'_, PyAny>>,
        leader_pose: Option<[f64; 3]>,
        start_error: (f64, f64),
        period: f64,
        duration: f64,
        noise: Option<&Bound<'_, PyDict>>,
        name: Option<String>,
    ) -> PyResult<PyScenario> {
        check_size("n: a wedge", Some(n), &n.to_string(), spacing, angle)?;
        let edges = formations::wedge(n, spacing, angle, self::gains(gains, RIGID_GAINS)?);
        let name = name.unwrap_or_else(|| format!("wedge{n}"));
        build(
            &name,
            &edges,
            trajectory,
            leader_pose,
            start_error,
            period,
            duration,
            noise,
        )
    }

    /// A rigid `rows × cols` lattice at `spacing` m, Theorem 2 on every edge: the leader is
    /// the corner `r0c0`, the first column follows down (`alpha* = −pi/2`), each row along
    /// (`alpha* = 0`). Default gains `(0.5, 0.15, 0.15)`; default trajectory a straight line
    /// at 0.1 m/s from the origin, so the grid only translates; others as in `chain`.
    #[staticmethod]
    #[pyo3(signature = (rows, cols, spacing = 0.4, *, gains = None, trajectory = None, leader_pose = None, start_error = (0.03, 0.1), period = 0.117, duration = 60.0, noise = None, name = None), text_signature = "(rows, cols, spacing=0.4, *, gains=None, trajectory=None, leader_pose=None, start_error=(0.03, 0.1), period=0.117, duration=60.0, noise=None, name=None)")]
    #[allow(clippy::too_many_arguments)]
    fn lattice(
        py: Python<'_>,
        rows: usize,
        cols: usize,
        spacing: f64,
        gains: Option<&Bound<'_, PyAny>>,
        trajectory: Option<&Bound<'_, PyAny>>,
        leader_pose: Option<[f64; 3]>,
        start_error: (f64, f64),
        period: f64,
        duration: f64,
        noise: Option<&Bound<'_, PyDict>>,
        name: Option<String>,
    ) -> PyResult<PyScenario> {
        check_size(
            "rows, cols: a lattice",
            rows.checked_mul(cols),
            &format!("{rows} x {cols}"),
            spacing,
            0.0,
        )?;
        let default_gains = GainsFile {
            k_d: 0.5,
            k_alpha: 0.15,
            k_theta: 0.15,
        };
        let edges =
            formations::lattice_edges(rows, cols, spacing, self::gains(gains, default_gains)?);
        let line = PyDict::new(py);
        line.set_item("type", "line")?;
        line.set_item("start", (0.0, 0.0))?;
        line.set_item("velocity", (0.0, 0.1))?;
        let trajectory = trajectory.cloned().unwrap_or_else(|| line.into_any());
        let leader_pose = leader_pose.or(Some([0.0, 0.0, 0.0]));
        let name = name.unwrap_or_else(|| format!("lattice{rows}x{cols}"));
        build(
            &name,
            &edges,
            Some(&trajectory),
            leader_pose,
            start_error,
            period,
            duration,
            noise,
        )
    }

    /// Any tree: `edges` is a list of `(name, follows, reference, gains)`, `reference` a
    /// `formation` dict or `("rigid_body", d, angle)` / `("marching", d)`, `gains` a triple
    /// `(k_d, k_alpha, k_theta)` or a dict; parents may come after their children. Bad trees
    /// raise ValueError with the field (unknown parent, cycle, duplicate name, …).
    #[staticmethod]
    #[pyo3(signature = (edges, *, trajectory = None, leader_pose = None, start_error = (0.03, 0.1), period = 0.117, duration = 60.0, noise = None, name = "formation"), text_signature = "(edges, *, trajectory=None, leader_pose=None, start_error=(0.03, 0.1), period=0.117, duration=60.0, noise=None, name='formation')")]
    #[allow(clippy::too_many_arguments)]
    fn from_edges(
        edges: Vec<(String, String, Bound<'_, PyAny>, Bound<'_, PyAny>)>,
        trajectory: Option<&Bound<'_, PyAny>>,
        leader_pose: Option<[f64; 3]>,
        start_error: (f64, f64),
        period: f64,
        duration: f64,
        noise: Option<&Bound<'_, PyDict>>,
        name: &str,
    ) -> PyResult<PyScenario> {
        if edges.is_empty() {
            return Err(value_error(
                "edges: at least one edge (name, follows, formation, gains)",
            ));
        }
        let specs = edges
            .iter()
            .map(|(name, follows, r, g)| {
                Ok(EdgeSpec {
                    name: name.clone(),
                    follows: follows.clone(),
                    formation: reference(r)?,
                    gains: self::gains(Some(g), RIGID_GAINS)?,
                })
            })
            .collect::<PyResult<Vec<_>>>()?;
        build(
            name,
            &specs,
            trajectory,
            leader_pose,
            start_error,
            period,
            duration,
            noise,
        )
    }
}
