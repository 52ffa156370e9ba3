//! `pia-fuzz`'s targets on their committed corpus (`crates/tools/fuzz/corpus`) and regressions
//! (`crates/tools/fuzz/regressions`), and a short campaign each (the CI smoke run; the long campaign is
//! `cargo run --release -p pia-fuzz`). They live in the workspace's one integration-test
//! binary, so the fuzz crate links no test binary of its own.

use std::path::{Path, PathBuf};
use std::time::Duration;

use pia_fuzz::{Target, campaign, read_dir_files, run_caught};
use pia_msgs::{
    ButtonCommand, Clock, ForcePrediction, Header, IntentionRequest, LaserScan, Odometry, PoseStamped, RosMessage, StringMsg,
    Time, Twist, WrenchStamped,
};

fn dir(kind: &str, target: Target) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/tools/fuzz").join(kind).join(target.name())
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

/// The seeds this build writes itself: the configs (each behind the byte that picks its
/// parser) and a query's window. (The model's seed, an untrained artifact, has random
/// weights: it is written only with `PIA_FUZZ_WRITE_SEEDS`.)
fn generated_seeds() -> Vec<(Target, String, Vec<u8>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = |p: &str| std::fs::read(root.join(p)).unwrap();
    let mut out = Vec::new();
    let configs: Vec<(&str, u8, Vec<u8>)> = vec![
        ("params.toml", 0, toml::to_string(&pia_forcemodel::Params::default()).unwrap().into_bytes()),
        ("map_exp1.toml", 1, text("scenarios/exp1.toml")),
        ("scenario_exp2.toml", 2, text("scenarios/exp2.toml")),
        ("window.toml", 3, toml::to_string(&pia_dataset::WindowConfig::default()).unwrap().into_bytes()),
        ("topics.toml", 4, toml::to_string(&pia_msgs::Topics::default()).unwrap().into_bytes()),
        ("plan_round1.toml", 5, text("docs/ab_round1/plan.toml")),
        ("cohort.toml", 6, toml::to_string(&pia_experiments::cohort::SimConfig::default()).unwrap().into_bytes()),
        ("control.toml", 7, toml::to_string(&pia_control::ControlConfig::default()).unwrap().into_bytes()),
    ];
    for (name, code, bytes) in configs {
        out.push((Target::Config, name.to_owned(), std::iter::once(code).chain(bytes).collect()));
    }
    // Twenty frames of a corridor: two walls of occupied cells, a steady push.
    let frames: Vec<_> = (0..20)
        .map(|k| {
            let occupied: Vec<usize> = (0..100).flat_map(|x| [x * 100 + 30, x * 100 + 70]).collect();
            let f = k as f32;
            serde_json::json!({"occupied": occupied, "scalars": [5.0, 0.5 * f, 1.0, -0.5, 0.3, 0.0, 4.0 - 0.1 * f, 0.2, 0.0, 0.0, 0.0, 0.0]})
        })
        .collect();
    out.push((Target::Query, "corridor_window.json".into(), serde_json::to_vec(&serde_json::json!({"frames": frames})).unwrap()));
    out
}

#[test]
fn the_generated_corpora_are_the_seeds_this_build_writes() {
    let write = std::env::var_os("PIA_FUZZ_WRITE_SEEDS").is_some();
    for (t, name, bytes) in generated_seeds() {
        let path = dir("corpus", t).join(&name);
        if write {
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(&path, &bytes).unwrap();
        }
        assert_eq!(std::fs::read(&path).unwrap(), bytes, "{name}: regenerate with PIA_FUZZ_WRITE_SEEDS=1");
    }
    let model = dir("corpus", Target::Model);
    if write {
        let tmp = std::env::temp_dir().join(format!("pia-fuzz-model-seed-{}", std::process::id()));
        let device = burn::tensor::Device::flex();
        let config = pia_model::CnnLstmConfig::new();
        let a = pia_model::Artifact::untrained(config.clone(), "untrained", pia_dataset::LAYOUT_VERSION, &device);
        pia_model::Artifact::save(&tmp, a.predictor.model(), &config, &a.meta, None).unwrap();
        std::fs::create_dir_all(&model).unwrap();
        std::fs::write(model.join("untrained.bin"), pia_fuzz::files::pack(&tmp).unwrap()).unwrap();
        std::fs::remove_dir_all(&tmp).unwrap();
    }
}

