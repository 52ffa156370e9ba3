//! The controller node's core: ROS 2 messages in, [`Controller::step`] at 10 Hz, `cmd_vel` out, with every safety fallback.
//!
//! [`ControlNode`] is pure: it holds the newest scan, odometry, wrist wrench,
//! human pose, button presses and force prediction, and on each [`ControlNode::tick`]
//! builds the force model's [`Inputs`] and returns a `geometry_msgs/Twist`. The
//! simulator calls it in-process; the live controller wraps it with Zenoh. Both run
//! exactly this code.
//!
//! Fallbacks (each counted in [`NodeCounters`]): no scan or odometry for
//! `sensor_timeout_s` (300 ms) → zero velocity; a prediction older than
//! `prediction_max_age_s` (200 ms) or a predictor whose liveliness is lost →
//! the force model alone; button presses in a condition without buttons → ignored.
//!
//! ```
//! use pia_control::{Condition, ControlNode, NodeConfig};
//! use pia_forcemodel::{Params, Vec2};
//!
//! let mut node = ControlNode::new(Params::default(), None, NodeConfig::default());
//! node.set_goal(Vec2::new(3.0, 0.0));
//! // No sensors yet: the node commands zero velocity and says why.
//! let out = node.tick(0.0);
//! assert_eq!(out.twist.linear.x, 0.0);
//! assert!(out.fallback.is_some());
//! assert_eq!(NodeConfig::default().condition, Condition::Baseline);
//! ```

pub mod ask;
mod config;
mod node;
mod publish;
mod scenario;
mod setup;
mod step;

pub use config::{ControlConfig, ControlConfigError};
pub use node::{
    Condition, ControlNode, Fallback, FrameIds, NodeConfig, NodeConfigError, NodeCounters, NodeError, TickOutput,
    UnknownCondition,
};
pub use publish::{MAP_FRAME, env_force_msg, goal_pose, occupancy_grid, tick_diagnostics};
pub use scenario::{ButtonSet, RunCondition, Scenario, ScenarioCondition, ScenarioError, Sign, Task};
pub use setup::{NodeSetup, SetupError};
pub use step::{Step, StepError};
