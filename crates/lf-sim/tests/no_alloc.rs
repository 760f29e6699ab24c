//! Once a run has started, stepping allocates nothing, with every noise feature on.
use lf_sim::{Scenario, Simulator};

#[global_allocator]
static GLOBAL: lf_testkit::Counting = lf_testkit::Counting;

#[test]
fn stepping_allocates_nothing() {
    let scenario = Scenario::builtin("experiment1")
        .unwrap()
        .unwrap()
        .with(|f| {
            f.duration_secs = 300.0;
            f.noise.delay_samples = 3;
            f.noise.dropout_probability = 0.1;
            Ok(())
        })
        .unwrap();
    let mut sim = Simulator::new(&scenario, 11).unwrap();
    let mut samples = 0;
    let before = lf_testkit::allocations();
    while let Some(step) = sim.step() {
        assert!(step.is_ok());
        samples += 1;
    }
    let after = lf_testkit::allocations();
    assert_eq!(samples, 2565);
    assert_eq!(after - before, 0, "allocations while stepping");
}

#[test]
fn a_hundred_robot_formation_steps_without_allocating() {
    // A marching chain of 100 (Corollary 4 on every edge), with delay and dropouts on.
    let mut toml = String::from(
        "name = \"chain100\"\n[leader]\ninitial_pose = [0.0, 0.7, 0.0]\n[noise]\ndelay_samples = 2\ndropout_probability = 0.05\n",
    );
    for i in 1..100 {
        let follows = if i == 1 {
            "leader".to_string()
        } else {
            format!("m{}", i - 1)
        };
        toml += &format!(
            "[[followers]]\nname = \"m{i}\"\nfollows = \"{follows}\"\ninitial_pose = [{}, 0.7, 0.0]\ngains = {{ k_d = 0.25, k_alpha = 0.07, k_theta = 0.07 }}\nformation = {{ mode = \"marching\", distance = 0.3 }}\n",
            -0.3 * f64::from(i)
        );
    }
    let scenario = Scenario::from_toml(&toml, "chain100.toml")
        .unwrap()
        .with(|f| {
            f.duration_secs = 10_000.0 * 0.117;
            Ok(())
        })
        .unwrap();
    assert_eq!(scenario.robots(), 100);
    let mut sim = Simulator::new(&scenario, 3).unwrap();
    let (mut samples, before) = (0, lf_testkit::allocations());
    while let Some(step) = sim.step() {
        assert!(step.is_ok(), "{:?}", step.err());
        samples += 1;
    }
    let after = lf_testkit::allocations();
    assert!(samples >= 10_000, "{samples}");
    assert_eq!(after - before, 0, "allocations while stepping 100 robots");
}
