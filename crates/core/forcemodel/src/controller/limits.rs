//! The inputs' checks (finite, within the plausibility limits, bounded counts) and the command's safety limits, one place for every code path.

use super::*;

pub(super) fn check(field: &str, v: f64) -> Result<(), InputError> {
    if v.is_finite() { Ok(()) } else { Err(InputError::NotFinite { field: field.into(), value: v.to_string() }) }
}

/// Finite and within `±limit` ([`LIMITS`]).
pub(super) fn bounded(field: &str, v: f64, limit: f64, unit: &str) -> Result<(), InputError> {
    check(field, v)?;
    if v.abs() > limit {
        return Err(InputError::OutOfRange { field: field.into(), reason: format!("{v} {unit} is beyond ±{limit} {unit}") });
    }
    Ok(())
}

pub(super) fn coordinate(field: &str, v: f64) -> Result<(), InputError> {
    bounded(field, v, LIMITS.coordinate_m, "m")
}

pub(super) fn force(field: &str, v: f64) -> Result<(), InputError> {
    bounded(field, v, LIMITS.force_n, "N")
}

pub(super) fn count(field: &str, n: usize, limit: usize, what: &str) -> Result<(), InputError> {
    if n > limit {
        return Err(InputError::OutOfRange { field: field.into(), reason: format!("{n} {what}, at most {limit}") });
    }
    Ok(())
}

/// Checks that every number a step uses is finite and plausible ([`LIMITS`]).
pub fn validate(inputs: &Inputs, dt: f64) -> Result<(), InputError> {
    check("dt", dt)?;
    if dt <= 0.0 || dt > 1.0 {
        return Err(InputError::OutOfRange { field: "dt".into(), reason: format!("{dt} s is not in (0, 1]") });
    }
    check("time_s", inputs.time_s)?;
    coordinate("robot.x", inputs.pose.x)?;
    coordinate("robot.y", inputs.pose.y)?;
    bounded("robot.yaw", inputs.pose.yaw, 1.0e6, "rad")?;
    bounded("robot.linear", inputs.velocity.linear, LIMITS.linear_mps, "m/s")?;
    bounded("robot.angular", inputs.velocity.angular, LIMITS.angular_rps, "rad/s")?;
    coordinate("goal.x", inputs.goal.x)?;
    coordinate("goal.y", inputs.goal.y)?;
    match &inputs.obstacles {
        ObstacleInput::None => {}
        ObstacleInput::Points(pts) => {
            count("obstacles", pts.len(), LIMITS.obstacle_points, "points")?;
            for (i, q) in pts.iter().enumerate() {
                coordinate(&format!("obstacles[{i}].x"), q.x)?;
                coordinate(&format!("obstacles[{i}].y"), q.y)?;
            }
        }
        ObstacleInput::Scans(scans) => {
            count("scan", scans.len(), 16, "scans")?;
            for (i, s) in scans.iter().enumerate() {
                check(&format!("scan[{i}].angle_min"), s.angle_min)?;
                check(&format!("scan[{i}].angle_increment"), s.angle_increment)?;
                check(&format!("scan[{i}].range_min"), s.range_min)?;
                bounded(&format!("scan[{i}].range_max"), s.range_max, LIMITS.range_m, "m")?;
                coordinate(&format!("scan[{i}].mount.x"), s.mount.x)?;
                coordinate(&format!("scan[{i}].mount.y"), s.mount.y)?;
                check(&format!("scan[{i}].mount.yaw"), s.mount.yaw)?;
                if s.range_min < 0.0 || s.range_max < s.range_min {
                    return Err(InputError::OutOfRange {
                        field: format!("scan[{i}].range_min/range_max"),
                        reason: "need 0 <= range_min <= range_max".into(),
                    });
                }
                count(&format!("scan[{i}].ranges"), s.ranges.len(), LIMITS.beams, "beams")?;
            }
        }
    }
    match inputs.human {
        HumanInput::None => {}
        HumanInput::AtC(f) => {
            force("human_force[0]", f.x)?;
            force("human_force[1]", f.y)?;
        }
        HumanInput::Wrench(f) => {
            force("wrench.force.x", f.x)?;
            force("wrench.force.y", f.y)?;
            force("wrench.force.z", f.z)?;
        }
    }
    if let Some(h) = inputs.human_position {
        coordinate("human.x", h.x)?;
        coordinate("human.y", h.y)?;
    }
    if let Some(h) = inputs.plan_hint {
        coordinate("plan_hint.x", h.x)?;
        coordinate("plan_hint.y", h.y)?;
    }
    count("buttons", inputs.buttons.len(), LIMITS.buttons, "presses")?;
    for (i, b) in inputs.buttons.iter().enumerate() {
        if let Some(v) = b.validity_s {
            check(&format!("buttons[{i}].validity_s"), v)?;
        }
    }
    Ok(())
}

/// True if a command is finite and within the configured velocity limits.
pub fn within_limits(cmd: &Command, p: &Params) -> bool {
    let c = &p.controller;
    cmd.linear <= c.v_lin_max + 1e-12
        && cmd.linear >= -c.v_lin_back_max - 1e-12
        && cmd.angular.abs() <= c.v_ang_max + 1e-12
        && cmd.linear.is_finite()
        && cmd.angular.is_finite()
}
