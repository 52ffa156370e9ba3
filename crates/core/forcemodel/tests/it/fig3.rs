//! The four situations of Fig. 3 of the paper, run through the whole controller
//! with a unicycle robot and virtual scans of a known map.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use pia_forcemodel::{
    Button, ButtonPress, Command, Controller, Diagnostics, HumanInput, Inputs, Map, ObstacleInput, Params, PlanStatus, Pose2,
    Role, Scan, Vec2, within_limits,
};

const DT: f64 = 0.1;

fn tiago_scan(map: &Map, pose: &Pose2) -> Scan {
    map.tiago_scan(pose)
}

struct Run {
    poses: Vec<Pose2>,
    diags: Vec<Diagnostics>,
    reached: bool,
}

/// Drives a unicycle with the controller's commands until the goal (0.35 m) or `max_s`.
fn drive(
    c: &mut Controller,
    map: &Map,
    start: Pose2,
    goal: Vec2,
    max_s: f64,
    mut human: impl FnMut(&Diagnostics, &Pose2) -> Vec2,
    mut buttons: impl FnMut(f64) -> Vec<ButtonPress>,
) -> Run {
    let mut pose = start;
    let mut vel = Command::default();
    let mut poses = vec![pose];
    let mut diags: Vec<Diagnostics> = Vec::new();
    let steps = (max_s / DT) as usize;
    for k in 0..steps {
        let t = k as f64 * DT;
        let f_h = diags.last().map_or(Vec2::zeros(), |d| human(d, &pose));
        let inputs = Inputs {
            time_s: t,
            pose,
            velocity: vel,
            goal,
            obstacles: ObstacleInput::Scans(vec![tiago_scan(map, &pose)]),
            human: HumanInput::AtC(f_h),
            buttons: buttons(t),
            ..Inputs::default()
        };
        let (cmd, d) = c.step(&inputs, DT);
        assert!(within_limits(&cmd, c.params()), "{cmd:?}");
        diags.push(d);
        // unicycle integration at 10 sub-steps
        for _ in 0..10 {
            let h = DT / 10.0;
            pose.x += cmd.linear * pose.yaw.cos() * h;
            pose.y += cmd.linear * pose.yaw.sin() * h;
            pose.yaw += cmd.angular * h;
        }
        vel = cmd;
        poses.push(pose);
        if (pose.position() - goal).norm() < 0.35 {
            return Run { poses, diags, reached: true };
        }
    }
    Run { poses, diags, reached: false }
}

fn min_clearance(map: &Map, run: &Run) -> f64 {
    run.poses.iter().map(|p| map.distance_to_solid(&p.position())).fold(f64::INFINITY, f64::min)
}

/// Fig. 3a: the robot alone reaches the goal around an obstacle.
#[test]
fn fig3a_robot_alone_reaches_goal_around_obstacle() {
    let map = Map::from_toml_str("[map]\nwidth_m = 8.0\nheight_m = 6.0\nboxes = [[3.5, 2.4, 4.5, 3.6]]\n").unwrap();
    let mut c = Controller::new(Params::paper_strict(), Some(map.clone()));
    let goal = Vec2::new(7.0, 3.0);
    let run = drive(&mut c, &map, Pose2::new(1.0, 3.0, 0.0), goal, 60.0, |_, _| Vec2::zeros(), |_| vec![]);
    assert!(run.reached, "did not reach the goal; last pose {:?}", run.poses.last());
    // it went around the box (never crossed it) and kept clear of every wall
    assert!(min_clearance(&map, &run) > 0.25, "clearance {}", min_clearance(&map, &run));
    assert!(run.poses.iter().any(|p| (p.y - 3.0).abs() > 0.6), "it must leave the straight line to pass the box");
    assert!(run.diags.iter().all(|d| d.role == Role::Neutral), "no human force: neutral");
    assert!(run.diags.iter().any(|d| !d.obstacles.is_empty()));
}

/// Fig. 3b: a collaborating human's force is amplified (i_im > 0, collaborative).
#[test]
fn fig3b_collaborating_human_is_amplified() {
    let mut c = Controller::new(Params::paper_strict(), None);
    let inputs = Inputs {
        pose: Pose2::new(0.0, 0.0, 0.0),
        goal: Vec2::new(5.0, 0.0),
        obstacles: ObstacleInput::Points(vec![Vec2::new(1.0, 0.7)]),
        human: HumanInput::AtC(Vec2::new(5.0, -1.0)),
        ..Inputs::default()
    };
    let (_, d) = c.step(&inputs, DT);
    assert_eq!(d.role, Role::Collaborative);
    // φ = atan2(−1, 5) = −11.31°, i_im = cos φ = 0.98058
    assert!((d.phi_deg.unwrap() + 11.309_932_474_020_215).abs() < 1e-9);
    assert!((d.i_im - 0.980_580_675_690_920_2).abs() < 1e-12);
    // F_H = (1 + i_im) f_h: amplified
    assert!((d.human_contribution - Vec2::new(5.0, -1.0) * (1.0 + d.i_im)).norm() < 1e-12);
    assert!(d.human_contribution.norm() > d.human_force_c.norm() * 1.9);
    // the task force is F_E^norm + F_H over w_E + w_H = 2
    assert!((d.task_force_norm - (d.env_force_norm + d.human_contribution) / 2.0).norm() < 1e-12);
}

