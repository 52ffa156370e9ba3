#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! Recordings without pia's topics: /pia/env_force and /pia/goal stripped from
//! simulated runs (by reading them under topic names the runs do not have), the
//! goal from a log sheet and F_E,C^norm recomputed by the force model from the scan
//! and odometry. The recomputed windows must agree with the recorded ones.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use pia_dataset::*;
use pia_msgs::Topics;
use pia_recordings::*;
use pia_sim::{Condition, EpisodeOptions, RunCondition, RunId, Scenario, TraitRanges, cohort, run_episode};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pia-recompute-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Three baseline runs of Exp. 6 (no buttons: no virtual obstacles a bag could not tell), 12 s each.
fn simulate(dir: &Path) -> (Vec<PathBuf>, Scenario) {
    let scn = Scenario::load("6").unwrap();
    let cond = RunCondition::resolve(Condition::Baseline, &scn);
    let opts = EpisodeOptions { timeout_s: Some(12.0), ..EpisodeOptions::default() };
    let topics = Topics::default();
    let mut paths = Vec::new();
    for (i, v) in cohort(3, 11, &TraitRanges::default()).unwrap().iter().enumerate() {
        let seed = 40 + i as u64;
        let id = RunId { volunteer: v.id.clone(), condition: cond.label(&scn), seed };
        let meta = RunMetadata {
            scenario: scn.name.clone(),
            volunteer: v.id.clone(),
            condition: id.condition.clone(),
            seed,
            ..Default::default()
        };
        let mut rec = Recorder::new(Cursor::new(Vec::new()), &meta, RecorderOptions::for_topics(&topics)).unwrap();
        run_episode(&scn, v, &cond, &id, &opts, None, &mut |t, m| rec.write_run(&topics, t, &m).unwrap()).unwrap();
        let path = dir.join(format!("{}.mcap", v.id));
        std::fs::write(&path, rec.finish_into_inner().unwrap().1.into_inner()).unwrap();
        paths.push(path);
    }
    (paths, scn)
}

fn only_train() -> WindowConfig {
    WindowConfig { train_fraction: 1.0, val_fraction: 0.0, test_fraction: 0.0, ..WindowConfig::default() }
}

#[test]
fn recomputed_environment_forces_agree_with_the_recorded_ones() {
    let dir = tmp("agree");
    let (paths, scn) = simulate(&dir);
    let recorded = WindowSet::build_from_runs(&paths, &only_train()).unwrap();

    // The same runs read as a lab's bags: no env force, no goal topic; the sheet gives the goal and the scenario.
    let mut stripped = only_train();
    stripped.topics.env_force = "/not_recorded/env_force".into();
    stripped.topics.goal = "/not_recorded/goal".into();
    stripped.topics.tf_static = "/not_recorded/tf_static".into();
    let [gx, gy] = scn.task.goal;
    let mut sheet = String::from("file,volunteer,goal_x,goal_y,scenario\n");
    for p in &paths {
        sheet.push_str(&format!(
            "{},{},{gx},{gy},exp6\n",
            p.file_name().unwrap().to_string_lossy(),
            p.file_stem().unwrap().to_string_lossy()
        ));
    }
    std::fs::write(dir.join("sheet.csv"), sheet).unwrap();
    let map = scn.build_map().unwrap();
    let out = dir.join("windows");
    let rep =
        build_from_sheet_with_maps(&dir.join("sheet.csv"), &out, &stripped, &|s| (s == "exp6").then(|| map.clone())).unwrap();
    let notes = rep.notes.join("\n");
    assert!(notes.contains("recomputed") && notes.contains("scenario's map") && notes.contains("recorded human pose"), "{notes}");
    // A bag without /tf_static says where the mounts came from.
    assert!(notes.contains("no /not_recorded/tf_static: the laser mount [0.202, 0, 0]"), "{notes}");
    let recomputed = WindowSet::load(&out).unwrap();
    assert_eq!(recomputed.len(), recorded.len(), "the same windows");

    // Every feature but the environment force is the same; the environment force agrees within tolerance.
    let (mut sum, mut max, mut n, mut within) = (0.0f64, 0.0f64, 0usize, 0usize);
    for w in 0..recorded.len() {
        let (a, b) = (recorded.raw_past_scalars(w).unwrap(), recomputed.raw_past_scalars(w).unwrap());
        for (fa, fb) in a.iter().zip(&b) {
            for k in (0..N_SCALARS).filter(|k| !matches!(k, 2 | 3)) {
                assert!((fa[k] - fb[k]).abs() < 1e-4, "window {w} feature {} {} vs {}", SCALAR_FEATURES[k], fa[k], fb[k]);
            }
            let e = f64::from((fa[2] - fb[2]).hypot(fa[3] - fb[3]));
            sum += e;
            max = max.max(e);
            n += 1;
            within += usize::from(e <= 0.5);
        }
    }
    let mean = sum / n as f64;
    println!(
        "recomputed F_E,C^norm vs recorded: mean {mean:.4} N, max {max:.4} N, {:.1} % within 0.5 N over {n} frames",
        100.0 * within as f64 / n as f64
    );
    // The replay is the controller's own code on the recorded inputs: on pia's runs it
    // reproduces the recorded force to float rounding (tolerance 0.01 N; measured: 0).
    assert!(max <= 0.01, "max error {max} N (mean {mean} N)");
    assert_eq!(within, n);

    // Without the scenario's map the planner cannot route round the walls: the goal
    // attracts straight, and the force is another (so the comparison above has teeth).
    let out2 = dir.join("windows_nomap");
    build_from_sheet(&dir.join("sheet.csv"), &out2, &stripped).unwrap();
    let nomap = WindowSet::load(&out2).unwrap();
    let mut sum2 = 0.0f64;
    for w in 0..recorded.len() {
        for (fa, fb) in recorded.raw_past_scalars(w).unwrap().iter().zip(&nomap.raw_past_scalars(w).unwrap()) {
            sum2 += f64::from((fa[2] - fb[2]).hypot(fa[3] - fb[3]));
        }
    }
    println!("without the map: mean {:.4} N", sum2 / n as f64);
    assert!(sum2 / n as f64 > mean + 0.1, "the map made no difference");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn without_recomputation_a_missing_environment_force_is_named() {
    let dir = tmp("off");
    let (paths, _) = simulate(&dir);
    let mut cfg = only_train();
    cfg.topics.env_force = "/not_recorded/env_force".into();
    cfg.recompute_env_force = false;
    let e = WindowSet::build_from_runs(&paths[..1], &cfg).unwrap_err().to_string();
    assert!(e.contains("/not_recorded/env_force"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
