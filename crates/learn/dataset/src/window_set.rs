//! Training windows in memory: [`WindowSet`], frames stored once and shared by the windows that overlap them.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::frames::{self, RunFrames};
use crate::split::Splits;
use crate::window_error::WindowError;
use pia_recordings::RunReader;
use pia_window::{Feature, HUMAN_FORCE, Normalisation, VELOCITY, pair_of};
use pia_window::{InputNormalisation, N_SCALARS, Split, WindowConfig};
mod batch;
mod subsets;

/// One training window: `past` consecutive stored frames from
/// `first_frame` (the input) and its targets (stored with it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Window {
    /// Index of its first past frame in the set's frames.
    pub first_frame: u32,
    /// Index of its run in [`WindowSet::runs`].
    pub run: u32,
    /// Its split (its run's volunteer's).
    pub split: Split,
}

/// One run (or one imported HDF5 file) of a window set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// The run file (as given) or the HDF5 file.
    pub file: String,
    /// The volunteer (`h5:<file stem>` for an HDF5 import).
    pub volunteer: String,
    /// The scenario (`h5` for an HDF5 import).
    pub scenario: String,
    /// The split of its windows.
    pub split: Split,
    /// Grid frames (HDF5: frames read, 20 per case).
    pub frames: u64,
    /// Windows kept.
    pub windows: u64,
    /// The file was cut short; the frames of what was recovered were used.
    pub truncated: bool,
    /// Windows dropped because a frame of theirs lacked a topic.
    pub dropped_for_gaps: u64,
    /// Windows kept with a repaired frame ([`GapPolicy::Repair`](crate::GapPolicy::Repair)).
    pub repaired: u64,
    /// Frames with a topic held over from an earlier frame.
    pub frames_repaired: u64,
    /// Frames at which each topic had no message (before any repair), by topic.
    pub frames_missing: BTreeMap<String, u64>,
    /// Messages that did not decode and were skipped.
    pub undecodable_messages: u64,
    /// Messages with a finite value beyond the plausibility limits, skipped.
    #[serde(default)]
    pub implausible_messages: u64,
    /// Messages whose header stamp is more than a minute from their log time (counted).
    #[serde(default)]
    pub stamps_off: u64,
    /// HDF5 import: the case id of each of its windows, in window order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub case_ids: Vec<String>,
    /// What the build noticed about the run: a log sheet that disagrees with the
    /// recording's metadata, a goal taken from the sheet.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// How the run ended (`goal`, `timeout`, `collision`, ...) from its `pia_outcome`
    /// record; absent where the recording has none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outcome: Option<String>,
}

impl RunSummary {
    pub(crate) fn new(file: String, volunteer: String, scenario: String) -> RunSummary {
        RunSummary {
            file,
            volunteer,
            scenario,
            split: Split::Train,
            frames: 0,
            windows: 0,
            truncated: false,
            dropped_for_gaps: 0,
            repaired: 0,
            frames_repaired: 0,
            frames_missing: BTreeMap::new(),
            undecodable_messages: 0,
            implausible_messages: 0,
            stamps_off: 0,
            case_ids: Vec::new(),
            notes: Vec::new(),
            outcome: None,
        }
    }
}

/// What a window set holds and what was left out building it, summed over its runs.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Counts {
    /// Runs (HDF5 files count one each).
    pub runs: u64,
    /// Runs whose file was truncated.
    pub runs_truncated: u64,
    /// Runs too short (or too gappy) for a single window.
    pub runs_without_windows: u64,
    /// Grid frames of all runs.
    pub frames: u64,
    /// Frames stored (each shared by the windows that overlap it).
    pub frames_stored: u64,
    /// Windows in all.
    pub windows: u64,
    /// Training windows.
    pub windows_train: u64,
    /// Validation windows.
    pub windows_val: u64,
    /// Test windows.
    pub windows_test: u64,
    /// Windows dropped because a frame of theirs lacked a topic.
    pub dropped_for_gaps: u64,
    /// Windows kept with a repaired frame.
    pub repaired: u64,
    /// Frames with a topic held over from an earlier frame.
    pub frames_repaired: u64,
    /// Frames at which each topic had no message (before any repair), by topic.
    pub frames_missing: BTreeMap<String, u64>,
    /// Messages that did not decode and were skipped.
    pub undecodable_messages: u64,
    /// Messages beyond the plausibility limits, skipped.
    #[serde(default)]
    pub implausible_messages: u64,
    /// Messages whose header stamp is more than a minute from their log time.
    #[serde(default)]
    pub stamps_off: u64,
}

