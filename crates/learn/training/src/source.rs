//! Where windows come from: a trait the dataset's window set implements.

pub use pia_dataset::Split;

use crate::error::TrainError;

/// Reusable buffers of one batch (row-major, see [`pia_model::WindowBatch`]).
#[derive(Debug, Clone)]
pub struct BatchBuffers {
    /// Windows in the batch.
    pub batch: usize,
    /// `B × 20 × cells × cells`, 0 or 1; empty when the grids are given as `cells`.
    pub maps: Vec<f32>,
    /// `B × 20` lists of each frame's occupied cells, ascending (a window set fills
    /// these straight from its bit-packed grids, [`pia_window::occupied_cells`], and no
    /// dense `maps`); empty when the grids are the dense `maps`.
    pub cells: Vec<Vec<usize>>,
    /// `B × PAST × width`, normalised: each frame's scalars, then its optional inputs.
    pub scalars: Vec<f32>,
    /// Values per frame in `scalars` ([`WindowSource::frame_width`]).
    pub width: usize,
    /// `B × 20 × 2` raw past human force [N].
    pub past_force: Vec<f32>,
    /// `B × 10 × 2` future human force [N].
    pub targets: Vec<f32>,
    /// `B × 10 × 2` future velocity.
    pub future_velocity: Vec<f32>,
}

impl Default for BatchBuffers {
    fn default() -> Self {
        Self {
            batch: 0,
            maps: Vec::new(),
            cells: Vec::new(),
            scalars: Vec::new(),
            width: pia_model::SCALARS,
            past_force: Vec::new(),
            targets: Vec::new(),
            future_velocity: Vec::new(),
        }
    }
}

impl BatchBuffers {
    /// The model's view of the batch.
    pub fn view(&self, map_cells: usize) -> pia_model::WindowBatch<'_> {
        pia_model::WindowBatch {
            batch: self.batch,
            map_cells,
            maps: &self.maps,
            cells: (!self.cells.is_empty()).then_some(self.cells.as_slice()),
            scalars: &self.scalars,
            width: self.width,
            past_force: &self.past_force,
        }
    }
}

/// A set of windows the loop can draw batches from.
pub trait WindowSource {
    /// Grid side, cells.
    fn map_cells(&self) -> usize;
    /// Values per frame its batches' scalars hold: the contract's scalars, plus any
    /// optional inputs (`pia_dataset::InputGroup`) the windows carry.
    fn frame_width(&self) -> usize {
        pia_model::SCALARS
    }
    /// The optional inputs its frames carry, in order (none by default).
    fn inputs(&self) -> Vec<pia_dataset::InputGroup> {
        Vec::new()
    }
    /// Their statistics on the training split (none without inputs).
    fn input_normalisation(&self) -> Option<pia_dataset::InputNormalisation> {
        None
    }
    /// The windows of a split.
    fn indices(&self, split: Split) -> Vec<usize>;
    /// Fills `buf` with the given windows (resizing its vectors).
    fn fill(&self, windows: &[usize], buf: &mut BatchBuffers) -> Result<(), TrainError>;
    /// The manifest of the windows, which training saves beside the model as
    /// `dataset_manifest.json` (`None` for a source that is not a window set).
    fn manifest(&self) -> Option<pia_dataset::WindowManifest> {
        None
    }
    /// Window `w`'s stream and its place in it: `(run, position)`, positions one
    /// frame apart in time order within a run (a gap may make two frames more than
    /// one period apart, never less). `None` when the source does not know its
    /// windows' runs: an evaluation then calibrates without adapting.
    fn stream_position(&self, _w: usize) -> Option<(u32, u64)> {
        None
    }
    /// Window `w`'s volunteer and run (a run index unique within the source), what the
    /// per-volunteer validation figure groups by ([`crate::SelectBy::Volunteers`]).
    /// `None` when the source does not know them.
    fn volunteer_run(&self, _w: usize) -> Option<(&str, u32)> {
        None
    }
}

/// The dataset's window set is a source: each frame's occupied cells from
/// [`pia_dataset::WindowSet::fill_cells`], normalised scalars from
/// [`pia_dataset::WindowSet::fill_batch`], raw past forces for the residual.
impl WindowSource for pia_dataset::WindowSet {
    fn map_cells(&self) -> usize {
        self.config().map_cells
    }

    fn frame_width(&self) -> usize {
        pia_dataset::WindowSet::frame_width(self)
    }

    fn inputs(&self) -> Vec<pia_dataset::InputGroup> {
        self.config().inputs.clone()
    }

    fn input_normalisation(&self) -> Option<pia_dataset::InputNormalisation> {
        pia_dataset::WindowSet::input_normalisation(self).cloned()
    }

    fn indices(&self, split: Split) -> Vec<usize> {
        pia_dataset::WindowSet::indices(self, split)
    }

    fn manifest(&self) -> Option<pia_dataset::WindowManifest> {
        Some(pia_dataset::WindowSet::manifest(self))
    }

    fn stream_position(&self, w: usize) -> Option<(u32, u64)> {
        let window = self.windows().get(w)?;
        Some((window.run, u64::from(window.first_frame) + self.config().past as u64 - 1))
    }

    fn volunteer_run(&self, w: usize) -> Option<(&str, u32)> {
        let window = self.windows().get(w)?;
        Some((self.runs().get(window.run as usize)?.volunteer.as_str(), window.run))
    }

    fn fill(&self, windows: &[usize], buf: &mut BatchBuffers) -> Result<(), TrainError> {
        let cfg = self.config();
        let b = windows.len();
        if cfg.past != pia_model::PAST || cfg.future != pia_model::HORIZON {
            return Err(TrainError::Data(format!(
                "windows of {} past / {} future steps; the model needs {} / {}",
                cfg.past,
                cfg.future,
                pia_model::PAST,
                pia_model::HORIZON
            )));
        }
        buf.batch = b;
        buf.width = pia_dataset::WindowSet::frame_width(self);
        // The grids as their occupied cells, read from the packed bits: no dense grid
        // (Burn's path makes its own from the cells, `pia_model::dense_maps`).
        buf.maps.clear();
        self.fill_cells(windows, &mut buf.cells)?;
        buf.scalars.resize(b * pia_model::PAST * buf.width, 0.0);
        buf.targets.resize(b * pia_model::HORIZON * 2, 0.0);
        buf.future_velocity.resize(b * pia_model::HORIZON * 2, 0.0);
        self.fill_batch(windows, &mut buf.maps, &mut buf.scalars, &mut buf.targets, &mut buf.future_velocity)?;
        buf.past_force.clear();
        for &w in windows {
            for f in self.raw_past_force(w)? {
                buf.past_force.extend_from_slice(&f);
            }
        }
        Ok(())
    }
}
