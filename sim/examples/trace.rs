//! Prints one run's trace (robot, human, beta) for debugging the pair.
#![allow(clippy::unwrap_used, missing_docs)]
use pia_forcemodel::Vec2;
use pia_sim::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scn = Scenario::load(args.get(1).map(|s| s.as_str()).unwrap_or("1")).unwrap();
    let vi: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    let cond_name: ConditionName = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(ConditionName::Paper);
    let vols = cohort(vi + 1, 7, &TraitRanges::default()).unwrap();
    let v = &vols[vi];
    let cond = RunCondition::resolve(cond_name, &scn);
    let id = RunId { volunteer: v.id.clone(), condition: cond.label(&scn), seed: v.seed };
    let mut k = 0;
    let r = run_episode(&scn, v, &cond, &id, &EpisodeOptions::default(), None, &mut |t, m| {
        if let SimMessage::Diagnostics(d) = &m {
            k += 1;
            if k % 5 == 0 {
                println!("{:.1} {}", t as f64 * 1e-9, d);
            }
        }
        if let SimMessage::HumanPose(p) = &m {
            if k % 5 == 4 {
                println!("   human {:.2} {:.2}", p.pose.position.x, p.pose.position.y);
            }
        }
        if let SimMessage::RobotPose(p) = &m {
            if k % 5 == 4 {
                println!("   robot {:.2} {:.2} yaw {:.2}", p.pose.position.x, p.pose.position.y, p.pose.orientation.yaw());
            }
        }
    })
    .unwrap();
    let _ = Vec2::zeros();
    println!("{:?} {:?} {:.1}", r.outcome, r.contact, r.duration_s);
}