/// A batch for the trainer (see [`WindowSet::fill_batch`] for the layout).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Batch {
    /// Windows in the batch (`B`).
    pub size: usize,
    /// `B × past × map_cells × map_cells`, 0 or 1.
    pub maps: Vec<f32>,
    /// `B × past × width`, normalised: each frame's scalars, then its optional inputs.
    pub scalars: Vec<f32>,
    /// `B × future × 2` future human force \[N\], not normalised.
    pub targets: Vec<f32>,
    /// `B × future × 2` future velocity (linear m/s, angular rad/s), not normalised.
    pub future_velocity: Vec<f32>,
}

/// Training windows: frames stored once, windows as (first frame, run,
/// split) plus their targets.
///
/// # Memory
///
/// A frame is its bit-packed map (`⌈map_cells² / 8⌉` bytes: 1250 for
/// 100 × 100) and 12 f32 scalars: 1298 bytes. A window adds a 12-byte index
/// entry and its targets (10 × 2 force + 10 × 2 velocity f32, 160 bytes):
/// 172 bytes. Windows of a run overlap and share its frames, so a long run
/// costs about 1298 + 172 = 1470 bytes per window with stride 1 (the 20 maps
/// of a window as f32 would be 800 kB). The paper's 246 runs of about 60 s
/// (601 frames, 572 windows each) need about 210 MB
/// ([`WindowConfig::estimate_bytes`]). Maps become f32 only in
/// [`fill_batch`](WindowSet::fill_batch), per batch.
///
/// A window's frames are its *past* frames; its targets are the human force
/// and velocity of the `future` frames after them (each force in its own
/// frame's base frame, as the sensor measures it), copied into the window.
#[derive(Clone, PartialEq)]
pub struct WindowSet {
    pub(crate) config: WindowConfig,
    /// `frames × map_bytes`: bit `i` of a frame (byte `i / 8`, bit `i % 8`)
    /// is cell `i = ix · map_cells + iy`.
    pub(crate) maps: Vec<u8>,
    /// Raw scalars per frame.
    pub(crate) scalars: Vec<[f32; N_SCALARS]>,
    /// `frames × input_width` raw optional inputs ([`WindowConfig::inputs`]; empty without).
    pub(crate) inputs: Vec<f32>,
    pub(crate) windows: Vec<Window>,
    /// `windows × future × 2`.
    pub(crate) future_force: Vec<f32>,
    /// `windows × future × 2`.
    pub(crate) future_velocity: Vec<f32>,
    pub(crate) runs: Vec<RunSummary>,
    pub(crate) splits: Splits,
    pub(crate) normalisation: Option<Normalisation>,
    /// The optional inputs' statistics on the same frames (`None` without inputs).
    pub(crate) input_normalisation: Option<InputNormalisation>,
}

impl std::fmt::Debug for WindowSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WindowSet")
            .field("windows", &self.windows.len())
            .field("frames", &self.scalars.len())
            .field("runs", &self.runs.len())
            .field("splits", &self.splits)
            .field("normalisation", &self.normalisation)
            .finish_non_exhaustive()
    }
}

/// The run's volunteer and scenario from somewhere other than its metadata.
pub(crate) type Lookup<'a> = &'a dyn Fn(&Path) -> Option<RunFacts>;

