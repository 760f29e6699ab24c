//! The closed loop allocates nothing: 10,000 samples of the leader law, the follower law, the
//! wheel speeds with saturation and both exact pose updates under a counting global allocator.
use lf_core::{
    AX12W_NO_LOAD_SPEED, Circle, Follower, Formation, Gains, Leader, LeaderGains, Mecanum, Pose,
    Trajectory,
};

#[global_allocator]
static GLOBAL: lf_testkit::Counting = lf_testkit::Counting;

#[test]
fn ten_thousand_closed_loop_steps_allocate_nothing() {
    let leader_law = Leader::new(LeaderGains::paper());
    let follower_law = Follower::new(Gains::paper(), 0.05).unwrap();
    let formation = Formation::rigid_body(0.35, 0.0).unwrap();
    let path = Circle::paper();
    let base = Mecanum::paper();
    let period = 0.117;
    let mut leader = Pose::new(0.460, -0.027, -0.3909);
    let mut follower = Pose::new(0.349, -0.297, -0.7115);
    let mut saturated = 0_usize;

    let before = lf_testkit::allocations();
    for k in 0..10_000 {
        let t = f64::from(k) * period;
        let u_l = leader_law.control(&leader, &path.sample(t)).unwrap();
        let reference = formation.reference(t, leader.theta, u_l.omega);
        let u_f = follower_law
            .control(&leader, &follower, &u_l, &reference)
            .unwrap();
        let s_l = base.saturate(&u_l, AX12W_NO_LOAD_SPEED).unwrap();
        let s_f = base.saturate(&u_f, AX12W_NO_LOAD_SPEED).unwrap();
        saturated += usize::from(s_l.acted) + usize::from(s_f.acted);
        leader = leader.advance(&s_l.twist, period);
        follower = follower.advance(&s_f.twist, period);
    }
    let after = lf_testkit::allocations();

    assert_eq!(after - before, 0, "the closed loop allocated");
    // The loop really ran: after 1,170 s the follower holds the formation distance.
    let d = ((leader.x - follower.x).powi(2) + (leader.y - follower.y).powi(2)).sqrt();
    assert!((d - 0.35).abs() < 1e-6, "d = {d}");
    assert_eq!(saturated, 0);
}
