//! How runs become training windows: [`WindowConfig`], [`GapPolicy`], [`Split`].

use pia_forcemodel::{HumanParams, Params};
use pia_msgs::Topics;
use serde::{Deserialize, Serialize};

use crate::{ConfigError, InputGroup};

use crate::N_SCALARS;

/// Bytes of a window's index entry in memory and on disk: first frame (u32),
/// run (u32), split (u8) and padding.
pub const WINDOW_INDEX_BYTES: usize = 12;

/// What to do with a grid time at which a topic has no message (a gap, e.g.
/// one of the simulator's 0.5 % dropped LiDAR frames).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GapPolicy {
    /// Drop every window that contains the gap (counted as `dropped_for_gaps`).
    Drop,
    /// Hold the topic's last message (the last scan's map, the last value)
    /// through a gap of at most [`WindowConfig::max_repair_frames`] frames;
    /// windows containing a repaired frame are kept and counted as
    /// `repaired`. Longer gaps, and gaps before a topic's first message, are
    /// dropped as with [`GapPolicy::Drop`]. The default: a 0.5 % frame loss would
    /// otherwise drop about 13 % of the windows.
    #[default]
    Repair,
}

/// How runs become training windows, in the layout of the authors' public
/// dataset (10 Hz, 20 past frames, 10 future frames, 100 × 100 maps).
///
/// Every key is optional in TOML or JSON (`#[serde(default)]`); unknown keys
/// are rejected. [`WindowConfig::validate`] checks the values once; every
/// entry point that takes a config calls it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WindowConfig {
    /// Past frames per window (the model's input). Public dataset: 20.
    pub past: usize,
    /// Future frames per window (the targets). Public dataset: 10.
    pub future: usize,
    /// Grid period \[s\]. Public dataset: 0.1 (10 Hz).
    pub dt_s: f64,
    /// Frames between the first frames of consecutive windows of a run (1: every frame).
    pub stride: usize,
    /// Cells per side of the local occupancy grid. Public dataset: 100.
    pub map_cells: usize,
    /// Cell size \[m\]: 0.05 → a 5 m × 5 m grid centred on the robot, axes
    /// along the robot's heading (x forward, y left).
    pub map_resolution_m: f64,
    /// What to do with a grid time that lacks a topic.
    pub gap_policy: GapPolicy,
    /// With [`GapPolicy::Repair`]: the longest gap \[frames\] that is repaired.
    pub max_repair_frames: usize,
    /// A topic's message counts for a grid time `t` if its log time is within
    /// this of `t` \[s\]: the newest at or before `t + max_skew_s`, if it is not
    /// older than `t − max_skew_s`. At most `dt_s / 2`. The goal is latched:
    /// its newest message at or before `t + max_skew_s` counts however old.
    pub max_skew_s: f64,
    /// Fraction of the volunteers in the training split.
    pub train_fraction: f64,
    /// Fraction of the volunteers in the validation split (0: no validation split).
    pub val_fraction: f64,
    /// Fraction of the volunteers in the test split (0: no test split).
    pub test_fraction: f64,
    /// Seed of the shuffle of the volunteers before they are split.
    pub split_seed: u64,
    /// The topics read from each run (a real robot's bag may name them differently).
    pub topics: Topics,
    /// The wrist sensor's parameters for eq. 10 (orientation, bias, object mass).
    pub human: HumanParams,
    /// The LiDAR's pose on the base `[x m, y m, yaw rad]` (TIAGo: 0.202 m forward).
    pub laser_mount: [f64; 3],
    /// A recording without the environment-force topic gets F_E,C^norm recomputed
    /// from its scan and odometry by the force model (the controller's perception and
    /// eq. 3–7, see the windows' report); `false` makes the missing topic an error.
    pub recompute_env_force: bool,
    /// Optional inputs each frame gets beside its twelve scalars, from topics a robot
    /// has ([`InputGroup`]: the partner's position from the human-pose topic, the
    /// controller's plan from its diagnostics). Empty by default, and then not written,
    /// so a set or model without them reads and writes as before.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub inputs: Vec<InputGroup>,
    /// In which base frame a window's future human forces (its targets) are expressed
    /// ([`TargetFrame`]): the window's last tick's (`at_t`, the default since
    /// 2026-12-25) or each future tick's own (`own`). Always written; in a stored config
    /// (a window set's or a model's manifest, [`deserialize_stored`]) an absent key is
    /// `own`, the only frame before the key existed.
    pub target_frame: TargetFrame,
}

