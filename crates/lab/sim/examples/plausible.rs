//! Plausibility of the simulated volunteers: every scenario, a cohort, its paper condition.
//! `cargo run --release -p pia-sim --example plausible -- [volunteers] [runs] [scenario]`
#![allow(clippy::unwrap_used, missing_docs)]
use pia_sim::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(6);
    let runs: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let only: Option<String> = args.get(3).cloned();
    let mut ranges = TraitRanges::default();
    if let Some(k) = std::env::var("PIA_K").ok().and_then(|s| s.parse::<f64>().ok()) {
        ranges.arm_stiffness_n_m = [k, k];
    }
    if let Some(d) = std::env::var("PIA_D").ok().and_then(|s| s.parse::<f64>().ok()) {
        ranges.arm_damping_ns_m = [d, d];
    }
    let vols = cohort(n, 7, &ranges).unwrap();
    for scn in Scenario::builtins().unwrap() {
        if only.as_ref().is_some_and(|o| *o != scn.name) {
            continue;
        }
        let cond = RunCondition::resolve(Condition::Paper, &scn);
        let mut pooled = RunPlausibility::default();
        let (mut goals, mut total, mut sim_s) = (0, 0, 0.0);
        let t0 = std::time::Instant::now();
        for v in &vols {
            for run in 1..=runs {
                let seed = run_seed(v.seed, run, &scn.name);
                let id = RunId { volunteer: v.id.clone(), condition: cond.label(&scn), seed };
                let r = run_episode(&scn, v, &cond, &id, &EpisodeOptions::default(), None, &mut |_, _| ()).unwrap();
                total += 1;
                goals += usize::from(r.outcome == Outcome::Goal);
                sim_s += r.duration_s;
                if r.outcome != Outcome::Goal {
                    println!("  {} {} r{}: {:?} after {:.1} s ({:?})", scn.name, v.id, run, r.outcome, r.duration_s, r.contact);
                }
                pooled.merge(&r.plausibility);
            }
        }
        let wall = t0.elapsed().as_secs_f64();
        println!("scenario {}: {goals}/{total} goal, {:.0}x real time", scn.name, sim_s / wall);
        print!("{}", pooled.summary().render());
    }
}
