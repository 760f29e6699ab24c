//! Scenario TOML parsing and validation on any bytes (seeded with the shipped scenarios, so
//! mutations stay close to real files): never a panic; a scenario it accepts runs its first
//! samples without panicking either.

/// One input: what this target holds, checked on `data` (panics where it does not hold).
pub fn run(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(s) = lf_sim::Scenario::from_toml(text, "fuzz.toml") {
        assert!(s.period_secs > 0.0 && s.duration_secs >= 0.0 && s.robots() >= 2);
        if s.robots() <= 64 {
            // A validated scenario's tree always runs.
            let mut sim = lf_sim::Simulator::new(&s, 0).expect("a validated scenario runs");
            for _ in 0..20 {
                if sim.step().is_none() {
                    break;
                }
            }
        }
    }
}
