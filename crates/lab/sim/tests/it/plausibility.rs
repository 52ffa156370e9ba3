//! The simulated volunteer moves and pushes like a person: physical bounds asserted as
//! properties over seeded runs of all six scenarios, measured on the run's own logged
//! messages (`/pia/human_pose`, `/pia/robot_pose`, `/wrist_right_ft`), as `pia inspect`
//! measures a recording.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use pia_forcemodel::Vec2;
use pia_msgs::RunMessage;
use pia_sim::{
    Condition, EpisodeOptions, ForceSample, MotionSample, RunCondition, RunId, RunPlausibility, Scenario, TraitRanges, cohort,
    run_seed,
};

/// The motion and force samples of a run, from its messages.
fn samples(msgs: &[(u64, RunMessage)]) -> (Vec<MotionSample>, Vec<ForceSample>) {
    let (mut motion, mut force) = (Vec::new(), Vec::new());
    let mut robot = None;
    for (t, m) in msgs {
        let t = *t as f64 * 1e-9;
        match m {
            RunMessage::RobotPose(p) => robot = Some(Vec2::new(p.pose.position.x, p.pose.position.y)),
            RunMessage::HumanPose(p) => {
                if let Some(r) = robot {
                    motion.push(MotionSample { t, human: Vec2::new(p.pose.position.x, p.pose.position.y), robot: r });
                }
            }
            RunMessage::WristFt(w) => force.push(ForceSample { t, force: Vec2::new(w.wrench.force.x, w.wrench.force.y) }),
            _ => {}
        }
    }
    (motion, force)
}

#[test]
fn the_volunteer_walks_and_pushes_within_human_bounds_in_every_scenario() {
    // The cohort the bounds are stated for (docs/simulated-human.md, 20 volunteers per
    // scenario). With 3, one run decides a p99: pia's controller has exp3 runs that time
    // out after 150 s squeezed along a wall, 58 % of such a cohort's samples
    // (docs/partnership.md).
    let vols = cohort(20, 21, &TraitRanges::default()).unwrap();
    for scn in Scenario::builtins().unwrap() {
        let map = scn.build_map().unwrap();
        let cond = RunCondition::resolve(Condition::Paper, &scn);
        let mut pooled = RunPlausibility::default();
        for v in &vols {
            let seed = run_seed(v.seed, 1, &scn.name);
            let id = RunId { volunteer: v.id.clone(), condition: cond.label(&scn), seed };
            let mut msgs = Vec::new();
            let r = pia_sim::run_episode(&scn, v, &cond, &id, &EpisodeOptions::default(), None, &mut |t, m| msgs.push((t, m)))
                .unwrap();
            let (motion, force) = samples(&msgs);
            let from_log = RunPlausibility::measure(&motion, &force, Some(&map), 0.22);
            // The episode's own measure is the log's (up to the stamps' nanosecond rounding).
            let (a, b) =
                (serde_json::to_value(from_log.summary()).unwrap(), serde_json::to_value(r.plausibility.summary()).unwrap());
            for (k, x) in a.as_object().unwrap() {
                let (x, y) = (x.as_f64().unwrap(), b[k].as_f64().unwrap());
                assert!((x - y).abs() <= 1e-6 * x.abs().max(1.0), "{} {} {k}: log {x} vs episode {y}", scn.name, v.id);
            }
            pooled.merge(&from_log);
        }
        let s = pooled.summary();
        let name = &scn.name;
        assert_eq!(s.runs, 20);
        assert!(s.speed_p99_mps <= 1.6, "{name}: speed p99 {:.2} m/s", s.speed_p99_mps);
        assert!(s.speed_max_mps <= 2.2, "{name}: speed max {:.2} m/s", s.speed_max_mps);
        assert!(s.accel_p99_mps2 <= 4.0, "{name}: acceleration p99 {:.2} m/s²", s.accel_p99_mps2);
        assert_eq!(s.centre_inside, 0, "{name}: the body's centre is never inside a solid");
        assert!(s.deep_fraction <= 0.01, "{name}: {:.3} of samples more than 10 cm inside a solid", s.deep_fraction);
        assert!(
            s.partner_min_m >= 0.4 && s.partner_max_m <= 2.0,
            "{name}: partner distance {:.2}–{:.2} m",
            s.partner_min_m,
            s.partner_max_m
        );
        assert!(s.force_below_2hz >= 0.9, "{name}: {:.3} of the force's variance below 2 Hz", s.force_below_2hz);
    }
}

#[test]
fn the_body_follows_the_pair_and_the_force_is_bounded_by_strength() {
    // A weak and a strong volunteer: the wrist never reads more than their strength
    // plus what the bar's own inertia and the sensor add.
    let scn = Scenario::load("6").unwrap();
    let cond = RunCondition::resolve(Condition::Baseline, &scn);
    for (strength, seed) in [(10.0, 3), (25.0, 4)] {
        let ranges = TraitRanges { strength_n: [strength, strength], ..TraitRanges::default() };
        let v = &cohort(1, seed, &ranges).unwrap()[0];
        let id = RunId { volunteer: v.id.clone(), condition: cond.label(&scn), seed };
        let mut msgs = Vec::new();
        pia_sim::run_episode(&scn, v, &cond, &id, &EpisodeOptions::default(), None, &mut |t, m| msgs.push((t, m))).unwrap();
        let (motion, force) = samples(&msgs);
        let fmax = force.iter().map(|f| f.force.norm()).fold(0.0, f64::max);
        assert!(fmax <= strength + 3.0, "strength {strength} N: the wrist read {fmax:.1} N");
        // The human stays with the bar: never further from the robot than the bar's reach allows.
        let dmax = motion.iter().map(|m| (m.human - m.robot).norm()).fold(0.0, f64::max);
        assert!(dmax < 2.0, "{dmax}");
    }
}
