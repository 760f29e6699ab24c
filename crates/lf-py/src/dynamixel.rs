//! `leader_follower._native.dynamixel`: Dynamixel Protocol 1.0 packets and AX-12W wheel
//! commands (`lf-dynamixel`), as bytes.

use crate::runs::value_error;
use lf_dynamixel::{self as dxl, Mount, StatusError, WheelServos};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

type Encoded = Result<usize, dxl::Error>;

/// The bytes of one packet; an error names the argument at fault: `id` for a servo ID out of
/// range, `data` for anything else (too long, bad SYNC WRITE data, a speed that is not finite).
fn packet<'py>(
    py: Python<'py>,
    (id, data): (&str, &str),
    encode: impl FnOnce(&mut [u8]) -> Encoded,
) -> PyResult<Bound<'py, PyBytes>> {
    let mut buf = [0u8; dxl::MAX_PACKET_LEN];
    let n = encode(&mut buf).map_err(|e| {
        let name = if matches!(e, dxl::Error::InvalidId(_)) {
            id
        } else {
            data
        };
        value_error(format!("{name}: {e}"))
    })?;
    Ok(PyBytes::new(py, buf.get(..n).unwrap_or_default()))
}

/// PING `id` (0-253): the instruction packet as bytes.
#[pyfunction]
fn ping(py: Python<'_>, id: u8) -> PyResult<Bound<'_, PyBytes>> {
    packet(py, ("id", "id"), |b| dxl::ping(b, id))
}

/// READ `length` bytes from `address` of servo `id` (0-253).
#[pyfunction]
fn read(py: Python<'_>, id: u8, address: u8, length: u8) -> PyResult<Bound<'_, PyBytes>> {
    packet(py, ("id", "length"), |b| dxl::read(b, id, address, length))
}

/// WRITE `data` to `address` of servo `id` (0-253, or 254 to broadcast).
#[pyfunction]
fn write<'py>(py: Python<'py>, id: u8, address: u8, data: &[u8]) -> PyResult<Bound<'py, PyBytes>> {
    packet(py, ("id", "data"), |b| dxl::write(b, id, address, data))
}

/// SYNC WRITE `data_length` bytes from `address` to several servos: `entries` is a list of
/// `(id, data)` with `len(data) == data_length` each.
#[pyfunction]
fn sync_write<'py>(
    py: Python<'py>,
    address: u8,
    data_length: u8,
    entries: Vec<(u8, Vec<u8>)>,
) -> PyResult<Bound<'py, PyBytes>> {
    let mut flat = Vec::with_capacity(entries.len() * (usize::from(data_length) + 1));
    for (id, data) in &entries {
        if data.len() != usize::from(data_length) {
            return Err(value_error(format!(
                "entries: servo {id} has {} data bytes, data_length is {data_length}",
                data.len()
            )));
        }
        flat.push(*id);
        flat.extend_from_slice(data);
    }
    packet(py, ("entries", "entries"), |b| {
        dxl::sync_write(b, address, data_length, &flat)
    })
}

fn mount(name: &str) -> PyResult<Mount> {
    match name {
        "direct" => Ok(Mount::Direct),
        "mirrored" => Ok(Mount::Mirrored),
        other => Err(value_error(format!(
            "mounts: '{other}' (each is 'direct' or 'mirrored')"
        ))),
    }
}

fn servos(
    ids: [u8; 4],
    mounts: [String; 4],
    scales: [f64; 4],
    no_load_speed: f64,
) -> PyResult<WheelServos<f64>> {
    let m = [
        mount(&mounts[0])?,
        mount(&mounts[1])?,
        mount(&mounts[2])?,
        mount(&mounts[3])?,
    ];
    // Each argument through lf-dynamixel's own checks with the others at good values, so that
    // the error names the argument at fault.
    fn named(name: &'static str) -> impl Fn(dxl::Error) -> PyErr {
        move |e| value_error(format!("{name}: {e}"))
    }
    WheelServos::new(ids, m, [1.0; 4], 1.0).map_err(named("ids"))?;
    WheelServos::new([1, 2, 3, 4], m, scales, 1.0).map_err(named("scales"))?;
    WheelServos::new(ids, m, scales, no_load_speed).map_err(named("no_load_speed"))
}

/// The Moving Speed registers for four wheel speeds (rad/s, eq. (14) order: front-left,
/// front-right, rear-left, rear-right) under the linear wheel-mode model: a dict with
/// `registers`, `commanded` (rad/s each register stands for) and `quantization_error`
/// (wanted − commanded, rad/s). The left wheels are mounted mirrored by default.
#[pyfunction]
#[pyo3(signature = (wheel_speeds, *, ids = [1, 2, 3, 4], mounts = [String::from("mirrored"), String::from("direct"), String::from("mirrored"), String::from("direct")], scales = [1.0; 4], no_load_speed = lf_core::AX12W_NO_LOAD_SPEED), text_signature = "(wheel_speeds, *, ids=(1, 2, 3, 4), mounts=('mirrored', 'direct', 'mirrored', 'direct'), scales=(1.0, 1.0, 1.0, 1.0), no_load_speed=49.21828490624009)")]
fn wheel_registers<'py>(
    py: Python<'py>,
    wheel_speeds: [f64; 4],
    ids: [u8; 4],
    mounts: [String; 4],
    scales: [f64; 4],
    no_load_speed: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let c = servos(ids, mounts, scales, no_load_speed)?
        .command(&wheel_speeds)
        .map_err(|e| value_error(format!("wheel_speeds: {e}")))?;
    let d = PyDict::new(py);
    d.set_item("registers", c.registers.to_vec())?;
    d.set_item("commanded", c.commanded.to_vec())?;
    d.set_item("quantization_error", c.quantization_error.to_vec())?;
    Ok(d)
}