/// What is known of a run from outside it: a runs folder's `manifest.json` row or a
/// log sheet's row.
#[derive(Debug, Clone, Default)]
pub(crate) struct RunFacts {
    pub(crate) volunteer: String,
    pub(crate) scenario: String,
    /// The goal [m], odometry frame, for a recording without a goal topic.
    pub(crate) goal: Option<[f64; 2]>,
    /// A log sheet's row wins over the recording's own metadata; a manifest's does not.
    pub(crate) authoritative: bool,
    /// Where it came from, for the notes (`log sheet line 4`).
    pub(crate) source: String,
    /// The scenario's map, for recomputing the environment force.
    pub(crate) map: Option<pia_forcemodel::Map>,
}

impl WindowSet {
    pub(crate) fn empty(config: WindowConfig) -> WindowSet {
        WindowSet {
            config,
            maps: Vec::new(),
            scalars: Vec::new(),
            inputs: Vec::new(),
            windows: Vec::new(),
            future_force: Vec::new(),
            future_velocity: Vec::new(),
            runs: Vec::new(),
            splits: Splits::default(),
            normalisation: None,
            input_normalisation: None,
        }
    }

    /// Builds the windows of the run files `paths` (ROS 2 MCAP, as `pia
    /// simulate` writes them), splits them by volunteer (the runs' `pia_run`
    /// metadata) and computes the normalisation on the training split.
    ///
    /// Each run's frames lie on a `dt_s` grid from its first odometry
    /// message (messages are matched by their MCAP log time). Per frame: the
    /// scan's occupancy grid; the human force at frame C by eq. 10 from the
    /// wrist reading and the robot's acceleration (odometry's backward
    /// difference and `v·ω`), before the 12 N saturation; the environment
    /// force rotated from the world into the base frame; odometry's linear and
    /// angular velocity; the goal's distance and bearing in the base frame.
    /// A grid time missing a topic is a gap, handled by
    /// [`WindowConfig::gap_policy`] and counted. A truncated run gives the
    /// windows of what was recovered and is counted as truncated.
    ///
    /// # Errors
    /// [`WindowError::Config`]; [`WindowError::Read`] for a file that is not
    /// a readable run; [`WindowError::MissingTopic`] naming the topic and the
    /// run; [`WindowError::MissingVolunteer`]; [`WindowError::NonFinite`];
    /// [`WindowError::EmptySplit`].
    pub fn build_from_runs<P: AsRef<Path>>(paths: &[P], cfg: &WindowConfig) -> Result<WindowSet, WindowError> {
        WindowSet::build_with(paths, cfg, &|_| None)
    }

