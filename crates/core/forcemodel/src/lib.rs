//! The Perception–Intention–Action force model: perception, planner, roles and the PD controller, pure and I/O-free.
//!
//! This crate is pia's core. It implements Sections 4.1–4.2 of Domínguez-Vidal &
//! Sanfeliu's PIA-cycle paper: obstacle repulsion (eq. 3), goal attraction (eq. 4),
//! weights and normalisation (eq. 5–7, 16–19), the human's force at frame C
//! (eq. 8–10), implicit intention and the five roles (eq. 11), explicit intentions as
//! timed virtual obstacles, configurations and routes (eq. 12), situation awareness
//! (eq. 13–15) and the PD task controller (eq. 20), with the paper's parameters as
//! defaults ([`Params`]). Zenoh, clocks, MCAP and the simulator are adapters around
//! [`Controller::step`]; nothing here does I/O except [`Map::from_file`].
//!
//! ```
//! use pia_forcemodel::{Controller, Inputs, HumanInput, ObstacleInput, Params, Pose2, Role, Vec2};
//!
//! // The paper's controller exactly: the role is read from this step's force alone.
//! // (`Params::default()` holds a role as a state: taken after 1.5 s of evidence.)
//! let mut c = Controller::new(Params::paper_strict(), None);
//! let inputs = Inputs {
//!     time_s: 0.0,
//!     pose: Pose2::new(0.0, 0.0, 0.0),
//!     goal: Vec2::new(5.0, 0.0),
//!     obstacles: ObstacleInput::Points(vec![Vec2::new(1.0, 0.8)]),
//!     human: HumanInput::AtC(Vec2::new(4.0, 0.5)),
//!     ..Inputs::default()
//! };
//! let (cmd, diag) = c.step(&inputs, 0.1);
//! assert_eq!(diag.role, Role::Collaborative);
//! assert!(diag.i_im > 0.9);
//! assert!(cmd.linear > 0.0 && cmd.linear <= c.params().controller.v_lin_max);
//! ```

mod controller;
mod environment;
mod error;
mod geometry;
mod governor;
mod human;
mod intention;
mod limits;
mod map;
mod params;
mod partnership;
mod perception;
mod planner;
mod robot;
mod situation;
mod yielding;

pub use controller::{
    Command, Controller, Counters, Diagnostics, HumanInput, Inputs, ObstacleInput, StopReason, validate, within_limits,
};
pub use environment::{
    EnvironmentForce, ObstacleForce, attraction_vector, eq3_obstacle_repulsion, eq4_goal_attraction, eq5_environment_force,
    eq17_normalisation_weight, eq18_normalise_repulsion, repulsion_vectors,
};
pub use error::{InputError, MapError, ParamsError};
pub use geometry::{Pose2, Vec2, point_segment, saturate, signed_angle, wrap_angle};
pub use governor::free_travel;
pub use human::{
    GRAVITY, ImplicitIntention, Role, WrenchReading, eq10_human_force_at_c, eq11_implicit_intention, saturate_human_force,
};
pub use intention::{ActiveIntention, Button, ButtonPress, Configuration, Effect, Intentions, PressContext, RejectedPress};
pub use limits::{LIMITS, Limits};
pub use map::{Decision, Map, MapSpec, OccupancyView, ray_segment};
pub use params::{
    ControllerParams, EnvironmentParams, HumanParams, IntentionParams, Params, PartnerParams, PerceptionParams, PlannerParams,
    RobotRole, SituationParams,
};
pub use partnership::{BehindSteering, ForceFilter, PartnershipParams, RoleTracker};
pub use perception::{MAX_SOR_K, Obstacle, PartnerZone, Perception, PerceptionStats, Scan};
pub use planner::{Disk, PlanOutcome, PlanRequest, PlanStatus, Planner, path_length};
pub use robot::{RobotGeometry, TIAGO};
pub use situation::{Pd, TaskForce, eq13_human_contribution, eq14_task_force, eq15_normalised_task_force};
