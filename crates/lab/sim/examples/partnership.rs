//! The partnership over every scenario: a cohort of volunteers in each scenario's
//! paper condition, goals, collisions, roles, opposition and the commanded speed's
//! steadiness, with the physical measures beside them.
//! `cargo run --release -p pia-sim --example partnership -- [volunteers] [runs] [scenario] [seed]`
//! (`PIA_PARAMS=params.toml` runs the controller with other parameters, `PIA_PAPER_STRICT=1`
//! the paper's controller exactly; `PIA_JSON=file.json` writes the raw per-run measures.)
#![allow(clippy::unwrap_used, missing_docs)]
use pia_sim::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(8);
    let runs: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let only: Option<String> = args.get(3).cloned().filter(|s| s != "all");
    let seed: u64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(7);
    let mut opts = EpisodeOptions::default();
    if let Ok(p) = std::env::var("PIA_PARAMS") {
        opts.params = pia_forcemodel::Params::from_toml_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    }
    if std::env::var_os("PIA_PAPER_STRICT").is_some() {
        opts.params.make_paper_strict();
    }
    let vols = cohort(n, seed, &TraitRanges::default()).unwrap();
    let mut json_rows = Vec::new();
    let mut json_humans = serde_json::Map::new();
    println!(
        "| scenario | goal | collisions | role changes/min (implicit, max) | adversarial | opposing | speed var >0.5 Hz | speed change /0.1 s | force change /0.1 s | x real time |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for scn in Scenario::builtins().unwrap() {
        if only.as_ref().is_some_and(|o| *o != scn.name) {
            continue;
        }
        let cond = RunCondition::resolve(Condition::Paper, &scn);
        let mut pooled = RunPlausibility::default();
        let mut parts = Vec::new();
        let (mut goals, mut coll, mut total, mut sim_s) = (0, 0, 0, 0.0);
        let t0 = std::time::Instant::now();
        for v in &vols {
            for run in 1..=runs {
                let seed = run_seed(v.seed, run, &scn.name);
                let id = RunId { volunteer: v.id.clone(), condition: cond.label(&scn), seed };
                let r = run_episode(&scn, v, &cond, &id, &opts, None, &mut |_, _| ()).unwrap();
                total += 1;
                goals += usize::from(r.outcome == Outcome::Goal);
                coll += usize::from(r.outcome == Outcome::Collision);
                sim_s += r.duration_s;
                if std::env::var_os("PIA_VERBOSE").is_some() && r.outcome != Outcome::Goal {
                    eprintln!("  {} {} r{}: {:?} after {:.1} s", scn.name, v.id, run, r.outcome, r.duration_s);
                }
                if std::env::var_os("PIA_VERBOSE").is_some() {
                    let h = r.plausibility.summary();
                    if h.partner_max_m > 1.9 || h.accel_p99_mps2 > 3.5 {
                        eprintln!(
                            "  {} {} r{}: partner {:.2}–{:.2} m, accel p99 {:.2} m/s² ({:?}, {:.1} s)",
                            scn.name, v.id, run, h.partner_min_m, h.partner_max_m, h.accel_p99_mps2, r.outcome, r.duration_s
                        );
                    }
                }
                pooled.merge(&r.plausibility);
                json_rows.push(serde_json::json!({
                    "scenario": scn.name, "volunteer": v.id, "run": run, "seed": seed,
                    "outcome": r.outcome, "duration_s": r.duration_s, "partnership": r.partnership,
                    "wrist_force_change_n": r.plausibility.summary().force_change_n,
                }));
                parts.extend(r.partnership);
            }
        }
        let wall = t0.elapsed().as_secs_f64();
        let p = PartnershipSummary::of(&parts);
        let h = pooled.summary();
        json_humans
            .insert(scn.name.clone(), serde_json::json!({ "human": h, "partnership": p, "real_time_factor": sim_s / wall }));
        println!(
            "| {} | {goals}/{total} | {coll} | {:.1} ({:.1}, {:.0}) | {:.0} % | {:.0} % | {:.0} % | {:.3} | {:.2} | {:.0} |",
            scn.name,
            p.role_changes_per_min,
            p.implicit_role_changes_per_min,
            p.role_changes_per_min_max,
            100.0 * p.role_fraction.get("adversarial").copied().unwrap_or(f64::NAN),
            100.0 * p.opposing_fraction,
            100.0 * p.speed_variance_above_0_5hz,
            p.speed_change_mps,
            h.force_change_n,
            sim_s / wall
        );
        if std::env::var_os("PIA_VERBOSE").is_some() {
            eprint!("{}", h.render());
        }
    }
    if let Ok(path) = std::env::var("PIA_JSON") {
        let doc = serde_json::json!({
            "command": std::env::args().collect::<Vec<_>>().join(" "),
            "paper_strict": opts.params.is_paper_strict(),
            "params": opts.params,
            "volunteers": n, "runs_per_volunteer": runs, "cohort_seed": seed,
            "runs": json_rows,
            "scenarios": json_humans,
        });
        std::fs::write(path, serde_json::to_string_pretty(&doc).unwrap()).unwrap();
    }
}
