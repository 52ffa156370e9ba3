//! Prints a run tick by tick: robot, body, slot, bar angle and force.
//! `cargo run --release -p pia-sim --example trace -- [scenario] [volunteer index] [seconds]`
#![allow(clippy::unwrap_used, missing_docs)]
use pia_msgs::RunMessage;
use pia_sim::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).cloned().unwrap_or_else(|| "exp1".into());
    let vi: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    let secs: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let vols = cohort(vi + 1, 7, &TraitRanges::default()).unwrap();
    let typical = Volunteer { id: "typical".into(), seed: 11, traits: Traits::typical(&TraitRanges::default()) };
    let v = if std::env::var_os("TYPICAL").is_some() { &typical } else { &vols[vi] };
    let scn = Scenario::builtins().unwrap().into_iter().find(|s| s.name == name).unwrap();
    let cond = RunCondition::resolve(Condition::Paper, &scn);
    let seed = if std::env::var_os("TYPICAL").is_some() { v.seed } else { run_seed(v.seed, 1, &scn.name) };
    let id = RunId { volunteer: v.id.clone(), condition: cond.label(&scn), seed };
    let mut rows: Vec<String> = Vec::new();
    let (mut hp, mut rp) = (None, None);
    let r = run_episode(&scn, v, &cond, &id, &EpisodeOptions::default(), None, &mut |t, m| {
        let ts = t as f64 * 1e-9;
        if ts > secs {
            return;
        }
        match m {
            RunMessage::HumanPose(p) => hp = Some((p.pose.position.x, p.pose.position.y)),
            RunMessage::RobotPose(p) => rp = Some((p.pose.position.x, p.pose.position.y)),
            RunMessage::WristFt(w) => {
                rows.push(format!("t {ts:5.1} F ({:6.1},{:6.1})", w.wrench.force.x, w.wrench.force.y));
            }
            RunMessage::CmdVel(c) => {
                if let (Some(h), Some(r), Some(last)) = (hp, rp, rows.last_mut()) {
                    last.push_str(&format!(
                        " robot ({:5.2},{:5.2}) human ({:5.2},{:5.2}) d {:4.2} cmd ({:5.2},{:5.2})",
                        r.0,
                        r.1,
                        h.0,
                        h.1,
                        ((h.0 - r.0).powi(2) + (h.1 - r.1).powi(2)).sqrt(),
                        c.linear.x,
                        c.angular.z
                    ));
                }
            }
            _ => {}
        }
    })
    .unwrap();
    for row in rows {
        println!("{row}");
    }
    println!("{:?} after {:.1} s; {:?}", r.outcome, r.duration_s, v.traits);
}