    pub(crate) fn build_with<P: AsRef<Path>>(
        paths: &[P],
        cfg: &WindowConfig,
        lookup: Lookup<'_>,
    ) -> Result<WindowSet, WindowError> {
        cfg.validate()?;
        let mut set = WindowSet::empty(cfg.clone());
        for path in paths {
            let path = path.as_ref();
            let name = path.display().to_string();
            let reader = RunReader::open(path).map_err(|source| WindowError::Read { path: path.to_owned(), source })?;
            let known = lookup(path);
            let own = reader.metadata().filter(|m| !m.volunteer.is_empty());
            let mut notes = Vec::new();
            let (volunteer, scenario) = match (own, &known) {
                (own, Some(k)) if k.authoritative => {
                    if let Some(m) = own {
                        if m.volunteer != k.volunteer {
                            notes.push(format!(
                                "{} says volunteer {:?}, the recording's pia_run {:?}: the sheet wins",
                                k.source, k.volunteer, m.volunteer
                            ));
                        }
                        if !k.scenario.is_empty() && !m.scenario.is_empty() && m.scenario != k.scenario {
                            notes.push(format!(
                                "{} says scenario {:?}, the recording's pia_run {:?}: the sheet wins",
                                k.source, k.scenario, m.scenario
                            ));
                        }
                    }
                    let scenario = if k.scenario.is_empty() {
                        own.map(|m| m.scenario.clone()).unwrap_or_default()
                    } else {
                        k.scenario.clone()
                    };
                    (k.volunteer.clone(), scenario)
                }
                (Some(m), _) => (m.volunteer.clone(), m.scenario.clone()),
                (None, Some(k)) => (k.volunteer.clone(), k.scenario.clone()),
                (None, None) => return Err(WindowError::MissingVolunteer { run: name }),
            };
            let goal = known.as_ref().and_then(|k| k.goal.map(|g| (g, k.source.clone())));
            let has_tf_static = reader.topics().iter().any(|t| t.topic == cfg.topics.tf_static && t.count > 0);
            if !has_tf_static {
                let [mx, my, myaw] = cfg.laser_mount;
                notes.push(format!(
                    "no {}: the laser mount [{mx}, {my}, {myaw}] and the wrist sensor's orientation come from the window config",
                    cfg.topics.tf_static
                ));
            }
            let map = known.as_ref().and_then(|k| k.map.as_ref());
            let frames = frames::extract(&reader, &name, cfg, goal.as_ref().map(|(g, _)| *g), map)?;
            let outcome =
                reader.metadata_records().get(pia_recordings::OUTCOME_METADATA).and_then(pia_recordings::RunOutcome::from_map);
            if frames.goal_from_sheet
                && let Some((g, source)) = &goal
            {
                notes.push(format!("no goal topic: the goal ({:.3}, {:.3}) m from {source}", g[0], g[1]));
            }
            if frames.env_recomputed {
                let [mx, my, myaw] = cfg.laser_mount;
                let planner =
                    if map.is_some() { "the planner on the scenario's map" } else { "no map: the goal attracts directly" };
                let partner = if frames.human_tracked { "the recorded human pose" } else { "the configured partner zone" };
                notes.push(format!(
                    "no {}: F_E,C^norm recomputed from {} and {} by the force model ({planner}; partner excluded by {partner}; laser mount [{mx}, {my}, {myaw}] from the window config)",
                    cfg.topics.env_force, cfg.topics.scan, cfg.topics.odom
                ));
            }
            drop(reader);
            let mut summary = RunSummary::new(name, volunteer, scenario);
            summary.notes = notes;
            summary.outcome = outcome.map(|o| o.outcome);
            set.push_run(&frames, summary)?;
        }
        let volunteers: Vec<&str> = set.runs.iter().map(|r| r.volunteer.as_str()).collect();
        set.splits = Splits::by_volunteer(&volunteers, cfg)?;
        for run in &mut set.runs {
            run.split = set.splits.of(&run.volunteer).unwrap_or(Split::Train);
        }
        for w in &mut set.windows {
            w.split = set.runs[w.run as usize].split;
        }
        set.normalisation = set.compute_normalisation();
        set.input_normalisation = set.compute_input_normalisation();
        Ok(set)
    }

