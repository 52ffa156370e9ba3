//! One full `Controller::step` from a 666-beam TIAGo-like scan through perception,
//! forces, the (cached) planner and the PD; plus its parts and a re-plan.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use pia_forcemodel::{Controller, HumanInput, Inputs, Map, ObstacleInput, Params, Perception, Pose2, Scan, Vec2};
use std::hint::black_box;

fn lab() -> Map {
    // A 7.8 × 5.7 m stage with walls and columns, like the paper's Exp. 6.
    Map::from_toml_str(
        "[map]\nwidth_m = 7.8\nheight_m = 5.7\n\
         walls = [[2.0, 0.0, 2.0, 2.2], [2.0, 3.4, 2.0, 5.7], [4.0, 1.2, 4.0, 4.5], [5.8, 0.0, 5.8, 2.0], [5.8, 3.2, 5.8, 5.7]]\n\
         boxes = [[3.0, 2.6, 3.3, 2.9], [6.6, 2.4, 6.9, 2.7]]\n",
    )
    .unwrap()
}

fn scan(map: &Map, pose: &Pose2) -> Scan {
    let inc = 190f64.to_radians() / 665.0;
    let amin = -95f64.to_radians();
    let mut ranges = map.scan(pose, amin, inc, 666, 25.0);
    // the human's legs and a few noisy returns, as on the real robot
    for r in ranges.iter_mut().skip(100).take(6) {
        *r = 1.3;
    }
    ranges[400] = 0.7;
    Scan { angle_min: amin, angle_increment: inc, range_min: 0.05, range_max: 25.0, ranges, mount: Pose2::default() }
}

fn bench(c: &mut Criterion) {
    let map = lab();
    let pose = Pose2::new(1.0, 2.8, 0.0);
    let inputs = Inputs {
        time_s: 0.0,
        pose,
        goal: Vec2::new(7.2, 2.8),
        obstacles: ObstacleInput::Scans(vec![scan(&map, &pose)]),
        human: HumanInput::AtC(Vec2::new(3.0, 0.5)),
        ..Inputs::default()
    };
    let params = Params::default();

    let mut ctl = Controller::new(params.clone(), Some(map.clone()));
    ctl.step(&inputs, 0.1); // plans once
    let mut t = 0.0;
    let mut i = inputs.clone();
    c.bench_function("controller_step_666_beams_planner_cached", |b| {
        b.iter(|| {
            // advance time by less than the re-plan period, so the plan stays cached
            t = (t + 1e-6) % 0.5;
            i.time_s = 0.1 + t;
            black_box(ctl.step(black_box(&i), 0.1))
        })
    });

    // The same step with the governor keeping clear of the scan's points only (not the map's walls).
    let mut scan_only = params.clone();
    scan_only.controller.governor_map_walls = false;
    let mut ctl_scan = Controller::new(scan_only, Some(map.clone()));
    ctl_scan.step(&inputs, 0.1);
    let mut ts = 0.0;
    let mut is = inputs.clone();
    c.bench_function("controller_step_666_beams_planner_cached_no_map_walls", |b| {
        b.iter(|| {
            ts = (ts + 1e-6) % 0.5;
            is.time_s = 0.1 + ts;
            black_box(ctl_scan.step(black_box(&is), 0.1))
        })
    });

    // The same step with the paper's controller exactly (no filter, roles, governor).
    let mut ctl_paper = Controller::new(Params::paper_strict(), Some(map.clone()));
    ctl_paper.step(&inputs, 0.1);
    let mut tp = 0.0;
    let mut ip = inputs.clone();
    c.bench_function("controller_step_666_beams_planner_cached_paper_strict", |b| {
        b.iter(|| {
            tp = (tp + 1e-6) % 0.5;
            ip.time_s = 0.1 + tp;
            black_box(ctl_paper.step(black_box(&ip), 0.1))
        })
    });

    let mut per = Perception::new(&params.perception, &params.environment);
    let scans = match &inputs.obstacles {
        ObstacleInput::Scans(s) => s.clone(),
        _ => unreachable!(),
    };
    let mut out = Vec::new();
    c.bench_function("perception_666_beams", |b| b.iter(|| black_box(per.process(black_box(&scans), None, &mut out))));

    let mut ctl2 = Controller::new(params.clone(), Some(map.clone()));
    let mut k = 0u64;
    let mut i = inputs.clone();
    c.bench_function("controller_step_with_replan", |b| {
        b.iter(|| {
            k += 1;
            // every call is past the re-plan period: A* runs each time
            i.time_s = k as f64 * 2.0;
            black_box(ctl2.step(black_box(&i), 0.1))
        })
    });

    let inputs_pts =
        Inputs { obstacles: ObstacleInput::Points(vec![Vec2::new(1.5, 3.5), Vec2::new(2.0, 2.0)]), ..inputs.clone() };
    let mut ctl3 = Controller::new(params, None);
    c.bench_function("controller_step_points_no_map", |b| b.iter(|| black_box(ctl3.step(black_box(&inputs_pts), 0.1))));
}

criterion_group!(benches, bench);
criterion_main!(benches);
