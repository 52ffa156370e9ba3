#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! `pia ab`: a plan in-process and the same plan through the live processes over
//! Zenoh give the same table, since both run the same controller on the same lab.

use std::path::{Path, PathBuf};
use std::process::Command;

const PIA: &str = env!("CARGO_BIN_EXE_pia");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pia-ab-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn rows(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    text.lines().map(|l| l.split(',').map(str::to_string).collect()).collect()
}

#[test]
fn live_and_in_process_runs_of_a_plan_agree() {
    let dir = tmp("plan");
    let plan = dir.join("plan.toml");
    std::fs::write(
        &plan,
        r#"
name = "tiny"
round = 2
order = "counterbalanced"
counterbalance = ["baseline", "buttons"]
runs_per_condition = 1
model = ""

[cohort]
size = 2
seed = 5

[[conditions]]
name = "baseline"
scenario = "exp6"
condition = "baseline"

[[conditions]]
name = "buttons"
scenario = "exp6"
condition = "buttons"
"#,
    )
    .unwrap();
    let run = |out: &Path, live: bool| {
        let mut c = Command::new(PIA);
        c.args(["ab", "--plan", plan.to_str().unwrap(), "--out", out.to_str().unwrap(), "--port", "27501"]);
        if live {
            c.arg("--live");
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let (a, b) = (dir.join("in-process"), dir.join("live"));
    let text = run(&a, false);
    assert!(text.contains("4 runs (in-process)"), "{text}");
    assert!(run(&b, true).contains("4 runs (live over Zenoh)"));
    let (ra, rb) = (rows(&a), rows(&b));
    assert_eq!(ra.len(), 5, "a header and 4 rows");
    assert_eq!(ra[0], rb[0]);
    let col = |name: &str| ra[0].iter().position(|c| c == name).unwrap();
    // Counterbalanced: v01 baseline first, v02 buttons first.
    assert_eq!((ra[1][col("volunteer")].as_str(), ra[1][col("condition")].as_str()), ("v01", "baseline"));
    assert_eq!((ra[3][col("volunteer")].as_str(), ra[3][col("condition")].as_str()), ("v02", "buttons"));
    // The same outcomes and measures, run for run.
    for name in [
        "volunteer",
        "condition",
        "order",
        "outcome",
        "duration_s",
        "path_length_m",
        "mean_force_n",
        "max_force_n",
        "button_presses",
    ] {
        let c = col(name);
        for (x, y) in ra[1..].iter().zip(&rb[1..]) {
            assert_eq!(x[c], y[c], "{name}: in-process {x:?} vs live {y:?}");
        }
    }
    for d in [&a, &b] {
        for f in ["stats.json", "report.md", "report.html", "plan.toml"] {
            assert!(d.join(f).is_file(), "{}/{f}", d.display());
        }
        assert_eq!(std::fs::read_dir(d.join("runs")).unwrap().count(), 4);
    }
}
