//! The core laws over rows of numpy arrays, for the analysis of recorded data.

use lf_core::{Follower, Gains, Leader, LeaderGains, Mecanum, Pose, Reference, Relative, Twist};
use lf_core::{TrajectorySample, WorldVelocity};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// What an argument is, for an error message: its type, dtype and shape.
fn describe(obj: &Bound<'_, PyAny>) -> String {
    let dtype = obj
        .getattr("dtype")
        .map(|d| d.to_string())
        .unwrap_or_default();
    let shape = obj
        .getattr("shape")
        .map(|d| d.to_string())
        .unwrap_or_default();
    let ty = obj
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_default();
    if dtype.is_empty() {
        ty
    } else {
        format!("{ty} of dtype {dtype} and shape {shape}")
    }
}

/// Rows of a float64 (N, C) array; the error names the argument.
fn table<const C: usize>(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; C]>> {
    let arr: PyReadonlyArray2<'_, f64> = obj.extract().map_err(|_| {
        value_error(format!(
            "{name}: expected a float64 numpy array of shape (N, {C}), got {}",
            describe(obj)
        ))
    })?;
    if arr.shape().get(1) != Some(&C) {
        return Err(value_error(format!(
            "{name}: expected shape (N, {C}), got {:?}",
            arr.shape()
        )));
    }
    let view = arr.as_array();
    Ok(view
        .rows()
        .into_iter()
        .map(|r| std::array::from_fn(|i| r.get(i).copied().unwrap_or(f64::NAN)))
        .collect())
}

/// A float64 (N,) array; the error names the argument.
fn column(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let arr: PyReadonlyArray1<'_, f64> = obj.extract().map_err(|_| {
        value_error(format!(
            "{name}: expected a float64 numpy array of shape (N,), got {}",
            describe(obj)
        ))
    })?;
    Ok(arr.as_array().to_vec())
}

fn same_length(names: &[&str], lens: &[usize]) -> PyResult<usize> {
    let n = lens.first().copied().unwrap_or(0);
    if let Some(i) = lens.iter().position(|&l| l != n) {
        return Err(value_error(format!(
            "{} has {} rows but {} has {n}",
            names.get(i).unwrap_or(&"?"),
            lens.get(i).unwrap_or(&0),
            names.first().unwrap_or(&"?")
        )));
    }
    Ok(n)
}

fn out3(py: Python<'_>, rows: Vec<[f64; 3]>) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let n = rows.len();
    Ok(
        Array2::from_shape_vec((n, 3), rows.into_iter().flatten().collect())
            .map_err(value_error)?
            .into_pyarray(py),
    )
}

fn pose(r: [f64; 3]) -> Pose<f64> {
    Pose::new(r[0], r[1], r[2])
}

/// An error of row `i`, naming the arguments whose rows it came from.
fn row_error(i: usize, of: &str, e: lf_core::Error) -> PyErr {
    value_error(format!("row {i} of {of}: {e}"))
}

/// Relative coordinates `eta = [d, alpha, theta_F]`, eq. (2), of leader and follower poses
/// (N, 3) each; alpha wrapped to (-pi, pi].
#[pyfunction]
pub fn relative<'py>(
    py: Python<'py>,
    leader: &Bound<'py, PyAny>,
    follower: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (l, f) = (
        table::<3>("leader", leader)?,
        table::<3>("follower", follower)?,
    );
    same_length(&["leader", "follower"], &[l.len(), f.len()])?;
    let rows = l
        .iter()
        .zip(&f)
        .enumerate()
        .map(|(i, (a, b))| {
            lf_core::relative(&pose(*a), &pose(*b))
                .map(|r| r.to_array())
                .map_err(|e| row_error(i, "leader, follower", e))
        })
        .collect::<PyResult<Vec<_>>>()?;
    out3(py, rows)
}

/// The closed-form inverse of B(alpha, d), eq. (5), for arrays alpha and d (N,): (N, 3, 3).
#[pyfunction]
pub fn b_inverse<'py>(
    py: Python<'py>,
    alpha: &Bound<'py, PyAny>,
    distance: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let (a, d) = (column("alpha", alpha)?, column("distance", distance)?);
    let n = same_length(&["alpha", "distance"], &[a.len(), d.len()])?;
    let mut out = Array3::zeros((n, 3, 3));
    for (i, (a, d)) in a.iter().zip(&d).enumerate() {
        let (s, c) = a.sin_cos();
        let m = lf_core::b_inverse(c, s, *d);
        for r in 0..3 {
            for k in 0..3 {
                if let (Some(slot), Some(v)) = (out.get_mut((i, r, k)), m.get((r, k))) {
                    *slot = *v;
                }
            }
        }
    }
    Ok(out.into_pyarray(py))
}

