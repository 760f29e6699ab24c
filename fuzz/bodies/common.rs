//! Shared by the targets: f64 values from raw bytes (every bit pattern: NaN, ±inf, subnormals)
//! and the invariants every law's result must keep.
#![allow(dead_code)]

/// The `i`-th little-endian f64 of `data` (zero past its end).
pub fn f(data: &[u8], i: usize) -> f64 {
    let mut b = [0u8; 8];
    if let Some(chunk) = data.get(8 * i..8 * i + 8) {
        b.copy_from_slice(chunk);
    }
    f64::from_le_bytes(b)
}

pub use lf_testkit::invariants::{check_saturated, finite};
