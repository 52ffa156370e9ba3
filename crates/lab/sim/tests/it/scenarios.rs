//! The simulated lab's behaviour on the paper's scenarios.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use pia_forcemodel::Vec2;
use pia_msgs::RunMessage;
use pia_sim::{
    Condition, EpisodeOptions, EpisodeResult, Outcome, RunCondition, RunId, Scenario, TraitRanges, Traits, Volunteer, cohort,
    run_episode,
};

fn typical() -> Volunteer {
    Volunteer { id: "typical".into(), seed: 11, traits: Traits::typical(&TraitRanges::default()) }
}

fn run_with(
    scn: &Scenario,
    v: &Volunteer,
    cond: Condition,
    opts: &EpisodeOptions,
    seed: u64,
) -> (EpisodeResult, Vec<(u64, RunMessage)>) {
    let c = RunCondition::resolve(cond, scn);
    let id = RunId { volunteer: v.id.clone(), condition: c.label(scn), seed };
    let mut msgs = Vec::new();
    let r = run_episode(scn, v, &c, &id, opts, None, &mut |t, m| msgs.push((t, m))).unwrap();
    (r, msgs)
}

fn run(scn: &Scenario, v: &Volunteer, cond: Condition) -> (EpisodeResult, Vec<(u64, RunMessage)>) {
    run_with(scn, v, cond, &EpisodeOptions::default(), v.seed)
}

/// The paper's controller exactly (`--paper-strict`).
fn paper() -> EpisodeOptions {
    EpisodeOptions { params: pia_forcemodel::Params::paper_strict(), ..EpisodeOptions::default() }
}

#[test]
fn every_scenario_is_solved_by_the_robot_alone() {
    let alone = EpisodeOptions { human_present: false, ..EpisodeOptions::default() };
    for scn in Scenario::builtins().unwrap() {
        let (r, _) = run_with(&scn, &typical(), Condition::Leader, &alone, 1);
        assert_eq!(r.outcome, Outcome::Goal, "{}: {:?} after {:.1} s", scn.name, r.outcome, r.duration_s);
        assert!(r.duration_s < 60.0, "{} took {:.1} s", scn.name, r.duration_s);
        assert!(r.max_force_n < 2.0, "{}: no human, only sensor noise: {}", scn.name, r.max_force_n);
    }
}

#[test]
fn every_scenario_is_solved_with_a_cooperative_human() {
    // Exp. 5 is measured over a cohort below: its 0.9 m corridor is walked behind the
    // robot, where the pair is not always stable (see docs/simulated-human.md).
    for scn in Scenario::builtins().unwrap().into_iter().filter(|s| s.name != "exp5") {
        let (r, _) = run(&scn, &typical(), Condition::Paper);
        assert_eq!(r.outcome, Outcome::Goal, "{}: {:?} after {:.1} s, routes {:?}", scn.name, r.outcome, r.duration_s, r.routes);
        assert!(r.duration_s < scn.task.timeout_s, "{}", scn.name);
    }
}

fn force_series(msgs: &[(u64, RunMessage)]) -> Vec<(f64, f64)> {
    msgs.iter()
        .filter_map(|(t, m)| match m {
            RunMessage::WristFt(w) => Some((*t as f64 * 1e-9, Vec2::new(w.wrench.force.x, w.wrench.force.y).norm())),
            _ => None,
        })
        .collect()
}

#[test]
fn exp3_without_buttons_the_human_pushes_harder_after_the_sign() {
    let scn = Scenario::load("3").unwrap();
    let vols = cohort(8, 3, &TraitRanges::default()).unwrap();
    let mut compared = 0;
    // The volunteer's reaction to a sign, met by the paper's controller (the property of
    // the simulated human; pia's controller follows a push sooner, and for some the
    // force after the sign is then lower: docs/partnership.md).
    for v in &vols {
        let (r, msgs) = run_with(&scn, v, Condition::Paper, &paper(), v.seed);
        let Some(ts) = r.sign_seen_s else { continue };
        assert_eq!(r.button_presses, 0, "no buttons in Exp. 3");
        let f = force_series(&msgs);
        let mean = |a: f64, b: f64| {
            let xs: Vec<f64> = f.iter().filter(|(t, _)| *t >= a && *t < b).map(|(_, x)| *x).collect();
            xs.iter().sum::<f64>() / xs.len().max(1) as f64
        };
        let before = mean(0.0, ts);
        let after = mean(ts, ts + 8.0);
        assert!(after > before, "{}: mean force {before:.2} N before the sign, {after:.2} N after", v.id);
        compared += 1;
    }
    assert!(compared >= 6, "most volunteers meet a sign on their route: {compared}");
}

