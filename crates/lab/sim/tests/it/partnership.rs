//! The pair walks together: the partnership measures as properties over seeded runs of
//! all six scenarios, with pia's controller (the default) and against the paper's
//! (`Params::paper_strict`), as `crates/lab/sim/tests/it/plausibility.rs` does for the physical bounds.
//!
//! The bounds are the measured values of docs/partnership.md (20 volunteers, seed 7)
//! with room for this smaller cohort (5 volunteers, seed 11): a test of the property, not
//! of one run's number.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use pia_forcemodel::Params;
use pia_sim::{
    Condition, EpisodeOptions, Outcome, PartnershipSummary, RunCondition, RunId, Scenario, TraitRanges, cohort, run_episode,
    run_seed,
};

struct Cohort {
    summary: PartnershipSummary,
    goals: usize,
    collisions: usize,
}

fn measure(scn: &Scenario, opts: &EpisodeOptions) -> Cohort {
    let vols = cohort(5, 11, &TraitRanges::default()).unwrap();
    let cond = RunCondition::resolve(Condition::Paper, scn);
    let (mut parts, mut goals, mut collisions) = (Vec::new(), 0, 0);
    for v in &vols {
        let id = RunId { volunteer: v.id.clone(), condition: cond.label(scn), seed: run_seed(v.seed, 1, &scn.name) };
        let r = run_episode(scn, v, &cond, &id, opts, None, &mut |_, _| ()).unwrap();
        goals += usize::from(r.outcome == Outcome::Goal);
        collisions += usize::from(r.outcome == Outcome::Collision);
        parts.push(r.partnership.expect("a run with a human has partnership measures"));
    }
    Cohort { summary: PartnershipSummary::of(&parts), goals, collisions }
}

#[test]
fn roles_are_states_and_the_speed_is_steadier_than_the_papers_in_every_scenario() {
    let pia = EpisodeOptions::default();
    let paper = EpisodeOptions { params: Params::paper_strict(), ..EpisodeOptions::default() };
    for scn in Scenario::builtins().unwrap() {
        let a = measure(&scn, &pia);
        let b = measure(&scn, &paper);
        let (p, q) = (&a.summary, &b.summary);
        let name = &scn.name;
        // A role is a state: at most a change every 4 s on average (measured ≤ 10 per
        // minute over 20 volunteers; the paper's per-tick angle flips 54–111 times).
        assert!(p.role_changes_per_min <= 15.0, "{name}: {:.1} role changes per minute", p.role_changes_per_min);
        // The role is taken from a lasting force: no run flips more than twice in 5 s.
        assert!(p.role_changes_per_min_max <= 24.0, "{name}: a run with {:.1} per minute", p.role_changes_per_min_max);
        // The commanded speed no longer slews at its acceleration limit (0.08 m/s per tick).
        assert!(p.speed_change_mps <= 0.04, "{name}: {:.3} m/s per 0.1 s", p.speed_change_mps);
        assert!(p.speed_variance_above_0_5hz <= 0.35, "{name}: {:.2} above 0.5 Hz", p.speed_variance_above_0_5hz);
        // And against the paper's controller on the same volunteers: steadier, and roles
        // that change less, wherever the paper's change at all (exp2's robot follows).
        assert!(
            p.speed_change_mps < q.speed_change_mps,
            "{name}: {:.3} vs the paper's {:.3}",
            p.speed_change_mps,
            q.speed_change_mps
        );
        if q.role_changes_per_min > 0.0 {
            assert!(p.role_changes_per_min < q.role_changes_per_min / 3.0, "{name}: {p:?} vs {q:?}");
        }
        // The base never touches a wall: the governor keeps it off the walls it perceives
        // and the map's walls it cannot (beside the bar, behind it). No collision in 240
        // runs of docs/partnership.md (seeds 7 and 11 × 20); the paper's controller had 29.
        assert_eq!(a.collisions, 0, "{name}: pia's controller collided");
        // The pair gets there: 118–119 of 120 runs on each of three 20-volunteer cohorts
        // (docs/partnership.md, ≥ 19/20 per scenario); these 5 runs may hold that one miss.
        assert!(a.goals >= 4, "{name}: {} of 5 runs reached the goal", a.goals);
        eprintln!(
            "{name}: goals {} (paper {}), collisions {} (paper {}); role changes {:.1}/min (paper {:.1}); speed change {:.3} (paper {:.3})",
            a.goals,
            b.goals,
            a.collisions,
            b.collisions,
            p.role_changes_per_min,
            q.role_changes_per_min,
            p.speed_change_mps,
            q.speed_change_mps
        );
    }
}
