//! The MCAP log reads back with every channel and message, carries what the samples hold, is
//! byte-identical for one seed, and its messages decode with independent protobuf decoders:
//! prost's own for Foxglove's types, and mirrors declared here (field numbers as the SDK's
//! derive assigns them, in declaration order) for the plot channels.
//! `python/tests/test_mcap.py` checks the same files against Foxglove's official JSON Schemas.

use lf_foxglove::{CHANNELS, expected_message_count, write_mcap};
use lf_sim::{Scenario, simulate, write_csv};
use prost::Message;
use std::collections::BTreeMap;
use std::io::Cursor;

fn scenario(noise: bool) -> Scenario {
    Scenario::builtin("experiment1")
        .unwrap()
        .unwrap()
        .with(|f| {
            f.noise.enabled = noise;
            f.duration_secs = 12.0;
            Ok(())
        })
        .unwrap()
}

fn mcap_bytes(s: &Scenario, seed: u64) -> Vec<u8> {
    let run = simulate(s, seed);
    write_mcap(Cursor::new(Vec::new()), &run)
        .unwrap()
        .into_inner()
}

/// `eta.Eta` / `etaerror.EtaError` decoded independently of the writer.
#[derive(Clone, PartialEq, prost::Message)]
struct Triple {
    #[prost(double, tag = "1")]
    a: f64,
    #[prost(double, tag = "2")]
    b: f64,
    #[prost(double, tag = "3")]
    c: f64,
}

/// `followerformation.FollowerFormation`.
#[derive(Clone, PartialEq, prost::Message)]
struct FollowerFormation {
    #[prost(message, optional, tag = "1")]
    eta: Option<Triple>,
    #[prost(message, optional, tag = "2")]
    eta_ref: Option<Triple>,
    #[prost(message, optional, tag = "3")]
    error: Option<Triple>,
    #[prost(message, optional, tag = "4")]
    error_true: Option<Triple>,
}

/// The names of `formationedges.FormationEdges` (prost skips the other fields).
#[derive(Clone, PartialEq, prost::Message)]
struct EdgeNames {
    #[prost(string, tag = "1")]
    robot: String,
    #[prost(string, tag = "2")]
    follows: String,
}

#[derive(Clone, PartialEq, prost::Message)]
struct Edges {
    #[prost(message, repeated, tag = "1")]
    edges: Vec<EdgeNames>,
}

fn triple(t: &Option<Triple>) -> [f64; 3] {
    let t = t.clone().unwrap_or_default();
    [t.a, t.b, t.c]
}

