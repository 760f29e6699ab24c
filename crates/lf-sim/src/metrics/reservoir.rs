//! The measurement noise a run's errors carried, `e_measured − e_true`: its RMS over every
//! edge and sample, and its 95th percentile from a fixed-size uniform sample (a reservoir),
//! so that memory does not grow with the run.

/// The measurement noise a run's errors carried: `e_measured − e_true` over every edge and
/// sample, per component (m, rad, rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseSeen {
    /// Root mean square.
    pub rms: [f64; 3],
    /// 95th percentile of the magnitude (exact up to [`NOISE_RESERVOIR`] values, of a
    /// uniform sample of them beyond).
    pub p95: [f64; 3],
    /// Values summed (edges × samples).
    pub count: usize,
}

/// Values of `|e_measured − e_true|` kept per component for the p95: a fixed-size uniform
/// sample (reservoir) with a deterministic stream, so memory does not grow with the run.
pub const NOISE_RESERVOIR: usize = 8192;

/// The noise seen so far: sums of squares and the reservoir, per component.
#[derive(Debug, Clone)]
pub(super) struct Reservoir {
    sq: [f64; 3],
    count: usize,
    sample: [Vec<f64>; 3],
}

impl Reservoir {
    /// Empty.
    pub(super) fn new() -> Self {
        Self {
            sq: [0.0; 3],
            count: 0,
            sample: std::array::from_fn(|_| Vec::with_capacity(NOISE_RESERVOIR.min(1 << 10))),
        }
    }

    /// Takes one edge's `e_measured − e_true` of one sample (finite).
    pub(super) fn push(&mut self, diff: [f64; 3]) {
        let n = self.count;
        // Algorithm R with a counter-based stream: the same run keeps the same values.
        let slot = if n < NOISE_RESERVOIR {
            Some(n)
        } else {
            let j = (splitmix64(n as u64) % (n as u64 + 1)) as usize;
            (j < NOISE_RESERVOIR).then_some(j)
        };
        for (c, d) in diff.iter().enumerate() {
            self.sq[c] += d * d;
            let sample = &mut self.sample[c];
            match slot {
                Some(j) if j < sample.len() => sample[j] = d.abs(),
                Some(_) => sample.push(d.abs()),
                None => {}
            }
        }
        self.count += 1;
    }

    /// What it saw, `None` before any value.
    pub(super) fn seen(&self) -> Option<NoiseSeen> {
        (self.count > 0).then(|| NoiseSeen {
            rms: self.sq.map(|s| (s / self.count as f64).sqrt()),
            p95: [0, 1, 2].map(|c| p95(&self.sample[c])),
            count: self.count,
        })
    }
}

/// A well-mixed 64-bit hash (SplitMix64's finalizer): the reservoir's deterministic stream.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The 95th percentile of `values` (the smallest value at or above 95 % of them). The values
/// are magnitudes: their sign bits are clear, so ordering their bits as integers orders them as
/// `f64::total_cmp` does, in a cheaper comparison.
fn p95(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v: Vec<u64> = values.iter().map(|x| x.abs().to_bits()).collect();
    let k = ((0.95 * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    let (_, x, _) = v.select_nth_unstable(k);
    f64::from_bits(*x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The percentile is the one of sorting the values by `total_cmp`, for any magnitudes
        /// (zeros, subnormals, infinities and NaN among them) and any count.
        #[test]
        fn p95_is_the_sorted_values_one(bits in proptest::collection::vec(any::<u64>(), 1..600)) {
            let values: Vec<f64> = bits.iter().map(|b| f64::from_bits(b & !(1 << 63))).collect();
            let mut sorted = values.clone();
            sorted.sort_by(f64::total_cmp);
            let k = ((0.95 * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
            prop_assert_eq!(p95(&values).to_bits(), sorted[k].to_bits());
        }
    }
}
