//! pia's training-window contract, written once.
//!
//! A window is [`PAST`] frames of input (a local occupancy grid and
//! [`N_SCALARS`] scalar features per frame, 10 Hz) and [`HORIZON`] frames of
//! target (the human force and the robot's velocity). The dataset writes
//! windows in this layout, the model reads batches of it, training fits on it
//! and inference assembles it live from the robot's messages. Everything they
//! must agree on lives here:
//!
//! - the sizes ([`PAST`], [`HORIZON`], [`N_SCALARS`], [`MAP_CELLS`]) and the
//!   [`LAYOUT_VERSION`] that names them on disk;
//! - the scalar features by name ([`Feature`]) and by group ([`HUMAN_FORCE`],
//!   [`ENV_FORCE`], [`VELOCITY`], [`GOAL`], [`POSE`]), so no crate indexes a
//!   frame with a bare number;
//! - their [`Normalisation`] (from the training split only), which the window
//!   set's manifest and the model's artifact both store;
//! - the [`Split`] a window belongs to, with its on-disk code.
//!
//! It also owns the frame: what one time step of the 10 Hz grid is, below the
//! recordings — the window config ([`WindowConfig`], its gap policy ([`match_grid`], [`repair_gaps`]) and splits), the
//! frame's scalars ([`frame_scalars`]) and its bit-packed occupancy map
//! ([`rasterise`], [`occupied_cells`], [`unpack_grid`]). The recordings crate builds its windows with it
//! and the predictor service its live frames, so serving needs no recording format
//! (no SQLite, zstd, HDF5, CSV or YAML).
//!
//! ```
//! use pia_window::{Feature, HUMAN_FORCE, N_SCALARS, Normalisation};
//!
//! let mut a = [0.0f32; N_SCALARS];
//! let mut b = [0.0f32; N_SCALARS];
//! a[Feature::HumanForceX.index()] = 1.0;
//! b[Feature::HumanForceX.index()] = 3.0;
//! let n = Normalisation::from_frames([&a, &b]).expect("two frames");
//! assert_eq!(n.force_std(), [1.0, 1.0]);
//! assert_eq!(n.apply(&b)[HUMAN_FORCE], [1.0, 0.0]);
//! ```

use std::fmt;
use std::ops::Range;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use thiserror::Error;

mod config;
mod grid;
mod inputs;
mod matching;

pub use config::{GapPolicy, TargetFrame, WINDOW_INDEX_BYTES, WindowConfig, deserialize_stored, from_stored};
pub use grid::{OdomSample, frame_scalars, occupied_cells, rasterise, unpack_grid};
pub use inputs::{InputGroup, InputNormalisation, input_names, input_width, partner_inputs, plan_inputs};
pub use matching::{match_grid, repair_gaps};

/// File name of the copy of a window set's manifest that training writes beside the
/// model (so a server builds frames the way the training windows were built).
pub const DATASET_MANIFEST_FILE: &str = "dataset_manifest.json";

/// A [`WindowConfig`] that does not hold.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// A value is out of range.
    #[error("window config: {field}: {reason}")]
    Invalid {
        /// The field.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Force-model parameters of the config that the force model refuses.
    #[error("window config: {field}: {source}")]
    Params {
        /// The config's field.
        field: &'static str,
        /// What the force model said.
        #[source]
        source: pia_forcemodel::ParamsError,
    },
}

/// Version of the window layout: the scalar features a frame carries and their
/// order. 1 had the public dataset's eight; 2 appended the robot's pose. Window
/// sets and models of another version are refused by it.
pub const LAYOUT_VERSION: u32 = 2;

