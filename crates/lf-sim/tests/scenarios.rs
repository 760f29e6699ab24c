//! Scenario files: the built-ins parse, bad values are refused before a run with the file,
//! line and field, overrides are checked, and a run the controller stops keeps its samples.

use lf_sim::{Scenario, ScenarioError, ScenarioFile, Summary, simulate, write_csv};

const GOOD: &str = r#"name = "t"
period_secs = 0.117
[leader]
initial_pose = [0.46, -0.027, -0.39]
[follower]
initial_pose = [0.35, -0.3, -0.71]
gains = { k_d = 0.4, k_alpha = 0.07, k_theta = 0.07 }
[formation]
mode = "rigid_body"
distance = 0.35
"#;

fn error_of(source: &str) -> String {
    match Scenario::from_toml(source, "s.toml") {
        Ok(_) => panic!("accepted:\n{source}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn built_ins_are_the_papers_experiments() {
    let e1 = Scenario::builtin("experiment1").unwrap().unwrap();
    assert_eq!(e1.period_secs, 0.117);
    assert_eq!(e1.duration_secs, 60.0);
    assert_eq!(e1.sample_count(), 513);
    assert_eq!(e1.starts[0].to_array(), [0.460, -0.027, -0.3909]);
    assert_eq!(e1.starts[1].to_array(), [0.349, -0.297, -0.7115]);
    assert_eq!(e1.names, ["leader", "follower"]);
    let g = e1.edges[0].follower().gains();
    assert_eq!(
        [g.k_distance(), g.k_alpha(), g.k_theta()],
        [0.4, 0.07, 0.07]
    );
    let e2 = Scenario::builtin("experiment2").unwrap().unwrap();
    assert_eq!(e2.starts[0].to_array(), [0.445, -0.032, -0.02]);
    assert_eq!(e2.edges[0].follower().gains().k_distance(), 0.25);
    assert!(Scenario::builtin("flexible").unwrap().is_ok());
    assert!(Scenario::from_toml(GOOD, "good.toml").is_ok());
}

#[test]
fn bad_values_name_file_line_and_field() {
    assert_eq!(
        error_of(&GOOD.replace("k_d = 0.4", "k_d = -0.4")),
        "s.toml:7: follower.gains.k_d: must be positive and finite (got -0.4)"
    );
    assert_eq!(
        error_of(&GOOD.replace("period_secs = 0.117", "period_secs = 0.0")),
        "s.toml:2: period_secs: must be positive and finite (got 0)"
    );
    assert_eq!(
        error_of(&format!("{GOOD}[noise]\nquantum = -0.005\n")),
        "s.toml:12: noise.quantum: must be >= 0 (got -0.005)"
    );
    let close = error_of(&GOOD.replace("[0.35, -0.3, -0.71]", "[0.45, -0.027, 0.0]"));
    assert!(
        close.starts_with("s.toml:6: follower.initial_pose: the robots start 0.01"),
        "{close}"
    );
    // Serde reports an unknown key of a tagged table at its table header.
    let unknown = error_of(&GOOD.replace("distance = 0.35", "distanse = 0.35"));
    assert!(
        unknown.starts_with("s.toml:8:1: unknown field `distanse`"),
        "{unknown}"
    );
    let mode = error_of(&GOOD.replace("rigid_body", "rigid"));
    assert!(
        mode.starts_with("s.toml:") && mode.contains("rigid"),
        "{mode}"
    );
    assert!(error_of("name = 3").contains("s.toml:1"));
}

#[test]
fn overrides_are_checked_against_the_format() {
    let mut f = ScenarioFile::from_toml(GOOD).unwrap();
    f.set("follower.gains.k_d", toml::Value::Float(0.9))
        .unwrap();
    assert_eq!(f.follower.as_ref().unwrap().gains.k_d, 0.9);
    f.set("noise.sigma_xy", toml::Value::Float(0.0)).unwrap();
    assert_eq!(f.noise.sigma_xy, 0.0);
    let bad_key = f
        .set("follower.gains.k_z", toml::Value::Float(1.0))
        .unwrap_err();
    assert!(
        matches!(&bad_key, ScenarioError::Field { path, .. } if path == "follower.gains.k_z"),
        "{bad_key}"
    );
    assert!(
        f.set("period_secs", toml::Value::String("fast".into()))
            .is_err()
    );
}

#[test]
fn a_refused_run_keeps_complete_logs() {
    // The formation asks for 6 cm while the law refuses below 10 cm: the follower closes in
    // until the law stops the run.
    let source = GOOD.replace("distance = 0.35", "distance = 0.06").replace(
        "gains = { k_d = 0.4, k_alpha = 0.07, k_theta = 0.07 }",
        "gains = { k_d = 0.4, k_alpha = 0.07, k_theta = 0.07 }\nmin_distance = 0.1",
    );
    let s = Scenario::from_toml(&source, "close.toml").unwrap();
    let run = simulate(&s, 0);
    let stop = run.stop.clone().expect("the law must refuse");
    assert!(matches!(stop.reason, lf_core::Error::TooClose { minimum, .. } if minimum == 0.1));
    assert!(stop.t > 0.0 && stop.t < 60.0);
    assert_eq!(run.pair_samples().len() as f64, (stop.t / 0.117).round());
    assert!(stop.to_string().starts_with("controller refused at t = "));
    assert_eq!(stop.name, "follower");
    assert_eq!(Summary::of(&run).stop, Some(stop));
    // The CSV holds every sample before the stop (the MCAP: lf-foxglove's tests).
    let mut csv = Vec::new();
    write_csv(&mut csv, &run.pair_samples()).unwrap();
    assert_eq!(
        String::from_utf8(csv).unwrap().lines().count(),
        run.pair_samples().len() + 1
    );
}

/// A formation file: the leader of `GOOD`, then `[[followers]]` entries `(name, follows, x)`.
fn formation(entries: &[(&str, &str, f64)]) -> String {
    let mut s = String::from("name = \"f\"\n[leader]\ninitial_pose = [0.0, 0.7, 0.0]\n");
    for (name, follows, x) in entries {
        s += &format!(
            "\n[[followers]]\nname = \"{name}\"\nfollows = \"{follows}\"\ninitial_pose = [{x}, 0.7, 0.0]\ngains = {{ k_d = 0.4, k_alpha = 0.07, k_theta = 0.07 }}\nformation = {{ mode = \"rigid_body\", distance = 0.35 }}\n"
        );
    }
    s
}

#[test]
fn followers_are_ordered_parents_first() {
    // Listed child first: repeatedly the first follower in file order whose parent already
    // has an index (docs/formations.md): a, then b (its parent a is placed), c, and d last.
    let s = Scenario::from_toml(
        &formation(&[
            ("c", "b", -1.05),
            ("b", "a", -0.7),
            ("a", "leader", -0.35),
            ("d", "leader", 0.35),
        ]),
        "f.toml",
    )
    .unwrap();
    assert_eq!(s.names, ["leader", "a", "b", "c", "d"]);
    let parents: Vec<usize> = s.edges.iter().map(|e| e.parent()).collect();
    assert_eq!(parents, [0, 1, 2, 0]);
}

#[test]
fn each_bad_field_of_a_followers_entry_is_named_by_its_path() {
    // The second entry of a good two-follower file with one field made bad: the error names
    // that field as `followers[1].…`, on that entry's line.
    let good = formation(&[("a", "leader", -0.35), ("b", "a", -0.7)]);
    let second = good.rfind("[[followers]]").unwrap();
    let bad = |from: &str, to: &str| {
        let (head, tail) = good.split_at(second);
        assert!(tail.contains(from), "{from}");
        error_of(&format!("{head}{}", tail.replacen(from, to, 1)))
    };
    let rigid = "formation = { mode = \"rigid_body\", distance = 0.35 }";
    for (from, to, says) in [
        (
            "k_d = 0.4",
            "k_d = -1.0",
            "s.toml:16: followers[1].gains.k_d: must be positive and finite (got -1)",
        ),
        (
            "k_alpha = 0.07",
            "k_alpha = inf",
            "s.toml:16: followers[1].gains.k_alpha: must be positive and finite (got inf)",
        ),
        (
            "k_theta = 0.07",
            "k_theta = 0.0",
            "s.toml:16: followers[1].gains.k_theta: must be positive and finite (got 0)",
        ),
        (
            "0.7, 0.0]",
            "nan, 0.0]",
            "s.toml:15: followers[1].initial_pose: ",
        ),
        (
            "distance = 0.35",
            "distance = -0.35",
            "s.toml:17: followers[1].formation.distance: ",
        ),
        (
            rigid,
            "formation = { mode = \"time_varying\", distance = { mean = 0.35, amplitude = 0.0, period_secs = 30.0 }, angle = { mean = 0.0, amplitude = 0.1, period_secs = -1.0 } }",
            "s.toml:17: followers[1].formation.angle: ",
        ),
        (
            rigid,
            &format!("{rigid}\nmin_distance = -1.0"),
            "s.toml:18: followers[1].min_distance: ",
        ),
    ] {
        let e = bad(from, to);
        assert!(e.starts_with(says), "{from} -> {to}: {e}");
    }
}

#[test]
fn bad_trees_name_file_line_and_field() {
    let err = |e: &[(&str, &str, f64)]| error_of(&formation(e));
    // Each entry is 7 lines after a 4-line head: entry i's `name` is on line 6 + 7 i.
    assert_eq!(
        err(&[("a", "leader", -0.35), ("b", "ghost", -0.7)]),
        "s.toml:14: followers[1].follows: unknown robot 'ghost' (neither 'leader' nor a follower's name)"
    );
    assert_eq!(
        err(&[("a", "leader", -0.35), ("a", "leader", 0.35)]),
        "s.toml:13: followers[1].name: duplicate name 'a' (also followers[0])"
    );
    assert_eq!(
        err(&[("leader", "leader", -0.35)]),
        "s.toml:6: followers[0].name: 'leader' is reserved for robot 0"
    );
    assert!(
        err(&[("a b", "leader", -0.35)])
            .starts_with("s.toml:6: followers[0].name: 'a b': a name is")
    );
    assert_eq!(
        err(&[("a", "a", -0.35)]),
        "s.toml:7: followers[0].follows: 'a' follows itself"
    );
    assert_eq!(
        err(&[
            ("a", "leader", -0.35),
            ("b", "c", -0.7),
            ("c", "d", -1.05),
            ("d", "b", -1.4)
        ]),
        "s.toml:14: followers[1].follows: a cycle: b -> c -> d -> b (each follows the next; none leads to 'leader')"
    );
    let close = err(&[("a", "leader", -0.35), ("b", "a", -0.37)]);
    assert!(
        close.starts_with("s.toml:15: followers[1].initial_pose: 'b' starts 0.02"),
        "{close}"
    );
    assert!(
        close.ends_with("from 'a', closer than its min_distance = 0.05 m"),
        "{close}"
    );
    let both = error_of(&format!(
        "{GOOD}\n[[followers]]\nname = \"a\"\nfollows = \"leader\"\ninitial_pose = [0.0, 0.0, 0.0]\ngains = {{ k_d = 1.0, k_alpha = 1.0, k_theta = 1.0 }}\nformation = {{ mode = \"marching\", distance = 0.3 }}\n"
    ));
    assert!(both.contains("followers: give either [follower] + [formation] (two robots) or [[followers]], not both"), "{both}");
}

#[test]
fn more_robots_than_supported_are_refused_with_the_limit() {
    // MAX_ROBOTS followers plus the leader: one robot too many. Written compactly as inline
    // tables so the 100,000-entry file parses in about a second.
    let mut s = String::from("name = \"big\"\nfollowers = [\n");
    for i in 0..lf_sim::MAX_ROBOTS {
        s += &format!(
            "{{ name = \"r{i}\", follows = \"leader\", initial_pose = [{}, 0.0, 0.0], gains = {{ k_d = 1.0, k_alpha = 1.0, k_theta = 1.0 }}, formation = {{ mode = \"marching\", distance = 1.0 }} }},\n",
            i + 1
        );
    }
    s += "]\n[leader]\ninitial_pose = [0.0, 0.0, 0.0]\n";
    let e = error_of(&s);
    assert_eq!(
        e,
        "s.toml:2: followers: 100001 robots, more than this program supports (100000, the leader included)"
    );
}

#[test]
fn mocap_names_map_robots_and_the_old_vicon_table_reads_the_same() {
    let mapped = |table: &str| {
        let source = format!("{GOOD}[{table}]\nnames = {{ follower = \"robot_B\" }}\n");
        Scenario::from_toml(&source, "s.toml")
            .expect("valid")
            .mocap_names
    };
    assert_eq!(mapped("mocap"), ["leader", "robot_B"]);
    assert_eq!(mapped("vicon"), mapped("mocap"));
    let plain = Scenario::from_toml(GOOD, "s.toml").expect("valid");
    assert_eq!(plain.mocap_names, plain.names);
    for (names, says) in [
        (
            "{ nobody = \"x\" }",
            "mocap.names.nobody: 'nobody' is not a robot of this scenario",
        ),
        (
            "{ leader = \"x\", follower = \"x\" }",
            "'x' names two robots",
        ),
        (
            "{ leader = \"\" }",
            "mocap.names.leader: '': a motion capture name is not empty",
        ),
    ] {
        let e = error_of(&format!("{GOOD}[mocap]\nnames = {names}\n"));
        assert!(e.contains(says), "{e}");
    }
}

#[test]
fn motion_limits_default_to_the_wheels_top_speed_and_are_checked() {
    let plain = Scenario::from_toml(GOOD, "s.toml").expect("valid");
    // 1.5 · r · ω_max and that over L + l: the paper's robots, r = 0.0275 m, ω_max = 470
    // rev/min (the AX-12W's no-load speed), L + l = 0.15 m: 2.03 m/s and 13.5 rad/s.
    let top = 1.5 * 0.0275 * lf_core::AX12W_NO_LOAD_SPEED;
    assert!((plain.motion.max_speed - top).abs() < 1e-12);
    assert!((plain.motion.max_turn_rate - top / 0.15).abs() < 1e-12);
    let set = Scenario::from_toml(
        &format!("{GOOD}[mocap]\nmax_speed = 1.0\nmax_turn_rate = 4.0\n"),
        "s.toml",
    )
    .expect("valid");
    assert_eq!((set.motion.max_speed, set.motion.max_turn_rate), (1.0, 4.0));
    let e = error_of(&format!("{GOOD}[mocap]\nmax_speed = -1.0\n"));
    assert!(
        e.contains("mocap.max_speed: must be positive and finite (got -1)"),
        "{e}"
    );
}
