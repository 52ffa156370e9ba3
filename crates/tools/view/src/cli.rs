//! `pia view RUN` (feature `cli`): a recorded run's view written to an MCAP. It reads
//! recordings and scenarios: for the binary, never for a robot's graph.

use std::path::PathBuf;

use pia_msgs::Topics;

use crate::{ViewError, ViewStatic};

/// `pia view RUN`: a recorded run's view in one MCAP.
#[derive(Debug, Clone, clap::Args)]
pub struct ExportArgs {
    /// The recording: an MCAP or sqlite3 (.db3) file, or a rosbag2 folder (metadata.yaml and its splits).
    pub run: PathBuf,
    /// The MCAP to write (replaced if it exists); by default beside the run, named RUN.view.mcap.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// Why `pia view` could not write a run's view.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The run could not be read.
    #[error(transparent)]
    Read(#[from] pia_recordings::ReadError),
    /// The scenario the run names has a map that does not build.
    #[error("the map of scenario {scenario}")]
    Map {
        /// The scenario.
        scenario: String,
        /// Why.
        #[source]
        source: pia_control::ScenarioError,
    },
    /// The view could not be written.
    #[error(transparent)]
    View(#[from] ViewError),
}

impl ExportArgs {
    /// Reads the run and writes its view ([`crate::export`]): the map and decision points
    /// of the scenario its metadata names, when pia knows it; messages that do not decode
    /// are left out and counted (`sent` is what was written).
    ///
    /// # Errors
    /// [`ExportError`].
    pub fn run(&self) -> Result<Exported, ExportError> {
        let run = pia_recordings::RunReader::open(&self.run)?;
        let scenario = run.metadata().map(|m| m.scenario.clone()).unwrap_or_default();
        let fixed = match pia_control::Scenario::load(&scenario) {
            Ok(scn) => ViewStatic::of_scenario(&scn).map_err(|source| ExportError::Map { scenario, source })?,
            Err(_) => ViewStatic::default(),
        };
        let out = self.out.clone().unwrap_or_else(|| {
            let stem = self.run.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into());
            self.run.with_file_name(format!("{stem}.view.mcap"))
        });
        let topics = Topics::default();
        let mut undecoded = 0u64;
        let messages = run.messages(&topics).filter_map(|m| match m {
            Ok(s) => Some((s.log_time_ns, s.msg)),
            Err(_) => {
                undecoded += 1;
                None
            }
        });
        let report = crate::export(messages, &topics, &fixed, &out)?;
        Ok(Exported { out, report, undecoded })
    }
}

/// What `pia view` wrote.
#[derive(Debug, Clone)]
pub struct Exported {
    /// The MCAP.
    pub out: PathBuf,
    /// Its counts: `sent` messages written, `ticks` of scene and state.
    pub report: crate::ViewReport,
    /// Messages of the run that did not decode (left out).
    pub undecoded: u64,
}

impl std::fmt::Display for Exported {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (out, r) = (self.out.display(), &self.report);
        write!(f, "{out}: {} messages, {} ticks of scene and state ({} not decoded, left out)", r.sent, r.ticks, self.undecoded)?;
        if r.odometry_scenes > 0 {
            write!(f, "; {} scenes from the odometry where no tick's diagnostics were", r.odometry_scenes)?;
        }
        Ok(())
    }
}