/// Past frames in a window: the model's input (2 s at 10 Hz).
pub const PAST: usize = 20;
/// Future frames in a window: what is predicted (1 s at 10 Hz).
pub const HORIZON: usize = 10;
/// The frame period \[s\] (10 Hz, the LiDAR's rate).
pub const DT_S: f64 = 0.1;
/// Cells per side of the local occupancy grid (the public dataset's 100).
pub const MAP_CELLS: usize = 100;
/// Cell size of the grid \[m\] (0.05: a 5 m × 5 m grid centred on the robot).
pub const MAP_RESOLUTION_M: f64 = 0.05;

/// Number of scalar features per frame ([`Feature::ALL`]).
pub const N_SCALARS: usize = 12;
/// The public dataset's scalar features: the first eight ([`POSE`] came later).
pub const N_PUBLIC_SCALARS: usize = 8;

/// One frame's scalar features, in [`Feature`] order.
pub type Scalars = [f32; N_SCALARS];

/// A scalar feature of a frame. Its discriminant is its position in a frame's
/// scalars, in the [`Normalisation`] and in a batch's scalar buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Feature {
    /// The human's force at frame C, x (forward) \[N\] (eq. 10).
    HumanForceX,
    /// The human's force at frame C, y (left) \[N\].
    HumanForceY,
    /// The environment force F_E,C^norm, x \[N\] (eq. 7).
    EnvForceX,
    /// The environment force, y \[N\].
    EnvForceY,
    /// The robot's linear velocity \[m/s\].
    VelocityLinear,
    /// The robot's angular velocity \[rad/s\].
    VelocityAngular,
    /// Distance to the goal \[m\].
    GoalDistance,
    /// Bearing of the goal in the base frame \[rad\].
    GoalAngle,
    /// The robot's x in the frame its odometry and the goal share \[m\] (layout 2).
    PoseX,
    /// The robot's y \[m\] (layout 2).
    PoseY,
    /// cos of the robot's yaw (layout 2).
    PoseCosYaw,
    /// sin of the robot's yaw (layout 2).
    PoseSinYaw,
}

impl Feature {
    /// Every feature, in frame order.
    pub const ALL: [Feature; N_SCALARS] = [
        Feature::HumanForceX,
        Feature::HumanForceY,
        Feature::EnvForceX,
        Feature::EnvForceY,
        Feature::VelocityLinear,
        Feature::VelocityAngular,
        Feature::GoalDistance,
        Feature::GoalAngle,
        Feature::PoseX,
        Feature::PoseY,
        Feature::PoseCosYaw,
        Feature::PoseSinYaw,
    ];

    /// Its position in a frame's scalars.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Its name in manifests and reports (the public dataset's names for the first eight).
    pub const fn name(self) -> &'static str {
        match self {
            Feature::HumanForceX => "human_force_x",
            Feature::HumanForceY => "human_force_y",
            Feature::EnvForceX => "sfm_force_x",
            Feature::EnvForceY => "sfm_force_y",
            Feature::VelocityLinear => "velocity_linear",
            Feature::VelocityAngular => "velocity_angular",
            Feature::GoalDistance => "distance_goal_magnitude",
            Feature::GoalAngle => "distance_goal_angle",
            Feature::PoseX => "pose_x",
            Feature::PoseY => "pose_y",
            Feature::PoseCosYaw => "pose_cos_yaw",
            Feature::PoseSinYaw => "pose_sin_yaw",
        }
    }
}

const fn pair(first: Feature, last: Feature) -> Range<usize> {
    first.index()..last.index() + 1
}

/// The human force (x, y) \[N\] within a frame's scalars: also the predicted target.
pub const HUMAN_FORCE: Range<usize> = pair(Feature::HumanForceX, Feature::HumanForceY);
/// The environment force (x, y) \[N\].
pub const ENV_FORCE: Range<usize> = pair(Feature::EnvForceX, Feature::EnvForceY);
/// The robot's velocity (linear, angular): the second target.
pub const VELOCITY: Range<usize> = pair(Feature::VelocityLinear, Feature::VelocityAngular);
/// The goal (distance, bearing).
pub const GOAL: Range<usize> = pair(Feature::GoalDistance, Feature::GoalAngle);
/// The robot's pose (x, y, cos yaw, sin yaw), since layout 2.
pub const POSE: Range<usize> = pair(Feature::PoseX, Feature::PoseSinYaw);

