//! What the live view costs the loop that feeds it: `View::send` of one control tick's
//! messages (a recorded exp6 run's, about a dozen per tick, the scan included), handed
//! over or cloned, with no client and with one independent client subscribed to every channel
//! (`tests/node/view_client.mjs`, when Node.js and its packages are installed). Compare
//! with the control tick itself (`cargo bench -p pia-forcemodel`, `Controller::step`).

#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use pia_msgs::RunMessage;
use pia_sim::{Condition, EpisodeOptions, RunCondition, RunId, Scenario, TraitRanges, Traits, Volunteer, run_episode};
use pia_view::{View, ViewOptions, ViewStatic};

fn ticks() -> Vec<Vec<(u64, RunMessage)>> {
    let scn = Scenario::load("6").unwrap();
    let v = Volunteer { id: "typical".into(), seed: 3, traits: Traits::typical(&TraitRanges::default()) };
    let cond = RunCondition::resolve(Condition::Baseline, &scn);
    let id = RunId { volunteer: v.id.clone(), condition: "baseline".into(), seed: 3 };
    let mut by_tick: BTreeMap<u64, Vec<(u64, RunMessage)>> = BTreeMap::new();
    run_episode(&scn, &v, &cond, &id, &EpisodeOptions::default(), None, &mut |t, m| by_tick.entry(t).or_default().push((t, m)))
        .unwrap();
    by_tick.into_values().filter(|m| m.len() > 3).collect()
}

fn bench(c: &mut Criterion) {
    let ticks = ticks();
    let per_tick = ticks.iter().map(Vec::len).sum::<usize>() as f64 / ticks.len() as f64;
    println!("{} ticks, {per_tick:.1} messages per tick", ticks.len());
    let mut g = c.benchmark_group("view");
    g.measurement_time(Duration::from_secs(5)).sample_size(30);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../tests/node/view_client.mjs");
    for clients in [0, 1] {
        let opts = ViewOptions { addr: "127.0.0.1:0".parse().unwrap(), ..ViewOptions::default() };
        let view = View::start(&opts, ViewStatic::default()).unwrap();
        let mut child = None;
        if clients == 1 {
            if !script.with_file_name("node_modules").is_dir() {
                println!("no Node.js client installed (npm ci in tests/node): one-client case skipped");
                continue;
            }
            let out = std::env::temp_dir().join("pia-view-bench-client.json");
            child = Some(
                Command::new("node")
                    .arg(&script)
                    .args([view.url(), out.to_str().unwrap(), "600", "read"])
                    .stdout(Stdio::null())
                    .spawn()
                    .unwrap(),
            );
            while view.report().connects == 0 {
                std::thread::sleep(Duration::from_millis(50));
            }
            std::thread::sleep(Duration::from_millis(500));
        }
        // At the control rate the publishing thread drains a tick long before the next:
        // each tick is handed over, timed, then given 2 ms to drain (untimed), so the
        // figure is the control loop's own cost, not contention with a flooded queue.
        // `handed_over`: what `pia control` pays, which is done with its messages and
        // hands them over (the copies are made before the clock starts, as the loop has
        // its messages anyway). `cloned`: what the lab pays (`pia sim --live --view`),
        // which still records each message: `send_copy`, a copy when someone watches.
        for cloned in [false, true] {
            let mut i = 0;
            let name = if cloned { "cloned" } else { "handed_over" };
            g.bench_function(format!("send_one_tick_{clients}_clients_{name}"), |b| {
                b.iter_custom(|iters| {
                    let mut spent = Duration::ZERO;
                    for _ in 0..iters {
                        let tick = &ticks[i % ticks.len()];
                        if cloned {
                            let start = std::time::Instant::now();
                            for (t, m) in tick {
                                view.send_copy(*t, m);
                            }
                            spent += start.elapsed();
                        } else {
                            let owned = tick.clone();
                            let start = std::time::Instant::now();
                            for (t, m) in owned {
                                view.send(t, m);
                            }
                            spent += start.elapsed();
                        }
                        i += 1;
                        std::thread::sleep(Duration::from_millis(2));
                    }
                    spent
                })
            });
        }
        let r = view.stop();
        println!("{clients} clients: {r:?}");
        if let Some(mut c) = child {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