    /// Appends a run's windows: every `stride`-th start whose `past + future`
    /// frames are all complete; stores the frames they use as past frames.
    fn push_run(&mut self, f: &RunFrames, mut summary: RunSummary) -> Result<(), WindowError> {
        let (past, future, stride) = (self.config.past, self.config.future, self.config.stride);
        let total = past + future;
        let run = u32::try_from(self.runs.len()).map_err(|_| self.too_many(&summary.file))?;
        let prefix = |flags: &[bool]| {
            let mut p = Vec::with_capacity(flags.len() + 1);
            p.push(0usize);
            for (i, &b) in flags.iter().enumerate() {
                p.push(p[i] + usize::from(b));
            }
            p
        };
        let incomplete: Vec<bool> = f.complete.iter().map(|c| !c).collect();
        let (bad, rep) = (prefix(&incomplete), prefix(&f.repaired));
        let mut kept = Vec::new();
        if f.n >= total {
            for s in (0..=f.n - total).step_by(stride) {
                if bad[s + total] == bad[s] {
                    kept.push(s);
                    if rep[s + total] > rep[s] {
                        summary.repaired += 1;
                    }
                } else {
                    summary.dropped_for_gaps += 1;
                }
            }
        }
        let mut used = vec![false; f.n];
        for &s in &kept {
            used[s..s + past].fill(true);
        }
        let map_bytes = self.config.map_bytes();
        let mut new_index = vec![0u32; f.n];
        for k in (0..f.n).filter(|&k| used[k]) {
            new_index[k] = u32::try_from(self.scalars.len()).map_err(|_| self.too_many(&summary.file))?;
            self.maps.extend_from_slice(&f.maps[k * map_bytes..(k + 1) * map_bytes]);
            self.scalars.push(f.scalars[k]);
            let w = self.config.input_width();
            self.inputs.extend_from_slice(&f.inputs[k * w..(k + 1) * w]);
        }
        let frame = self.config.target_frame;
        let heading = |v: &[f32; N_SCALARS]| [v[Feature::PoseCosYaw.index()], v[Feature::PoseSinYaw.index()]];
        for &s in &kept {
            self.windows.push(Window { first_frame: new_index[s], run, split: summary.split });
            // The targets in the base frame the config names: their own tick's, or the last past tick's.
            let heading_t = heading(&f.scalars[s + past - 1]);
            for k in s + past..s + total {
                let v = &f.scalars[k];
                let force = [v[HUMAN_FORCE.start], v[HUMAN_FORCE.start + 1]];
                self.future_force.extend_from_slice(&frame.express(force, heading(v), heading_t));
                self.future_velocity.extend_from_slice(&v[VELOCITY]);
            }
        }
        debug_assert_eq!(self.future_force.len(), self.windows.len() * future * 2);
        summary.frames = f.n as u64;
        summary.windows = kept.len() as u64;
        summary.truncated = f.truncated;
        summary.frames_repaired = f.repaired.iter().filter(|r| **r).count() as u64;
        summary.frames_missing = f.missing.clone();
        summary.undecodable_messages = f.undecodable;
        summary.implausible_messages = f.implausible;
        summary.stamps_off = f.stamps_off;
        self.runs.push(summary);
        Ok(())
    }

    fn too_many(&self, run: &str) -> WindowError {
        WindowError::TooManyFrames { run: run.to_owned(), frames: self.scalars.len() as u64, max: u64::from(u32::MAX) }
    }

    /// Which stored frames are past frames of a training window.
    fn training_frames(&self) -> Vec<bool> {
        let mut used = vec![false; self.scalars.len()];
        for w in self.windows.iter().filter(|w| w.split == Split::Train) {
            let first = w.first_frame as usize;
            used[first..first + self.config.past].fill(true);
        }
        used
    }

    /// Normalisation over the distinct past frames of the training windows.
    pub(crate) fn compute_normalisation(&self) -> Option<Normalisation> {
        let used = self.training_frames();
        Normalisation::from_frames(self.scalars.iter().zip(&used).filter(|(_, u)| **u).map(|(s, _)| s))
    }

    /// The optional inputs' statistics over the same frames; `None` without inputs.
    pub(crate) fn compute_input_normalisation(&self) -> Option<InputNormalisation> {
        let width = self.config.input_width();
        if width == 0 {
            return None;
        }
        let used = self.training_frames();
        InputNormalisation::from_frames(width, self.inputs.chunks_exact(width).zip(&used).filter(|(_, u)| **u).map(|(s, _)| s))
    }

    /// The optional inputs' statistics (the training split's, as
    /// [`normalisation`](WindowSet::normalisation)); `None` for a set without inputs.
    pub fn input_normalisation(&self) -> Option<&InputNormalisation> {
        self.input_normalisation.as_ref()
    }

    /// How many optional inputs each frame has ([`WindowConfig::inputs`]).
    pub fn input_width(&self) -> usize {
        self.config.input_width()
    }

    /// The same set with `normalisation` (e.g. a training set's, for a
    /// validation or test set imported alone).
    pub fn with_normalisation(mut self, normalisation: &Normalisation) -> WindowSet {
        self.normalisation = Some(normalisation.clone());
        self
    }

    /// The same set with the optional inputs' statistics `normalisation` (a model's, for
    /// windows it was not trained on: see [`with_normalisation`](WindowSet::with_normalisation)).
    pub fn with_input_normalisation(mut self, normalisation: Option<&InputNormalisation>) -> WindowSet {
        self.input_normalisation = normalisation.cloned();
        self
    }

