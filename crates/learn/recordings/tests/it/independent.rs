//! A run pia wrote, read by tools that are not pia: Python `mcap` reads the records
//! (CRCs checked) and Python `rosbags` decodes every message's CDR with types built from
//! the schema text the file carries (`tests/fixtures/read_with_python.py`). Every field
//! of every message must come back as pia wrote it. Under CI
//! (`PIA_REQUIRE_INDEPENDENT_CLIENTS`) a missing Python package fails the test.

use std::path::Path;
use std::process::Command;

use crate::common::*;
use pia_msgs::Topics;
use pia_recordings::{RecorderOptions, RunMessage, Stamped};
use serde_json::Value;

/// The interpreter with `mcap` and `rosbags`, or `None` (a skip) outside CI.
fn python() -> Option<String> {
    let python = std::env::var("PIA_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Command::new(&python).args(["-c", "import mcap, rosbags"]).status().is_ok_and(|s| s.success());
    if !ok {
        assert!(
            std::env::var_os("PIA_REQUIRE_INDEPENDENT_CLIENTS").is_none(),
            "PIA_REQUIRE_INDEPENDENT_CLIENTS is set and {python} lacks mcap or rosbags (pip install mcap rosbags)"
        );
        eprintln!("skipped: {python} lacks mcap or rosbags");
        return None;
    }
    Some(python)
}

/// The message as serde writes it (pia's field names are ROS 2's).
fn fields(s: &Stamped) -> Value {
    let v = match &s.msg {
        RunMessage::Scan(m) => serde_json::to_value(m),
        RunMessage::WristFt(m) | RunMessage::EnvForce(m) => serde_json::to_value(m),
        RunMessage::Odom(m) => serde_json::to_value(m.as_ref()),
        RunMessage::CmdVel(m) => serde_json::to_value(m),
        RunMessage::Tf(m) | RunMessage::TfStatic(m) => serde_json::to_value(m),
        RunMessage::Goal(m) | RunMessage::HumanPose(m) | RunMessage::RobotPose(m) => serde_json::to_value(m),
        RunMessage::Buttons(m) => serde_json::to_value(m),
        RunMessage::Prediction(m) => serde_json::to_value(m),
        RunMessage::Request(m) => serde_json::to_value(m),
        RunMessage::RunInfo(m) => serde_json::to_value(m),
        RunMessage::Diagnostics(m) => serde_json::to_value(m),
        RunMessage::Other { .. } => serde_json::to_value(pia_msgs::Twist::planar(1.0, 2.0)),
    };
    v.unwrap()
}

/// Equal, numbers within the rounding of an `f32` printed as `f64` (pia writes `f32`
/// fields; serde prints them shortest, Python as the double they are).
fn same(a: &Value, b: &Value, at: &str) -> Result<(), String> {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap_or(f64::NAN), y.as_f64().unwrap_or(f64::NAN));
            if (x - y).abs() <= 1e-6 * x.abs().max(1.0) { Ok(()) } else { Err(format!("{at}: {x} != {y}")) }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            x.iter().zip(y).enumerate().try_for_each(|(i, (x, y))| same(x, y, &format!("{at}[{i}]")))
        }
        (Value::Object(x), Value::Object(y)) if x.len() == y.len() => x.iter().try_for_each(|(k, v)| {
            y.get(k).ok_or_else(|| format!("{at}.{k}: missing in Python's")).and_then(|w| same(v, w, &format!("{at}.{k}")))
        }),
        _ if a == b => Ok(()),
        _ => Err(format!("{at}: {a} != {b}")),
    }
}

#[test]
fn python_mcap_and_rosbags_read_every_message_of_a_pia_run_as_pia_wrote_it() {
    let Some(python) = python() else { return };
    let topics = Topics::default();
    let written: Vec<Stamped> =
        [(1_000_000_000, 1), (1_100_000_000, 2)].into_iter().flat_map(|(t, i)| one_of_each(&topics, t, i)).collect();
    let dir = std::env::temp_dir().join(format!("pia-independent-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = dir.join("run.mcap");
    std::fs::write(&run, record(&written, RecorderOptions::default())).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/read_with_python.py");
    let out = Command::new(&python).arg(&script).arg(&run).output().unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let read: Value = serde_json::from_slice(&out.stdout).unwrap();

    assert_eq!(read["profile"], "ros2");
    let meta = serde_json::to_value(meta().to_map()).unwrap();
    assert_eq!(read["metadata"]["pia_run"], meta);
    let mut compared = 0;
    for (name, t) in read["topics"].as_object().unwrap() {
        let mine: Vec<&Stamped> = written.iter().filter(|s| s.topic == *name).collect();
        let theirs = t["messages"].as_array().unwrap();
        assert_eq!(theirs.len(), mine.len(), "{name}: messages");
        assert_eq!((t["schema_encoding"].as_str(), t["message_encoding"].as_str()), (Some("ros2msg"), Some("cdr")), "{name}");
        assert!(t["metadata"]["offered_qos_profiles"].as_str().is_some_and(|q| q.contains("reliability")), "{name}: {t}");
        for (k, (m, p)) in mine.iter().zip(theirs).enumerate() {
            assert_eq!(p["log_time"].as_u64(), Some(m.log_time_ns), "{name} #{k}");
            same(&fields(m), &p["msg"], name).unwrap_or_else(|e| panic!("{name} #{k}: {e}"));
            compared += 1;
        }
    }
    assert_eq!(compared, written.len(), "every message written was read by Python");
}
