//! The simulated lab: the paper's six scenarios, a robot–human pair carrying a bar, simulated volunteers, and every sensor as a ROS 2 message.
//!
//! There is no recorded data to train on and no volunteers to compare conditions
//! with; this crate makes both. A run ([`run_episode`]) integrates the pair at
//! 100 Hz, senses and controls at 10 Hz through the same [`pia_control::ControlNode`]
//! the live controller runs, and hands every message to a sink (an MCAP recorder, a
//! Zenoh publisher, a test). It does no I/O itself except reading scenario files.
//!
//! ```
//! use pia_sim::{Condition, EpisodeOptions, RunCondition, RunId, Scenario, TraitRanges, cohort, run_episode};
//!
//! let scn = Scenario::load("1")?;
//! let v = &cohort(1, 7, &TraitRanges::default())?[0];
//! let cond = RunCondition::resolve(Condition::Paper, &scn);
//! let id = RunId { volunteer: v.id.clone(), condition: cond.label(&scn), seed: 1 };
//! let mut n = 0;
//! let r = run_episode(&scn, v, &cond, &id, &EpisodeOptions::default(), None, &mut |_, _| n += 1)?;
//! assert!(r.duration_s > 0.0 && n > 100);
//! # Ok::<(), pia_sim::SimError>(())
//! ```

mod body;
mod cohort;
mod episode;
mod error;
mod human;
mod pair;
mod partnership;
mod plausibility;
mod sensors;

pub use body::{Body, WalkLimits};
pub use cohort::{MAX_DECISIONS, Range, TraitRanges, Traits, Volunteer, cohort, run_seed};
pub use episode::{
    EpisodeOptions, EpisodeResult, Observation, Outcome, PredictorHook, RequestTally, RunId, Sensed, World, controller_node,
    force_measures, run_episode,
};
pub use error::SimError;
pub use human::{FORCE_RATE, HAPTIC_DELAY_S, Human, INTENT_S, POSTURE_S};
pub use pair::{BETA_BEHIND, BETA_SIDE, Contact, Pair, PairConfig};
pub use partnership::{
    BaseForceSample, MOVING_MPS, OPPOSING_N, PartnershipSummary, RoleSample, RunPartnership, SPEED_CUT_HZ, SpeedSample,
};
pub use pia_control::{ButtonSet, RunCondition, Scenario, ScenarioCondition, ScenarioError, Sign, Task, occupancy_grid};
pub use pia_msgs::{Condition, UnknownCondition};
pub use plausibility::{ForceSample, MotionSample, PlausibilitySummary, RunPlausibility, quantile};
pub use sensors::{SensorConfig, frames, lidar, odometry, pose_stamped, ros_time, tf, tf_static, transmitted_force, wrist_ft};