/// The feature names in frame order (the manifest's `scalar_features`).
pub const SCALAR_FEATURES: [&str; N_SCALARS] = {
    let mut names = [""; N_SCALARS];
    let mut i = 0;
    while i < N_SCALARS {
        names[i] = Feature::ALL[i].name();
        i += 1;
    }
    names
};

// The contract's own consistency, checked when it compiles.
const _: () = {
    let mut i = 0;
    while i < N_SCALARS {
        assert!(Feature::ALL[i].index() == i, "Feature::ALL is in frame order");
        i += 1;
    }
    assert!(HUMAN_FORCE.end - HUMAN_FORCE.start == 2 && ENV_FORCE.end - ENV_FORCE.start == 2);
    assert!(VELOCITY.end - VELOCITY.start == 2 && GOAL.end - GOAL.start == 2);
    assert!(POSE.start == N_PUBLIC_SCALARS && POSE.end == N_SCALARS, "layout 2 appends the pose after the public eight");
};

/// The two values of a two-feature group (`group` one of [`HUMAN_FORCE`],
/// [`ENV_FORCE`], [`VELOCITY`], [`GOAL`]).
pub fn pair_of(s: &[f32], group: Range<usize>) -> [f32; 2] {
    [s[group.start], s[group.start + 1]]
}

/// The smallest standard deviation used: a feature that is (nearly) constant in
/// the training data is divided by 1 instead.
pub const MIN_STD: f32 = 1e-6;

/// Mean and standard deviation of each scalar feature ([`Feature`] order),
/// computed on the training split only: over every distinct frame that is a past
/// frame of a training window (each frame counted once, however many windows share
/// it). `normalised = (raw − mean) / std`.
///
/// The window set's manifest and the model's artifact store the same value. It
/// reads both its own form (`mean`, `std`, `frames`) and the form of model
/// artifacts before version 3 (`scalar_mean`, `scalar_std` and the force and
/// velocity statistics they repeated, which must agree with them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "NormalisationRepr")]
pub struct Normalisation {
    /// Mean per feature.
    pub mean: Scalars,
    /// Population standard deviation per feature (at least [`MIN_STD`], else 1).
    pub std: Scalars,
    /// Frames the statistics were computed on (0 where the source did not say).
    pub frames: u64,
}

impl Normalisation {
    /// No normalisation: zero means, unit deviations (untrained models, tests, benchmarks).
    pub fn identity() -> Self {
        Normalisation { mean: [0.0; N_SCALARS], std: [1.0; N_SCALARS], frames: 0 }
    }

    /// Statistics of `frames` (each a frame's raw scalars); `None` without frames.
    /// (The optional inputs' statistics, [`InputNormalisation::from_frames`], by the
    /// same shifted sums.)
    pub fn from_frames<'a>(frames: impl IntoIterator<Item = &'a Scalars>) -> Option<Normalisation> {
        let n = InputNormalisation::from_frames(N_SCALARS, frames.into_iter().map(|f| &f[..]))?;
        let (mut mean, mut std) = ([0f32; N_SCALARS], [0f32; N_SCALARS]);
        mean.copy_from_slice(&n.mean);
        std.copy_from_slice(&n.std);
        Some(Normalisation { mean, std, frames: n.frames })
    }

    /// `(raw − mean) / std` per feature.
    pub fn apply(&self, raw: &Scalars) -> Scalars {
        std::array::from_fn(|j| (raw[j] - self.mean[j]) / self.std[j])
    }

    /// Standard deviation of the human force (x, y) \[N\]: the scale of the
    /// predicted residual.
    pub fn force_std(&self) -> [f32; 2] {
        pair_of(&self.std, HUMAN_FORCE)
    }

    /// Mean of the robot's velocity (linear, angular).
    pub fn velocity_mean(&self) -> [f32; 2] {
        pair_of(&self.mean, VELOCITY)
    }

    /// Standard deviation of the robot's velocity (linear, angular).
    pub fn velocity_std(&self) -> [f32; 2] {
        pair_of(&self.std, VELOCITY)
    }

    /// Whether every statistic is finite and every deviation positive.
    pub fn is_valid(&self) -> bool {
        self.mean.iter().all(|m| m.is_finite()) && self.std.iter().all(|s| s.is_finite() && *s > 0.0)
    }
}

