//! Safety limits hold on every path: velocity and acceleration saturation, NaN
//! rejection, stop on an adversarial human where configured.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use nalgebra::Vector3;
use pia_forcemodel::{
    Button, ButtonPress, Command, Controller, HumanInput, Inputs, ObstacleInput, Params, Pose2, Role, Scan, StopReason, Vec2,
    within_limits,
};
use proptest::prelude::*;

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![-1e3f64..1e3, -1e12f64..1e12, Just(0.0)]
}

fn button() -> impl Strategy<Value = Button> {
    prop::sample::select(Button::ALL.to_vec())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// For any finite input, every command is within the velocity limits and
    /// changes by at most the acceleration limit per step.
    #[test]
    fn commands_always_within_limits(
        steps in prop::collection::vec((
            (finite(), finite(), finite()),
            (finite(), finite()),
            (finite(), finite()),
            prop::collection::vec((finite(), finite()), 0..20),
            prop::option::of(button()),
            prop::collection::vec(prop_oneof![Just(f32::NAN), Just(f32::INFINITY), 0.0f32..30.0], 0..50),
        ), 1..12),
        wrench in any::<bool>(),
    ) {
        let p = Params::default();
        let mut c = Controller::new(p.clone(), None);
        let mut last = Command::default();
        for (k, ((x, y, yaw), (gx, gy), (fx, fy), obs, b, ranges)) in steps.into_iter().enumerate() {
            let obstacles = if k % 2 == 0 {
                ObstacleInput::Points(obs.iter().map(|(a, b)| Vec2::new(*a, *b)).collect())
            } else {
                ObstacleInput::Scans(vec![Scan { angle_min: -1.6, angle_increment: 0.05, range_min: 0.05, range_max: 25.0, ranges, mount: Pose2::default() }])
            };
            let human = if wrench { HumanInput::Wrench(Vector3::new(fx, fy, 3.0)) } else { HumanInput::AtC(Vec2::new(fx, fy)) };
            let inputs = Inputs {
                time_s: k as f64 * 0.1,
                pose: Pose2::new(x, y, yaw),
                velocity: last,
                goal: Vec2::new(gx, gy),
                obstacles,
                human,
                buttons: b.map(|button| ButtonPress { button, validity_s: None }).into_iter().collect(),
                ..Inputs::default()
            };
            let (cmd, d) = c.step(&inputs, 0.1);
            prop_assert!(within_limits(&cmd, &p), "{:?}", cmd);
            // The acceleration limit holds but where the approach governor brakes for a
            // point in the base's path (harder than a_lin_max only then, and only down).
            let governed = d.approach_limit_mps.is_some_and(|l| cmd.linear.abs() <= l + 1e-12 && cmd.linear.abs() < last.linear.abs());
            prop_assert!((cmd.linear - last.linear).abs() <= p.controller.a_lin_max * 0.1 + 1e-9 || d.stop.is_some() || governed);
            prop_assert!((cmd.angular - last.angular).abs() <= p.controller.a_ang_max * 0.1 + 1e-9 || d.stop.is_some());
            prop_assert!(d.task_force_norm.iter().all(|v| v.is_finite()));
            prop_assert!(d.human_force_c.norm() <= p.human.saturation_n + 1e-9);
            last = cmd;
        }
    }

    /// NaN or infinite inputs are rejected: the command is zero and the stop names the field.
    #[test]
    fn non_finite_inputs_never_reach_a_command(which in 0usize..9, bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]) {
        let mut c = Controller::new(Params::default(), None);
        let good = Inputs { goal: Vec2::new(3.0, 0.0), human: HumanInput::AtC(Vec2::new(2.0, 0.0)), ..Inputs::default() };
        let (cmd, _) = c.step(&good, 0.1);
        prop_assert!(cmd.linear > 0.0);
        let mut i = good.clone();
        let mut dt = 0.1;
        match which {
            0 => i.pose.x = bad,
            1 => i.pose.yaw = bad,
            2 => i.goal.y = bad,
            3 => i.human = HumanInput::AtC(Vec2::new(bad, 0.0)),
            4 => i.obstacles = ObstacleInput::Points(vec![Vec2::new(1.0, bad)]),
            5 => i.velocity.angular = bad,
            6 => i.time_s = bad,
            7 => dt = bad,
            _ => i.human = HumanInput::Wrench(Vector3::new(0.0, 0.0, bad)),
        }
        let (cmd, d) = c.step(&i, dt);
        prop_assert_eq!(cmd, Command::default());
        let is_fault = matches!(d.stop, Some(StopReason::InputFault { .. }));
        prop_assert!(is_fault);
        prop_assert_eq!(c.counters().input_faults, 1);
    }
}