    /// The normalisation statistics: the training split's, or those given by
    /// [`with_normalisation`](WindowSet::with_normalisation); `None` for a
    /// set without training windows until they are given.
    pub fn normalisation(&self) -> Option<&Normalisation> {
        self.normalisation.as_ref()
    }

    /// The config the windows were built with.
    pub fn config(&self) -> &WindowConfig {
        &self.config
    }

    /// The volunteers of each split.
    pub fn splits(&self) -> &Splits {
        &self.splits
    }

    /// The runs (or imported files), indexed by [`Window::run`].
    pub fn runs(&self) -> &[RunSummary] {
        &self.runs
    }

    /// Every window.
    pub fn windows(&self) -> &[Window] {
        &self.windows
    }

    /// Windows in all.
    pub fn len(&self) -> usize {
        self.windows.len()
    }

    /// Whether the set has no window.
    pub fn is_empty(&self) -> bool {
        self.windows.is_empty()
    }

    /// Windows in `split`.
    pub fn len_split(&self, split: Split) -> usize {
        self.windows.iter().filter(|w| w.split == split).count()
    }

    /// The indices of the windows in `split`, ascending.
    pub fn indices(&self, split: Split) -> Vec<usize> {
        self.windows.iter().enumerate().filter(|(_, w)| w.split == split).map(|(i, _)| i).collect()
    }

    /// Frames stored.
    pub fn frame_count(&self) -> usize {
        self.scalars.len()
    }

    /// Bytes the frames and windows take in memory (and on disk, less headers).
    pub fn memory_bytes(&self) -> u64 {
        self.scalars.len() as u64 * self.config.frame_bytes() as u64
            + self.windows.len() as u64 * self.config.window_bytes() as u64
    }

    /// [`memory_bytes`](WindowSet::memory_bytes) per window (0 without windows).
    pub fn bytes_per_window(&self) -> f64 {
        if self.windows.is_empty() { 0.0 } else { self.memory_bytes() as f64 / self.windows.len() as f64 }
    }

    /// The counts over all runs.
    pub fn counts(&self) -> Counts {
        let mut c = Counts {
            runs: self.runs.len() as u64,
            frames_stored: self.scalars.len() as u64,
            windows: self.windows.len() as u64,
            ..Counts::default()
        };
        for r in &self.runs {
            c.runs_truncated += u64::from(r.truncated);
            c.runs_without_windows += u64::from(r.windows == 0);
            c.frames += r.frames;
            c.dropped_for_gaps += r.dropped_for_gaps;
            c.repaired += r.repaired;
            c.frames_repaired += r.frames_repaired;
            c.undecodable_messages += r.undecodable_messages;
            c.implausible_messages += r.implausible_messages;
            c.stamps_off += r.stamps_off;
            for (topic, n) in &r.frames_missing {
                *c.frames_missing.entry(topic.clone()).or_default() += n;
            }
        }
        for w in &self.windows {
            match w.split {
                Split::Train => c.windows_train += 1,
                Split::Val => c.windows_val += 1,
                Split::Test => c.windows_test += 1,
            }
        }
        c
    }

    fn get(&self, index: usize) -> Result<&Window, WindowError> {
        self.windows.get(index).ok_or(WindowError::WindowIndex { index, len: self.windows.len() })
    }

    /// Window `index`.
    ///
    /// # Errors
    /// [`WindowError::WindowIndex`] past the end.
    pub fn window(&self, index: usize) -> Result<&Window, WindowError> {
        self.get(index)
    }

    /// The run (or imported file) window `index` comes from.
    ///
    /// # Errors
    /// [`WindowError::WindowIndex`] past the end.
    pub fn run_of(&self, index: usize) -> Result<&RunSummary, WindowError> {
        let w = self.get(index)?;
        self.runs.get(w.run as usize).ok_or(WindowError::WindowIndex { index, len: self.windows.len() })
    }

    fn past_frames(&self, index: usize) -> Result<&[[f32; N_SCALARS]], WindowError> {
        let first = self.get(index)?.first_frame as usize;
        Ok(&self.scalars[first..first + self.config.past])
    }

