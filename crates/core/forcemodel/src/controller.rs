//! The whole PIA cycle as one pure step: perception → environment forces →
//! human intention → explicit intentions → situation awareness → PD → limits.

use nalgebra::Vector3;
pub use pia_msgs::StopReason;
/// A velocity command or measurement of a differential-drive base (the wire's [`pia_msgs::Velocity`]).
pub use pia_msgs::Velocity as Command;
use serde::Serialize;

use crate::environment::{EnvironmentForce, ObstacleForce, attraction_vector, eq3_obstacle_repulsion, eq5_environment_force};
use crate::error::InputError;
use crate::geometry::{Pose2, Vec2};
use crate::governor::{HELD_MPS, approach_limit_at, clearer_turn, partner_in_base, push_map_walls, push_partner_body};
use crate::human::{ImplicitIntention, Role, WrenchReading, eq10_human_force_at_c, saturate_human_force};
use crate::intention::{ActiveIntention, ButtonPress, Configuration, Effect, Intentions, PressContext, RejectedPress};
use crate::limits::LIMITS;
use crate::map::Map;
use crate::params::{Params, RobotRole};
use crate::partnership::{BehindSteering, ForceFilter, RoleTracker};
use crate::perception::{Obstacle, PartnerZone, Perception, PerceptionStats, Scan};
use crate::planner::{Disk, PlanOutcome, PlanRequest, PlanStatus, Planner};
use crate::situation::{Pd, TaskForce, eq14_task_force, eq15_normalised_task_force};
use crate::yielding::{Opposition, RouteYield};
mod diagnostics;
pub use diagnostics::{Counters, Diagnostics};
mod limits;
pub use limits::{validate, within_limits};

/// How the environment is perceived this step.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum ObstacleInput {
    /// Nothing perceived.
    #[default]
    None,
    /// Obstacles' nearest points, world frame [m] (already processed).
    Points(Vec<Vec2>),
    /// Raw scans, run through the perception pipeline (Sec. 4.2.1).
    Scans(Vec<Scan>),
}

/// The human's force this step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum HumanInput {
    /// No force sensor reading.
    #[default]
    None,
    /// The human's force at frame C, already in the world frame [N].
    AtC(Vec2),
    /// A wrist force/torque reading, sensor frame [N] (eq. 8–10 are applied).
    Wrench(Vector3<f64>),
}

/// Everything one control step reads.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Inputs {
    /// Time [s], monotonic (simulated or wall clock); intentions expire on it.
    pub time_s: f64,
    /// The robot's pose, world frame.
    pub pose: Pose2,
    /// The robot's measured velocity (odometry).
    pub velocity: Command,
    /// The task's goal, world frame [m].
    pub goal: Vec2,
    /// Obstacles.
    pub obstacles: ObstacleInput,
    /// The human's force.
    pub human: HumanInput,
    /// The human's position, world frame [m], if tracked (motion capture); else the configured offset.
    pub human_position: Option<Vec2>,
    /// Buttons pressed since the last step.
    pub buttons: Vec<ButtonPress>,
    /// Where a predictor expects the human to head (Sec. 5.3): conditions the planner's start.
    pub plan_hint: Option<Vec2>,
}

/// The PIA controller: owns its state (plan, intentions, PD memory, last command)
/// and buffers; `step` is a pure function of that state and the inputs.
#[derive(Debug, Clone)]
pub struct Controller {
    params: Params,
    map: Option<Map>,
    perception: Perception,
    planner: Planner,
    intentions: Intentions,
    pd: Pd,
    /// The last command sent; `None` before the first step (the measured velocity is the reference then).
    last_cmd: Option<Command>,
    prev_velocity: Option<Command>,
    adversarial_since: Option<f64>,
    /// The route yielded to a lasting push (`partnership.yield_route_after_s`).
    route_yield: RouteYield,
    force_filter: ForceFilter,
    roles: RoleTracker,
    counters: Counters,
    // scratch
    detected: Vec<Obstacle>,
    rep_dirs: Vec<(Vec2, f64, Vec2, bool)>,
    repulsion: Vec<Vec2>,
    virtuals: Vec<Disk>,
    vias: Vec<Vec2>,
    /// Perceived points (base frame) the approach governor checks this step.
    solid_points: Vec<Vec2>,
}

