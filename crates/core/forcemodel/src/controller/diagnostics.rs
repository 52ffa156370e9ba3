//! What a step reports (every intermediate quantity, so users can see why the robot moved) and the controller's running counts.

use super::*;

/// Every intermediate quantity of one step, so users can see why the robot moved.
/// Vectors are `[x, y]` in the world frame, SI units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Diagnostics {
    /// Step time [s].
    pub time_s: f64,
    /// The obstacle pipeline's counts (scans only).
    pub perception: Option<PerceptionStats>,
    /// Each obstacle's nearest point and raw repulsion (eq. 3).
    pub obstacles: Vec<ObstacleForce>,
    /// `Σ f_obs^norm` (eq. 18–19) [N].
    pub repulsive: Vec2,
    /// `f_goal` (eq. 4) [N].
    pub attractive: Vec2,
    /// `w_obs` (eq. 17).
    pub w_obs: f64,
    /// `F_E,C` (eq. 5) [N].
    pub env_force: Vec2,
    /// `F_E,C^norm` (eq. 7) [N].
    pub env_force_norm: Vec2,
    /// The human's force at C before saturation [N].
    pub human_force_raw: Vec2,
    /// `f_h,C` saturated (eq. 10) [N].
    pub human_force_c: Vec2,
    /// The human's force as the model reads it (role, eq. 11, 13–15): `human_force_c`
    /// through the `[partnership]` filter (equal to it with the paper's parameters) [N].
    pub human_force_read: Vec2,
    /// True while the partner walks behind the robot's axle and the lateral force is
    /// read as a trailer's (`partnership.behind_steering`).
    pub partner_behind: bool,
    /// `φ_h,C;goal` [deg], when defined.
    pub phi_deg: Option<f64>,
    /// `i_im` (eq. 11).
    pub i_im: f64,
    /// The human's role.
    pub role: Role,
    /// `w_H` used.
    pub w_h: f64,
    /// `F_H,C` (eq. 13) [N].
    pub human_contribution: Vec2,
    /// One task force per active explicit intention (eq. 14–15), or one for `none`.
    pub task_forces: Vec<TaskForce>,
    /// `F_Task,C` of the intentions in force (eq. 14) [N].
    pub task_force: Vec2,
    /// `F_Task,C^norm` (eq. 15) [N].
    pub task_force_norm: Vec2,
    /// `F_Task,C^norm` in the robot frame [N] (x forward, y left): the PD's input.
    pub task_force_robot: Vec2,
    /// The waypoint attracted to.
    pub waypoint: Option<Vec2>,
    /// The current plan's waypoints (world frame) [m]: the route the waypoint is on.
    pub path: Vec<Vec2>,
    /// Planner status.
    pub plan: PlanStatus,
    /// The decision's option the robot took after a lasting push against its route
    /// (`partnership.yield_route_after_s`), while it is followed.
    pub yielded_route: Option<String>,
    /// Remaining path length [m].
    pub remaining_m: Option<f64>,
    /// True if the planner ran this step.
    pub replanned: bool,
    /// The pair's configuration.
    pub configuration: Configuration,
    /// The explicit intentions in force.
    pub intentions: Vec<ActiveIntention>,
    /// Presses this step that had no effect.
    pub rejected_buttons: Vec<RejectedPress>,
    /// The PD output before limits.
    pub cmd_raw: Command,
    /// The command sent (after acceleration and velocity limits).
    pub cmd_vel: Command,
    /// True if a limit changed the command.
    pub limited: bool,
    /// The approach governor's speed limit this step [m/s] (`None`: nothing ahead or off).
    pub approach_limit_mps: Option<f64>,
    /// The point that sets that limit, world frame [m]: what the governor keeps clear of.
    pub approach_point: Option<Vec2>,
    /// Set when the step commanded a stop.
    pub stop: Option<StopReason>,
}

/// Running counts of what the controller did (each fallback counted).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Counters {
    /// Steps run.
    pub steps: u64,
    /// Steps refused for bad input.
    pub input_faults: u64,
    /// Steps stopped for an adversarial human.
    pub adversarial_stops: u64,
    /// Steps whose command was limited.
    pub limited: u64,
    /// A* runs.
    pub plans: u64,
    /// Presses rejected.
    pub rejected_buttons: u64,
    /// Steps whose linear command the approach governor lowered.
    pub approach_limited: u64,
    /// Of those, steps where it braked harder than `a_lin_max` (a point appeared in the
    /// base's path closer than a comfortable stop allows).
    pub approach_hard_brakes: u64,
    /// Routes yielded to a lasting push (`partnership.yield_route_after_s`).
    pub route_yields: u64,
    /// Steps where the governor, holding the base on its arc, turned it toward a clearer
    /// one (`controller.governor_steers`).
    pub approach_steered: u64,
}
