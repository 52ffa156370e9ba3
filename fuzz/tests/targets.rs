//! The fuzz targets on their committed corpus and regressions, and a short campaign
//! each (the CI smoke run; the long campaign is `cargo run --release -p pia-fuzz`).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::path::{Path, PathBuf};
use std::time::Duration;

use pia_fuzz::{Target, campaign, read_dir_files, run_caught};
use pia_msgs::{
    ButtonCommand, Clock, ForcePrediction, Header, IntentionRequest, LaserScan, Odometry, PoseStamped, RosMessage, StringMsg,
    Time, Twist, WrenchStamped,
};

fn dir(kind: &str, target: Target) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(kind).join(target.name())
}

/// The CDR seeds: one message of each type the wire carries, its type's code first.
fn cdr_seeds() -> Vec<(String, Vec<u8>)> {
    let h = Header::new(Time::new(12, 500_000_000), "base_footprint");
    let scan = LaserScan {
        header: h.clone(),
        angle_min: -1.6,
        angle_max: 1.6,
        angle_increment: 0.4,
        range_max: 10.0,
        ranges: vec![1.0, 2.0, f32::INFINITY, 3.0, 0.5, 1.5, 2.5, 4.0, 9.0],
        ..LaserScan::default()
    };
    let prediction = ForcePrediction {
        header: h.clone(),
        dt_s: 0.1,
        horizon: 10,
        force_x: vec![1.0; 10],
        force_y: vec![-1.0; 10],
        model_id: "seed".into(),
        covariance_xx: vec![2.0; 10],
        covariance_xy: vec![0.3; 10],
        covariance_yy: vec![1.5; 10],
        ..ForcePrediction::default()
    };
    let request = IntentionRequest {
        header: h.clone(),
        id: 4,
        question: "Which way: left or right?".into(),
        options: vec!["left".into(), "right".into()],
        deadline_s: 3.0,
    };
    let seeds: Vec<(&str, u8, Vec<u8>)> = vec![
        ("laser_scan", 0, scan.encode().unwrap()),
        ("odometry", 1, Odometry { header: h.clone(), ..Odometry::default() }.encode().unwrap()),
        ("wrench", 2, WrenchStamped { header: h.clone(), ..WrenchStamped::default() }.encode().unwrap()),
        ("pose", 3, PoseStamped { header: h.clone(), ..PoseStamped::default() }.encode().unwrap()),
        ("twist", 4, Twist::planar(0.3, -0.1).encode().unwrap()),
        ("clock", 5, Clock { clock: Time::new(3, 100_000_000) }.encode().unwrap()),
        ("button", 6, ButtonCommand { header: h.clone(), command: 2, ..ButtonCommand::default() }.encode().unwrap()),
        ("prediction", 7, prediction.encode().unwrap()),
        ("string", 9, StringMsg { data: "{\"t\": 1.0}".into() }.encode().unwrap()),
        ("request", 12, request.encode().unwrap()),
    ];
    seeds.into_iter().map(|(name, code, bytes)| (format!("{name}.bin"), std::iter::once(code).chain(bytes).collect())).collect()
}

#[test]
fn the_cdr_corpus_is_the_seeds_this_build_encodes() {
    let d = dir("corpus", Target::Cdr);
    for (name, bytes) in cdr_seeds() {
        let path = d.join(&name);
        if std::env::var_os("PIA_FUZZ_WRITE_SEEDS").is_some() {
            std::fs::write(&path, &bytes).unwrap();
        }
        assert_eq!(std::fs::read(&path).unwrap(), bytes, "{name}: regenerate with PIA_FUZZ_WRITE_SEEDS=1");
    }
}

#[test]
fn every_seed_and_every_regression_runs_clean() {
    for t in Target::ALL {
        let corpus = read_dir_files(&dir("corpus", t));
        assert!(!corpus.is_empty(), "{}: no corpus", t.name());
        for kind in ["corpus", "regressions"] {
            for (i, input) in read_dir_files(&dir(kind, t)).iter().enumerate() {
                assert_eq!(run_caught(t, input), Ok(()), "{} {kind} #{i}", t.name());
            }
        }
    }
}

#[test]
fn a_short_campaign_per_target_finds_nothing() {
    for t in Target::ALL {
        let corpus = read_dir_files(&dir("corpus", t));
        let r = campaign(t, &corpus, 20_000, Duration::from_secs(3), 7);
        let first = r.failures.first().map(|f| f.message.clone());
        assert_eq!(r.failed, 0, "{}: {first:?}", t.name());
        assert!(r.execs > corpus.len() as u64, "{}: {} inputs", t.name(), r.execs);
    }
}

#[test]
fn the_driver_catches_panics_and_mutates() {
    // The step oracle sees the command: a valid document gives a finite, limited one.
    let doc = br#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 3, "y": 0}, "obstacles": []}"#;
    assert_eq!(Target::Step.run(doc), Ok(()));
    // The driver turns a panic into a failure instead of dying.
    let r = std::panic::catch_unwind(|| run_caught(Target::Cdr, &[]));
    assert!(r.is_ok());
    // Mutations change the input and keep it bounded.
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
    let seed = vec![0u8; 64];
    let changed = (0..100).filter(|_| pia_fuzz::mutate(&mut rng, &seed, &seed) != seed).count();
    assert!(changed > 80, "{changed}");
}
