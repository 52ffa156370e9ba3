//! The robot's own view as Foxglove scene entities (`foxglove.SceneUpdate`, map frame):
//! pure functions from what one tick knew to the entities that show it.
//!
//! Forces are drawn as arrows from the robot's centre, [`METRES_PER_NEWTON`] long per
//! newton; each force entity carries its value in newtons as metadata (`fx_n`, `fy_n`),
//! so a client can read the number without measuring the arrow.

use foxglove::messages::{
    ArrowPrimitive, Color, CylinderPrimitive, KeyValuePair, LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneUpdate,
    SpherePrimitive, TextPrimitive, Timestamp, Vector3, line_primitive,
};
use pia_msgs::{ForcePrediction, TickDiagnostics};

/// The frame every entity is in.
pub const FRAME: &str = "map";
/// Arrow length per newton of force [m/N]: 20 N is a metre.
pub const METRES_PER_NEWTON: f64 = 0.05;
/// The squared Mahalanobis radius of a 2-D Gaussian's 90 % region (χ²₂ at 0.9).
pub const CHI2_2_90: f64 = 4.605_170_185_988_091;
/// The TIAGo base's radius [m] (the robot's body in the scene).
const ROBOT_RADIUS_M: f64 = 0.27;
/// A person's body radius in the scene [m].
const HUMAN_RADIUS_M: f64 = 0.25;

/// A planar pose in the map frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Planar {
    /// x [m].
    pub x: f64,
    /// y [m].
    pub y: f64,
    /// Heading [rad].
    pub yaw: f64,
}

/// What the scene of one tick is drawn from.
#[derive(Debug, Clone, Default)]
pub struct SceneInput<'a> {
    /// The tick (its time stamps the entities).
    pub tick: Option<&'a TickDiagnostics>,
    /// The time stamping the entities when there is no tick [s] (a recording without
    /// the controller's diagnostics: the robot's own odometry's stamp).
    pub stamp_s: Option<f64>,
    /// The robot's pose (motion capture, or odometry where the odometry frame is the map's).
    pub robot: Option<Planar>,
    /// The person's pose, where the robot can sense it.
    pub human: Option<Planar>,
    /// The newest prediction (force at frame C, the robot's frame).
    pub prediction: Option<&'a ForcePrediction>,
    /// The goal in force.
    pub goal: Option<[f64; 2]>,
    /// The map's decision points.
    pub decisions: &'a [[f64; 2]],
}