impl Controller {
    /// A controller for validated `params` on a known `map` (or none).
    pub fn new(params: Params, map: Option<Map>) -> Self {
        let perception = Perception::new(&params.perception, &params.environment);
        let planner = Planner::new(map.as_ref(), &params.planner);
        Self {
            params,
            map,
            perception,
            planner,
            intentions: Intentions::default(),
            pd: Pd::default(),
            last_cmd: None,
            prev_velocity: None,
            adversarial_since: None,
            route_yield: RouteYield::default(),
            force_filter: ForceFilter::default(),
            roles: RoleTracker::default(),
            counters: Counters::default(),
            detected: Vec::new(),
            rep_dirs: Vec::new(),
            repulsion: Vec::new(),
            virtuals: Vec::new(),
            vias: Vec::new(),
            solid_points: Vec::new(),
        }
    }

    /// The parameters in use.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Replaces the map (a robot's map arriving, or changing, while it runs): the
    /// planner starts over on it; the PD memory and the explicit intentions are kept.
    pub fn set_map(&mut self, map: Option<Map>) {
        let plans = self.planner.plans;
        self.planner = Planner::new(map.as_ref(), &self.params.planner);
        self.planner.plans = plans;
        self.map = map;
    }

    /// The map, if any.
    pub fn map(&self) -> Option<&Map> {
        self.map.as_ref()
    }

    /// The counters so far.
    pub fn counters(&self) -> Counters {
        Counters { plans: self.planner.plans, route_yields: self.route_yield.yields, ..self.counters }
    }

    /// The planner's current waypoints.
    pub fn waypoints(&self) -> &[Vec2] {
        self.planner.waypoints()
    }

    /// The last command sent (zero before the first step).
    pub fn last_command(&self) -> Command {
        self.last_cmd.unwrap_or_default()
    }

