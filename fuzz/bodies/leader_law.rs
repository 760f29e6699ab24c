//! The leader law and every trajectory at any time `t` and any bit patterns: never a panic,
//! `Ok` only for finite inputs, with a finite twist.
use crate::common::{f, finite};
use lf_core::{Circle, FigureEight, Leader, LeaderGains, Line, Pose, Trajectory};

/// One input: what this target holds, checked on `data` (panics where it does not hold).
pub fn run(data: &[u8]) {
    let v: Vec<f64> = (0..8).map(|i| f(data, i)).collect();
    let t = v[0];
    let samples = [
        Circle::paper().sample(t),
        FigureEight::new([0.0, 0.0], 1.0, 0.5, 40.0, -core::f64::consts::FRAC_PI_2)
            .map(|p| p.sample(t))
            .unwrap_or_default(),
        Line::new([v[4], v[5]], [v[6], v[7]], 0.0)
            .map(|p| p.sample(t))
            .unwrap_or_default(),
    ];
    let leader = Leader::new(LeaderGains::paper());
    for target in samples {
        let pose = Pose::new(v[1], v[2], v[3]);
        if let Ok(u) = leader.control(&pose, &target) {
            assert!(
                finite(&pose.to_array())
                    && finite(&target.pose.to_array())
                    && finite(&target.velocity.to_array())
            );
            assert!(finite(&u.to_array()), "{pose:?} {target:?} gave {u:?}");
        }
    }
}