/// Each seed reaches the reader's deep path (it reads whole), so mutations start from
/// inputs that open: a seed that failed at the first check would fuzz only that check.
#[test]
fn every_seed_reads_whole() {
    let scratch = std::env::temp_dir().join(format!("pia-fuzz-seeds-{}", std::process::id()));
    let unpack_to = |bytes: &[u8]| {
        let _ = std::fs::remove_dir_all(&scratch);
        std::fs::create_dir_all(&scratch).unwrap();
        pia_fuzz::files::unpack_into(&scratch, bytes).unwrap();
        scratch.clone()
    };
    for bytes in read_dir_files(&dir("corpus", Target::Bag)) {
        let run = pia_recordings::RunReader::open(&unpack_to(&bytes)).unwrap();
        assert_eq!(run.message_count(), 6);
        run.check_complete().unwrap();
    }
    for bytes in read_dir_files(&dir("corpus", Target::Sqlite)) {
        let db = unpack_to(&[]).join("run.db3");
        std::fs::write(&db, bytes).unwrap();
        assert_eq!(pia_recordings::RunReader::open(&db).unwrap().message_count(), 6);
    }
    for bytes in read_dir_files(&dir("corpus", Target::H5)) {
        let file = unpack_to(&[]).join("public.h5");
        std::fs::write(&file, &bytes).unwrap();
        let own = pia_dataset::WindowConfig { target_frame: pia_dataset::TargetFrame::Own, ..Default::default() };
        let set = pia_dataset::import_h5(&file, pia_dataset::Split::Train, &own).unwrap();
        assert_eq!(set.len(), 1);
        // The target imports it (not refused at the config), so mutations reach the reader.
        assert_eq!(pia_fuzz::files::h5_imported_windows(&bytes).unwrap(), 1);
    }
    // The window loader's seeds each load whole; the one with optional inputs through its
    // inputs.bin (made by corpus/make_window_seeds.sh).
    let mut with_inputs = 0;
    for bytes in read_dir_files(&dir("corpus", Target::Window)) {
        let set = pia_fuzz::window_seed(&bytes).unwrap();
        assert!(set.len() > 10, "{} windows", set.len());
        with_inputs += usize::from(set.input_width() == 5);
    }
    assert_eq!(with_inputs, 1, "the seed with the partner and the plan");
    for bytes in read_dir_files(&dir("corpus", Target::Sheet)) {
        let d = unpack_to(&[]);
        for f in ["sheet.csv", "run1.mcap", "run2.mcap"] {
            std::fs::write(d.join(f), if f == "sheet.csv" { &bytes[..] } else { b"" }).unwrap();
        }
        assert_eq!(pia_dataset::Sheet::read(&d.join("sheet.csv")).unwrap().rows.len(), 2);
    }
    let device = burn::tensor::Device::flex();
    for bytes in read_dir_files(&dir("corpus", Target::Model)) {
        pia_model::Artifact::load(&unpack_to(&bytes), pia_dataset::LAYOUT_VERSION, &device).unwrap();
    }
    let _ = std::fs::remove_dir_all(&scratch);
    for (t, name, bytes) in generated_seeds() {
        match t {
            Target::Config => pia_fuzz::files::parse_config(bytes[0], std::str::from_utf8(&bytes[1..]).unwrap())
                .unwrap()
                .unwrap_or_else(|e| panic!("{name}: {e}")),
            _ => {
                let artifact =
                    pia_model::Artifact::untrained(pia_model::CnnLstmConfig::new(), "seed", pia_dataset::LAYOUT_VERSION, &device);
                let cfg = (pia_dataset::WindowConfig::default(), pia_inference::ServiceConfig::default());
                let mut svc = pia_inference::Service::new(artifact, cfg.0, cfg.1).unwrap();
                let p = svc.answer_query(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
                assert_eq!(p.force_x.len(), 10, "{name}");
            }
        }
    }
}

#[test]
fn a_forged_model_size_is_refused_before_anything_is_allocated() {
    let bytes = &read_dir_files(&dir("corpus", Target::Model))[0];
    let forged: Vec<(String, Vec<u8>)> = pia_fuzz::files::unpack(bytes)
        .into_iter()
        .map(|(name, body)| {
            let body = if name == "model_config.json" {
                let mut c: serde_json::Value = serde_json::from_slice(body).unwrap();
                c["hidden"] = serde_json::json!(1_000_000_000u64);
                serde_json::to_vec(&c).unwrap()
            } else {
                body.to_vec()
            };
            (name, body)
        })
        .collect();
    let d = std::env::temp_dir().join(format!("pia-fuzz-forged-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    for (name, body) in &forged {
        std::fs::write(d.join(name), body).unwrap();
    }
    let e = pia_model::Artifact::load(&d, pia_dataset::LAYOUT_VERSION, &burn::tensor::Device::flex()).err().unwrap();
    std::fs::remove_dir_all(&d).unwrap();
    assert!(e.to_string().contains("parameters, over the"), "{e}");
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
        let r = campaign(t, &corpus, 20_000, Duration::from_secs(2), 7);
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