    /// One cycle of the PIA model. Never panics; bad input yields a stop with the
    /// reason in the diagnostics.
    ///
    /// Why it is long: it is the paper's cycle in the paper's order (eq. 3–20), each
    /// phase a commented block whose intermediates feed the next phase and the step's
    /// `Diagnostics`; perception and planning are methods of their own (`perceive`,
    /// `plan`).
    pub fn step(&mut self, inputs: &Inputs, dt: f64) -> (Command, Diagnostics) {
        self.counters.steps += 1;
        if let Err(e) = validate(inputs, dt) {
            self.counters.input_faults += 1;
            return self.stop_with(inputs.time_s, StopReason::InputFault { error: e.to_string() });
        }
        let p = &self.params;
        let t = inputs.time_s;
        let pos = inputs.pose.position();

        // Explicit intentions: expire, then apply this step's presses (eq. 12).
        self.intentions.expire(t);
        let point_ahead = self
            .planner
            .point_ahead(&pos, p.intentions.virtual_obstacle_ahead_m)
            .or_else(|| Some(inputs.pose.to_world(Vec2::new(p.intentions.virtual_obstacle_ahead_m, 0.0))));
        let map = self.map.as_ref();
        let route = |name: &str| map.and_then(|m| m.route_at(name, &pos));
        let ctx = PressContext { time_s: t, point_ahead, route: &route };
        let mut rejected = Vec::new();
        for b in &inputs.buttons {
            if let Err(r) = self.intentions.press(b, &ctx, &p.intentions) {
                rejected.push(r);
            }
        }
        self.counters.rejected_buttons += rejected.len() as u64;
        let configuration = self.intentions.configuration();
        let take_control = self.intentions.take_control();
        self.intentions.virtual_obstacles(&mut self.virtuals);
        // Where the partner is (tracked, or where the configuration puts them), base frame:
        // the perception's partner zone, the sweep limit and the governor all use it.
        let partner = partner_in_base(inputs, configuration, &p.perception.partner);

        let stats = self.perceive(inputs, partner);
        let (plan, explicit_route) = self.plan(inputs, configuration);
        let p = &self.params;

        // Environment forces (eq. 3–7, 16–19).
        let env_p = &p.environment;
        let f_goal = plan.waypoint.map_or(Vec2::zeros(), |wp| attraction_vector(&pos, &wp, plan.remaining_m, env_p));
        let w_att = if p.situation.robot_role == RobotRole::Follower { p.situation.w_att_follower } else { env_p.w_att };
        self.repulsion.clear();
        let mut obstacle_diag = Vec::with_capacity(self.rep_dirs.len());
        for (u, d, q, virt) in &self.rep_dirs {
            let f = u * eq3_obstacle_repulsion(*d, env_p);
            self.repulsion.push(f);
            obstacle_diag.push(ObstacleForce { point: [q.x, q.y], distance_m: *d, force: [f.x, f.y], is_virtual: *virt });
        }
        let env: EnvironmentForce = eq5_environment_force(&mut self.repulsion, f_goal, env_p.w_rep, w_att, env_p.f_max_n);

        // The human (eq. 8–11).
        let accel = match self.prev_velocity {
            Some(prev) => {
                Vec2::new((inputs.velocity.linear - prev.linear) / dt, inputs.velocity.linear * inputs.velocity.angular)
            }
            None => Vec2::zeros(),
        };
        self.prev_velocity = Some(inputs.velocity);
        let human_raw = match inputs.human {
            HumanInput::None => Vec2::zeros(),
            HumanInput::AtC(f) => f,
            HumanInput::Wrench(f) => inputs
                .pose
                .vector_to_world(eq10_human_force_at_c(&WrenchReading { force_sensor: f, robot_accel: accel }, &p.human)),
        };
        let f_h_c = saturate_human_force(human_raw, &p.human);
        let q = &p.partnership;
        let f_h = self.force_filter.step(f_h_c, q.force_filter_s, dt);
        let implicit: ImplicitIntention =
            self.roles.update(&f_h, &f_goal, &p.human, q, p.situation.robot_role, take_control, t, dt);
        if let Some(map) = &self.map {
            let o = Opposition {
                time_s: t,
                role: implicit.role,
                force: f_h,
                position: pos,
                waypoint: plan.waypoint,
                explicit_route,
                map,
            };
            self.route_yield.observe(&o, q.yield_route_after_s, q.yield_radius_m);
        }

        // Situation awareness (eq. 13–15).
        let s = &p.situation;
        let w_h = if take_control { s.w_h_take_control } else { s.w_h };
        let task = eq14_task_force(&env.normalised, &f_h, implicit.i_im, s.w_e, w_h);
        let task_norm = eq15_normalised_task_force(&task, s.w_e, w_h);
        let task_forces = self.task_forces(&f_goal, w_att, &f_h, &implicit, task, task_norm);

        // The PD (eq. 20) on the robot-frame, f_max-normalised task force.
        let c = &p.controller;
        let mut task_robot = inputs.pose.vector_to_body(task_norm);
        // A partner behind the axle: their lateral force does not turn the robot (a trailer's hitch).
        // A partner behind: the configuration says so (the "change configuration" button).
        // A tracked partner who drifts behind for a moment is not taken for one: the
        // mapping would flip under their force.
        let behind = q.behind_steering != BehindSteering::Paper && configuration == Configuration::HumanBehind;
        if behind {
            let human_body = inputs.pose.vector_to_body(f_h * (w_h * (1.0 + implicit.i_im) / (s.w_e + w_h)));
            let keep = if q.behind_steering == BehindSteering::Torque { -1.0 } else { 0.0 };
            task_robot.y += (keep - 1.0) * human_body.y;
        }
        let f_hat = task_robot / env_p.f_max_n;
        let u = self.pd.step(&f_hat, c.kp, c.kd, dt);
        let pd_cmd = Command { linear: c.linear_gain * u.x, angular: c.angular_gain * u.y };
        // The admittance's virtual mass: the command follows the PD's with a first-order lag.
        let raw = match (self.last_cmd, pd_cmd.linear.is_finite() && pd_cmd.angular.is_finite()) {
            (Some(last), true) => {
                // Without a lag the PD's command itself, bit for bit (the paper's controller).
                let follow =
                    |from: f64, to: f64, tau: f64| if tau > 0.0 { from + (to - from) * (1.0 - (-dt / tau).exp()) } else { to };
                Command {
                    linear: follow(last.linear, pd_cmd.linear, q.linear_admittance_s),
                    angular: follow(last.angular, pd_cmd.angular, q.angular_admittance_s),
                }
            }
            _ => pd_cmd,
        };

        // Stop on a persistent adversarial role, where configured.
        let mut stop = None;
        if implicit.role == Role::Adversarial {
            let since = *self.adversarial_since.get_or_insert(t);
            if c.stop_on_adversarial && t - since >= c.adversarial_stop_s {
                stop = Some(StopReason::Adversarial { for_s: t - since });
            }
        } else {
            self.adversarial_since = None;
        }
        let mut approach_limit_mps = None;
        let mut approach_point = None;
        let (cmd, limited) = if stop.is_some() {
            self.counters.adversarial_stops += 1;
            self.pd.reset();
            (Command::default(), true)
        } else {
            let (mut cmd, mut limited) = self.limit(raw, inputs.velocity, dt);
            // The command the base is following (the first step: its measured velocity).
            let reference = self.last_cmd.unwrap_or(inputs.velocity);
            // The turn carries the partner round on an arc they must walk.
            if q.partner_sweep_mps > 0.0 {
                let w_max = q.partner_sweep_mps / partner.norm().max(0.5);
                if cmd.angular.abs() > w_max {
                    cmd.angular = w_max.copysign(cmd.angular);
                    limited = true;
                }
            }
            if c.approach_governor {
                // The partner is not in the map's blind-sector fill, nor always in the
                // LiDAR's view (behind the robot): their body, where it is tracked or
                // where the configuration puts it, is kept clear of too.
                push_partner_body(partner, c.partner_clearance_m.max(0.0), &mut self.solid_points);
                if c.governor_map_walls
                    && let Some(map) = &self.map
                {
                    push_map_walls(map, &inputs.pose, c, dt, &mut self.solid_points);
                }
                let mut v_limit = approach_limit_at(&self.solid_points, cmd, c, dt);
                // Held on this arc: turn toward the side whose arc is clearer.
                if c.governor_steers
                    && v_limit.is_some_and(|(v, _)| v < HELD_MPS && cmd.linear.abs() > v)
                    && let Some(w) = clearer_turn(&self.solid_points, cmd, c, dt, reference.angular, partner.norm())
                {
                    cmd.angular = w;
                    limited = true;
                    self.counters.approach_steered += 1;
                    v_limit = approach_limit_at(&self.solid_points, cmd, c, dt);
                }
                if let Some((v_max, at)) = v_limit {
                    approach_limit_mps = Some(v_max);
                    approach_point = Some(inputs.pose.to_world(at));
                    if cmd.linear.abs() > v_max {
                        cmd.linear = v_max.copysign(cmd.linear);
                        limited = true;
                        self.counters.approach_limited += 1;
                        if (reference.linear - cmd.linear).abs() > c.a_lin_max * dt + 1e-9 {
                            self.counters.approach_hard_brakes += 1;
                        }
                    }
                }
            }
            (cmd, limited)
        };
        if limited {
            self.counters.limited += 1;
        }
        self.last_cmd = Some(cmd);
        let diag = Diagnostics {
            time_s: t,
            perception: stats,
            obstacles: obstacle_diag,
            repulsive: env.repulsive,
            attractive: env.attractive,
            w_obs: env.w_obs,
            env_force: env.total,
            env_force_norm: env.normalised,
            human_force_raw: human_raw,
            human_force_c: f_h_c,
            human_force_read: f_h,
            partner_behind: behind,
            phi_deg: implicit.phi.map(f64::to_degrees),
            i_im: implicit.i_im,
            role: implicit.role,
            w_h,
            human_contribution: f_h * (1.0 + implicit.i_im),
            task_forces,
            task_force: task,
            task_force_norm: task_norm,
            task_force_robot: task_robot,
            waypoint: plan.waypoint,
            path: self.planner.waypoints().to_vec(),
            plan: plan.status,
            yielded_route: self.route_yield.route_name().map(str::to_string),
            remaining_m: plan.remaining_m.is_finite().then_some(plan.remaining_m),
            replanned: plan.replanned,
            configuration,
            intentions: self.intentions.active().to_vec(),
            rejected_buttons: rejected,
            cmd_raw: raw,
            cmd_vel: cmd,
            limited,
            approach_limit_mps,
            approach_point,
            stop,
        };
        (cmd, diag)
    }