#[test]
fn round_trip_counts_channels_and_messages() {
    let s = scenario(true);
    let run = simulate(&s, 5);
    let bytes = mcap_bytes(&s, 5);
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary section");
    assert_eq!(summary.channels.len(), CHANNELS.len());
    let stats = summary.stats.expect("statistics");
    assert_eq!(
        stats.message_count as usize,
        expected_message_count(run.len(), run.scenario.period_secs, 2)
    );
    assert_eq!(run.pair_samples().len(), 103); // t_k = k · 0.117 ≤ 12 s

    let schemas: BTreeMap<&str, &str> = CHANNELS.into_iter().collect();
    let mut per_topic: BTreeMap<String, usize> = BTreeMap::new();
    let (mut formation, mut tf) = (Vec::new(), Vec::new());
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(m.channel.message_encoding, "protobuf");
        assert_eq!(schema.encoding, "protobuf");
        assert_eq!(
            schema.name,
            schemas[m.channel.topic.as_str()],
            "{}",
            m.channel.topic
        );
        // The schema is a FileDescriptorSet that defines the message it names.
        let set = prost_types::FileDescriptorSet::decode(schema.data.as_ref()).unwrap();
        let (package, name) = schema.name.split_once('.').unwrap();
        assert!(
            set.file
                .iter()
                .any(|f| f.package() == package && f.message_type.iter().any(|t| t.name() == name))
        );
        *per_topic.entry(m.channel.topic.clone()).or_default() += 1;
        match m.channel.topic.as_str() {
            "/follower/formation" => formation.push((
                m.log_time,
                FollowerFormation::decode(m.data.as_ref()).unwrap(),
            )),
            "/tf" => tf.push(foxglove::messages::FrameTransforms::decode(m.data.as_ref()).unwrap()),
            _ => {}
        }
    }
    for (topic, _) in CHANNELS {
        let extra = usize::from(topic == "/scene");
        assert_eq!(
            per_topic[topic],
            run.pair_samples().len() + extra,
            "{topic}"
        );
    }
    // Log time is simulation time, and the values are the samples' to the last bit.
    for ((log_time, msg), s) in formation.iter().zip(&run.pair_samples()) {
        assert_eq!(*log_time, (s.t * 1e9).round() as u64);
        assert_eq!(
            triple(&msg.error),
            [s.error.distance, s.error.alpha, s.error.theta_f]
        );
        assert_eq!(
            triple(&msg.eta),
            [s.eta.distance, s.eta.alpha, s.eta.theta_f]
        );
        assert_eq!(
            triple(&msg.eta_ref),
            [s.eta_ref.distance, s.eta_ref.alpha, s.eta_ref.theta_f]
        );
    }
    // /tf: leader, follower, the leader's reference, the follower's desired pose.
    for (msg, s) in tf.iter().zip(&run.pair_samples()) {
        let names: Vec<&str> = msg
            .transforms
            .iter()
            .map(|t| t.child_frame_id.as_str())
            .collect();
        assert_eq!(
            names,
            ["leader", "follower", "leader_reference", "follower_desired"]
        );
        for (tr, pose) in msg.transforms.iter().zip([s.leader, s.follower]) {
            let p = tr.translation.unwrap();
            let q = tr.rotation.unwrap();
            assert_eq!((p.x, p.y, p.z), (pose.x, pose.y, 0.0));
            assert_eq!(tr.parent_frame_id, "world");
            assert!((2.0 * q.z.atan2(q.w) - pose.theta).sin().abs() < 1e-12);
            let stamp = tr.timestamp.unwrap();
            assert_eq!(stamp.total_nanos(), (s.t * 1e9).round() as u64);
        }
    }
    assert_eq!(tf.len(), run.pair_samples().len());
}

#[test]
fn same_seed_same_bytes() {
    let s = scenario(true);
    assert_eq!(mcap_bytes(&s, 3), mcap_bytes(&s, 3));
    assert_ne!(mcap_bytes(&s, 3), mcap_bytes(&s, 4));
    let csv = |seed| {
        let mut v = Vec::new();
        write_csv(&mut v, &simulate(&s, seed).pair_samples()).unwrap();
        v
    };
    assert_eq!(csv(3), csv(3));
    assert_ne!(csv(3), csv(4));
}

#[test]
fn the_static_scene_holds_the_bodies_and_the_reference_path() {
    let bytes = mcap_bytes(&scenario(false), 0);
    let first = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == "/scene")
        .unwrap();
    assert_eq!(first.log_time, 0);
    let scene = foxglove::messages::SceneUpdate::decode(first.data.as_ref()).unwrap();
    let ids: Vec<&str> = scene.entities.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(
        ids,
        ["leader_reference_path", "leader_body", "follower_body"]
    );
    let body = &scene.entities[1];
    assert!(body.frame_locked);
    assert_eq!(
        (body.cubes.len(), body.arrows.len(), body.texts.len()),
        (1, 1, 1)
    );
    // Every 0.1 s of the 12 s reference.
    assert_eq!(scene.entities[0].lines[0].points.len(), 121);
}

