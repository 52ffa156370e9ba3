#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! Plans and counterbalancing: the shipped plans load, and the schedule is exact.

use pia_experiments::plan::{OrderPolicy, Plan, PlanError, schedule};

fn orders(plan: &Plan) -> Vec<Vec<String>> {
    let runs = schedule(plan).unwrap();
    (0..plan.cohort.size)
        .map(|v| {
            let mut mine: Vec<_> = runs.iter().filter(|r| r.volunteer_index == v).collect();
            mine.sort_by_key(|r| r.order);
            assert!(mine.iter().enumerate().all(|(i, r)| r.order == i + 1), "orders are 1-based and contiguous");
            mine.iter().map(|r| r.condition.clone()).collect()
        })
        .collect()
}

#[test]
fn round2_is_counterbalanced_half_and_half_alternating() {
    let plan = Plan::load("round2").unwrap();
    assert_eq!(plan.round, 2);
    assert_eq!(plan.cohort.size, 18);
    assert_eq!(plan.order, OrderPolicy::Counterbalanced);
    let o = orders(&plan);
    assert_eq!(o.len(), 18);
    let mut predictor_first = 0;
    for (i, seq) in o.iter().enumerate() {
        assert_eq!(seq.len(), 4);
        assert_eq!(seq[0], "baseline");
        assert_eq!(seq[3], "both");
        let expected: [&str; 2] = if i % 2 == 0 { ["predictor", "buttons"] } else { ["buttons", "predictor"] };
        assert_eq!([seq[1].as_str(), seq[2].as_str()], expected, "volunteer index {i}");
        predictor_first += usize::from(seq[1] == "predictor");
    }
    assert_eq!(predictor_first, 9, "9 of 18 start with the predictor, as in the paper");
    let runs = schedule(&plan).unwrap();
    assert_eq!(runs.len(), 72);
    assert_eq!(runs[0].volunteer, "v01");
    assert!(runs.iter().all(|r| r.scenario == "exp6"));
}

#[test]
fn odd_cohort_gives_plan_order_to_one_more_volunteer() {
    let mut plan = Plan::load("round2").unwrap();
    plan.cohort.size = 7;
    let o = orders(&plan);
    let first: usize = o.iter().filter(|s| s[1] == "predictor").count();
    assert_eq!(first, 4, "indices 0, 2, 4, 6 take the plan order");
    assert_eq!(o.iter().filter(|s| s[1] == "buttons").count(), 3);
}

#[test]
fn three_condition_block_rotates() {
    let mut plan = Plan::load("round2").unwrap();
    plan.counterbalance = vec!["predictor".into(), "buttons".into(), "both".into()];
    plan.cohort.size = 6;
    let o = orders(&plan);
    assert_eq!(o[0], ["baseline", "predictor", "buttons", "both"]);
    assert_eq!(o[1], ["baseline", "buttons", "both", "predictor"]);
    assert_eq!(o[2], ["baseline", "both", "predictor", "buttons"]);
    assert_eq!(o[3], o[0]);
    // Each condition of the block is in each position equally often.
    for pos in 1..4 {
        for c in ["predictor", "buttons", "both"] {
            assert_eq!(o.iter().filter(|s| s[pos] == c).count(), 2);
        }
    }
}

#[test]
fn round1_runs_exp1_to_exp5_in_order() {
    let plan = Plan::load("round1").unwrap();
    assert_eq!(plan.round, 1);
    assert_eq!(plan.cohort.size, 27);
    let o = orders(&plan);
    for seq in &o {
        assert_eq!(seq, &["exp1", "exp2", "exp3", "exp4", "exp5"]);
    }
    let (scn1, c1) = plan.resolve("exp1").unwrap();
    assert_eq!(scn1.name, "exp1");
    assert_eq!(c1.robot_role, pia_forcemodel::RobotRole::Leader);
    let (_, c2) = plan.resolve("exp2").unwrap();
    assert_eq!(c2.robot_role, pia_forcemodel::RobotRole::Follower);
    let (_, c3) = plan.resolve("exp3").unwrap();
    let (_, c4) = plan.resolve("exp4").unwrap();
    assert_eq!(c3.buttons, pia_sim::ButtonSet::None);
    assert_eq!(c4.buttons, pia_sim::ButtonSet::Round1);
    let (_, c5) = plan.resolve("exp5").unwrap();
    assert_eq!(c5.buttons, pia_sim::ButtonSet::Round1);
    assert!(!plan.needs_predictor().unwrap());
}

#[test]
fn repetitions_are_consecutive() {
    let mut plan = Plan::load("round1").unwrap();
    plan.runs_per_condition = 2;
    plan.cohort.size = 1;
    let runs = schedule(&plan).unwrap();
    let seq: Vec<(String, usize, usize)> = runs.iter().map(|r| (r.condition.clone(), r.repetition, r.order)).collect();
    assert_eq!(seq[0], ("exp1".into(), 0, 1));
    assert_eq!(seq[1], ("exp1".into(), 1, 2));
    assert_eq!(seq[2], ("exp2".into(), 0, 3));
    assert_eq!(runs.len(), 10);
}

#[test]
fn plans_round_trip_and_bad_plans_are_named() {
    for name in ["round1", "round2"] {
        let plan = Plan::load(name).unwrap();
        let text = plan.to_toml_string().unwrap();
        assert_eq!(Plan::from_toml_str(&text, name).unwrap(), plan, "{name} round-trips through plan.toml");
    }
    let base = include_str!("../../plans/round2.toml");
    let e = Plan::from_toml_str(&format!("{base}\nbogus = 1\n"), "x").unwrap_err();
    assert!(matches!(e, PlanError::Parse { .. }), "{e}");
    let e = Plan::from_toml_str(&base.replace("round = 2", "round = 3"), "x").unwrap_err();
    assert!(e.to_string().contains("round"), "{e}");
    let e = Plan::from_toml_str(&base.replace("[\"predictor\", \"buttons\"]", "[\"baseline\", \"buttons\"]"), "x").unwrap_err();
    assert!(e.to_string().contains("contiguous"), "{e}");
    let e = Plan::from_toml_str(&base.replace("condition = \"both\"", "condition = \"nope\""), "x").unwrap_err();
    assert!(e.to_string().contains("nope"), "{e}");
    assert!(matches!(Plan::load("no-such-plan").unwrap_err(), PlanError::NotFound(_)));
}
