//! Plausibility limits for every physical input, in one place.
//!
//! A finite number can still be absurd: a 1e308 N push overflows the force sum to
//! NaN; a pose 10²⁰ m away loses every centimetre of precision; a scan of a million
//! beams costs seconds. Every reader of physical input checks against [`LIMITS`],
//! each field with one policy:
//!
//! | input | limit | policy |
//! |---|---|---|
//! | coordinates: poses, goals, obstacles, hints, the human's position | \|v\| ≤ 10 km | refuse |
//! | linear velocity (odometry, a step's robot) | \|v\| ≤ 5 m/s | refuse |
//! | angular velocity | \|ω\| ≤ 10 rad/s | refuse |
//! | forces: the wrist's wrench, a step's human force, a prediction, run logs | \|F\| ≤ 1 kN per axis | refuse (live, `pia step`); count and drop the frame (window builds) |
//! | a scan's `range_max` | ≤ 1 km | refuse |
//! | a range beyond `range_max` or below `range_min` | — | count (`PerceptionStats::beams` − `in_range`): no return |
//! | beams per scan | ≤ 8,192 | refuse (the outlier filter's cost grows with the beams sharing a neighbourhood) |
//! | obstacle points in one step | ≤ 100,000 | refuse |
//! | button presses in one step | ≤ 32 | refuse |
//! | map files | ≤ 8 MiB, ≤ 10,000 walls and boxes, ≤ 200 m a side, regular files only | refuse |
//! | stamps | nanoseconds < 10⁹, seconds ≥ 0, no further ahead of the receiver's clock than its tolerance | refuse and count |
//!
//! The limits are far beyond any robot pia drives (TIAGo: 1 m/s, its wrist sensor
//! saturates near 200 N): they stop absurd values, not hard pushes.

/// The plausibility limits (see the module's table).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest coordinate magnitude [m].
    pub coordinate_m: f64,
    /// Largest linear speed [m/s].
    pub linear_mps: f64,
    /// Largest angular speed [rad/s].
    pub angular_rps: f64,
    /// Largest force per axis [N].
    pub force_n: f64,
    /// Largest `range_max` of a scan [m].
    pub range_m: f64,
    /// Most beams in one scan.
    pub beams: usize,
    /// Most obstacle points in one step.
    pub obstacle_points: usize,
    /// Most button presses in one step.
    pub buttons: usize,
    /// Largest map file [bytes].
    pub map_bytes: u64,
    /// Most walls and boxes in a map.
    pub map_segments: usize,
}

/// pia's limits.
pub const LIMITS: Limits = Limits {
    coordinate_m: 1.0e4,
    linear_mps: 5.0,
    angular_rps: 10.0,
    force_n: 1.0e3,
    range_m: 1.0e3,
    beams: 8192,
    obstacle_points: 100_000,
    buttons: 32,
    map_bytes: pia_files::Kind::Map.max_bytes(),
    map_segments: 10_000,
};

impl Limits {
    /// True if `v` is finite and within `±limit`.
    pub fn within(v: f64, limit: f64) -> bool {
        v.is_finite() && v.abs() <= limit
    }

    /// True if every coordinate is finite and within [`Limits::coordinate_m`].
    pub fn coordinates(&self, vs: &[f64]) -> bool {
        vs.iter().all(|v| Self::within(*v, self.coordinate_m))
    }

    /// True if every force component is finite and within [`Limits::force_n`].
    pub fn forces(&self, vs: &[f64]) -> bool {
        vs.iter().all(|v| Self::within(*v, self.force_n))
    }
}
