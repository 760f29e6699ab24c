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
    let mut sim = Simulator::new(&scenario, 11);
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
