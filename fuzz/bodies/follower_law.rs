//! The follower law (6)-(7) and `Geometry` on any 15 f64 bit patterns, then the saturation of
//! what it returns: never a panic, `Err` for any non-finite input, `Ok` ⇒ finite outputs and a
//! saturated twist within the limit in the asked direction.
use crate::common::{check_saturated, f, finite};
use lf_core::{AX12W_NO_LOAD_SPEED, Follower, Gains, Mecanum, Pose, Reference, Relative, Twist};

/// One input: what this target holds, checked on `data` (panics where it does not hold).
pub fn run(data: &[u8]) {
    let v: Vec<f64> = (0..17).map(|i| f(data, i)).collect();
    // `min` and `max` rather than `clamp`: a NaN becomes 1 m and the input still runs.
    #[allow(clippy::manual_clamp)]
    let Ok(law) = Follower::new(Gains::paper(), v[15].abs().min(1.0).max(1e-9)) else {
        return;
    };
    let inputs = &v[..15];
    let r = law.step(
        &Pose::new(v[0], v[1], v[2]),
        &Pose::new(v[3], v[4], v[5]),
        &Twist::new(v[6], v[7], v[8]),
        &Reference::new(
            Relative::new(v[9], v[10], v[11]),
            Relative::new(v[12], v[13], v[14]),
        ),
    );
    if let Ok(s) = r {
        assert!(finite(inputs), "accepted {inputs:?}");
        let out = [
            s.twist.to_array(),
            s.relative.to_array(),
            s.error.to_array(),
        ]
        .concat();
        assert!(finite(&out), "{inputs:?} gave {out:?}");
        if let Ok(sat) = Mecanum::<f64>::paper().saturate(&s.twist, AX12W_NO_LOAD_SPEED) {
            check_saturated(&sat, Some(&s.twist), AX12W_NO_LOAD_SPEED);
        }
    }
    // Saturation alone, any twist and limit.
    let twist = Twist::new(v[0], v[1], v[2]);
    if let Ok(sat) = Mecanum::<f64>::paper().saturate(&twist, v[16]) {
        assert!(finite(&[v[0], v[1], v[2], v[16]]) && v[16] > 0.0);
        check_saturated(&sat, Some(&twist), v[16]);
    }
}
