//! The inputs a robot has beyond a frame's twelve scalars, measured worth adding
//! (`docs/predictor-ablation.md`, "Inputs a robot has"): the partner's position and the
//! robot's own plan, each in the base frame at the frame's time. They are defined here,
//! below the recordings, so that the windows and the predictor service will compute them
//! with one function each, as they do the scalars ([`crate::frame_scalars`]).
//! `docs/figures/predictor-inputs/inputs.py` measured them with the same definitions.

use std::fmt;

use pia_forcemodel::{Pose2, Vec2};
use serde::{Deserialize, Serialize};

/// An optional group of per-frame inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InputGroup {
    /// The partner's position in the base frame (x forward, y left) \[m\]
    /// ([`partner_inputs`]): what `/pia/human_pose` gives, a leg tracker on a TIAGo's
    /// laser or a motion-capture system.
    Partner,
    /// The robot's own plan ([`plan_inputs`]): its waypoint in the base frame \[m\] and
    /// the plan's remaining length \[m\], from the controller's `/pia/diagnostics`.
    Plan,
}

impl InputGroup {
    /// Every group.
    pub const ALL: [InputGroup; 2] = [InputGroup::Partner, InputGroup::Plan];

    /// Its inputs' names, in order.
    pub const fn names(self) -> &'static [&'static str] {
        match self {
            InputGroup::Partner => &["partner_x", "partner_y"],
            InputGroup::Plan => &["plan_waypoint_x", "plan_waypoint_y", "plan_length"],
        }
    }

    /// How many inputs a frame gets.
    pub const fn width(self) -> usize {
        self.names().len()
    }

    /// The snake_case name.
    pub const fn as_str(self) -> &'static str {
        match self {
            InputGroup::Partner => "partner",
            InputGroup::Plan => "plan",
        }
    }
}

impl fmt::Display for InputGroup {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

fn finite(values: &[f64], what: &'static str) -> Result<(), &'static str> {
    if values.iter().all(|v| v.is_finite()) { Ok(()) } else { Err(what) }
}

/// [`InputGroup::Partner`]: the partner's position `partner` (world frame) seen from the
/// robot at `robot`.
///
/// # Errors
/// The name of the first non-finite value.
pub fn partner_inputs(robot: &Pose2, partner: Vec2) -> Result<[f32; 2], &'static str> {
    finite(&[robot.x, robot.y, robot.yaw], "robot pose")?;
    finite(&[partner.x, partner.y], "partner position")?;
    let p = robot.vector_to_body(partner - robot.position());
    Ok([p.x as f32, p.y as f32])
}

/// [`InputGroup::Plan`]: the plan's `waypoint` (world frame) seen from the robot at
/// `robot`, and the plan's remaining length: from the robot to the first point of `path`
/// and along it (0 when the controller has no path, as `inputs.py` measured it).
///
/// # Errors
/// The name of the first non-finite value.
pub fn plan_inputs(robot: &Pose2, waypoint: Vec2, path: &[Vec2]) -> Result<[f32; 3], &'static str> {
    finite(&[robot.x, robot.y, robot.yaw], "robot pose")?;
    finite(&[waypoint.x, waypoint.y], "plan waypoint")?;
    if path.iter().any(|p| !(p.x.is_finite() && p.y.is_finite())) {
        return Err("plan path");
    }
    let w = robot.vector_to_body(waypoint - robot.position());
    let mut length = 0.0;
    let mut at = robot.position();
    for p in path {
        length += (p - at).norm();
        at = *p;
    }
    Ok([w.x as f32, w.y as f32, length as f32])
}

/// The inputs a frame gets from `groups`, in order: each group's
/// [`InputGroup::names`] after the previous group's.
pub fn input_names(groups: &[InputGroup]) -> Vec<&'static str> {
    groups.iter().flat_map(|g| g.names().iter().copied()).collect()
}

/// How many inputs a frame gets from `groups`.
pub fn input_width(groups: &[InputGroup]) -> usize {
    groups.iter().map(|g| g.width()).sum()
}

/// Mean and standard deviation of each optional input, on the training split's distinct
/// past frames, as [`crate::Normalisation`] has them for the twelve scalars
/// (`normalised = (raw − mean) / std`; a deviation below [`crate::MIN_STD`] divides by 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InputNormalisation {
    /// Mean per input, in [`input_names`] order.
    pub mean: Vec<f32>,
    /// Population standard deviation per input.
    pub std: Vec<f32>,
    /// Frames the statistics were computed on.
    pub frames: u64,
}