    /// The planner's step: the route vias (the predictor's hint first, quantised to
    /// 0.25 m so it does not re-plan every tick; then an explicit route's, else a yielded
    /// one's) and the clearance of the configuration, to the next waypoint; and whether
    /// an explicit route is being followed.
    fn plan(&mut self, inputs: &Inputs, configuration: Configuration) -> (PlanOutcome, bool) {
        let (p, pos, t) = (&self.params, inputs.pose.position(), inputs.time_s);
        self.vias.clear();
        if let Some(h) = inputs.plan_hint {
            let q = Vec2::new((h.x / 0.25).round() * 0.25, (h.y / 0.25).round() * 0.25);
            if (q - pos).norm() > p.planner.via_reached_m {
                self.vias.push(q);
            }
        }
        let route_vias = self.intentions.route_vias(&pos, p.planner.via_reached_m);
        let explicit_route = !route_vias.is_empty();
        self.vias.extend_from_slice(route_vias);
        if explicit_route {
            self.route_yield.clear();
        } else {
            self.vias.extend_from_slice(self.route_yield.vias(&pos, &inputs.goal, p.planner.via_reached_m));
        }
        let clearance = match configuration {
            Configuration::SideBySide => p.planner.clearance_side_by_side_m,
            Configuration::HumanBehind => p.planner.clearance_behind_m,
        };
        let plan = self.planner.update(&PlanRequest {
            position: pos,
            goal: inputs.goal,
            vias: &self.vias,
            clearance_m: clearance,
            virtual_obstacles: &self.virtuals,
            time_s: t,
        });
        (plan, explicit_route)
    }

