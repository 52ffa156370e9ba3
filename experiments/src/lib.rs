//! The paper's experiments as plans: cohorts, conditions, counterbalancing,
//! statistics and the A/B report.

pub mod stats;