/// The base frame a window's future human forces are expressed in.
///
/// The human force at frame C is measured in the base frame of its tick; over the
/// 1 s horizon the robot turns (10.7° on average in scenario 6,
/// `docs/predictor-ablation.md`, "The target's frame"), so a future force in its own
/// tick's frame mixes the partner's intent with the robot's own turning.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetFrame {
    /// Each future force in its own tick's base frame, as it will be measured.
    #[default]
    Own,
    /// Every future force in the base frame of the window's last tick (the time *t*
    /// the prediction is made at), rotated by the robot's yaw since then.
    AtT,
}

impl TargetFrame {
    /// True for [`TargetFrame::Own`] (the default: not written).
    pub fn is_own(&self) -> bool {
        *self == TargetFrame::Own
    }

    /// The snake_case name.
    pub fn as_str(self) -> &'static str {
        match self {
            TargetFrame::Own => "own",
            TargetFrame::AtT => "at_t",
        }
    }

    /// `force` (the base frame at a tick of heading `(cos, sin)`) in this frame, for a
    /// window whose last tick has heading `(cos_t, sin_t)`: itself for [`TargetFrame::Own`],
    /// rotated by the yaw turned since *t* for [`TargetFrame::AtT`].
    pub fn express(self, force: [f32; 2], heading: [f32; 2], heading_t: [f32; 2]) -> [f32; 2] {
        match self {
            TargetFrame::Own => force,
            TargetFrame::AtT => {
                // R(ψ_k − ψ_t): cos = c_k c_t + s_k s_t, sin = s_k c_t − c_k s_t.
                let (c, s) = (
                    heading[0] * heading_t[0] + heading[1] * heading_t[1],
                    heading[1] * heading_t[0] - heading[0] * heading_t[1],
                );
                [c * force[0] - s * force[1], s * force[0] + c * force[1]]
            }
        }
    }
}

impl Default for WindowConfig {
    fn default() -> Self {
        Self {
            past: crate::PAST,
            future: crate::HORIZON,
            dt_s: crate::DT_S,
            stride: 1,
            map_cells: crate::MAP_CELLS,
            map_resolution_m: crate::MAP_RESOLUTION_M,
            gap_policy: GapPolicy::Repair,
            max_repair_frames: 2,
            max_skew_s: 0.05,
            train_fraction: 0.7,
            val_fraction: 0.15,
            test_fraction: 0.15,
            split_seed: 0,
            topics: Topics::default(),
            human: HumanParams::default(),
            laser_mount: pia_forcemodel::TIAGO.laser_mount,
            recompute_env_force: true,
            inputs: Vec::new(),
            target_frame: TargetFrame::AtT,
        }
    }
}

/// Reads a [`WindowConfig`] stored in an artifact (a window set's or a model's
/// manifest) as a user's config is read, except that an absent `target_frame` is
/// [`TargetFrame::Own`]: every artifact written before the key existed holds its
/// targets in their own frames, so it reads as what it holds, not as today's default.
///
/// For `#[serde(deserialize_with = "pia_window::deserialize_stored")]`.
///
/// # Errors
/// The deserialiser's, for a config that is not an object or breaks a field.
pub fn deserialize_stored<'de, D: serde::Deserializer<'de>>(d: D) -> Result<WindowConfig, D::Error> {
    from_stored(serde_json::Value::deserialize(d)?).map_err(serde::de::Error::custom)
}