#[test]
fn the_scene_is_thinned_to_twenty_hertz_at_short_periods() {
    let s = Scenario::builtin("experiment1")
        .unwrap()
        .unwrap()
        .with(|f| {
            f.period_secs = 0.01;
            f.duration_secs = 5.0;
            Ok(())
        })
        .unwrap();
    let run = simulate(&s, 0);
    assert_eq!(run.pair_samples().len(), 501);
    assert_eq!(lf_foxglove::scene_stride(0.01, 2), 5);
    let bytes = write_mcap(Cursor::new(Vec::new()), &run)
        .unwrap()
        .into_inner();
    let (mut scenes, mut formations) = (0, 0);
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        match m.unwrap().channel.topic.as_str() {
            "/scene" => scenes += 1,
            "/follower/formation" => formations += 1,
            _ => {}
        }
    }
    // Every sample on the plot channels; the scene every 50 ms plus the static one.
    assert_eq!((formations, scenes), (501, 101 + 1));
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(
        summary.stats.unwrap().message_count as usize,
        expected_message_count(501, 0.01, 2)
    );
}

#[test]
fn a_thousand_robot_log_is_complete_and_bounded() {
    // 1,000 robots for 5 s: every robot on /tf, /scene and /formation/edges, plot channels
    // for the first PLOT_CHANNEL_ROBOTS, the scene thinned to every 0.5 s.
    let s = lf_sim::formations::lattice(25, 40, 0.4)
        .unwrap()
        .validate()
        .unwrap()
        .with(|f| {
            f.duration_secs = 5.0;
            Ok(())
        })
        .unwrap();
    let run = simulate(&s, 0);
    assert!(run.stop.is_none());
    let bytes = write_mcap(Cursor::new(Vec::new()), &run)
        .unwrap()
        .into_inner();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary section");
    let plotted = lf_foxglove::PLOT_CHANNEL_ROBOTS;
    assert_eq!(summary.channels.len(), 4 + 6 * plotted - 1);
    assert_eq!(
        summary.stats.unwrap().message_count as usize,
        expected_message_count(run.len(), 0.117, 1000)
    );
    assert_eq!(lf_foxglove::scene_stride(0.117, 1000), 5);
    // Every robot's frame is in /tf; the edges message names all 999 followers.
    let (mut tf_frames, mut edges) = (0, Vec::new());
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.log_time == 0 && m.channel.topic == "/tf" {
            let v = foxglove::messages::FrameTransforms::decode(m.data.as_ref()).unwrap();
            tf_frames = v.transforms.len();
        }
        if m.log_time == 0 && m.channel.topic == "/formation/edges" {
            edges = Edges::decode(m.data.as_ref()).unwrap().edges;
        }
    }
    assert_eq!((tf_frames, edges.len()), (1000 + 1 + 999, 999));
    for (i, e) in edges.iter().enumerate() {
        assert_eq!(e.robot, run.scenario.names[i + 1]);
        assert_eq!(
            e.follows,
            run.scenario.names[run.scenario.edges[i].parent()]
        );
    }
    // About 2.1 MB a simulated second (2.5 MB with the JSON writer before the SDK; the
    // minute's size is measured in BENCHMARKS.md).
    let per_second = bytes.len() as f64 / 5.0;
    assert!(
        per_second < 2.3e6,
        "{per_second} bytes per simulated second"
    );
}

#[test]
fn a_refused_run_keeps_a_complete_log() {
    // The formation asks for 6 cm while the law refuses below 10 cm: the follower closes in
    // until the law stops the run; the log holds every sample before it and is a whole file.
    let s = scenario(false)
        .with(|f| {
            f.set("formation.distance", toml::Value::Float(0.06))?;
            f.set("follower.min_distance", toml::Value::Float(0.1))
        })
        .unwrap();
    let run = simulate(&s, 0);
    assert!(run.stop.is_some(), "the law must refuse");
    let mcap = write_mcap(Cursor::new(Vec::new()), &run).unwrap();
    let summary = mcap::Summary::read(mcap.get_ref()).unwrap().unwrap();
    assert_eq!(
        summary.stats.unwrap().message_count as usize,
        expected_message_count(run.len(), run.scenario.period_secs, 2)
    );
}
