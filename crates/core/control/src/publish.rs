//! A tick's outputs besides `/cmd_vel`, as the messages the node publishes: the
//! diagnostics (`/pia/diagnostics`), the environment force (`/pia/env_force`) and the
//! goal in force (`/pia/goal`). The simulator records exactly these, the live
//! controller puts them on the wire.

use pia_forcemodel::{Diagnostics, Effect, Map, Vec2};
use pia_msgs::{
    ControllerState, DIAGNOSTICS_SCHEMA_VERSION, Fallback, Header, OccupancyGrid, Point, Pose, PoseStamped, Quaternion,
    TickDiagnostics, Time, Vector3 as RosVector3, Velocity, Wrench, WrenchStamped,
};

/// The frame the node's world-frame outputs are in.
pub const MAP_FRAME: &str = "map";

fn xy(v: Vec2) -> [f64; 2] {
    [v.x, v.y]
}

fn stamp(t: f64) -> Time {
    Time::from_secs_f64(t.max(0.0)).unwrap_or_default()
}

/// The tick at `t` [s] as `/pia/diagnostics`: the controller's state when it ran
/// (`diagnostics`), the fallback taken and the person's hint in force. A tick the
/// node stopped before the force model ran has no state and a zero command.
pub fn tick_diagnostics(
    t: f64,
    diagnostics: Option<&Diagnostics>,
    fallback: Option<&Fallback>,
    hint: Option<Vec2>,
) -> TickDiagnostics {
    let state = diagnostics.map(|d| ControllerState {
        role: d.role,
        i_im: d.i_im,
        phi_deg: d.phi_deg,
        human_force_c: xy(d.human_force_c),
        env_force_norm: xy(d.env_force_norm),
        task_force_norm: xy(d.task_force_norm),
        waypoint: d.waypoint.map(xy),
        path: d.path.iter().map(|v| xy(*v)).collect(),
        plan: d.plan,
        yielded_route: d.yielded_route.clone(),
        configuration: d.configuration,
        intentions: d.intentions.iter().map(|a| a.button).collect(),
        stop: d.stop.clone(),
        approach_limit: d.approach_limit_mps,
        approach_point: d.approach_point.map(xy),
        partner_behind: d.partner_behind,
        virtual_obstacles: d
            .intentions
            .iter()
            .filter_map(|a| match &a.effect {
                Effect::VirtualObstacle { disk } => Some([disk.center.x, disk.center.y, disk.radius]),
                _ => None,
            })
            .collect(),
        subgoals: d
            .intentions
            .iter()
            .flat_map(|a| match &a.effect {
                Effect::Route { vias, .. } => vias.iter().map(|v| xy(*v)).collect(),
                _ => Vec::new(),
            })
            .collect(),
    });
    TickDiagnostics {
        schema: DIAGNOSTICS_SCHEMA_VERSION,
        t,
        cmd: diagnostics.map_or(Velocity::default(), |d| d.cmd_vel),
        fallback: fallback.cloned(),
        hint: hint.map(xy),
        state,
    }
}

/// The environment force of a tick's diagnostics as `/pia/env_force` (map frame, N).
pub fn env_force_msg(d: &Diagnostics, t: f64) -> WrenchStamped {
    let e = d.env_force_norm;
    WrenchStamped {
        header: Header::new(stamp(t), MAP_FRAME),
        wrench: Wrench { force: RosVector3::new(e.x, e.y, 0.0), torque: RosVector3::new(0.0, 0.0, 0.0) },
    }
}

/// The goal in force as `/pia/goal` (map frame, facing +x).
pub fn goal_pose(goal: Vec2, t: f64) -> PoseStamped {
    let mut g = PoseStamped { header: Header::new(stamp(t), MAP_FRAME), ..PoseStamped::default() };
    g.pose.position.x = goal.x;
    g.pose.position.y = goal.y;
    g.pose.orientation = Quaternion::from_yaw(0.0);
    g
}

/// The map as map_server would publish it (`nav_msgs/OccupancyGrid`, frame `map`):
/// the stage at `resolution` [m/cell] from its origin, a cell occupied (100) when its
/// centre is within half a cell of a solid, free (0) otherwise.
pub fn occupancy_grid(map: &Map, resolution: f64, t: f64) -> OccupancyGrid {
    let spec = map.spec();
    let r = if resolution.is_finite() && resolution > 0.0 { resolution } else { 0.05 };
    let (w, h) = ((spec.width_m / r).ceil().max(1.0) as usize, (spec.height_m / r).ceil().max(1.0) as usize);
    let [x0, y0] = spec.origin;
    let mut data = Vec::with_capacity(w * h);
    for j in 0..h {
        for i in 0..w {
            let c = Vec2::new(x0 + (i as f64 + 0.5) * r, y0 + (j as f64 + 0.5) * r);
            data.push(if map.distance_to_solid(&c) <= r / 2.0 { 100 } else { 0 });
        }
    }
    let mut g = OccupancyGrid { header: Header::new(stamp(t), MAP_FRAME), data, ..OccupancyGrid::default() };
    g.info.resolution = r as f32;
    (g.info.width, g.info.height) = (w as u32, h as u32);
    g.info.origin = Pose { position: Point::new(x0, y0, 0.0), orientation: Quaternion::from_yaw(0.0) };
    g
}
