//! Every file a command is given (parameters, window configs, scenarios, plans,
//! topic tables, Zenoh configs, models) must be a bounded regular file: a
//! device reads for ever and a named pipe blocks until a writer comes. Each
//! command here gets one and must fail at once with a message naming the path,
//! never hang, never read it.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs pia; a run still going after 60 s is killed and fails the test (it read the device).
fn pia_refuses(args: &[&str], path: &Path, found: &str) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_pia"))
        .args(args)
        .current_dir(root())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run pia");
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("pia {args:?} still running after 60 s: it is reading {}", path.display());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "pia {args:?}: {stderr}");
    assert!(out.stdout.is_empty(), "pia {args:?} wrote to stdout: {}", String::from_utf8_lossy(&out.stdout));
    let want = format!("{}: is {found}, not a regular file", path.display());
    assert!(stderr.contains(&want), "pia {args:?}: stderr lacks {want:?}: {stderr}");
}

#[test]
fn devices_pipes_and_folders_given_as_files_are_refused_by_every_command() {
    let tmp = tempfile::tempdir().unwrap();
    let fifo = tmp.path().join("config.fifo");
    let has_fifo = Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
    let dev = Path::new("/dev/zero");
    let dir = tmp.path();
    let out = tmp.path().join("out");
    let out = out.to_str().unwrap();
    let situation = "examples/step/situation.json";
    let cases: Vec<(Vec<String>, &Path, &str)> = {
        let mut v = Vec::new();
        let mut case = |args: &[&str], p: &'static str, path: &'static Path| {
            let mut a: Vec<String> = args.iter().map(|s| (*s).to_owned()).collect();
            a.push(path.to_str().unwrap().to_owned());
            v.push((a, path, p));
        };
        case(&["params", "--config"], "a device", dev);
        case(&["step", "--input", situation, "--config"], "a device", dev);
        case(&["step", "--input"], "a device", dev);
        case(&["simulate", "--out", out, "--scenario"], "a device", dev);
        case(&["simulate", "--out", out, "--config"], "a device", dev);
        case(&["dataset", "build", "--runs", "examples", "--out", out, "--config"], "a device", dev);
        case(&["ab", "--out", out, "--plan"], "a device", dev);
        case(&["control", "--topics"], "a device", dev);
        case(&["control", "--config"], "a device", dev);
        case(&["control", "--zenoh-config"], "a device", dev);
        case(&["sim", "--out", out, "--topics"], "a device", dev);
        v
    };
    for (args, path, found) in &cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        pia_refuses(&a, path, found);
    }
    // A folder where a file is meant.
    let d = dir.to_str().unwrap();
    pia_refuses(&["params", "--config", d], dir, "a folder");
    pia_refuses(&["sim", "--scenario", "1", "--config", d], dir, "a folder");
    // A named pipe: opening it would block until a writer comes.
    if has_fifo {
        let f = fifo.to_str().unwrap();
        pia_refuses(&["params", "--config", f], &fifo, "a named pipe");
        pia_refuses(&["sim", "--out", out, "--scenario", f], &fifo, "a named pipe");
        pia_refuses(&["control", "--zenoh-config", f], &fifo, "a named pipe");
    }
}

#[test]
fn a_config_larger_than_a_config_may_be_is_refused_unread() {
    let tmp = tempfile::tempdir().unwrap();
    let big = tmp.path().join("params.toml");
    std::fs::File::create(&big).unwrap().set_len(pia_files::Kind::Config.max_bytes() + 1).unwrap();
    let out =
        Command::new(env!("CARGO_BIN_EXE_pia")).args(["params", "--config", big.to_str().unwrap()]).output().expect("run pia");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("larger than a configuration file may be"), "{stderr}");
}