/// Fig. 3c: an opposing human is adversarial and not amplified; when they exactly
/// cancel F_E the robot stops.
#[test]
fn fig3c_opposing_human_is_adversarial_and_cancelling_stops_the_robot() {
    let mut c = Controller::new(Params::paper_strict(), None);
    let mut inputs = Inputs {
        pose: Pose2::new(0.0, 0.0, 0.0),
        goal: Vec2::new(5.0, 0.0),
        obstacles: ObstacleInput::Points(vec![Vec2::new(1.0, 0.7)]),
        ..Inputs::default()
    };
    let (_, d0) = c.step(&inputs, DT);
    let cancel = -d0.env_force_norm;
    inputs.human = HumanInput::AtC(cancel);
    let mut last = None;
    for k in 1..30 {
        inputs.time_s = k as f64 * DT;
        let (cmd, d) = c.step(&inputs, DT);
        assert_eq!(d.role, Role::Adversarial);
        assert_eq!(d.i_im, 0.0);
        assert!((d.human_contribution - cancel).norm() < 1e-12, "not amplified");
        assert!(d.task_force.norm() < 1e-9, "F_Task = 0");
        last = Some(cmd);
    }
    let cmd = last.unwrap();
    assert!(cmd.linear.abs() < 1e-9 && cmd.angular.abs() < 1e-9, "{cmd:?}");
}

/// A wall with a narrow pass (0.8 m clear) on the short route and a wide one far away.
fn narrow_map() -> Map {
    Map::from_toml_str("[map]\nwidth_m = 8.0\nheight_m = 6.0\nwalls = [[4.0, 0.0, 4.0, 0.55], [4.0, 1.45, 4.0, 4.0]]\n").unwrap()
}

fn through_narrow(run: &Run) -> bool {
    run.poses.iter().any(|p| (p.x - 4.0).abs() < 0.2 && p.y < 1.5)
}

/// Fig. 3d: the narrow pass is taken only after "change configuration".
#[test]
fn fig3d_narrow_pass_after_explicit_intention() {
    let map = narrow_map();
    let start = Pose2::new(1.5, 1.0, 0.0);
    let goal = Vec2::new(6.5, 1.0);
    // A collaborating human pushes gently towards the robot's waypoint.
    let push = |d: &Diagnostics, p: &Pose2| {
        d.waypoint.map_or(Vec2::zeros(), |w| (w - p.position()).try_normalize(1e-9).unwrap_or_default() * 3.0)
    };

    let mut c = Controller::new(Params::paper_strict(), Some(map.clone()));
    let run = drive(&mut c, &map, start, goal, 90.0, push, |_| vec![]);
    assert!(run.reached, "side by side must reach the goal the long way");
    assert!(!through_narrow(&run), "side by side must not take the narrow pass");
    assert!(run.poses.iter().any(|p| p.y > 4.0), "the long way goes over the wall");

    let mut c = Controller::new(Params::paper_strict(), Some(map.clone()));
    let press = |t: f64| {
        if t == 0.0 { vec![ButtonPress { button: Button::ChangeConfiguration, validity_s: None }] } else { vec![] }
    };
    let run2 = drive(&mut c, &map, start, goal, 90.0, push, press);
    assert!(run2.reached, "human behind must reach the goal");
    assert!(through_narrow(&run2), "human behind takes the narrow pass");
    assert!(run2.poses.len() < run.poses.len(), "and it is shorter");
    assert!(min_clearance(&map, &run2) > 0.2, "without touching the walls: {}", min_clearance(&map, &run2));
    assert!(run2.diags.iter().all(|d| d.role == Role::Collaborative || d.role == Role::Neutral));
}