#[test]
fn fault_message_names_the_field() {
    let mut c = Controller::new(Params::default(), None);
    let i = Inputs { goal: Vec2::new(f64::NAN, 0.0), ..Inputs::default() };
    let (_, d) = c.step(&i, 0.1);
    match d.stop {
        Some(StopReason::InputFault { error }) => assert!(error.contains("goal.x"), "{error}"),
        other => panic!("expected a fault, got {other:?}"),
    }
    let (_, d) = c.step(&Inputs::default(), 0.0);
    assert!(matches!(d.stop, Some(StopReason::InputFault { ref error }) if error.contains("dt")));
}

#[test]
fn stops_on_persistent_adversarial_role_when_configured() {
    // 2 s of a collaborating force, then opposition. The paper's roles switch at once.
    // pia's (here with a 0.5 s filter and a 1.5 s dwell) read the force through the
    // filter, more than 3 N against the goal from the 11th tick of opposition (tick 30),
    // and take the role 1.5 s later (tick 44). The stop follows 0.5 s of the role in both.
    let pia = Params {
        partnership: pia_forcemodel::PartnershipParams {
            force_filter_s: 0.5,
            role_dwell_s: 1.5,
            ..pia_forcemodel::PartnershipParams::default()
        },
        ..Params::default()
    };
    for (mut p, adversarial_from, stop_at) in [(Params::paper_strict(), 20, 25), (pia, 44, 49)] {
        p.controller.stop_on_adversarial = true;
        p.controller.adversarial_stop_s = 0.5;
        let mut c = Controller::new(p, None);
        let mut i = Inputs { goal: Vec2::new(5.0, 0.0), ..Inputs::default() };
        let mut stopped_at = None;
        for k in 0..60 {
            i.time_s = k as f64 * 0.1;
            i.human = HumanInput::AtC(Vec2::new(if k < 20 { 4.0 } else { -4.0 }, 0.0));
            let (cmd, d) = c.step(&i, 0.1);
            assert_eq!(d.role == Role::Adversarial, k >= adversarial_from, "tick {k}: {:?}", d.role);
            if k < 20 {
                assert_eq!(d.role, Role::Collaborative, "tick {k}");
            }
            if let Some(StopReason::Adversarial { for_s }) = d.stop {
                assert!(for_s >= 0.5 - 1e-9);
                assert_eq!(cmd, Command::default());
                stopped_at.get_or_insert(k);
            } else {
                assert!(stopped_at.is_none(), "once stopped, it stays stopped while adversarial");
            }
        }
        assert_eq!(stopped_at, Some(stop_at), "stops after 0.5 s of adversarial role");
    }
    let mut i = Inputs { goal: Vec2::new(5.0, 0.0), human: HumanInput::AtC(Vec2::new(-4.0, 0.0)), ..Inputs::default() };
    // Without the option, the robot is not stopped by the role itself.
    let mut c = Controller::new(Params::default(), None);
    i.time_s = 0.0;
    for k in 0..20 {
        i.time_s = k as f64 * 0.1;
        let (_, d) = c.step(&i, 0.1);
        assert!(d.stop.is_none());
    }
}

#[test]
fn acceleration_limit_ramps_the_command() {
    let p = Params::default();
    let mut c = Controller::new(p.clone(), None);
    let i = Inputs { goal: Vec2::new(10.0, 0.0), human: HumanInput::AtC(Vec2::new(12.0, 0.0)), ..Inputs::default() };
    let (cmd, d) = c.step(&i, 0.1);
    // a_lin_max = 0.8 m/s² → at most 0.08 m/s after one step from rest
    assert!((cmd.linear - 0.08).abs() < 1e-12, "{cmd:?}");
    assert!(d.cmd_raw.linear > cmd.linear && d.limited);
    let mut v = cmd.linear;
    for _ in 0..20 {
        let (cmd, _) = c.step(&i, 0.1);
        assert!(cmd.linear <= p.controller.v_lin_max + 1e-12);
        v = cmd.linear;
    }
    assert!((v - p.controller.v_lin_max).abs() < 1e-12, "saturates at v_lin_max: {v}");
}