/// The two stored forms of a [`Normalisation`].
#[derive(Deserialize)]
#[serde(untagged)]
enum NormalisationRepr {
    Current {
        mean: Scalars,
        std: Scalars,
        #[serde(default)]
        frames: u64,
    },
    /// Model artifacts of versions 1 and 2.
    Artifact { scalar_mean: Scalars, scalar_std: Scalars, force_std: [f32; 2], velocity_mean: [f32; 2], velocity_std: [f32; 2] },
}

impl TryFrom<NormalisationRepr> for Normalisation {
    type Error = String;

    fn try_from(r: NormalisationRepr) -> Result<Self, String> {
        match r {
            NormalisationRepr::Current { mean, std, frames } => Ok(Normalisation { mean, std, frames }),
            NormalisationRepr::Artifact { scalar_mean, scalar_std, force_std, velocity_mean, velocity_std } => {
                let n = Normalisation { mean: scalar_mean, std: scalar_std, frames: 0 };
                if n.force_std() != force_std || n.velocity_mean() != velocity_mean || n.velocity_std() != velocity_std {
                    return Err(format!(
                        "the normalisation's force_std {force_std:?}, velocity_mean {velocity_mean:?} and velocity_std \
                         {velocity_std:?} disagree with its scalar statistics (features {HUMAN_FORCE:?} and {VELOCITY:?})"
                    ));
                }
                Ok(n)
            }
        }
    }
}

/// The split a window belongs to (by its run's volunteer).
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// Training data: normalisation statistics come from it alone.
    #[cfg_attr(feature = "clap", value(alias = "training"))]
    Train,
    /// Validation data.
    #[cfg_attr(feature = "clap", value(aliases = ["valid", "validation"]))]
    Val,
    /// Test data.
    Test,
}

/// A split name that is none of `train`, `val`, `test`.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("unknown split {name:?} (train, val or test)")]
pub struct UnknownSplit {
    /// The name given.
    pub name: String,
}

impl Split {
    /// The three splits.
    pub const ALL: [Split; 3] = [Split::Train, Split::Val, Split::Test];

    /// `train`, `val` or `test`.
    pub fn as_str(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }

    /// Its code in a window's index entry on disk.
    pub fn code(self) -> u8 {
        match self {
            Split::Train => 0,
            Split::Val => 1,
            Split::Test => 2,
        }
    }

    /// The split of an on-disk code; `None` for an unknown code.
    pub fn from_code(code: u8) -> Option<Split> {
        Split::ALL.get(usize::from(code)).copied()
    }
}

impl fmt::Display for Split {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Split {
    type Err = UnknownSplit;

