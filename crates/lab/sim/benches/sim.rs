//! Simulation speed (one run at the full sensor rate, one core) and MCAP recording
//! throughput of a run's messages.

#![allow(clippy::unwrap_used, missing_docs)]

use std::hint::black_box;
use std::io::Cursor;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pia_msgs::{RunMessage, Topics};
use pia_recordings::{Recorder, RecorderOptions, RunMetadata};
use pia_sim::{Condition, EpisodeOptions, RunCondition, RunId, Scenario, TraitRanges, Traits, Volunteer, run_episode};

fn bench(c: &mut Criterion) {
    let scn = Scenario::load("6").unwrap();
    let v = Volunteer { id: "typical".into(), seed: 3, traits: Traits::typical(&TraitRanges::default()) };
    let cond = RunCondition::resolve(Condition::Baseline, &scn);
    let id = RunId { volunteer: v.id.clone(), condition: "baseline".into(), seed: 3 };
    let opts = EpisodeOptions::default();
    // One run to know its simulated duration.
    let mut msgs: Vec<(u64, RunMessage)> = Vec::new();
    let r = run_episode(&scn, &v, &cond, &id, &opts, None, &mut |t, m| msgs.push((t, m))).unwrap();
    println!("exp6 baseline run: {:.1} simulated s, {} messages", r.duration_s, msgs.len());

    let mut g = c.benchmark_group("simulate");
    g.sample_size(20);
    g.bench_function("exp6_baseline_run_no_sink", |b| {
        b.iter(|| black_box(run_episode(&scn, &v, &cond, &id, &opts, None, &mut |_, m| drop(black_box(m))).unwrap()))
    });
    g.finish();

    let topics = Topics::default();
    let meta = RunMetadata {
        scenario: "exp6".into(),
        volunteer: "typical".into(),
        condition: "baseline".into(),
        seed: 3,
        ..RunMetadata::default()
    };
    let mut size = Cursor::new(Vec::new());
    {
        let mut rec = Recorder::new(&mut size, &meta, RecorderOptions::default()).unwrap();
        for (t, m) in &msgs {
            rec.write_run(&topics, *t, m).unwrap();
        }
        rec.finish().unwrap();
    }
    let bytes = size.into_inner().len() as u64;
    println!("recorded MCAP: {bytes} bytes");
    let mut g = c.benchmark_group("record");
    g.throughput(Throughput::Bytes(bytes));
    g.sample_size(20);
    g.bench_function("exp6_run_to_mcap_in_memory", |b| {
        b.iter(|| {
            let mut out = Cursor::new(Vec::with_capacity(bytes as usize));
            let mut rec = Recorder::new(&mut out, &meta, RecorderOptions::default()).unwrap();
            for (t, m) in &msgs {
                rec.write_run(&topics, *t, m).unwrap();
            }
            black_box(rec.finish().unwrap())
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