fn stamp(t: f64) -> Timestamp {
    let t = if t.is_finite() { t.clamp(0.0, f64::from(u32::MAX)) } else { 0.0 };
    let sec = t.floor();
    Timestamp::new(sec as u32, ((t - sec) * 1e9).round().min(999_999_999.0) as u32)
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

fn yaw_quat(yaw: f64) -> Option<Quaternion> {
    let q = pia_msgs::Quaternion::from_yaw(yaw);
    Some(Quaternion { x: q.x, y: q.y, z: q.z, w: q.w })
}

fn at(x: f64, y: f64, z: f64, yaw: f64) -> Option<Pose> {
    Some(Pose { position: Some(Vector3 { x, y, z }), orientation: yaw_quat(yaw) })
}

fn kv(key: &str, value: f64) -> KeyValuePair {
    KeyValuePair { key: key.into(), value: format!("{value}") }
}

fn entity(id: &str, t: f64) -> SceneEntity {
    SceneEntity { timestamp: Some(stamp(t)), frame_id: FRAME.into(), id: id.into(), ..SceneEntity::default() }
}

/// A force `f` [N] drawn from `from` as an arrow, with its value as metadata.
pub fn force_arrow(id: &str, t: f64, from: [f64; 2], f: [f64; 2], rgb: (f64, f64, f64)) -> SceneEntity {
    let mut e = entity(id, t);
    e.metadata = vec![kv("fx_n", f[0]), kv("fy_n", f[1])];
    let length = f[0].hypot(f[1]) * METRES_PER_NEWTON;
    if length.is_finite() && length > 1e-6 {
        let head = (0.25 * length).min(0.15);
        e.arrows.push(ArrowPrimitive {
            pose: at(from[0], from[1], 0.5, f[1].atan2(f[0])),
            shaft_length: length - head,
            shaft_diameter: 0.03,
            head_length: head,
            head_diameter: 0.08,
            color: color(rgb.0, rgb.1, rgb.2, 0.9),
        });
    }
    e
}

fn disc(id: &str, t: f64, p: Planar, radius: f64, height: f64, rgb: (f64, f64, f64)) -> SceneEntity {
    let mut e = entity(id, t);
    e.cylinders.push(CylinderPrimitive {
        pose: at(p.x, p.y, height / 2.0, p.yaw),
        size: Some(Vector3 { x: 2.0 * radius, y: 2.0 * radius, z: height }),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: color(rgb.0, rgb.1, rgb.2, 0.6),
    });
    e
}

fn sphere(e: &mut SceneEntity, p: [f64; 2], d: f64, rgb: (f64, f64, f64)) {
    e.spheres.push(SpherePrimitive {
        pose: at(p[0], p[1], 0.1, 0.0),
        size: Some(Vector3 { x: d, y: d, z: d }),
        color: color(rgb.0, rgb.1, rgb.2, 0.8),
    });
}

fn line(kind: line_primitive::Type, points: Vec<Point3>, thickness: f64, rgb: (f64, f64, f64, f64)) -> LinePrimitive {
    LinePrimitive {
        r#type: kind as i32,
        pose: at(0.0, 0.0, 0.0, 0.0),
        thickness,
        scale_invariant: false,
        points,
        color: color(rgb.0, rgb.1, rgb.2, rgb.3),
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

/// The predicted next second of force as the path of its arrow's tip from the robot,
/// each step's 90 % region as an ellipse around its tip (from the step's covariance;
/// none where the model gives none). The prediction is in the robot's frame: it is
/// turned by the robot's heading.
pub fn prediction_entity(t: f64, robot: Planar, p: &ForcePrediction) -> SceneEntity {
    let mut e = entity("prediction", t);
    let (c, s) = (robot.yaw.cos(), robot.yaw.sin());
    let world = |fx: f64, fy: f64| (c * fx - s * fy, s * fx + c * fy);
    let mut tips = vec![Point3 { x: robot.x, y: robot.y, z: 0.5 }];
    for (k, (&fx, &fy)) in p.force_x.iter().zip(&p.force_y).enumerate() {
        let (wx, wy) = world(f64::from(fx), f64::from(fy));
        if !(wx.is_finite() && wy.is_finite()) {
            continue;
        }
        let tip = (robot.x + wx * METRES_PER_NEWTON, robot.y + wy * METRES_PER_NEWTON);
        tips.push(Point3 { x: tip.0, y: tip.1, z: 0.5 });
        let cov = |v: &[f32]| v.get(k).map(|&x| f64::from(x));
        if let (Some(xx), Some(xy), Some(yy)) = (cov(&p.covariance_xx), cov(&p.covariance_xy), cov(&p.covariance_yy)) {
            // The covariance in the map frame: R Σ Rᵀ; its eigen-axes give the ellipse.
            let (a, b, d) = (
                c * c * xx - 2.0 * c * s * xy + s * s * yy,
                c * s * (xx - yy) + (c * c - s * s) * xy,
                s * s * xx + 2.0 * c * s * xy + c * c * yy,
            );
            let mean = (a + d) / 2.0;
            let spread = (((a - d) / 2.0).powi(2) + b * b).sqrt();
            let (l1, l2) = ((mean + spread).max(0.0), (mean - spread).max(0.0));
            let angle = 0.5 * (2.0 * b).atan2(a - d);
            let (r1, r2) = ((l1 * CHI2_2_90).sqrt() * METRES_PER_NEWTON, (l2 * CHI2_2_90).sqrt() * METRES_PER_NEWTON);
            if r1.is_finite() && r2.is_finite() && r1 > 0.0 {
                let ring = (0..16)
                    .map(|i| {
                        let th = f64::from(i) / 16.0 * std::f64::consts::TAU;
                        let (u, v) = (r1 * th.cos(), r2 * th.sin());
                        Point3 {
                            x: tip.0 + angle.cos() * u - angle.sin() * v,
                            y: tip.1 + angle.sin() * u + angle.cos() * v,
                            z: 0.5,
                        }
                    })
                    .collect();
                e.lines.push(line(line_primitive::Type::LineLoop, ring, 0.01, (0.6, 0.3, 0.9, 0.5)));
            }
        }
    }
    e.lines.insert(0, line(line_primitive::Type::LineStrip, tips, 0.03, (0.6, 0.3, 0.9, 0.9)));
    e.metadata = vec![KeyValuePair { key: "model".into(), value: p.model_id.clone() }];
    e
}

/// The whole scene of one tick.
pub fn scene(input: &SceneInput<'_>) -> SceneUpdate {
    let t = input.tick.map(|d| d.t).or(input.stamp_s).unwrap_or(0.0);
    let mut entities = Vec::new();
    if let Some(r) = input.robot {
        entities.push(disc("robot", t, r, ROBOT_RADIUS_M, 1.0, (0.85, 0.85, 0.9)));
        if let Some(s) = input.tick.and_then(|d| d.state.as_ref()) {
            let from = [r.x, r.y];
            entities.push(force_arrow("human_force", t, from, s.human_force_c, (0.1, 0.6, 1.0)));
            entities.push(force_arrow("env_force", t, from, s.env_force_norm, (1.0, 0.5, 0.1)));
            entities.push(force_arrow("task_force", t, from, s.task_force_norm, (0.2, 0.8, 0.3)));
            let mut w = entity("waypoint", t);
            if let Some(p) = s.waypoint {
                sphere(&mut w, p, 0.15, (0.2, 0.8, 0.3));
                let pts = vec![Point3 { x: r.x, y: r.y, z: 0.05 }, Point3 { x: p[0], y: p[1], z: 0.05 }];
                w.lines.push(line(line_primitive::Type::LineStrip, pts, 0.02, (0.2, 0.8, 0.3, 0.6)));
            }
            // The planner's whole route, thinner, from the robot on.
            if !s.path.is_empty() {
                let pts = std::iter::once([r.x, r.y]).chain(s.path.iter().copied()).map(|p| Point3 { x: p[0], y: p[1], z: 0.04 });
                w.lines.push(line(line_primitive::Type::LineStrip, pts.collect(), 0.01, (0.2, 0.8, 0.3, 0.35)));
            }
            if let Some(p) = s.approach_point {
                sphere(&mut w, p, 0.1, (1.0, 0.1, 0.1));
            }
            entities.push(w);
            // What the buttons put in force: virtual obstacles and a chosen route's vias.
            let mut buttons = entity("button_effects", t);
            for &[x, y, r] in &s.virtual_obstacles {
                let mut d = disc("", t, Planar { x, y, yaw: 0.0 }, r, 0.5, (1.0, 0.2, 0.2));
                buttons.cylinders.append(&mut d.cylinders);
            }
            for g in &s.subgoals {
                sphere(&mut buttons, *g, 0.15, (0.3, 0.5, 1.0));
            }
            if !s.subgoals.is_empty() {
                let pts = std::iter::once([r.x, r.y])
                    .chain(s.subgoals.iter().copied())
                    .map(|p| Point3 { x: p[0], y: p[1], z: 0.05 })
                    .collect();
                buttons.lines.push(line(line_primitive::Type::LineStrip, pts, 0.02, (0.3, 0.5, 1.0, 0.7)));
            }
            entities.push(buttons);
            let mut label = entity("state", t);
            let intentions: Vec<&str> = s.intentions.iter().map(|b| b.as_str()).collect();
            let fallback = input.tick.and_then(|d| d.fallback.as_ref()).map(|_| " · fallback").unwrap_or("");
            label.texts.push(TextPrimitive {
                pose: at(r.x, r.y, 1.4, 0.0),
                billboard: true,
                font_size: 14.0,
                scale_invariant: true,
                color: color(1.0, 1.0, 1.0, 1.0),
                text: format!(
                    "{} · {:?}{}{}",
                    s.role.as_str(),
                    s.configuration,
                    if intentions.is_empty() { String::new() } else { format!(" · {}", intentions.join(", ")) },
                    fallback
                ),
            });
            entities.push(label);
        }
        if let Some(p) = input.prediction {
            entities.push(prediction_entity(t, r, p));
        }
    }
    if let Some(h) = input.human {
        entities.push(disc("human", t, h, HUMAN_RADIUS_M, 1.7, (1.0, 0.8, 0.5)));
    }
    let mut marks = entity("goal_and_decisions", t);
    if let Some(g) = input.goal {
        sphere(&mut marks, g, 0.3, (1.0, 0.85, 0.0));
    }
    for d in input.decisions {
        sphere(&mut marks, *d, 0.2, (0.7, 0.7, 0.7));
    }
    entities.push(marks);
    SceneUpdate { deletions: Vec::new(), entities }
}