fn waypoints(msgs: &[(u64, RunMessage)]) -> Vec<(f64, Option<[f64; 2]>)> {
    msgs.iter()
        .filter_map(|(t, m)| match m {
            RunMessage::Diagnostics(d) => {
                let v: serde_json::Value = serde_json::from_str(&d.data).unwrap();
                let wp = v["waypoint"].as_array().map(|a| [a[0].as_f64().unwrap(), a[1].as_f64().unwrap()]);
                Some((*t as f64 * 1e-9, wp))
            }
            _ => None,
        })
        .collect()
}

#[test]
fn exp4_one_not_this_path_press_makes_the_robot_replan() {
    let scn = Scenario::load("4").unwrap();
    let mut v = typical();
    v.traits.button_readiness = 1.0;
    v.traits.wrong_button_rate = 0.0;
    let (r, msgs) = run(&scn, &v, Condition::Paper);
    let (tp, _) = r.presses.iter().find(|(_, b)| b == "not_this_path").expect("the human presses not_this_path").clone();
    assert_eq!(r.presses.iter().filter(|(_, b)| b == "not_this_path").count(), 1);
    let wps = waypoints(&msgs);
    let before = wps.iter().rev().find(|(t, w)| *t < tp && w.is_some()).unwrap().1.unwrap();
    let after = wps.iter().find(|(t, w)| *t >= tp && w.is_some()).unwrap().1.unwrap();
    // The central block spans x 2.6–5.2, y 2.1–3.6: the routes pass above (y > 3.6) and below (y < 2.1).
    let above = before[1] > 2.85;
    assert!(
        (after[0] - before[0]).abs() + (after[1] - before[1]).abs() > 1.0,
        "the waypoint jumps at the press: {before:?} → {after:?}"
    );
    let other_side = wps
        .iter()
        .filter(|(t, _)| *t >= tp && *t < tp + 30.0)
        .filter_map(|(_, w)| *w)
        .any(|w| (2.6..5.2).contains(&w[0]) && if above { w[1] < 2.1 } else { w[1] > 3.6 });
    assert!(other_side, "within 30 s the robot follows the other route");
    assert_eq!(r.outcome, Outcome::Goal);
}

fn entered_corridor(msgs: &[(u64, RunMessage)]) -> bool {
    msgs.iter().any(|(_, m)| match m {
        RunMessage::RobotPose(p) => {
            let (x, y) = (p.pose.position.x, p.pose.position.y);
            (2.8..5.2).contains(&x) && y < 1.65
        }
        _ => false,
    })
}

#[test]
fn exp5_the_narrow_corridor_needs_the_configuration_change() {
    let scn = Scenario::load("5").unwrap();
    let mut vols = cohort(8, 13, &TraitRanges::default()).unwrap();
    for v in &mut vols {
        v.traits.button_readiness = 1.0;
        v.traits.wrong_button_rate = 0.0;
    }
    // Both controllers: the paper's, and pia's partnership controller (the default).
    for (controller, opts) in [("paper", paper()), ("pia", EpisodeOptions::default())] {
        let (mut chose_short, mut corridor, mut corridor_goal, mut faster) = (0, 0, 0, 0);
        for v in &vols {
            // Without buttons the human cannot ask to walk behind: the corridor is not taken.
            let (r, msgs) = run_with(&scn, v, Condition::Baseline, &opts, v.seed);
            assert!(!entered_corridor(&msgs), "{controller} {}: no configuration change, no corridor", v.id);
            assert_eq!(r.routes, vec!["long".to_string()], "{controller} {}: {:?} {:?}", v.id, r.outcome, r.routes);
            // With the round-1 buttons the human asks, walks behind, and the pair takes it.
            let (r2, msgs2) = run_with(&scn, v, Condition::Paper, &opts, v.seed);
            if r2.routes != vec!["short".to_string()] {
                continue; // they preferred the long way round
            }
            chose_short += 1;
            assert!(r2.presses.iter().any(|(_, b)| b == "change_configuration"), "{controller} {}", v.id);
            if entered_corridor(&msgs2) {
                corridor += 1;
                if r2.outcome == Outcome::Goal {
                    corridor_goal += 1;
                    faster += usize::from(r2.duration_s < r.duration_s);
                }
            }
        }
        assert!(chose_short >= 4, "{controller}: most prefer the short route when they can walk behind: {chose_short} of 8");
        assert!(corridor >= 2, "{controller}: the corridor is taken after change_configuration: {corridor} of {chose_short}");
        // The rear configuration in the 0.9 m corridor is the hardest manoeuvre; the
        // property is that it can be done.
        assert!(corridor_goal >= 1, "{controller}: and walked through to the goal: {corridor_goal} of {corridor}");
        // With the paper's controller the short route saves time whenever it is walked
        // through. pia's approach governor slows the base where a corner enters its path,
        // and the short route is then no faster (docs/partnership.md).
        if controller == "paper" {
            assert_eq!(faster, corridor_goal, "the short route is faster whenever it is walked through");
        }
    }
}

