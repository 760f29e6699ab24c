//! The `lf` binary: exit codes, one clear line on bad input, the summary and the files.

use std::path::PathBuf;
use std::process::{Command, Output};

fn lf(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lf"))
        .args(args)
        .output()
        .expect("lf runs")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lf-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn list_names_the_built_ins() {
    let out = lf(&["list"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for name in [
        "experiment1",
        "experiment2",
        "flexible",
        "wedge5",
        "chain10",
        "lattice3x3",
        "swap4",
        "overtake",
    ] {
        assert!(text.lines().any(|l| l.starts_with(name)), "{text}");
    }
}

#[test]
fn run_writes_csv_and_mcap_and_prints_the_summary() {
    let (csv, mcap) = (tmp("e1.csv"), tmp("e1.mcap"));
    let out = lf(&[
        "run",
        "experiment1",
        "--no-noise",
        "--duration",
        "180",
        "--csv",
        csv.to_str().unwrap(),
        "--mcap",
        mcap.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("samples           1539"), "{text}");
    // The Theorem 2 residual is printed in mm and is below 0.1 mm after 180 s.
    let line = text
        .lines()
        .find(|l| l.starts_with("theorem 2"))
        .expect("theorem 2 line");
    let spread: f64 = line
        .split("spread ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(spread < 0.1, "{line}");
    assert!(
        text.contains("saturated samples: leader 0, follower 0"),
        "{text}"
    );
    let csv_text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(csv_text.lines().count(), 1540);
    assert!(csv_text.starts_with("t,x_l,y_l,theta_l,x_f,y_f,theta_f,d,alpha,e_d,e_alpha,e_theta,vx_l,vy_l,w_l,vx_f,vy_f,w_f\n"));
    assert!(std::fs::metadata(&mcap).unwrap().len() > 100_000);
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let bad_toml = tmp("bad.toml");
    std::fs::write(&bad_toml, "name = \"x\"\nperiod_secs = -1.0\n").unwrap();
    for args in [
        vec!["run", "no-such"],
        vec!["run", "experiment1", "--period", "-1"],
        vec!["run", "experiment1", "--duration", "nan"],
        vec!["run", bad_toml.to_str().unwrap()],
        vec!["run", "experiment1", "--mcap", "/nonexistent-dir/x.mcap"],
    ] {
        let out = lf(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("lf: "), "{err}");
    }
}

#[test]
fn a_stopped_run_exits_1_and_keeps_its_logs() {
    let scenario = tmp("close.toml");
    let source = include_str!("../../../scenarios/experiment1.toml")
        .replace("distance = 0.35", "distance = 0.06")
        .replace(
            "gains = { k_d = 0.4, k_alpha = 0.07, k_theta = 0.07 }",
            "gains = { k_d = 0.4, k_alpha = 0.07, k_theta = 0.07 }\nmin_distance = 0.1",
        );
    std::fs::write(&scenario, source).unwrap();
    let (csv, mcap) = (tmp("close.csv"), tmp("close.mcap"));
    let out = lf(&[
        "run",
        scenario.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--mcap",
        mcap.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.starts_with("lf: controller refused at t = "), "{err}");
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count() - 1;
    assert!(
        rows > 0 && err.contains(&format!("the logs hold the {rows} samples")),
        "{err}"
    );
    let bytes = std::fs::read(&mcap).unwrap();
    assert!(
        mcap::Summary::read(&bytes).unwrap().is_some(),
        "the MCAP is finished"
    );
}

#[test]
fn a_formation_writes_the_long_csv_and_a_readable_summary() {
    let (csv, mcap) = (tmp("w5.csv"), tmp("w5.mcap"));
    let out = lf(&[
        "run",
        "wedge5",
        "--duration",
        "10",
        "--csv",
        csv.to_str().unwrap(),
        "--mcap",
        mcap.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("formation         5 robots, 4 edges"),
        "{text}"
    );
    assert!(text.contains("closest approach"), "{text}");
    let csv = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "t,robot,follows,x,y,theta,d,alpha,e_d,e_alpha,e_theta,vx,vy,w"
    );
    // 86 samples (t_k = k · 0.117 ≤ 10 s) of 5 robots, in index order, the leader's edge empty.
    assert_eq!(lines.len(), 1 + 86 * 5);
    let leader: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(
        (leader[1], leader[2], leader[6], leader.len()),
        ("leader", "", "", 14)
    );
    let robots: Vec<&str> = lines[1..6]
        .iter()
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(robots, ["leader", "left1", "left2", "right1", "right2"]);
    let left2: Vec<&str> = lines[3].split(',').collect();
    assert_eq!(left2[2], "left1");
    assert!(left2[6].parse::<f64>().unwrap() > 0.0);
    // The long layout for the pair on request: two rows a sample.
    let pair = tmp("pair.csv");
    let out = lf(&[
        "run",
        "experiment1",
        "--duration",
        "1",
        "--csv",
        pair.to_str().unwrap(),
        "--csv-format",
        "long",
        "--mcap",
        tmp("p.mcap").to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let pair = std::fs::read_to_string(&pair).unwrap();
    let rows: Vec<&str> = pair.lines().collect();
    assert_eq!(rows.len(), 1 + 9 * 2);
    assert!(
        rows[2].starts_with("0.0,follower,leader,0.349,-0.297,-0.7115,"),
        "{}",
        rows[2]
    );
    // The wide layout is the pair's only.
    let bad = lf(&[
        "run",
        "wedge5",
        "--csv",
        tmp("x.csv").to_str().unwrap(),
        "--csv-format",
        "wide",
    ]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn a_bad_tree_is_one_line_naming_file_line_and_field() {
    let path = tmp("cycle.toml");
    let source = include_str!("../../../scenarios/chain10.toml").replacen(
        "follows = \"leader\"",
        "follows = \"m9\"",
        1,
    );
    std::fs::write(&path, &source).unwrap();
    let out = lf(&["run", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("followers[0].follows: a cycle: m1 -> m9 -> m8 -> m7 -> m6 -> m5 -> m4 -> m3 -> m2 -> m1"),
        "{err}"
    );
    assert!(
        err.starts_with(&format!("lf: {}:", path.display())),
        "{err}"
    );
}

#[test]
fn a_full_disk_is_one_line_and_the_other_log_is_finished() {
    // The CSV on a full device: exit 1, one line; the MCAP still a complete file.
    let mcap = tmp("full.mcap");
    let out = lf(&[
        "run",
        "experiment1",
        "--csv",
        "/dev/full",
        "--mcap",
        mcap.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(
        err.trim(),
        "lf: cannot write /dev/full: No space left on device (os error 28)"
    );
    let bytes = std::fs::read(&mcap).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a finished MCAP");
    assert!(summary.stats.unwrap().message_count > 0);
    // The MCAP on a full device: exit 1, one line naming it.
    let out = lf(&["run", "experiment1", "--mcap", "/dev/full"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("lf: cannot write /dev/full: MCAP: "),
        "{err}"
    );
}

#[test]
fn a_run_too_long_to_hold_is_refused_with_the_number() {
    let out = lf(&[
        "run",
        "experiment1",
        "--duration",
        "1e9",
        "--period",
        "0.001",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(
        err.trim(),
        "lf: duration_secs: 1000000000 s at period_secs = 0.001 s is 1000000000001 samples, more than this program runs (1000000000)"
    );
}

#[test]
fn a_large_formation_runs_in_two_stages_to_the_same_bytes() {
    // 400 robots: lf run hands each frame to a second thread for the summary and the files.
    // Its CSV and summary are those of the simulator's frames written in one thread.
    let file = lf_sim::formations::lattice(20, 20, 0.4)
        .unwrap()
        .validate()
        .unwrap()
        .with(|f| {
            f.duration_secs = 6.0;
            Ok(())
        })
        .unwrap();
    let toml = tmp("lattice400.toml");
    std::fs::write(&toml, file.file.to_toml()).unwrap();
    let csv = tmp("lattice400.csv");
    let out = lf(&[
        "run",
        toml.to_str().unwrap(),
        "--no-mcap",
        "--csv",
        csv.to_str().unwrap(),
        "--verbose",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let scenario = lf_sim::Scenario::from_toml(&file.file.to_toml(), "lattice400.toml").unwrap();
    let run = lf_sim::simulate(&scenario, 0);
    let mut want = Vec::new();
    let mut w = lf_sim::LongCsvWriter::new(&mut want, &scenario).unwrap();
    for f in run.samples() {
        w.write(&f).unwrap();
    }
    w.finish().unwrap();
    assert_eq!(std::fs::read(&csv).unwrap(), want, "the CSV");
    let mut summary = String::new();
    lf_sim::Summary::of(&run).write(&mut summary, true).unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains(&summary),
        "the summary:\n{text}\nwant:\n{summary}"
    );
}

#[test]
fn lf_simd_picks_the_level_and_every_level_writes_the_same_bytes() {
    // A chain of 20 robots: at least `lf_control::simd::LANES_FROM` (16), so the sample runs
    // in lanes. Noise on (seed 0).
    let mut toml = String::from(
        "name = \"chain20\"\nperiod_secs = 0.117\nduration_secs = 20.0\n\n[leader]\n\
         initial_pose = [0.445, -0.032, -0.02]\n\n[leader.trajectory]\ntype = \"circle\"\n\
         radius = 0.7\nperiod_secs = 20.0\n",
    );
    for i in 1..20 {
        let parent = if i == 1 {
            "leader".to_string()
        } else {
            format!("m{}", i - 1)
        };
        let (x, y) = (0.069 - 0.4 * (i - 1) as f64, 0.03 * (i % 3) as f64);
        toml += &format!(
            "\n[[followers]]\nname = \"m{i}\"\nfollows = \"{parent}\"\ninitial_pose = [{x}, {y}, 0.1]\n\
             gains = {{ k_d = 0.25, k_alpha = 0.07, k_theta = 0.07 }}\n\
             formation = {{ mode = \"marching\", distance = 0.4 }}\nmin_distance = 0.1\n"
        );
    }
    let scenario = tmp("chain20.toml");
    std::fs::write(&scenario, toml).unwrap();
    let run = |level: &str| {
        let csv = tmp(&format!("chain20-{level}.csv"));
        let out = Command::new(env!("CARGO_BIN_EXE_lf"))
            .env("LF_SIMD", level)
            .args(["run", scenario.to_str().unwrap(), "--no-mcap", "--csv"])
            .arg(&csv)
            .output()
            .expect("lf runs");
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "LF_SIMD={level}: {stderr}");
        (std::fs::read(&csv).unwrap(), stderr)
    };
    let (baseline, quiet) = run("baseline");
    assert!(!quiet.contains("LF_SIMD"), "{quiet}");
    // 20 robots a sample, 171 samples, and a header.
    assert_eq!(
        baseline.iter().filter(|&&b| b == b'\n').count(),
        20 * 171 + 1
    );
    // AVX2 where the processor has it; elsewhere the name is refused and the widest (the
    // baseline) runs. Either way the same bytes.
    let (avx2, _) = run("avx2");
    assert!(avx2 == baseline, "LF_SIMD=avx2 wrote other bytes");
    let (unknown, said) = run("sse9");
    assert!(
        said.contains("LF_SIMD=\"sse9\" is not one of baseline, avx2"),
        "{said}"
    );
    assert!(unknown == baseline, "an unknown LF_SIMD wrote other bytes");
}
