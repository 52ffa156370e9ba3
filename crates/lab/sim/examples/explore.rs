//! Runs each scenario under its paper condition for a few volunteers and prints the results.
#![allow(clippy::unwrap_used, missing_docs)]
use pia_sim::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(3);
    let cond_name: Condition = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(Condition::Paper);
    let only: Option<String> = args.get(3).cloned();
    let vols = cohort(n, 7, &TraitRanges::default()).unwrap();
    for scn in Scenario::builtins().unwrap() {
        if only.as_ref().is_some_and(|o| *o != scn.name) {
            continue;
        }
        let cond = RunCondition::resolve(cond_name, &scn);
        for v in &vols {
            let id = RunId { volunteer: v.id.clone(), condition: cond.label(&scn), seed: v.seed };
            let t0 = std::time::Instant::now();
            let mut msgs = 0;
            let r = run_episode(&scn, v, &cond, &id, &EpisodeOptions::default(), None, &mut |_, _| msgs += 1).unwrap();
            println!(
                "{} {} {:?} {:?} dur {:.1}s len {:.1} mean {:.1} max {:.1} last25 {:.1} presses {} hc {:.1} routes {:?} roles {:?} wall {:.3}s end {:?}",
                scn.name,
                v.id,
                r.outcome,
                r.contact,
                r.duration_s,
                r.path_length_m,
                r.mean_force_n,
                r.max_force_n,
                r.mean_force_last25_n,
                r.button_presses,
                r.human_contact_s,
                r.routes,
                r.role_fraction.iter().filter(|(_, f)| **f > 0.0).map(|(k, f)| format!("{k}:{f:.2}")).collect::<Vec<_>>(),
                t0.elapsed().as_secs_f64(),
                r.trajectory.last()
            );
        }
    }
}
