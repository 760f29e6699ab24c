//! The paper's experiment 1 on the core alone: 60 s at the 117 ms period, noise-free, printing
//! the errors every 10 s. The simulator (`lf-sim`) adds measurement noise, scenarios and logs.

use lf_core::{
    AX12W_NO_LOAD_SPEED, Circle, Error, Follower, Formation, Gains, Leader, LeaderGains, Mecanum,
    Pose, Trajectory,
};

fn main() -> Result<(), Error> {
    let leader_law = Leader::new(LeaderGains::paper());
    let follower_law = Follower::new(Gains::paper(), Follower::default_min_distance())?;
    let formation = Formation::rigid_body(0.35, 0.0)?;
    let (path, base, period) = (Circle::paper(), Mecanum::paper(), 0.117);
    let mut leader = Pose::new(0.460, -0.027, -0.3909);
    let mut follower = Pose::new(0.349, -0.297, -0.7115);
    println!(
        "{:>6} {:>10} {:>10} {:>10}",
        "t [s]", "e_d [m]", "e_a [rad]", "e_th [rad]"
    );
    for k in 0..=513_u32 {
        let t = f64::from(k) * period;
        let u_l = base
            .saturate(
                &leader_law.control(&leader, &path.sample(t))?,
                AX12W_NO_LOAD_SPEED,
            )?
            .twist;
        let reference = formation.reference(t, leader.theta, u_l.omega);
        let step = follower_law.step(&leader, &follower, &u_l, &reference)?;
        let u_f = base.saturate(&step.twist, AX12W_NO_LOAD_SPEED)?.twist;
        if k % 85 == 0 {
            let e = step.error;
            println!(
                "{t:>6.1} {:>10.5} {:>10.5} {:>10.5}",
                e.distance, e.alpha, e.theta_f
            );
        }
        leader = leader.advance(&u_l, period);
        follower = follower.advance(&u_f, period);
    }
    Ok(())
}