/// The follower law, eq. (6)-(7), row by row: poses, the leader's twist and the reference
/// `eta_ref`, `eta_ref_rate` (N, 3) each, gains `(k_d, k_alpha, k_theta)`. Returns u_F (N, 3).
/// A row the law refuses (too close, non-finite) raises ValueError naming the row.
#[pyfunction]
#[pyo3(signature = (leader, follower, u_leader, eta_ref, eta_ref_rate, *, gains, min_distance = 0.05))]
#[allow(clippy::too_many_arguments)]
pub fn follower_law<'py>(
    py: Python<'py>,
    leader: &Bound<'py, PyAny>,
    follower: &Bound<'py, PyAny>,
    u_leader: &Bound<'py, PyAny>,
    eta_ref: &Bound<'py, PyAny>,
    eta_ref_rate: &Bound<'py, PyAny>,
    gains: (f64, f64, f64),
    min_distance: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let names = ["leader", "follower", "u_leader", "eta_ref", "eta_ref_rate"];
    let args = [leader, follower, u_leader, eta_ref, eta_ref_rate];
    let t: Vec<Vec<[f64; 3]>> = names
        .iter()
        .zip(args)
        .map(|(n, a)| table::<3>(n, a))
        .collect::<PyResult<_>>()?;
    let lens: Vec<usize> = t.iter().map(Vec::len).collect();
    let n = same_length(&names, &lens)?;
    let g =
        Gains::new(gains.0, gains.1, gains.2).map_err(|e| value_error(format!("gains: {e}")))?;
    let law =
        Follower::new(g, min_distance).map_err(|e| value_error(format!("min_distance: {e}")))?;
    let [l, f, u, r, rr] = [&t[0], &t[1], &t[2], &t[3], &t[4]];
    let rows = (0..n)
        .map(|i| {
            let reference = Reference::new(
                Relative::new(r[i][0], r[i][1], r[i][2]),
                Relative::new(rr[i][0], rr[i][1], rr[i][2]),
            );
            let ul = Twist::new(u[i][0], u[i][1], u[i][2]);
            law.control(&pose(l[i]), &pose(f[i]), &ul, &reference)
                .map(|x| x.to_array())
                .map_err(|e| {
                    let of = match e {
                        lf_core::Error::TooClose { .. } => "leader, follower",
                        _ => "leader, follower, u_leader, eta_ref, eta_ref_rate",
                    };
                    row_error(i, of, e)
                })
        })
        .collect::<PyResult<Vec<_>>>()?;
    out3(py, rows)
}

/// The leader's tracking law, row by row: its pose, the target pose and the target's world
/// velocity `[vx, vy, omega]` (N, 3) each, gains `(k_x, k_y, k_theta)`. Returns u_L (N, 3).
#[pyfunction]
#[pyo3(signature = (pose, target_pose, target_velocity, *, gains = (0.1, 0.1, 0.02)), text_signature = "(pose, target_pose, target_velocity, *, gains=(0.1, 0.1, 0.02))")]
pub fn leader_law<'py>(
    py: Python<'py>,
    pose: &Bound<'py, PyAny>,
    target_pose: &Bound<'py, PyAny>,
    target_velocity: &Bound<'py, PyAny>,
    gains: (f64, f64, f64),
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let p = table::<3>("pose", pose)?;
    let tp = table::<3>("target_pose", target_pose)?;
    let tv = table::<3>("target_velocity", target_velocity)?;
    same_length(
        &["pose", "target_pose", "target_velocity"],
        &[p.len(), tp.len(), tv.len()],
    )?;
    let law = Leader::new(
        LeaderGains::new(gains.0, gains.1, gains.2)
            .map_err(|e| value_error(format!("gains: {e}")))?,
    );
    let rows = p
        .iter()
        .zip(&tp)
        .zip(&tv)
        .enumerate()
        .map(|(i, ((p, tp), tv))| {
            let target = TrajectorySample {
                pose: self::pose(*tp),
                velocity: WorldVelocity::new(tv[0], tv[1], tv[2]),
            };
            law.control(&self::pose(*p), &target)
                .map(|x| x.to_array())
                .map_err(|e| row_error(i, "pose, target_pose, target_velocity", e))
        })
        .collect::<PyResult<Vec<_>>>()?;
    out3(py, rows)
}

fn base(geometry: (f64, f64, f64)) -> PyResult<Mecanum<f64>> {
    Mecanum::new(geometry.0, geometry.1, geometry.2)
        .map_err(|e| value_error(format!("geometry: {e}")))
}

/// Wheel speeds (N, 4), rad/s, of body twists (N, 3), eq. (14); `geometry = (L, l, r)` in m.
#[pyfunction]
#[pyo3(signature = (twist, *, geometry = (0.10, 0.05, 0.0275)), text_signature = "(twist, *, geometry=(0.1, 0.05, 0.0275))")]
pub fn wheel_speeds<'py>(
    py: Python<'py>,
    twist: &Bound<'py, PyAny>,
    geometry: (f64, f64, f64),
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let u = table::<3>("twist", twist)?;
    let m = base(geometry)?;
    let flat: Vec<f64> = u
        .iter()
        .flat_map(|r| m.wheel_speeds(&Twist::new(r[0], r[1], r[2])))
        .collect();
    Ok(Array2::from_shape_vec((u.len(), 4), flat)
        .map_err(value_error)?
        .into_pyarray(py))
}

