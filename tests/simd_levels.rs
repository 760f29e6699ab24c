//! The same seed gives the same bits at every SIMD level this processor has (`LF_SIMD`,
//! `lf_control::simd`): each level forced in turn, the experiments' runs reproduce their
//! golden CSVs byte for byte (tests/golden/README.md), and a 100-robot lattice with noise gives
//! the same poses, measurements, commands, edge states and summary. Its own test binary, so
//! that forcing a level touches no other test.
use leader_follower::sim::simd::{self, Level};
use leader_follower::sim::{Run, Scenario, Summary, formations::lattice, simulate, write_csv};

fn csv(name: &str) -> String {
    let s = Scenario::builtin(name).unwrap().unwrap();
    let mut out = Vec::new();
    write_csv(&mut out, &simulate(&s, 0).pair_samples()).unwrap();
    String::from_utf8(out).unwrap()
}

/// Every recorded value of a run, as bits.
fn bits(run: &Run) -> Vec<u64> {
    let poses = run
        .truth
        .iter()
        .chain(&run.measured)
        .flat_map(|p| p.to_array());
    let commands = run.commands.iter().flat_map(|u| {
        u.twist
            .to_array()
            .into_iter()
            .chain(u.wheels)
            .chain([u.scale])
    });
    let edges = run.edges.iter().flat_map(|e| {
        [e.relative, e.error, e.reference.eta, e.reference.eta_rate]
            .into_iter()
            .flat_map(|r| r.to_array())
    });
    poses
        .chain(commands)
        .chain(edges)
        .map(f64::to_bits)
        .collect()
}

#[test]
fn every_level_gives_the_same_bits() {
    let levels: Vec<Level> = Level::ALL.into_iter().filter(|l| l.available()).collect();
    eprintln!("levels on this processor: {levels:?}");
    assert!(levels.contains(&Level::Baseline));
    let grid = lattice(10, 10, 0.4).and_then(|f| f.validate()).unwrap();
    let mut lattice_bits = Vec::new();
    for &level in &levels {
        simd::force(Some(level)).unwrap();
        assert_eq!(simd::level(), level);
        assert_eq!(
            csv("experiment1"),
            include_str!("golden/experiment1_seed0_60s.csv"),
            "{level:?}"
        );
        assert_eq!(
            csv("experiment2"),
            include_str!("golden/experiment2_seed0_60s.csv"),
            "{level:?}"
        );
        let run = simulate(&grid, 3);
        assert!(run.stop.is_none() && run.len() > 500, "{level:?}");
        // The summary too: its true errors are computed in lanes from 16 robots.
        let summary = format!("{:?}", Summary::of(&run));
        lattice_bits.push((level, (bits(&run), summary)));
    }
    simd::force(None).unwrap();
    let (first, reference) = &lattice_bits[0];
    for (level, b) in &lattice_bits[1..] {
        assert!(b == reference, "{level:?} differs from {first:?}");
    }
}

#[test]
fn a_level_is_named_as_lf_simd_takes_it_and_an_unknown_name_is_refused() {
    assert_eq!(Level::parse("baseline"), Ok(Level::Baseline));
    assert_eq!(Level::parse(" Baseline "), Ok(Level::Baseline));
    let e = Level::parse("avx9").unwrap_err();
    assert!(e.contains("baseline, avx2"), "{e}");
    for level in Level::ALL {
        assert_eq!(Level::parse(level.name()).is_ok(), level.available());
        if !level.available() {
            assert!(simd::force(Some(level)).is_err());
        }
    }
}