/// [`deserialize_stored`] on a JSON value already read (a model bundle's manifest).
///
/// # Errors
/// serde_json's, naming the field.
pub fn from_stored(mut value: serde_json::Value) -> Result<WindowConfig, serde_json::Error> {
    if let Some(obj) = value.as_object_mut() {
        obj.entry("target_frame").or_insert_with(|| TargetFrame::Own.as_str().into());
    }
    serde_json::from_value(value)
}

/// The largest `map_cells` accepted (a 1000 × 1000 grid is 125 kB per frame).
const MAX_MAP_CELLS: usize = 1000;
/// The largest `past` or `future` accepted.
const MAX_FRAMES: usize = 10_000;

impl WindowConfig {
    /// Checks every value.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] naming the first bad field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |field: &str, reason: String| Err(ConfigError::Invalid { field: field.to_owned(), reason });
        for (field, v) in [("past", self.past), ("future", self.future)] {
            if v == 0 || v > MAX_FRAMES {
                return bad(field, format!("{v} frames; must be 1..={MAX_FRAMES}"));
            }
        }
        if self.stride == 0 {
            return bad("stride", "0; must be at least 1 frame".into());
        }
        if self.map_cells == 0 || self.map_cells > MAX_MAP_CELLS {
            return bad("map_cells", format!("{}; must be 1..={MAX_MAP_CELLS}", self.map_cells));
        }
        for (field, v) in [("dt_s", self.dt_s), ("map_resolution_m", self.map_resolution_m)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, format!("{v}; must be finite and positive"));
            }
        }
        if self.dt_s > 3600.0 {
            return bad("dt_s", format!("{}; must be at most 3600 s", self.dt_s));
        }
        if !(self.max_skew_s.is_finite() && self.max_skew_s >= 0.0 && self.max_skew_s <= self.dt_s / 2.0) {
            return bad("max_skew_s", format!("{}; must be in [0, dt_s / 2 = {}]", self.max_skew_s, self.dt_s / 2.0));
        }
        let fractions =
            [("train_fraction", self.train_fraction), ("val_fraction", self.val_fraction), ("test_fraction", self.test_fraction)];
        for (field, v) in fractions {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return bad(field, format!("{v}; must be in [0, 1]"));
            }
        }
        if self.train_fraction <= 0.0 {
            return bad("train_fraction", "0; the training split is required".into());
        }
        let sum = self.train_fraction + self.val_fraction + self.test_fraction;
        if (sum - 1.0).abs() > 1e-6 {
            return bad("train_fraction", format!("train + val + test fractions sum to {sum}, not 1"));
        }
        if let Some(v) = self.laser_mount.iter().find(|v| !v.is_finite()) {
            return bad("laser_mount", format!("{v}; must be finite"));
        }
        if let Some(g) = self.inputs.iter().enumerate().find_map(|(i, g)| self.inputs[..i].contains(g).then_some(g)) {
            return bad("inputs", format!("{g} given twice"));
        }
        let params = Params { human: self.human.clone(), ..Params::default() };
        params.validate().map_err(|source| ConfigError::Params { field: "human", source })?;
        let h = &self.human;
        let sensor = h.sensor_rpy_deg.iter().chain(&h.sensor_bias_n).chain([&h.object_mass_kg, &h.inertial_mass_kg]);
        if let Some(v) = sensor.into_iter().find(|v| !v.is_finite()) {
            return bad("human", format!("{v}: sensor orientation, bias and masses must be finite"));
        }
        Ok(())
    }

    /// Bits of one frame's map (`map_cells²`).
    pub fn map_bits(&self) -> usize {
        self.map_cells * self.map_cells
    }

    /// Bytes of one frame's bit-packed map (`⌈map_cells² / 8⌉`: 1250 for 100 × 100).
    pub fn map_bytes(&self) -> usize {
        self.map_bits().div_ceil(8)
    }

    /// Bytes of one stored frame: its packed map, [`N_SCALARS`] f32 and its optional
    /// inputs' f32 (1298 for 100 × 100 without inputs).
    pub fn frame_bytes(&self) -> usize {
        self.map_bytes() + (N_SCALARS + self.input_width()) * 4
    }

    /// How many optional inputs a frame gets ([`WindowConfig::inputs`]).
    pub fn input_width(&self) -> usize {
        crate::input_width(&self.inputs)
    }

    /// Bytes of one window besides its frames: the index entry and its
    /// targets (`future` × (force x, y + velocity linear, angular) f32): 172 for 10 future frames.
    pub fn window_bytes(&self) -> usize {
        WINDOW_INDEX_BYTES + self.future * 4 * 4
    }

    /// Estimated memory (bytes) of a window set built from `runs` runs of
    /// `seconds_per_run` each with this config and no gaps: every past frame
    /// stored once (frames are shared by the windows that overlap them), plus
    /// [`window_bytes`](WindowConfig::window_bytes) per window.
    pub fn estimate_bytes(&self, runs: u64, seconds_per_run: f64) -> u64 {
        let frames = if seconds_per_run.is_finite() && seconds_per_run > 0.0 {
            (seconds_per_run / self.dt_s).floor() as u64 + 1
        } else {
            0
        };
        let (past, total, stride) = (self.past as u64, (self.past + self.future) as u64, self.stride as u64);
        if frames < total {
            return 0;
        }
        let windows = (frames - total) / stride + 1;
        // Frames used as past frames of some window.
        let stored = ((windows - 1) * stride + past).min(frames);
        runs * (stored * self.frame_bytes() as u64 + windows * self.window_bytes() as u64)
    }

    /// The grid period \[ns\].
    pub fn dt_ns(&self) -> u64 {
        (self.dt_s * 1e9).round() as u64
    }

    /// The skew \[ns\].
    pub fn skew_ns(&self) -> u64 {
        (self.max_skew_s * 1e9).round() as u64
    }

    /// Whether `other` has the same window layout (frames, grid, map, optional inputs,
    /// the targets' frame).
    pub fn same_layout(&self, other: &WindowConfig) -> bool {
        self.inputs == other.inputs
            && self.target_frame == other.target_frame
            && self.past == other.past
            && self.future == other.future
            && self.dt_s == other.dt_s
            && self.map_cells == other.map_cells
            && self.map_resolution_m == other.map_resolution_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_sized_like_the_public_dataset() {
        let cfg = WindowConfig::default();
        cfg.validate().unwrap();
        assert_eq!(cfg.map_bytes(), 1250);
        assert_eq!(cfg.frame_bytes(), 1298);
        assert_eq!(cfg.window_bytes(), 172);
    }

    #[test]
    fn bad_values_name_their_field() {
        let cases: [(&str, WindowConfig); 7] = [
            ("past", WindowConfig { past: 0, ..WindowConfig::default() }),
            ("stride", WindowConfig { stride: 0, ..WindowConfig::default() }),
            ("map_resolution_m", WindowConfig { map_resolution_m: f64::NAN, ..WindowConfig::default() }),
            ("max_skew_s", WindowConfig { max_skew_s: 0.2, ..WindowConfig::default() }),
            ("train_fraction", WindowConfig { val_fraction: 0.5, ..WindowConfig::default() }),
            ("laser_mount", WindowConfig { laser_mount: [f64::INFINITY, 0.0, 0.0], ..WindowConfig::default() }),
            (
                "inputs",
                WindowConfig {
                    inputs: vec![InputGroup::Partner, InputGroup::Plan, InputGroup::Partner],
                    ..WindowConfig::default()
                },
            ),
        ];
        for (field, cfg) in cases {
            match cfg.validate() {
                Err(ConfigError::Invalid { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }

    #[test]
    fn the_targets_frame_is_at_t_by_default_own_in_an_old_artifact_and_rotates_by_the_yaw_turned() {
        let plain = serde_json::to_value(WindowConfig::default()).unwrap();
        assert_eq!(plain["target_frame"], "at_t", "always written: {plain}");
        // A user's config without the key gets today's default.
        let user: WindowConfig = from_json(r#"{"stride": 2}"#);
        assert_eq!(user.target_frame, TargetFrame::AtT);
        // A stored config without it (written before the key existed) is what it holds.
        let old = from_stored(serde_json::json!({"stride": 2})).unwrap();
        assert_eq!((old.target_frame, old.stride), (TargetFrame::Own, 2));
        let kept = from_stored(serde_json::json!({"target_frame": "at_t"})).unwrap();
        assert_eq!(kept.target_frame, TargetFrame::AtT);
        // Written and read back as stored: unchanged either way.
        for frame in [TargetFrame::Own, TargetFrame::AtT] {
            let cfg = WindowConfig { target_frame: frame, ..WindowConfig::default() };
            assert_eq!(from_stored(serde_json::to_value(&cfg).unwrap()).unwrap(), cfg);
        }
        assert!(from_stored(serde_json::json!({"target_frame": "map"})).is_err());
        assert!(from_stored(serde_json::json!({"nonsense": 1})).is_err(), "unknown keys are still refused");
        let own = WindowConfig { target_frame: TargetFrame::Own, ..WindowConfig::default() };
        assert!(!own.same_layout(&WindowConfig::default()), "a model of one target cannot score the other");
        assert!(serde_json::from_str::<WindowConfig>(r#"{"target_frame": "map"}"#).is_err());
        // At t the robot faces +x; a tick later it has turned 90° left and is pushed
        // forward (+x in its own frame): at t that push points along +y.
        let (at_t, later) = ([1.0, 0.0], [0.0, 1.0]);
        let f = TargetFrame::AtT.express([2.0, 0.0], later, at_t);
        assert!((f[0]).abs() < 1e-6 && (f[1] - 2.0).abs() < 1e-6, "{f:?}");
        assert_eq!(TargetFrame::Own.express([2.0, 0.0], later, at_t), [2.0, 0.0]);
        // No turn: the same force.
        let h = [0.6, 0.8];
        let g = TargetFrame::AtT.express([1.0, -3.0], h, h);
        assert!((g[0] - 1.0).abs() < 1e-6 && (g[1] + 3.0).abs() < 1e-6, "{g:?}");
    }

    #[test]
    fn inputs_are_read_and_written_only_when_given() {
        let plain = serde_json::to_string(&WindowConfig::default()).unwrap();
        assert!(!plain.contains("inputs"), "a config without inputs is written as before: {plain}");
        let cfg: WindowConfig = from_json(r#"{"inputs": ["partner", "plan"]}"#);
        assert_eq!(cfg.inputs, [InputGroup::Partner, InputGroup::Plan]);
        assert_eq!((cfg.input_width(), cfg.frame_bytes()), (5, 1298 + 20));
        assert!(serde_json::to_string(&cfg).unwrap().contains(r#""inputs":["partner","plan"]"#));
        assert!(!cfg.same_layout(&WindowConfig::default()), "a model with inputs cannot take windows without them");
        assert!(serde_json::from_str::<WindowConfig>(r#"{"inputs": ["route"]}"#).is_err());
    }

    #[test]
    fn json_with_some_keys() {
        let cfg: WindowConfig = from_json(r#"{"gap_policy": "repair", "stride": 2, "topics": {"scan": "/base_scan"}}"#);
        assert_eq!(cfg.gap_policy, GapPolicy::Repair);
        assert_eq!(cfg.stride, 2);
        assert_eq!(cfg.topics.scan, "/base_scan");
        assert_eq!(cfg.topics.odom, "/mobile_base_controller/odom");
        assert_eq!(cfg.past, 20);
    }

    fn from_json(json: &str) -> WindowConfig {
        serde_json::from_str(json).unwrap()
    }

    #[test]
    fn estimate_for_the_papers_runs() {
        // 246 runs of 60 s: 601 frames, 572 windows, 591 stored frames each.
        let cfg = WindowConfig::default();
        let bytes = cfg.estimate_bytes(246, 60.0);
        assert_eq!(bytes, 246 * (591 * 1298 + 572 * 172));
        assert!(bytes < 256 << 20, "{bytes}");
    }
}
