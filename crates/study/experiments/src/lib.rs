//! The paper's experiments as plans: cohorts, conditions, counterbalancing,
//! statistics and the A/B report.
//!
//! The `pia ab` command calls, in order: [`plan::Plan::load`], [`runner::run_plan`] (or
//! [`runner::run_plan_with`] and a live [`runner::RunExecutor`]), then
//! [`report::write_report`].

pub mod analyze;
pub mod cohort;
pub mod inspect;
pub mod plan;
pub mod report;
pub mod runner;
pub mod stats;
pub mod study;
pub mod verdict;
pub mod viz;

/// The round-2 conditions' labels as the runs carry them ([`pia_sim::Condition`]'s
/// names; a paper condition's label is its scenario's, `exp3`).
pub mod labels {
    use pia_sim::Condition;

    /// No predictor, no buttons.
    pub const BASELINE: &str = Condition::Baseline.as_str();
    /// The predictor alone.
    pub const PREDICTOR: &str = Condition::Predictor.as_str();
    /// The buttons alone.
    pub const BUTTONS: &str = Condition::Buttons.as_str();
    /// Both.
    pub const BOTH: &str = Condition::Both.as_str();
    /// Both, and the robot asks when unsure.
    pub const ASK: &str = Condition::Ask.as_str();
}

pub use inspect::{Inspection, TopicLine, inspect, render as render_inspection};
pub use plan::{OrderPolicy, Plan, PlanError, ScheduledRun, schedule};
pub use report::{ReportError, write_report};
pub use runner::{
    InProcess, PlanResults, RunContext, RunExecutor, RunOptions, RunOutput, RunRecord, RunnerError, ServiceHook, StatsFile,
    run_outcome, run_plan, run_plan_with,
};
