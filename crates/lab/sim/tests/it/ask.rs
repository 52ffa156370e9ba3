//! The `ask` condition in process: the controller's questions reach the simulated
//! volunteer, who answers by their traits (in time, late, not at all, or wrong).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use pia_msgs::RunMessage;
use pia_sim::{
    Condition, EpisodeOptions, EpisodeResult, RunCondition, RunId, Scenario, TraitRanges, Traits, Volunteer, run_episode,
};

/// Predicts a push straight ahead with a wide sideways spread: never sure of the route.
struct Unsure;

impl pia_sim::PredictorHook for Unsure {
    fn predict(&mut self, obs: &pia_sim::Observation<'_>) -> Option<pia_msgs::ForcePrediction> {
        Some(pia_msgs::ForcePrediction {
            header: pia_msgs::Header::new(pia_sim::ros_time(obs.time_s), "base_footprint"),
            dt_s: 0.1,
            horizon: 10,
            force_x: vec![4.0; 10],
            force_y: vec![0.0; 10],
            model_id: "unsure".into(),
            covariance_xx: vec![4.0; 10],
            covariance_xy: vec![0.0; 10],
            covariance_yy: vec![36.0; 10],
            ..pia_msgs::ForcePrediction::default()
        })
    }
}

fn run(condition: Condition, traits: impl Fn(&mut Traits)) -> (EpisodeResult, Vec<RunMessage>) {
    let scn = Scenario::load("6").unwrap();
    let mut t = Traits::typical(&TraitRanges::default());
    traits(&mut t);
    let v = Volunteer { id: "v".into(), seed: 11, traits: t };
    let c = RunCondition::resolve(condition, &scn);
    let id = RunId { volunteer: "v".into(), condition: condition.as_str().into(), seed: 5 };
    let mut msgs = Vec::new();
    let r = run_episode(&scn, &v, &c, &id, &EpisodeOptions::default(), Some(&mut Unsure), &mut |_, m| msgs.push(m)).unwrap();
    (r, msgs)
}

fn requests(msgs: &[RunMessage]) -> Vec<&pia_msgs::IntentionRequest> {
    msgs.iter().filter_map(|m| if let RunMessage::Request(r) = m { Some(r) } else { None }).collect()
}

fn replies(msgs: &[RunMessage]) -> Vec<&pia_msgs::ButtonCommand> {
    msgs.iter()
        .filter_map(|m| if let RunMessage::Buttons(b) = m { Some(b) } else { None })
        .filter(|b| b.in_reply_to != 0)
        .collect()
}

#[test]
fn a_ready_volunteer_answers_every_request_with_their_route() {
    let (r, msgs) = run(Condition::Ask, |t| {
        t.button_readiness = 1.0;
        t.wrong_button_rate = 0.0;
        t.button_delay_s = 0.5;
    });
    let reqs = requests(&msgs);
    assert!(!reqs.is_empty(), "no request in scenario 6 with an unsure predictor");
    assert_eq!(reqs.iter().map(|q| q.id).collect::<Vec<_>>(), (1..=reqs.len() as u32).collect::<Vec<_>>());
    assert!(reqs.iter().all(|q| q.validate().is_ok()));
    assert_eq!(u64::from(r.requests.made), r.node.requests);
    // At most one request per decision point.
    assert!(r.requests.made as usize <= Scenario::load("6").unwrap().map.decisions.len());
    // Ready and quick, they answer every request about a choice they have not already
    // pressed for (the first comes as they press for the first decision point
    // unasked: they do not say it twice) — and they say each choice once.
    assert!(r.requests.answered >= 1 && r.requests.late == 0, "{:?}", r.requests);
    assert_eq!(r.requests.answered + r.requests.ignored, r.requests.made);
    assert_eq!(r.node.answered, u64::from(r.requests.answered));
    let route_presses = msgs.iter().filter(|m| matches!(m, RunMessage::Buttons(_))).count();
    assert_eq!(route_presses, Scenario::load("6").unwrap().map.decisions.len(), "{:?}", r.presses);
    // Each answer is the route they walk: the route they ended up choosing there.
    let answers = replies(&msgs);
    assert_eq!(answers.len() as u32, r.requests.answered);
    for a in &answers {
        let b = a.button().unwrap();
        assert!(r.routes.iter().any(|route| route == b.as_str()), "answered {b} but chose {:?}", r.routes);
    }
}

#[test]
fn answers_follow_the_traits_never_late_and_wrong() {
    // Never ready: nothing is answered, every request is ignored, no press at all.
    let (r, msgs) = run(Condition::Ask, |t| t.button_readiness = 0.0);
    assert!(r.requests.made > 0);
    assert_eq!((r.requests.answered, r.requests.late, r.requests.ignored), (0, 0, r.requests.made));
    assert_eq!(r.node.lapsed, u64::from(r.requests.made));
    assert!(replies(&msgs).is_empty());
    // Slow (their own delay past the 3 s deadline): answered, but late.
    let (r, _) = run(Condition::Ask, |t| {
        t.button_readiness = 1.0;
        t.button_delay_s = 6.0;
    });
    assert!(r.requests.late > 0 && r.requests.answered == 0, "{:?}", r.requests);
    assert_eq!(r.node.late_answers, u64::from(r.requests.late));
    // Always pressing the wrong button: the answer is never the route they walk.
    let (r, msgs) = run(Condition::Ask, |t| {
        t.button_readiness = 1.0;
        t.wrong_button_rate = 1.0;
        t.button_delay_s = 0.5;
    });
    let first = replies(&msgs)[0].button().unwrap();
    assert_ne!(Some(first.as_str()), r.routes.first().map(String::as_str), "{:?}", r.routes);
}

#[test]
fn both_never_asks_even_when_unsure() {
    let (r, msgs) = run(Condition::Both, |_| {});
    assert!(requests(&msgs).is_empty());
    assert_eq!((r.requests.made, r.node.requests), (0, 0));
}
