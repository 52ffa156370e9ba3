//! Prints a run's controller diagnostics tick by tick (robot pose, the human in the
//! robot frame, the force read, role, configuration, command).
//! `cargo run --release -p pia-sim --example diag -- [scenario] [volunteer index] [from s] [to s] [seed]`
#![allow(clippy::unwrap_used, missing_docs)]
use pia_msgs::RunMessage;
use pia_sim::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).cloned().unwrap_or_else(|| "exp5".into());
    let vi: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    let from: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let to: f64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(20.0);
    let cseed: u64 = args.get(5).and_then(|s| s.parse().ok()).unwrap_or(7);
    let mut opts = EpisodeOptions::default();
    if let Ok(p) = std::env::var("PIA_PARAMS") {
        opts.params = pia_forcemodel::Params::from_toml_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    }
    let vols = cohort(vi + 1, cseed, &TraitRanges::default()).unwrap();
    let v = &vols[vi];
    let scn = Scenario::builtins().unwrap().into_iter().find(|s| s.name == name).unwrap();
    let cond = RunCondition::resolve(Condition::Paper, &scn);
    let id = RunId { volunteer: v.id.clone(), condition: cond.label(&scn), seed: run_seed(v.seed, 1, &scn.name) };
    let (mut robot, mut human) = (pia_forcemodel::Pose2::default(), pia_forcemodel::Vec2::zeros());
    let r = run_episode(&scn, v, &cond, &id, &opts, None, &mut |t, m| {
        let ts = t as f64 * 1e-9;
        match m {
            RunMessage::RobotPose(p) => {
                let q = &p.pose.orientation;
                robot = pia_forcemodel::Pose2::new(p.pose.position.x, p.pose.position.y, 2.0 * q.z.atan2(q.w));
            }
            RunMessage::HumanPose(p) => human = pia_forcemodel::Vec2::new(p.pose.position.x, p.pose.position.y),
            RunMessage::Diagnostics(d) if ts >= from && ts <= to => {
                let v: serde_json::Value = serde_json::from_str(&d.data).unwrap();
                let hb = robot.vector_to_body(human - robot.position());
                let f = v["human_force_c"].as_array().unwrap();
                let fb = robot.vector_to_body(pia_forcemodel::Vec2::new(f[0].as_f64().unwrap(), f[1].as_f64().unwrap()));
                println!(
                    "t {ts:5.1} robot ({:5.2},{:5.2},{:5.0}°) human@base ({:5.2},{:5.2}) F@base ({:5.1},{:5.1}) {:<13} {:<14} wp {} cmd ({:5.2},{:5.2}) lim {} behind {}",
                    robot.x, robot.y, robot.yaw.to_degrees(), hb.x, hb.y, fb.x, fb.y,
                    v["role"].as_str().unwrap_or(""), v["configuration"].as_str().unwrap_or(""), v["waypoint"], v["cmd"]["linear"].as_f64().unwrap_or(0.0), v["cmd"]["angular"].as_f64().unwrap_or(0.0), v["approach_limit"], v["partner_behind"]
                );
            }
            _ => {}
        }
    })
    .unwrap();
    println!("{:?} after {:.1} s; contact {:?}", r.outcome, r.duration_s, r.contact);
}