    /// Perception (Sec. 4.2.1): the direction, distance and point of every obstacle
    /// (`rep_dirs`: sensed or given, and each virtual obstacle's nearest border), the
    /// solid points the governor keeps clear of, and the scans' statistics when the
    /// obstacles are scans (the known map filling the LiDARs' blind sector where set).
    fn perceive(&mut self, inputs: &Inputs, partner: Vec2) -> Option<PerceptionStats> {
        let (p, pos) = (&self.params, inputs.pose.position());
        let d_max = p.environment.d_max_m;
        self.rep_dirs.clear();
        let mut stats = None;
        self.solid_points.clear();
        match &inputs.obstacles {
            ObstacleInput::None => {}
            ObstacleInput::Points(points) => {
                for q in points {
                    self.solid_points.push(inputs.pose.vector_to_body(q - pos));
                    let r = pos - q;
                    let d = r.norm();
                    if d <= d_max {
                        self.rep_dirs.push((r.try_normalize(1e-9).unwrap_or_else(Vec2::zeros), d, *q, false));
                    }
                }
            }
            ObstacleInput::Scans(scans) => {
                let pp = &p.perception.partner;
                let zone = PartnerZone {
                    human: partner,
                    grasp: Vec2::from(pp.grasp_point_m),
                    human_radius: pp.human_radius_m,
                    bar_margin: pp.bar_margin_m,
                    grasp_behind: pp.arm_self_filter.then(|| Vec2::from(pp.grasp_behind_m)),
                };
                let blind = match (&self.map, p.perception.map_fills_blind_sector) {
                    (Some(map), true) => blind_sector_scan(map, &inputs.pose, scans, d_max),
                    _ => None,
                };
                stats = Some(match blind {
                    Some(b) => {
                        let mut all = scans.clone();
                        all.push(b);
                        self.perception.process(&all, Some(&zone), &mut self.detected)
                    }
                    None => self.perception.process(scans, Some(&zone), &mut self.detected),
                });
                self.solid_points.extend_from_slice(self.perception.guard_points());
                for o in &self.detected {
                    let q = inputs.pose.to_world(Vec2::from(o.nearest));
                    let r = pos - q;
                    self.rep_dirs.push((r.try_normalize(1e-9).unwrap_or_else(Vec2::zeros), o.distance_m, q, false));
                }
            }
        }
        // Virtual obstacles repel from their nearest border.
        for d in &self.virtuals {
            let r = pos - d.center;
            let u = r.try_normalize(1e-9).unwrap_or_else(|| inputs.pose.vector_to_world(Vec2::new(-1.0, 0.0)));
            let dist = (r.norm() - d.radius).max(0.0);
            if dist <= d_max {
                self.rep_dirs.push((u, dist, d.center + u * d.radius, true));
            }
        }
        stats
    }

    /// One task force per active explicit intention (eq. 14–15): each with the
    /// environment modified by that intention alone; `none` when there is none.
    fn task_forces(
        &self,
        f_goal: &Vec2,
        w_att: f64,
        f_h: &Vec2,
        implicit: &ImplicitIntention,
        task: Vec2,
        task_norm: Vec2,
    ) -> Vec<TaskForce> {
        let active = self.intentions.active();
        let s = &self.params.situation;
        let env_p = &self.params.environment;
        if active.len() <= 1 {
            let name = active.first().map_or("none", |a| a.button.as_str());
            return vec![TaskForce {
                intention: name.into(),
                task_force: [task.x, task.y],
                task_force_norm: [task_norm.x, task_norm.y],
            }];
        }
        active
            .iter()
            .map(|a| {
                // Real obstacles plus only this intention's virtual obstacle.
                let mut rep: Vec<Vec2> = Vec::with_capacity(self.rep_dirs.len());
                for (u, d, q, virt) in &self.rep_dirs {
                    let mine = match a.effect {
                        Effect::VirtualObstacle { disk } => (disk.center + u * disk.radius - q).norm() < 1e-9,
                        _ => false,
                    };
                    if !virt || mine {
                        rep.push(u * eq3_obstacle_repulsion(*d, env_p));
                    }
                }
                let e = eq5_environment_force(&mut rep, *f_goal, env_p.w_rep, w_att, env_p.f_max_n);
                let w_h = if a.effect == Effect::TakeControl { s.w_h_take_control } else { s.w_h };
                let tf = eq14_task_force(&e.normalised, f_h, implicit.i_im, s.w_e, w_h);
                let tn = eq15_normalised_task_force(&tf, s.w_e, w_h);
                TaskForce { intention: a.button.as_str().into(), task_force: [tf.x, tf.y], task_force_norm: [tn.x, tn.y] }
            })
            .collect()
    }