    /// `train`, `val` (or `validation`) or `test`, any case.
    fn from_str(s: &str) -> Result<Split, UnknownSplit> {
        match s.to_ascii_lowercase().as_str() {
            "train" | "training" => Ok(Split::Train),
            "val" | "valid" | "validation" => Ok(Split::Val),
            "test" => Ok(Split::Test),
            _ => Err(UnknownSplit { name: s.to_owned() }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn occupied_cells_are_the_set_bits_of_the_packed_grid_and_nothing_past_it() {
        // 21 cells in 3 bytes: cells 0, 7, 8, 13 and 20 set, and padding bits 21–23 too
        // (they are not cells and must not be listed).
        let packed = [0b1000_0001u8, 0b0010_0001, 0b1111_0000];
        let mut cells = vec![99];
        occupied_cells(&packed, 21, &mut cells);
        assert_eq!(cells, [99, 0, 7, 8, 13, 20]);
        // The same cells as the dense grid's ones.
        let mut dense = [0.0f32; 24];
        unpack_grid(&packed, &mut dense);
        let ones: Vec<usize> = (0..21).filter(|&i| dense[i] == 1.0).collect();
        assert_eq!(&cells[1..], ones.as_slice());
        let mut none = Vec::new();
        occupied_cells(&[0, 0], 16, &mut none);
        assert!(none.is_empty());
    }

    #[test]
    fn mean_and_std_by_hand() {
        let mut frames = vec![[1.0; N_SCALARS], [3.0; N_SCALARS]];
        frames[1][Feature::GoalAngle.index()] = 1.0;
        let n = Normalisation::from_frames(&frames).expect("frames");
        assert_eq!(n.frames, 2);
        assert_eq!(n.mean[0], 2.0);
        assert_eq!(n.std[0], 1.0);
        assert_eq!((n.mean[7], n.std[7]), (1.0, 1.0), "a constant feature is divided by 1");
        assert_eq!(n.apply(&[3.0; N_SCALARS])[0], 1.0);
        assert!(Normalisation::from_frames(&[]).is_none());
    }

    #[test]
    fn names_and_groups() {
        assert_eq!(SCALAR_FEATURES[0], "human_force_x");
        assert_eq!(SCALAR_FEATURES[N_SCALARS - 1], "pose_sin_yaw");
        assert_eq!(HUMAN_FORCE, 0..2);
        assert_eq!(ENV_FORCE, 2..4);
        assert_eq!(VELOCITY, 4..6);
        assert_eq!(GOAL, 6..8);
        assert_eq!(POSE, 8..12);
        let names: std::collections::BTreeSet<_> = SCALAR_FEATURES.iter().collect();
        assert_eq!(names.len(), N_SCALARS, "names are distinct");
    }

    #[test]
    fn both_stored_forms_read() {
        let mut n = Normalisation::identity();
        n.mean[Feature::VelocityLinear.index()] = 0.3;
        n.std[Feature::HumanForceY.index()] = 2.5;
        n.frames = 7;
        let json = serde_json::to_string(&n).expect("serialise");
        assert_eq!(serde_json::from_str::<Normalisation>(&json).expect("current form"), n);
        let legacy = serde_json::json!({
            "scalar_mean": n.mean, "scalar_std": n.std, "force_std": n.force_std(),
            "velocity_mean": n.velocity_mean(), "velocity_std": n.velocity_std(),
        });
        let read: Normalisation = serde_json::from_value(legacy.clone()).expect("artifact form");
        assert_eq!((read.mean, read.std, read.frames), (n.mean, n.std, 0));
        let mut bad = legacy;
        bad["force_std"] = serde_json::json!([1.0, 9.0]);
        let err = serde_json::from_value::<Normalisation>(bad).expect_err("disagreeing legacy form");
        assert!(err.to_string().contains("disagree"), "{err}");
        assert!(serde_json::from_str::<Normalisation>(r#"{"mean": [0.0]}"#).is_err());
    }

    #[test]
    fn split_codes_and_names() {
        for s in Split::ALL {
            assert_eq!(Split::from_code(s.code()), Some(s));
            assert_eq!(s.as_str().parse::<Split>(), Ok(s));
        }
        assert_eq!(Split::from_code(3), None);
        assert_eq!("Validation".parse::<Split>(), Ok(Split::Val));
        assert_eq!("dev".parse::<Split>(), Err(UnknownSplit { name: "dev".into() }));
    }
}