    /// The raw (not normalised) scalars of window `index`'s past frames, oldest first.
    ///
    /// # Errors
    /// [`WindowError::WindowIndex`] past the end.
    pub fn raw_past_scalars(&self, index: usize) -> Result<Vec<[f32; N_SCALARS]>, WindowError> {
        Ok(self.past_frames(index)?.to_vec())
    }

    /// The raw optional inputs of window `index`'s past frames, oldest first:
    /// `past × input_width` values, each frame's in [`pia_window::input_names`] order
    /// (empty for a set without inputs).
    ///
    /// # Errors
    /// [`WindowError::WindowIndex`] past the end.
    pub fn raw_past_inputs(&self, index: usize) -> Result<&[f32], WindowError> {
        let (first, w) = (self.get(index)?.first_frame as usize, self.config.input_width());
        Ok(&self.inputs[first * w..(first + self.config.past) * w])
    }

    /// The human force at frame C \[N\] of window `index`'s past frames, oldest
    /// first (for baselines that need no maps: persistence, linear AR).
    ///
    /// # Errors
    /// [`WindowError::WindowIndex`] past the end.
    pub fn raw_past_force(&self, index: usize) -> Result<Vec<[f32; 2]>, WindowError> {
        Ok(self.past_frames(index)?.iter().map(|s| pair_of(s, HUMAN_FORCE)).collect())
    }

    /// The velocity (linear m/s, angular rad/s) of window `index`'s past frames, oldest first.
    ///
    /// # Errors
    /// [`WindowError::WindowIndex`] past the end.
    pub fn raw_past_velocity(&self, index: usize) -> Result<Vec<[f32; 2]>, WindowError> {
        Ok(self.past_frames(index)?.iter().map(|s| pair_of(s, VELOCITY)).collect())
    }

    fn pairs(v: &[f32]) -> Vec<[f32; 2]> {
        v.chunks_exact(2).map(|c| [c[0], c[1]]).collect()
    }

    /// The targets of window `index`: the human force \[N\] of the `future`
    /// frames after its past frames, each in its own frame's base frame.
    ///
    /// # Errors
    /// [`WindowError::WindowIndex`] past the end.
    pub fn future_force(&self, index: usize) -> Result<Vec<[f32; 2]>, WindowError> {
        self.get(index)?;
        let n = self.config.future * 2;
        Ok(Self::pairs(&self.future_force[index * n..(index + 1) * n]))
    }

    /// The velocity (linear m/s, angular rad/s) of the `future` frames after window `index`'s past frames.
    ///
    /// # Errors
    /// [`WindowError::WindowIndex`] past the end.
    pub fn future_velocity(&self, index: usize) -> Result<Vec<[f32; 2]>, WindowError> {
        self.get(index)?;
        let n = self.config.future * 2;
        Ok(Self::pairs(&self.future_velocity[index * n..(index + 1) * n]))
    }

    fn map_of(&self, index: usize, frame: usize) -> Result<&[u8], WindowError> {
        let past = self.config.past;
        if frame >= past {
            return Err(WindowError::FrameIndex { frame, past });
        }
        let f = self.get(index)?.first_frame as usize + frame;
        let b = self.config.map_bytes();
        Ok(&self.maps[f * b..(f + 1) * b])
    }

    /// The occupied cells of past frame `frame` (0 = oldest) of window
    /// `index`, ascending. Cell `ix · map_cells + iy`: `ix` along the robot's
    /// heading (x forward; 0 is `map_cells/2` cells behind the robot), `iy`
    /// to its left (0 is `map_cells/2` cells to its right); the robot's base
    /// is at the corner between cells `map_cells/2 − 1` and `map_cells/2` on each axis.
    ///
    /// # Errors
    /// [`WindowError::WindowIndex`], [`WindowError::FrameIndex`].
    pub fn occupied_cells(&self, index: usize, frame: usize) -> Result<Vec<usize>, WindowError> {
        let mut out = Vec::new();
        pia_window::occupied_cells(self.map_of(index, frame)?, self.config.map_bits(), &mut out);
        Ok(out)
    }
}