impl InputNormalisation {
    /// Statistics of `frames` (each a frame's `width` raw inputs); `None` without frames.
    pub fn from_frames<'a>(width: usize, frames: impl IntoIterator<Item = &'a [f32]>) -> Option<InputNormalisation> {
        let mut n = 0u64;
        let (mut sum, mut sum_sq) = (vec![0f64; width], vec![0f64; width]);
        let mut shift: Option<Vec<f64>> = None;
        for f in frames {
            // Shifted sums (by the first frame) keep the variance accurate.
            let s = shift.get_or_insert_with(|| f.iter().map(|v| f64::from(*v)).collect());
            for j in 0..width {
                let d = f64::from(f[j]) - s[j];
                sum[j] += d;
                sum_sq[j] += d * d;
            }
            n += 1;
        }
        let s = shift?;
        let nf = n as f64;
        let (mut mean, mut std) = (vec![0f32; width], vec![0f32; width]);
        for j in 0..width {
            let m = sum[j] / nf;
            mean[j] = (s[j] + m) as f32;
            let sd = (sum_sq[j] / nf - m * m).max(0.0).sqrt() as f32;
            std[j] = if sd >= crate::MIN_STD { sd } else { 1.0 };
        }
        Some(InputNormalisation { mean, std, frames: n })
    }

    /// The width it normalises.
    pub fn width(&self) -> usize {
        self.mean.len()
    }

    /// `(raw − mean) / std` per input, into `out` (both of [`width`](Self::width)).
    pub fn apply_into(&self, raw: &[f32], out: &mut [f32]) {
        for (j, o) in out.iter_mut().enumerate() {
            *o = (raw[j] - self.mean[j]) / self.std[j];
        }
    }

    /// Whether both vectors have `width` entries, every statistic finite and every
    /// deviation positive.
    pub fn is_valid_for(&self, width: usize) -> bool {
        self.mean.len() == width
            && self.std.len() == width
            && self.mean.iter().all(|m| m.is_finite())
            && self.std.iter().all(|s| s.is_finite() && *s > 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn the_partner_is_seen_from_the_base() {
        // Facing +y: a partner 1 m further along +y is ahead, one at +x is to the right.
        let robot = Pose2::new(2.0, 1.0, FRAC_PI_2);
        let ahead = partner_inputs(&robot, Vec2::new(2.0, 2.0)).unwrap();
        assert!((ahead[0] - 1.0).abs() < 1e-6 && ahead[1].abs() < 1e-6, "{ahead:?}");
        let right = partner_inputs(&robot, Vec2::new(3.0, 1.0)).unwrap();
        assert!(right[0].abs() < 1e-6 && (right[1] + 1.0).abs() < 1e-6, "{right:?}");
        assert_eq!(partner_inputs(&robot, Vec2::new(f64::NAN, 0.0)), Err("partner position"));
        assert_eq!(partner_inputs(&Pose2::new(0.0, 0.0, f64::INFINITY), Vec2::zeros()), Err("robot pose"));
    }

    #[test]
    fn the_plan_is_its_waypoint_and_the_length_left() {
        let robot = Pose2::new(0.0, 0.0, 0.0);
        let path = [Vec2::new(3.0, 4.0), Vec2::new(3.0, 10.0)];
        let p = plan_inputs(&robot, Vec2::new(3.0, 4.0), &path).unwrap();
        assert_eq!(p, [3.0, 4.0, 11.0]);
        // No path: nothing left to walk along it.
        assert_eq!(plan_inputs(&robot, Vec2::new(0.0, -2.0), &[]).unwrap(), [0.0, -2.0, 0.0]);
        assert_eq!(plan_inputs(&robot, Vec2::zeros(), &[Vec2::new(1.0, f64::NAN)]), Err("plan path"));
    }

    #[test]
    fn the_inputs_statistics_are_each_input_s_mean_and_deviation() {
        let frames = [[1.0f32, 5.0], [3.0, 5.0]];
        let n = InputNormalisation::from_frames(2, frames.iter().map(|f| &f[..])).unwrap();
        assert_eq!((n.mean.clone(), n.std.clone(), n.frames), (vec![2.0, 5.0], vec![1.0, 1.0], 2));
        let mut out = [0f32; 2];
        n.apply_into(&[3.0, 7.0], &mut out);
        assert_eq!(out, [1.0, 2.0], "a constant input is divided by 1, not by 0");
        assert!(n.is_valid_for(2) && !n.is_valid_for(3));
        assert!(InputNormalisation::from_frames(2, std::iter::empty()).is_none());
        let groups = [InputGroup::Plan, InputGroup::Partner];
        assert_eq!(input_width(&groups), 5);
        assert_eq!(input_names(&groups), ["plan_waypoint_x", "plan_waypoint_y", "plan_length", "partner_x", "partner_y"]);
    }

    #[test]
    fn each_group_names_its_inputs_once() {
        let names: Vec<&str> = InputGroup::ALL.iter().flat_map(|g| g.names().iter().copied()).collect();
        let unique: std::collections::BTreeSet<&str> = names.iter().copied().collect();
        assert_eq!(unique.len(), names.len());
        assert_eq!(InputGroup::ALL.map(InputGroup::width), [2, 3]);
        assert_eq!(serde_json::to_string(&InputGroup::Plan).ok().as_deref(), Some("\"plan\""));
    }
}