/// Scales each twist (N, 3) so that no wheel exceeds `limit` (rad/s), keeping its direction.
/// Returns `(twists (N, 3), wheel speeds (N, 4), acted (N,) bool)`.
#[pyfunction]
#[pyo3(signature = (twist, *, limit = lf_core::AX12W_NO_LOAD_SPEED, geometry = (0.10, 0.05, 0.0275)), text_signature = "(twist, *, limit=49.21828490624009, geometry=(0.1, 0.05, 0.0275))")]
#[allow(clippy::type_complexity)]
pub fn saturate<'py>(
    py: Python<'py>,
    twist: &Bound<'py, PyAny>,
    limit: f64,
    geometry: (f64, f64, f64),
) -> PyResult<(
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<bool>>,
)> {
    let u = table::<3>("twist", twist)?;
    let m = base(geometry)?;
    let sat = u
        .iter()
        .enumerate()
        .map(|(i, r)| {
            m.saturate(&Twist::new(r[0], r[1], r[2]), limit)
                .map_err(|e| row_error(i, "twist", e))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let twists = out3(py, sat.iter().map(|s| s.twist.to_array()).collect())?;
    let wheels: Vec<f64> = sat.iter().flat_map(|s| s.wheels).collect();
    let wheels = Array2::from_shape_vec((sat.len(), 4), wheels)
        .map_err(value_error)?
        .into_pyarray(py);
    let acted = Array1::from_iter(sat.iter().map(|s| s.acted)).into_pyarray(py);
    Ok((twists, wheels, acted))
}

/// The safety filter between robots (docs/safety.md): planar world `velocities` (N, 2) of
/// robots at `positions` (N, 2), filtered so that `ḣ_ij ≥ −rate h_ij` with
/// `h_ij = |p_i − p_j|² − separation²` for every pair within `sensing` (m): `mode =
/// "decentralized"` each robot's own QP with half of each pair's responsibility (exact, by
/// active sets), `"centralized"` one QP of all robots (Clarabel). A robot whose velocity
/// already satisfies every constraint keeps it bit for bit. Returns (N, 2).
#[pyfunction]
#[pyo3(signature = (positions, velocities, *, separation, rate, sensing = f64::INFINITY, mode = "decentralized"))]
#[pyo3(
    text_signature = "(positions, velocities, *, separation, rate, sensing=inf, mode='decentralized')"
)]
pub fn safety_filter<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    velocities: &Bound<'py, PyAny>,
    separation: f64,
    rate: f64,
    sensing: f64,
    mode: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (p, v) = (
        table::<2>("positions", positions)?,
        table::<2>("velocities", velocities)?,
    );
    same_length(&["positions", "velocities"], &[p.len(), v.len()])?;
    let mode = lf_sim::safety::Mode::parse(mode).ok_or_else(|| {
        value_error(format!(
            "mode: 'decentralized' or 'centralized' (got {mode:?})"
        ))
    })?;
    let barrier = lf_core::safety::Barrier::new(separation, rate, sensing).map_err(value_error)?;
    let out = py
        .detach(|| lf_sim::safety::filter_all(&barrier, mode, &p, &v))
        .map_err(value_error)?;
    let n = out.velocities.len();
    Ok(
        Array2::from_shape_vec((n, 2), out.velocities.into_iter().flatten().collect())
            .map_err(value_error)?
            .into_pyarray(py),
    )
}

/// Two float64 arrays (N,).
type Columns<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// `(sin x, cos x)` of a float64 array (N,) by `lf_core::trig` (one text for one
/// robot and for lanes of many, within 1 ulp; not yet the laws', which use libm's).
#[pyfunction]
pub fn sincos<'py>(py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Columns<'py>> {
    let x = column("x", x)?;
    let (s, c): (Vec<f64>, Vec<f64>) = x.iter().map(|&v| lf_core::trig::sincos(v)).unzip();
    Ok((s.into_pyarray(py), c.into_pyarray(py)))
}

/// `atan2(y, x)` of float64 arrays (N,) by `lf_core::trig`.
#[pyfunction]
pub fn atan2<'py>(
    py: Python<'py>,
    y: &Bound<'py, PyAny>,
    x: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (y, x) = (column("y", y)?, column("x", x)?);
    same_length(&["y", "x"], &[y.len(), x.len()])?;
    let out: Vec<f64> = y
        .iter()
        .zip(&x)
        .map(|(&a, &b)| lf_core::trig::atan2(a, b))
        .collect();
    Ok(out.into_pyarray(py))
}