/// "Don't continue along this path": the robot re-plans onto the other route.
#[test]
fn not_this_path_makes_the_planner_replan() {
    // Two equal routes around a central wall; start below, goal above.
    let map = Map::from_toml_str("[map]\nwidth_m = 8.0\nheight_m = 6.0\nwalls = [[2.0, 3.0, 6.0, 3.0]]\n").unwrap();
    let mut c = Controller::new(Params::paper_strict(), Some(map.clone()));
    let mut inputs = Inputs { pose: Pose2::new(4.0, 1.0, 0.0), goal: Vec2::new(4.0, 5.0), ..Inputs::default() };
    let (_, d0) = c.step(&inputs, DT);
    assert_eq!(d0.plan, PlanStatus::Ok);
    let side0 = c.waypoints().iter().any(|w| w.x > 6.0);
    inputs.time_s = 0.1;
    inputs.buttons = vec![ButtonPress { button: Button::NotThisPath, validity_s: None }];
    let (_, d1) = c.step(&inputs, DT);
    assert!(d1.replanned);
    assert_eq!(d1.plan, PlanStatus::Ok);
    assert!(d1.obstacles.iter().any(|o| o.is_virtual), "the virtual obstacle repels");
    let side1 = c.waypoints().iter().any(|w| w.x > 6.0);
    assert_ne!(side0, side1, "the route changed side");
    assert_eq!(d1.intentions.len(), 1);
}

/// A predictor's hint conditions the planner's start (Sec. 5.3): the route follows it.
#[test]
fn plan_hint_selects_the_route() {
    let map = Map::from_toml_str("[map]\nwidth_m = 8.0\nheight_m = 6.0\nwalls = [[2.0, 3.0, 6.0, 3.0]]\n").unwrap();
    for (hint_x, expect_right) in [(6.8, true), (1.2, false)] {
        let mut c = Controller::new(Params::paper_strict(), Some(map.clone()));
        let inputs = Inputs {
            pose: Pose2::new(4.0, 1.0, 0.0),
            goal: Vec2::new(4.0, 5.0),
            plan_hint: Some(Vec2::new(hint_x, 2.0)),
            ..Inputs::default()
        };
        c.step(&inputs, DT);
        let right = c.waypoints().iter().any(|w| w.x > 6.0);
        assert_eq!(right, expect_right, "hint {hint_x}: {:?}", c.waypoints());
    }
}

/// Round 2's route buttons restrict the planner to the named route.
#[test]
fn route_buttons_restrict_the_planner() {
    let map = Map::from_toml_str(
        "[map]\nwidth_m = 8.0\nheight_m = 6.0\nwalls = [[2.0, 3.0, 6.0, 3.0]]\n[map.routes]\nleft = [[1.0, 3.0]]\nright = [[7.0, 3.0]]\n",
    )
    .unwrap();
    for (b, want_right) in [(Button::Right, true), (Button::Left, false)] {
        let mut c = Controller::new(Params::paper_strict(), Some(map.clone()));
        let inputs = Inputs {
            pose: Pose2::new(4.0, 1.0, 0.0),
            goal: Vec2::new(4.0, 5.0),
            buttons: vec![ButtonPress { button: b, validity_s: None }],
            ..Inputs::default()
        };
        let (_, d) = c.step(&inputs, DT);
        assert!(d.rejected_buttons.is_empty());
        assert_eq!(c.waypoints().iter().any(|w| w.x > 6.0), want_right, "{b}: {:?}", c.waypoints());
    }
    // A route the map does not define is reported, not applied.
    let mut c = Controller::new(Params::paper_strict(), Some(map));
    let inputs = Inputs {
        pose: Pose2::new(4.0, 1.0, 0.0),
        goal: Vec2::new(4.0, 5.0),
        buttons: vec![ButtonPress { button: Button::Middle, validity_s: None }],
        ..Inputs::default()
    };
    let (_, d) = c.step(&inputs, DT);
    assert_eq!(d.rejected_buttons.len(), 1);
    assert_eq!(c.counters().rejected_buttons, 1);
}

/// Take control raises w_H and makes the human the leader for its validity.
#[test]
fn take_control_makes_the_human_leader_for_its_validity() {
    let mut c = Controller::new(Params::paper_strict(), None);
    let mut inputs = Inputs {
        goal: Vec2::new(5.0, 0.0),
        human: HumanInput::AtC(Vec2::new(0.0, 6.0)),
        buttons: vec![ButtonPress { button: Button::TakeControl, validity_s: Some(2.0) }],
        ..Inputs::default()
    };
    let (_, d) = c.step(&inputs, DT);
    assert_eq!((d.role, d.w_h, d.i_im), (Role::Leader, 3.0, 0.0));
    // F_Task^norm = (F_E^norm + 3 f_h) / 4: the human's share is 3/4
    assert!((d.task_force_norm - (d.env_force_norm + Vec2::new(0.0, 6.0) * 3.0) / 4.0).norm() < 1e-12);
    inputs.buttons.clear();
    inputs.time_s = 2.5;
    let (_, d) = c.step(&inputs, DT);
    assert_eq!((d.role, d.w_h), (Role::Neutral, 1.0));
}
