//! What a controller node is built from: plain data, no simulator, no scenario files.
//!
//! A robot's own graph fills a [`NodeSetup`] from its configuration (or leaves the map
//! and goal to ROS); the simulated lab fills one from a scenario and a condition. Both
//! then build the same [`ControlNode`].

use pia_forcemodel::{Map, Params, ParamsError, RobotRole, Vec2};

use crate::node::{Condition, ControlNode, NodeConfig, NodeConfigError};

/// A controller node's parameters, node settings, map and goal.
#[derive(Debug, Clone, Default)]
pub struct NodeSetup {
    /// The force model's parameters (the robot's role among them).
    pub params: Params,
    /// The node's settings: condition, timeouts, frames, laser mount.
    pub node: NodeConfig,
    /// The map the planner plans on (`None`: none until ROS sends one; the goal is then
    /// the only waypoint).
    pub map: Option<Map>,
    /// The goal (`None`: the base stands still until ROS sends one).
    pub goal: Option<Vec2>,
}

/// A [`NodeSetup`] that cannot run.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// Parameters that do not validate.
    #[error(transparent)]
    Params(#[from] ParamsError),
    /// Node settings that do not validate at the parameters' control rate.
    #[error(transparent)]
    Node(#[from] NodeConfigError),
    /// A goal that is not a finite point.
    #[error("goal ({x}, {y}) is not a finite point")]
    Goal {
        /// x [m].
        x: f64,
        /// y [m].
        y: f64,
    },
}

impl NodeSetup {
    /// The node, after validating the parameters, the node settings (at the
    /// parameters' control rate) and the goal. A `leader` or `follower` condition sets the
    /// robot's role in the parameters (and merges as `baseline`); `paper` is refused.
    ///
    /// # Errors
    /// [`SetupError`] for parameters or settings that do not validate, or a goal that
    /// is not finite.
    pub fn build(mut self) -> Result<ControlNode, SetupError> {
        // Round 1's conditions are the robot's role, with the force model alone.
        match self.node.condition {
            Condition::Leader => self.params.situation.robot_role = RobotRole::Leader,
            Condition::Follower => self.params.situation.robot_role = RobotRole::Follower,
            _ => {}
        }
        self.params.validate()?;
        self.node.validate(self.params.controller.rate_hz)?;
        if let Some(g) = self.goal
            && !(g.x.is_finite() && g.y.is_finite())
        {
            return Err(SetupError::Goal { x: g.x, y: g.y });
        }
        let mut node = ControlNode::new(self.params, self.map, self.node);
        if let Some(g) = self.goal {
            node.set_goal(g);
        }
        Ok(node)
    }
}