    /// Acceleration limits against the last command (on the first step, the measured
    /// velocity), then velocity limits. Always within `[-v_lin_back_max, v_lin_max]`
    /// and `±v_ang_max`.
    fn limit(&self, raw: Command, measured: Command, dt: f64) -> (Command, bool) {
        let c = &self.params.controller;
        let (mut lin, mut ang) = (raw.linear, raw.angular);
        if !lin.is_finite() || !ang.is_finite() {
            return (Command::default(), true);
        }
        let dl = c.a_lin_max * dt;
        let da = c.a_ang_max * dt;
        let reference = self.last_cmd.unwrap_or(measured);
        lin = lin.clamp(reference.linear - dl, reference.linear + dl);
        ang = ang.clamp(reference.angular - da, reference.angular + da);
        lin = lin.clamp(-c.v_lin_back_max, c.v_lin_max);
        ang = ang.clamp(-c.v_ang_max, c.v_ang_max);
        let cmd = Command { linear: lin, angular: ang };
        (cmd, cmd != raw)
    }

    fn stop_with(&mut self, t: f64, reason: StopReason) -> (Command, Diagnostics) {
        self.pd.reset();
        self.force_filter.reset();
        self.roles.reset();
        self.last_cmd = Some(Command::default());
        let z = Vec2::zeros();
        let diag = Diagnostics {
            time_s: if t.is_finite() { t } else { 0.0 },
            perception: None,
            obstacles: Vec::new(),
            repulsive: z,
            attractive: z,
            w_obs: 1.0,
            env_force: z,
            env_force_norm: z,
            human_force_raw: z,
            human_force_c: z,
            human_force_read: z,
            partner_behind: false,
            phi_deg: None,
            i_im: 0.0,
            role: Role::Neutral,
            w_h: self.params.situation.w_h,
            human_contribution: z,
            task_forces: Vec::new(),
            task_force: z,
            task_force_norm: z,
            task_force_robot: z,
            waypoint: None,
            path: Vec::new(),
            plan: PlanStatus::NoRoute,
            yielded_route: None,
            remaining_m: None,
            replanned: false,
            configuration: self.intentions.configuration(),
            intentions: self.intentions.active().to_vec(),
            rejected_buttons: Vec::new(),
            cmd_raw: Command::default(),
            cmd_vel: Command::default(),
            limited: true,
            approach_limit_mps: None,
            approach_point: None,
            stop: Some(reason),
        };
        (Command::default(), diag)
    }
}

/// A virtual scan of the known map over the angles no LiDAR covers (1° beams),
/// mounted at the base origin; `None` when the scans cover the full circle.
fn blind_sector_scan(map: &Map, pose: &Pose2, scans: &[Scan], range: f64) -> Option<Scan> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in scans {
        if s.ranges.is_empty() {
            continue;
        }
        let a0 = s.mount.yaw + s.angle_min;
        let a1 = a0 + s.angle_increment * (s.ranges.len() - 1) as f64;
        lo = lo.min(a0.min(a1));
        hi = hi.max(a0.max(a1));
    }
    let tau = std::f64::consts::TAU;
    let (start, span) = if lo.is_finite() { (hi, tau - (hi - lo)) } else { (0.0, tau) };
    let step = 1f64.to_radians();
    if span <= step {
        return None;
    }
    let beams = (span / step).floor() as usize;
    let from = Pose2::new(pose.x, pose.y, pose.yaw);
    Some(Scan {
        angle_min: start + step,
        angle_increment: step,
        range_min: 0.0,
        range_max: range,
        ranges: map.scan(&from, start + step, step, beams, range),
        mount: Pose2::default(),
    })
}
