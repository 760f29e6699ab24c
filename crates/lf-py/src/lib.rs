//! `leader_follower._native`: the Python skin over `lf-sim` and `lf-core`. Docstrings here are
//! the Python API's; `python/leader_follower/` re-exports them with typed wrappers.

mod drive;
mod dynamixel;
mod formations;
mod laws;
mod runs;

use pyo3::prelude::*;

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<runs::PyScenario>()?;
    m.add_class::<runs::NativeRun>()?;
    m.add_class::<formations::PyFormation>()?;
    m.add_class::<drive::DriveSession>()?;
    m.add_function(wrap_pyfunction!(runs::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(runs::simulate_logged, m)?)?;
    m.add_function(wrap_pyfunction!(runs::simulate_many, m)?)?;
    m.add_function(wrap_pyfunction!(runs::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(runs::sweep_points, m)?)?;
    m.add("SWEEP_COUNT_COLUMNS", lf_sim::sweep::COUNT_COLUMNS.to_vec())?;
    m.add_function(wrap_pyfunction!(runs::builtin_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(laws::relative, m)?)?;
    m.add_function(wrap_pyfunction!(laws::b_inverse, m)?)?;
    m.add_function(wrap_pyfunction!(laws::follower_law, m)?)?;
    m.add_function(wrap_pyfunction!(laws::leader_law, m)?)?;
    m.add_function(wrap_pyfunction!(laws::wheel_speeds, m)?)?;
    m.add_function(wrap_pyfunction!(laws::saturate, m)?)?;
    m.add_function(wrap_pyfunction!(laws::safety_filter, m)?)?;
    m.add_function(wrap_pyfunction!(laws::sincos, m)?)?;
    m.add_function(wrap_pyfunction!(laws::atan2, m)?)?;
    m.add("AX12W_NO_LOAD_SPEED", lf_core::AX12W_NO_LOAD_SPEED)?;
    m.add("CSV_COLUMNS", lf_sim::COLUMNS.to_vec())?;
    m.add("LONG_CSV_COLUMNS", lf_sim::LONG_COLUMNS.to_vec())?;
    let pair: Vec<&str> = runs::COLUMNS3.iter().map(|(name, _)| *name).collect();
    m.add("PAIR_ARRAYS3", pair)?;
    let swept: Vec<&str> = lf_sim::sweep::Array::ALL.iter().map(|(n, _)| *n).collect();
    m.add("SWEEP_ARRAYS", swept)?;
    let topics = pyo3::types::PyDict::new(m.py());
    for (what, topic) in lf_foxglove::TOPICS {
        topics.set_item(what, topic)?;
    }
    m.add("MCAP_TOPICS", topics)?;
    dynamixel::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
