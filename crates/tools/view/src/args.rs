//! `--view` as a command's flags (feature `args`): the binary and the robot's processes
//! flatten [`ViewArgs`] into each command that can show its run. It links no recording
//! format (`pia view`, a recorded run's view, is [`crate::cli`]).

use std::net::SocketAddr;
use std::path::Path;

use pia_msgs::Topics;

use crate::{DEFAULT_VIEW_ADDR, View, ViewError, ViewStatic};

/// `--view [ADDR]` and `--view-remote`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ViewArgs {
    /// Serve a live, read-only view for Foxglove or Lichtblick (the Foxglove WebSocket protocol) at ADDR; given alone, 127.0.0.1:8765 (ws://, reachable from this machine only).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = DEFAULT_VIEW_ADDR)]
    pub view: Option<SocketAddr>,
    /// Let --view bind beyond the loopback. On the secure wire (a --zenoh-config of `pia secure init`) it then serves wss:// only, with that role's certificate (clients trust the folder's ca.pem); without one anyone who reaches the address sees the run.
    #[arg(long, requires = "view")]
    pub view_remote: bool,
}

impl ViewArgs {
    /// The view, started (its address logged), when `--view` was given; `zenoh_config`
    /// is the process's Zenoh configuration (beside which a secure one keeps its
    /// certificate).
    ///
    /// # Errors
    /// As [`View::start_for`].
    pub fn start(
        &self,
        zenoh_config: Option<&Path>,
        topics: &Topics,
        fixed: ViewStatic,
        real_time: bool,
    ) -> Result<Option<View>, ViewError> {
        let remote = self.view_remote.then_some(zenoh_config);
        self.view.map(|addr| View::start_for(addr, remote, topics, fixed, real_time)).transpose()
    }
}

impl ViewStatic {
    /// The map (as an occupancy grid, 5 cm cells) and decision points of a scenario.
    ///
    /// # Errors
    /// The scenario's map does not build.
    pub fn of_scenario(scn: &pia_control::Scenario) -> Result<ViewStatic, pia_control::ScenarioError> {
        let map = scn.build_map()?;
        let decisions = map.spec().decisions.iter().map(|d| d.at).collect();
        Ok(ViewStatic { map: Some(pia_control::occupancy_grid(&map, 0.05, 0.0)), decisions })
    }
}