/// One robot's SYNC WRITE of Moving Speed (20 bytes) for four wheel speeds (rad/s); the
/// keyword arguments as in `wheel_registers`.
#[pyfunction]
#[pyo3(signature = (wheel_speeds, *, ids = [1, 2, 3, 4], mounts = [String::from("mirrored"), String::from("direct"), String::from("mirrored"), String::from("direct")], scales = [1.0; 4], no_load_speed = lf_core::AX12W_NO_LOAD_SPEED), text_signature = "(wheel_speeds, *, ids=(1, 2, 3, 4), mounts=('mirrored', 'direct', 'mirrored', 'direct'), scales=(1.0, 1.0, 1.0, 1.0), no_load_speed=49.21828490624009)")]
fn wheel_packet<'py>(
    py: Python<'py>,
    wheel_speeds: [f64; 4],
    ids: [u8; 4],
    mounts: [String; 4],
    scales: [f64; 4],
    no_load_speed: f64,
) -> PyResult<Bound<'py, PyBytes>> {
    let s = servos(ids, mounts, scales, no_load_speed)?;
    packet(py, ("ids", "wheel_speeds"), |b| {
        s.sync_write(&wheel_speeds, b).map(|(n, _)| n)
    })
}

/// The setup packets of the four servos `ids`: wheel mode (both angle limits 0), then torque
/// on; a list of two byte strings.
#[pyfunction]
#[pyo3(signature = (ids = [1, 2, 3, 4]), text_signature = "(ids=(1, 2, 3, 4))")]
fn setup_packets(py: Python<'_>, ids: [u8; 4]) -> PyResult<Vec<Bound<'_, PyBytes>>> {
    let s = WheelServos::new(ids, [Mount::Direct; 4], [1.0; 4], 1.0)
        .map_err(|e| value_error(format!("ids: {e}")))?;
    let mut buf = [0u8; 64];
    let (a, b) = s.setup(&mut buf).map_err(value_error)?;
    Ok(vec![
        PyBytes::new(py, buf.get(..a).unwrap_or_default()),
        PyBytes::new(py, buf.get(a..a + b).unwrap_or_default()),
    ])
}

const ERROR_NAMES: [&str; 7] = [
    "input_voltage",
    "angle_limit",
    "overheating",
    "range",
    "checksum",
    "overload",
    "instruction",
];

/// The first status packet in `data` (junk before it is skipped): a dict with `id`, `error`
/// (the error byte), `errors` (the names of its set bits), `params` (bytes) and `consumed`
/// (bytes up to the packet's end); `None` when `data` holds no whole packet. A packet with a
/// wrong checksum raises ValueError.
#[pyfunction]
fn parse_status<'py>(py: Python<'py>, data: &[u8]) -> PyResult<Option<Bound<'py, PyDict>>> {
    match dxl::parse_status(data) {
        Ok((id, error, params, consumed)) => {
            let d = PyDict::new(py);
            d.set_item("id", id)?;
            d.set_item("error", error.0)?;
            let names: Vec<&str> = ERROR_NAMES
                .iter()
                .enumerate()
                .filter(|(bit, _)| error.0 & (1 << bit) != 0)
                .map(|(_, n)| *n)
                .collect();
            d.set_item("errors", names)?;
            d.set_item("params", PyBytes::new(py, params))?;
            d.set_item("consumed", consumed)?;
            Ok(Some(d))
        }
        Err(StatusError::Incomplete { .. }) => Ok(None),
        Err(e) => Err(value_error(e)),
    }
}

/// Registers the submodule.
pub fn register(parent: &Bound<'_, PyModule>) -> PyResult<()> {
    let m = PyModule::new(parent.py(), "dynamixel")?;
    m.add_function(wrap_pyfunction!(ping, &m)?)?;
    m.add_function(wrap_pyfunction!(read, &m)?)?;
    m.add_function(wrap_pyfunction!(write, &m)?)?;
    m.add_function(wrap_pyfunction!(sync_write, &m)?)?;
    m.add_function(wrap_pyfunction!(wheel_registers, &m)?)?;
    m.add_function(wrap_pyfunction!(wheel_packet, &m)?)?;
    m.add_function(wrap_pyfunction!(setup_packets, &m)?)?;
    m.add_function(wrap_pyfunction!(parse_status, &m)?)?;
    m.add("BROADCAST_ID", dxl::BROADCAST_ID)?;
    m.add("MOVING_SPEED", dxl::ax12w::MOVING_SPEED)?;
    m.add("TORQUE_ENABLE", dxl::ax12w::TORQUE_ENABLE)?;
    m.add("CW_ANGLE_LIMIT", dxl::ax12w::CW_ANGLE_LIMIT)?;
    m.add("PRESENT_SPEED", dxl::ax12w::PRESENT_SPEED)?;
    parent.add_submodule(&m)
}