#[test]
fn a_map_path_must_be_a_bounded_regular_file() {
    use pia_forcemodel::{Map, MapError};
    let dir = std::env::temp_dir().join(format!("pia-mapfile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A folder, and a device that would read forever.
    for p in [dir.as_path(), std::path::Path::new("/dev/zero")] {
        let e = Map::from_file(p).unwrap_err();
        assert!(matches!(e, MapError::File(pia_files::FileError::NotAFile { .. })), "{}: {e}", p.display());
    }
    // A file past the size limit is refused before it is read.
    let big = dir.join("big.toml");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(pia_forcemodel::LIMITS.map_bytes + 1).unwrap();
    assert!(matches!(Map::from_file(&big).unwrap_err(), MapError::File(pia_files::FileError::TooLarge { .. })));
    // A missing file keeps the OS's reason as its source.
    let e = Map::from_file(&dir.join("absent.toml")).unwrap_err();
    assert!(matches!(&e, MapError::File(f) if f.is_not_found()) && std::error::Error::source(&e).is_some(), "{e}");
    // Too many walls: refused by count, not after minutes of ray casting.
    let walls: Vec<String> = (0..=pia_forcemodel::LIMITS.map_segments).map(|i| format!("[0, {i}, 1, {i}]")).collect();
    let text = format!("[map]\nwidth_m = 100\nheight_m = 100\nwalls = [{}]\n", walls.join(", "));
    assert!(matches!(Map::from_toml_str(&text).unwrap_err(), MapError::Invalid(_)));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn absurd_but_finite_inputs_are_refused_by_name() {
    let base = Inputs { goal: Vec2::new(3.0, 0.0), ..Inputs::default() };
    let cases = [
        Inputs { pose: Pose2::new(1e300, 0.0, 0.0), ..base.clone() },
        Inputs { human: HumanInput::AtC(Vec2::new(1e308, 0.0)), ..base.clone() },
        Inputs { human: HumanInput::Wrench(Vector3::new(0.0, 0.0, -1e12)), ..base.clone() },
        Inputs { velocity: Command { linear: 1e9, angular: 0.0 }, ..base.clone() },
        Inputs { obstacles: ObstacleInput::Points(vec![Vec2::new(1e200, 1.0)]), ..base.clone() },
    ];
    for inputs in cases {
        let e = pia_forcemodel::validate(&inputs, 0.1).unwrap_err();
        assert!(e.to_string().contains("beyond"), "{e}");
        // The controller refuses them too: a zero command, never a NaN.
        let mut c = Controller::new(Params::default(), None);
        let (cmd, _) = c.step(&inputs, 0.1);
        assert!(cmd.linear == 0.0 && cmd.angular == 0.0, "{cmd:?}");
    }
}

/// The approach governor's swept path: straight, on an arc, backwards; a point beside
/// the base or one it moves away from never limits; turning in place never does.
#[test]
fn the_governor_measures_the_free_path_along_the_commanded_arc() {
    use pia_forcemodel::free_travel;
    let (r, m) = (0.27, 0.05);
    let ahead = [Vec2::new(1.0, 0.0)];
    let fwd = Command { linear: 0.3, angular: 0.0 };
    // Straight at a point 1 m ahead: contact after 1 − 0.27 m, less the margin (0.02 m steps).
    let g = free_travel(&ahead, r, m, fwd, 2.0);
    assert!((g - (1.0 - r - m)).abs() <= 0.02 + 1e-9, "{g}");
    // Backwards it is not in the way; behind, it is.
    assert_eq!(free_travel(&ahead, r, m, Command { linear: -0.3, angular: 0.0 }, 2.0), f64::INFINITY);
    let g = free_travel(&[Vec2::new(-0.8, 0.1)], r, m, Command { linear: -0.2, angular: 0.0 }, 2.0);
    assert!(g < 0.8 - 0.2 && g > 0.3, "{g}");
    // A wall 0.3 m to the side of a straight path is passed.
    assert_eq!(free_travel(&[Vec2::new(0.5, 0.3), Vec2::new(1.0, -0.3)], r, m, fwd, 2.0), f64::INFINITY);
    // Turning left on a 0.5 m radius meets a point on that circle, a straight path misses it.
    let on_circle = [Vec2::new(0.5, 0.5)];
    let left = Command { linear: 0.25, angular: 0.5 };
    assert!(free_travel(&on_circle, r, m, left, 2.0).is_finite());
    assert_eq!(free_travel(&on_circle, r, m, fwd, 2.0), f64::INFINITY);
    // Turning in place, or beyond the horizon, nothing limits.
    assert_eq!(free_travel(&ahead, r, m, Command { linear: 0.0, angular: 0.8 }, 2.0), f64::INFINITY);
    assert_eq!(free_travel(&ahead, r, m, fwd, 0.5), f64::INFINITY);
    // A point the base already touches, left behind as it drives on, does not hold it.
    assert_eq!(free_travel(&[Vec2::new(-0.1, 0.25)], r, m, fwd, 2.0), f64::INFINITY);
    // Non-finite commands never produce a limit of NaN.
    assert_eq!(free_travel(&ahead, r, m, Command { linear: f64::NAN, angular: 0.0 }, 2.0), f64::INFINITY);
}

/// One control period (0.1 s) of the base following `cmd` with a 0.15 s lag and at most
/// 1 m/s² (the simulator's base), in 10 ms steps; the nearest it came to a solid [m].
fn follow(cmd: Command, pose: &mut Pose2, vel: &mut Command, map: &pia_forcemodel::Map) -> f64 {
    let mut closest = f64::INFINITY;
    for _ in 0..10 {
        let h = 0.01;
        let dv = ((cmd.linear - vel.linear) * (h / 0.15)).clamp(-h, h);
        vel.linear += dv;
        vel.angular = cmd.angular;
        pose.x += vel.linear * pose.yaw.cos() * h;
        pose.y += vel.linear * pose.yaw.sin() * h;
        pose.yaw += vel.angular * h;
        closest = closest.min(map.distance_to_solid(&pose.position()));
    }
    closest
}

/// A human pushing the robot at a wall at full force: the governor stops the base before
/// its footprint touches it, and it stays stopped; the paper's controller drives into it.
#[test]
fn a_push_toward_a_wall_stops_short_of_it() {
    let map =
        pia_forcemodel::Map::from_toml_str("[map]\nwidth_m = 8.0\nheight_m = 4.0\nwalls = [[5.0, 0.0, 5.0, 4.0]]\n").unwrap();
    for (p, governed) in [(Params::default(), true), (Params::paper_strict(), false)] {
        let footprint = p.controller.footprint_radius_m;
        let mut c = Controller::new(p, None);
        let (mut pose, mut vel) = (Pose2::new(2.0, 2.0, 0.0), Command::default());
        let mut closest = f64::INFINITY;
        for k in 0..300 {
            let inputs = Inputs {
                time_s: k as f64 * 0.1,
                pose,
                velocity: vel,
                // The goal beyond the wall pulls too; the person pushes at 12 N toward it.
                goal: Vec2::new(7.0, 2.0),
                obstacles: ObstacleInput::Scans(vec![map.tiago_scan(&pose)]),
                human: HumanInput::AtC(Vec2::new(12.0, 0.0)),
                ..Inputs::default()
            };
            let (cmd, _) = c.step(&inputs, 0.1);
            closest = closest.min(follow(cmd, &mut pose, &mut vel, &map));
        }
        if governed {
            assert!(closest > footprint, "the footprint reached the wall: {closest:.3} m");
            assert!(c.counters().approach_limited > 0);
        } else {
            assert!(closest < footprint, "the paper's controller has no governor: {closest:.3} m");
        }
    }
}

/// A wall beside the bar that the partner filter takes for the bar (the person ahead and
/// to the right, the bar from the grasp toward them along the wall), so the scan does not
/// show it: with the map known, the governor keeps the base off it as the person pulls
/// it to the right; with `governor_map_walls` off the base turns into it.
#[test]
fn a_known_wall_the_partner_filter_hides_still_stops_the_base() {
    let map = pia_forcemodel::Map::from_toml_str(
        "[map]\nwidth_m = 8.0\nheight_m = 4.0\nwall_thickness_m = 0.04\nwalls = [[0.5, 1.65, 7.5, 1.65]]\n",
    )
    .unwrap();
    for map_walls in [true, false] {
        let mut p = Params::default();
        p.perception.map_fills_blind_sector = false;
        p.controller.governor_map_walls = map_walls;
        let footprint = p.controller.footprint_radius_m;
        let mut c = Controller::new(p, Some(map.clone()));
        let (mut pose, mut vel) = (Pose2::new(2.0, 2.0, 0.0), Command::default());
        let mut closest = f64::INFINITY;
        let mut misses = map.tiago_scan(&pose);
        misses.ranges.iter_mut().for_each(|r| *r = f32::INFINITY);
        for k in 0..60 {
            let inputs = Inputs {
                time_s: k as f64 * 0.1,
                pose,
                velocity: vel,
                goal: Vec2::new(7.0, 2.0),
                obstacles: ObstacleInput::Scans(vec![misses.clone()]),
                human: HumanInput::AtC(pose.vector_to_world(Vec2::new(8.0, -6.0))),
                // Tracked 1.2 m ahead and 0.25 m right: the bar runs along the wall.
                human_position: Some(pose.to_world(Vec2::new(1.2, -0.25))),
                ..Inputs::default()
            };
            let (cmd, _) = c.step(&inputs, 0.1);
            closest = closest.min(follow(cmd, &mut pose, &mut vel, &map));
        }
        if map_walls {
            assert!(closest > footprint, "the footprint reached the wall: {closest:.3} m, {pose:?}");
            assert!(c.counters().approach_limited > 0, "{closest} {pose:?}");
        } else {
            assert!(closest < footprint, "the scan hides the wall, so the base meets it: {closest:.3} m, {pose:?}");
        }
    }
}

/// The partner behind, the pull and the goal both backward: the governor stops the base
/// `partner_clearance_m` short of the person's body, not at it; with no clearance the
/// base backs up to the body as to a wall.
#[test]
fn backing_toward_the_partner_stops_short_of_their_body() {
    let map = pia_forcemodel::Map::from_toml_str("[map]\nwidth_m = 8.0\nheight_m = 4.0\n").unwrap();
    let partner = Vec2::new(0.9, 2.0);
    for clearance in [0.2, 0.0] {
        let mut p = Params::default();
        p.controller.partner_clearance_m = clearance;
        let footprint = p.controller.footprint_radius_m;
        let mut c = Controller::new(p, Some(map.clone()));
        let (mut pose, mut vel) = (Pose2::new(2.2, 2.0, 0.0), Command::default());
        let mut closest = f64::INFINITY;
        for k in 0..100 {
            let inputs = Inputs {
                time_s: k as f64 * 0.1,
                pose,
                velocity: vel,
                goal: Vec2::new(0.2, 2.0),
                obstacles: ObstacleInput::Scans(vec![map.tiago_scan(&pose)]),
                human: HumanInput::AtC(Vec2::new(-12.0, 0.0)),
                human_position: Some(partner),
                ..Inputs::default()
            };
            let (cmd, _) = c.step(&inputs, 0.1);
            follow(cmd, &mut pose, &mut vel, &map);
            // the gap between the footprint and the person's 0.22 m body
            closest = closest.min((pose.position() - partner).norm() - footprint - 0.22);
        }
        assert!(closest < 0.4, "the base backed toward the partner: {closest:.3} m");
        if clearance > 0.0 {
            // (the base's lag carries it a few centimetres into the stop margin)
            assert!(closest > clearance - 0.03, "{closest:.3} m from the partner's body, clearance {clearance}");
        } else {
            assert!(closest < 0.1, "without a clearance the body is a wall: {closest:.3} m");
        }
    }
}

/// `Params::paper_strict()` is the paper's pipeline bit for bit: the role of eq. 11 from
/// this step's force alone, the force read unfiltered, and the PD's command of eq. 20
/// before the limits, recomputed here from the step's own diagnostics.
#[test]
fn paper_strict_is_the_papers_controller_bit_for_bit() {
    use pia_forcemodel::{RobotRole, eq11_implicit_intention};
    let p = Params::paper_strict();
    let mut c = Controller::new(p.clone(), None);
    let mut prev_e: Option<Vec2> = None;
    let mut vel = Command::default();
    for k in 0..60 {
        let a = k as f64 * 0.7;
        let f = Vec2::new(6.0 * a.cos() + 1.0, 4.0 * (1.3 * a).sin());
        let pose = Pose2::new(0.02 * k as f64, 0.0, 0.05 * (0.3 * a).sin());
        let inputs = Inputs {
            time_s: k as f64 * 0.1,
            pose,
            velocity: vel,
            goal: Vec2::new(6.0, 1.0),
            human: HumanInput::AtC(f),
            ..Inputs::default()
        };
        let (cmd, d) = c.step(&inputs, 0.1);
        assert_eq!(d.human_force_read, d.human_force_c, "the force is read unfiltered");
        let f_goal = d.attractive;
        let i = eq11_implicit_intention(&d.human_force_c, &f_goal, &p.human, RobotRole::Collaborative, false);
        assert_eq!((d.role, d.i_im), (i.role, i.i_im), "tick {k}: eq. 11 from this step's force alone");
        let f_hat = pose.vector_to_body(d.task_force_norm) / p.environment.f_max_n;
        let e = -f_hat;
        let de = prev_e.map_or(Vec2::zeros(), |pe| (e - pe) / 0.1);
        prev_e = Some(e);
        let u = p.controller.kp * e + p.controller.kd * de;
        let raw = Command { linear: p.controller.linear_gain * u.x, angular: p.controller.angular_gain * u.y };
        assert_eq!(d.cmd_raw, raw, "tick {k}: the PD's command of eq. 20, unfiltered");
        assert_eq!(d.approach_limit_mps, None);
        vel = cmd;
    }
}
