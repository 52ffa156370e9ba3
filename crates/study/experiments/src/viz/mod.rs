//! pia's figures, drawn once for every command that makes one.
//!
//! - [`plot_run`]: one run file as a PNG — the scenario's map with both trajectories
//!   and the button presses, the wrist force over time with the human's role (`pia plot`,
//!   `pia demo`).
//! - [`plot_horizon`]: each predictor's error and success rate over the horizon
//!   (`pia evaluate`).
//! - [`force_over_time`], [`role_shares`], [`trajectories`]: the A/B report's
//!   figures (Fig. 10, Fig. 14 and the runs on their maps), from plain series so any
//!   study's results can be drawn.
//!
//! One palette ([`role_colour`] keyed by [`Role`](pia_forcemodel::Role),
//! [`condition_colour`], [`predictor_colour`]) and one embedded font (DejaVu Sans, no
//! system fonts) serve them all; the map panel (a scenario's walls, boxes, signs and decision
//! points on an equal-scale chart) is the same in a run's figure and in the report.

mod figures;
mod map;
mod run;
mod style;

pub use figures::{
    BarSeries, ForceCurve, HorizonSeries, ReliabilitySeries, TrajectoryPanel, TrajectoryRun, force_over_time, grouped_bars,
    plot_horizon, plot_reliability, role_shares, trajectories,
};
pub use run::{HEIGHT, PlotSummary, WIDTH, plot_run};
pub use style::{VizError, condition_colour, font, predictor_colour, register_font, role_colour, role_colour_by_name};
