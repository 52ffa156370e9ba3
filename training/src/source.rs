//! Where windows come from: a trait the dataset's window set implements.

pub use pia_dataset::Split;

/// Reusable buffers of one batch (row-major, see [`pia_model::WindowBatch`]).
#[derive(Debug, Clone, Default)]
pub struct BatchBuffers {
    /// Windows in the batch.
    pub batch: usize,
    /// `B × 20 × cells × cells`, 0 or 1.
    pub maps: Vec<f32>,
    /// `B × 20 × 8`, normalised.
    pub scalars: Vec<f32>,
    /// `B × 20 × 2` raw past human force [N].
    pub past_force: Vec<f32>,
    /// `B × 10 × 2` future human force [N].
    pub targets: Vec<f32>,
    /// `B × 10 × 2` future velocity.
    pub future_velocity: Vec<f32>,
}

impl BatchBuffers {
    /// The model's view of the batch.
    pub fn view(&self, map_cells: usize) -> pia_model::WindowBatch<'_> {
        pia_model::WindowBatch {
            batch: self.batch,
            map_cells,
            maps: &self.maps,
            scalars: &self.scalars,
            past_force: &self.past_force,
        }
    }
}

/// A set of windows the loop can draw batches from.
pub trait WindowSource {
    /// Grid side, cells.
    fn map_cells(&self) -> usize;
    /// The windows of a split.
    fn indices(&self, split: Split) -> Vec<usize>;
    /// Fills `buf` with the given windows (resizing its vectors).
    fn fill(&self, windows: &[usize], buf: &mut BatchBuffers) -> Result<(), String>;
}

/// The dataset's window set is a source: maps and normalised scalars from
/// [`pia_dataset::WindowSet::fill_batch`], raw past forces for the residual.
impl WindowSource for pia_dataset::WindowSet {
    fn map_cells(&self) -> usize {
        self.config().map_cells
    }

    fn indices(&self, split: Split) -> Vec<usize> {
        pia_dataset::WindowSet::indices(self, split)
    }

    fn fill(&self, windows: &[usize], buf: &mut BatchBuffers) -> Result<(), String> {
        let cfg = self.config();
        let (b, cells) = (windows.len(), cfg.map_cells);
        if cfg.past != pia_model::PAST || cfg.future != pia_model::HORIZON {
            return Err(format!(
                "windows of {} past / {} future steps; the model needs {} / {}",
                cfg.past,
                cfg.future,
                pia_model::PAST,
                pia_model::HORIZON
            ));
        }
        buf.batch = b;
        buf.maps.resize(b * pia_model::PAST * cells * cells, 0.0);
        buf.scalars.resize(b * pia_model::PAST * pia_model::SCALARS, 0.0);
        buf.targets.resize(b * pia_model::HORIZON * 2, 0.0);
        buf.future_velocity.resize(b * pia_model::HORIZON * 2, 0.0);
        self.fill_batch(windows, &mut buf.maps, &mut buf.scalars, &mut buf.targets, &mut buf.future_velocity)
            .map_err(|e| e.to_string())?;
        buf.past_force.clear();
        for &w in windows {
            for f in self.raw_past_force(w).map_err(|e| e.to_string())? {
                buf.past_force.extend_from_slice(&f);
            }
        }
        Ok(())
    }
}

/// The model's normalisation from the dataset's (training split) statistics:
/// human force is features 0–1, velocity 4–5.
pub fn model_normalisation(n: &pia_dataset::Normalisation) -> pia_model::Normalisation {
    pia_model::Normalisation {
        scalar_mean: n.mean,
        scalar_std: n.std,
        force_std: [n.std[0], n.std[1]],
        velocity_mean: [n.mean[4], n.mean[5]],
        velocity_std: [n.std[4], n.std[5]],
    }
}
