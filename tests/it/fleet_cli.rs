//! Separate `pia serve` processes sharing robots through a router (the deployment of
//! `docs/fleet.md` on one machine): one killed with SIGKILL (its token goes with its
//! session's lease), one joining mid-run, one paused with SIGSTOP (a hang) and resumed.
//! Through all of it no tick gets two predictions, and a dead or hung service's robots
//! are served again within 1 s.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use crate::common;

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;
use std::time::{Duration, Instant};

use common::{Proc, model_with_id, tmp};
use pia_live::{Arrival, Mode, RobotLoad, ZenohOptions, free_loopback_port, recorded_ticks, services_seen};

/// The slowest of `robots`' first prediction from a model other than `gone` after `since` [s].
fn handover(arrivals: &[Arrival], robots: &BTreeSet<usize>, gone: &str, since: Instant) -> f64 {
    robots
        .iter()
        .map(|r| {
            arrivals
                .iter()
                .filter(|a| a.robot == *r && a.model_id != gone && a.at >= since)
                .map(|a| a.at.duration_since(since).as_secs_f64())
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

/// The robots `model` served in the second before `t`.
fn served_by(arrivals: &[Arrival], model: &str, t: Instant) -> BTreeSet<usize> {
    arrivals
        .iter()
        .filter(|a| a.model_id == model && a.at < t && t.duration_since(a.at) < Duration::from_secs(1))
        .map(|a| a.robot)
        .collect()
}

/// Every process's log, for a failure's message.
fn logs(dir: &std::path::Path) -> String {
    let mut out = String::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        if e.path().extension().is_some_and(|x| x == "log") {
            let text = std::fs::read_to_string(e.path()).unwrap_or_default();
            let tail: Vec<&str> = text.lines().rev().take(15).collect();
            out += &format!("\n--- {}\n{}", e.path().display(), tail.into_iter().rev().collect::<Vec<_>>().join("\n"));
        }
    }
    out
}

fn signal(p: &Proc, sig: &str) {
    assert!(Command::new("kill").args([sig, &p.child.id().to_string()]).status().unwrap().success());
}

#[test]
fn services_crash_join_and_hang_without_a_tick_predicted_twice() {
    let dir = tmp("fleet");
    let port = free_loopback_port().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    // The site's router (zenohd's part), here in the test's process.
    let _router = ZenohOptions { mode: Mode::Router, ..ZenohOptions::listening(&endpoint) }.open().unwrap();
    // Each service a client of it, with a 500 ms lease: a dead one is seen within it.
    let config = dir.path().join("serve.json5");
    std::fs::write(
        &config,
        format!(
            r#"{{ mode: "client", connect: {{ endpoints: ["{endpoint}"] }}, listen: {{ endpoints: [] }}, scouting: {{ multicast: {{ enabled: false }} }},
                transport: {{ link: {{ tx: {{ lease: 500, keep_alive: 4 }} }} }} }}"#
        ),
    )
    .unwrap();
    let serve = |id: &str| {
        let model = model_with_id(id);
        // The same --name for all: each still differs by its session's identity.
        let args = ["serve", "--model", model.to_str().unwrap(), "--name", "fleet", "--zenoh-config", config.to_str().unwrap()];
        Proc::spawn(id, dir.path(), &args)
    };
    let mut a = serve("svc-a");
    let mut b = serve("svc-b");
    let robots_side = ZenohOptions { mode: Mode::Client, ..ZenohOptions::connecting(&endpoint) }.open().unwrap();
    let deadline = Instant::now() + common::PATIENCE;
    while services_seen(&robots_side).len() < 2 {
        assert!(Instant::now() < deadline, "two services never came up");
        assert!(a.alive() && b.alive(), "a service exited:{}", logs(dir.path()));
        std::thread::sleep(Duration::from_millis(50));
    }
    let names: Vec<String> = (0..12).map(|i| format!("fleet{i:02}")).collect();
    let robots = RobotLoad::new(&robots_side, names, recorded_ticks(200).unwrap()).unwrap();
    std::thread::sleep(Duration::from_millis(300));

    let (mut killed, mut paused, mut resumed) = (None, None, None);
    let mut c: Option<Proc> = None;
    let (_, published) = robots.drive(125, true, |m| match m {
        20 => {
            a.kill9();
            killed = Some(Instant::now());
        }
        25 => c = Some(serve("svc-c")),
        85 => {
            signal(&b, "-STOP");
            paused = Some(Instant::now());
        }
        105 => {
            signal(&b, "-CONT");
            resumed = Some(Instant::now());
        }
        _ => {}
    });
    std::thread::sleep(Duration::from_millis(300));
    let arrivals = robots.arrivals();
    let (killed, paused, resumed) = (killed.unwrap(), paused.unwrap(), resumed.unwrap());
    let mut c = c.unwrap();
    assert!(c.alive() && b.alive(), "a service exited:{}", logs(dir.path()));

    // Never two predictions for one tick.
    let mut per_tick: BTreeMap<(usize, i64), Vec<&str>> = BTreeMap::new();
    for x in &arrivals {
        per_tick.entry((x.robot, x.stamp_ns)).or_default().push(&x.model_id);
    }
    let twice: Vec<_> = per_tick.iter().filter(|(_, v)| v.len() > 1).collect();
    assert!(twice.is_empty(), "{} ticks predicted twice, e.g. {:?}", twice.len(), twice.first());

    // The crash: A's robots served by another within 1 s (the lease).
    let of_a = served_by(&arrivals, "svc-a", killed);
    assert!(!of_a.is_empty(), "A served nobody before its crash");
    let crash = handover(&arrivals, &of_a, "svc-a", killed);
    assert!(crash < 1.0, "after the crash, A's robots waited {crash:.2} s");

    // The join: C takes its share (some robots, not all) while B keeps the rest — seen
    // in the second before the pause, long after C settled (its process start, then
    // 2.3 s).
    let before_pause = paused - Duration::from_millis(100);
    let (of_b, of_c) = (served_by(&arrivals, "svc-b", before_pause), served_by(&arrivals, "svc-c", before_pause));
    assert!(!of_c.is_empty() && !of_b.is_empty(), "B {of_b:?}, C {of_c:?}");
    assert!(of_b.is_disjoint(&of_c), "B {of_b:?} and C {of_c:?} both serve a robot");

    // The hang: B's robots served by C within 1 s.
    let hang = handover(&arrivals, &of_b, "svc-b", paused);
    assert!(hang < 1.0, "after the hang, B's robots waited {hang:.2} s");
    // While B was paused nothing came from it.
    assert!(!arrivals.iter().any(|x| x.model_id == "svc-b" && x.at > paused + Duration::from_millis(50) && x.at < resumed));

    // Every tick was predicted but for those around the crash and the hang (the
    // controller falls back to the force model meanwhile).
    let answered = published.keys().filter(|k| per_tick.contains_key(k)).count();
    assert!(answered * 10 >= published.len() * 9, "{answered} of {} ticks predicted", published.len());
    eprintln!("crash hand-over {crash:.3} s, hang hand-over {hang:.3} s, {answered} of {} ticks predicted", published.len());
    c.interrupt();
    b.interrupt();
}