#[test]
fn same_seed_same_messages_other_seed_other_messages() {
    let scn = Scenario::load("6").unwrap();
    let v = &cohort(2, 5, &TraitRanges::default()).unwrap()[1];
    let (a, ma) = run_with(&scn, v, Condition::Baseline, &EpisodeOptions::default(), 42);
    let (b, mb) = run_with(&scn, v, Condition::Baseline, &EpisodeOptions::default(), 42);
    assert_eq!(ma, mb);
    assert_eq!(a, b);
    let (_, mc) = run_with(&scn, v, Condition::Baseline, &EpisodeOptions::default(), 43);
    assert_ne!(ma, mc);
    // time order within the stream
    assert!(ma.windows(2).all(|w| w[0].0 <= w[1].0));
}

#[test]
fn runs_report_their_measures_consistently() {
    let scn = Scenario::load("6").unwrap();
    let (r, msgs) = run(&scn, &typical(), Condition::Baseline);
    let f = force_series(&msgs);
    let mean = f.iter().map(|x| x.1).sum::<f64>() / f.len() as f64;
    assert!((r.mean_force_n - mean).abs() < 1e-9);
    assert!(r.max_force_n >= r.mean_force_n);
    let roles: f64 = r.role_fraction.values().sum();
    assert!((roles - 1.0).abs() < 1e-9, "role fractions sum to 1: {roles}");
    assert!(r.path_length_m > (scn.goal() - scn.start().position()).norm() - 0.5);
    // one run_info at the start and one with the outcome at the end
    let infos: Vec<_> =
        msgs.iter().filter_map(|(_, m)| if let RunMessage::RunInfo(i) = m { Some(i.clone()) } else { None }).collect();
    assert_eq!(infos.len(), 2);
    assert_eq!(infos[1].outcome, "goal");
    assert!(infos[0].outcome.is_empty());
}

/// A predictor that always predicts the human pushing towards the robot's left.
struct LeftPusher;

impl pia_sim::PredictorHook for LeftPusher {
    fn predict(&mut self, obs: &pia_sim::Observation<'_>) -> Option<pia_msgs::ForcePrediction> {
        Some(pia_msgs::ForcePrediction {
            header: pia_msgs::Header::new(pia_sim::ros_time(obs.time_s), "base_footprint"),
            dt_s: 0.1,
            horizon: 10,
            force_x: vec![1.0; 10],
            force_y: vec![6.0; 10],
            model_id: "left-pusher".into(),
            ..pia_msgs::ForcePrediction::default()
        })
    }
}

#[test]
fn the_predictor_hook_reaches_the_controller_and_the_log() {
    let scn = Scenario::load("6").unwrap();
    let v = typical();
    let c = RunCondition::resolve(Condition::Predictor, &scn);
    let id = RunId { volunteer: v.id.clone(), condition: "predictor".into(), seed: 5 };
    let mut msgs = Vec::new();
    let mut p = LeftPusher;
    let r = run_episode(&scn, &v, &c, &id, &EpisodeOptions::default(), Some(&mut p), &mut |t, m| msgs.push((t, m))).unwrap();
    assert!(r.node.prediction_used > 0, "{:?}", r.node);
    let preds = msgs.iter().filter(|(_, m)| matches!(m, RunMessage::Prediction(_))).count();
    assert!(preds > 10);
    // the hint shows up in the diagnostics
    let hinted = msgs.iter().any(|(_, m)| matches!(m, RunMessage::Diagnostics(d) if !d.data.contains("\"hint\":null")));
    assert!(hinted);
    // without the predictor condition the hook is not called
    let c0 = RunCondition::resolve(Condition::Baseline, &scn);
    let r0 = run_episode(&scn, &v, &c0, &id, &EpisodeOptions::default(), Some(&mut p), &mut |_, _| {}).unwrap();
    assert_eq!(r0.node.prediction_used, 0);
}
