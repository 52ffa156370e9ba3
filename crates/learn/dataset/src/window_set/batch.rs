//! A set's windows as the trainer's batches: scalars normalised, targets, and each frame's grid as its occupied cells (or dense, for Burn).

use super::*;

impl WindowSet {
    /// Fills a batch of `windows` (indices into the set) for the trainer:
    ///
    /// - `maps`: `B × past × map_cells × map_cells`, 1.0 occupied, 0.0 free, or empty for
    ///   no dense grids (read the cells with [`fill_cells`](WindowSet::fill_cells))
    ///   (cell order as [`occupied_cells`](WindowSet::occupied_cells));
    /// - `scalars`: `B × past × width` ([`frame_width`](WindowSet::frame_width)): each frame's
    ///   scalars normalised ([`normalisation`](WindowSet::normalisation)),
    ///   [`SCALAR_FEATURES`](crate::SCALAR_FEATURES) order, then its optional inputs
    ///   normalised ([`input_normalisation`](WindowSet::input_normalisation)), if any;
    /// - `targets`: `B × future × 2`, the future human force \[N\], not normalised;
    /// - `future_velocity`: `B × future × 2` (m/s, rad/s), not normalised.
    ///
    /// Row-major, oldest frame first.
    ///
    /// # Errors
    /// [`WindowError::BatchShape`] for a buffer of the wrong length,
    /// [`WindowError::WindowIndex`], [`WindowError::NoNormalisation`] (also for a set with
    /// inputs but not their statistics).
    pub fn fill_batch(
        &self,
        windows: &[usize],
        maps: &mut [f32],
        scalars: &mut [f32],
        targets: &mut [f32],
        future_velocity: &mut [f32],
    ) -> Result<(), WindowError> {
        let (past, future, bits) = (self.config.past, self.config.future, self.config.map_bits());
        let b = windows.len();
        let dense = !maps.is_empty();
        for (buffer, expected, found) in [
            ("maps", if dense { b * past * bits } else { 0 }, maps.len()),
            ("scalars", b * past * self.frame_width(), scalars.len()),
            ("targets", b * future * 2, targets.len()),
            ("future_velocity", b * future * 2, future_velocity.len()),
        ] {
            if expected != found {
                return Err(WindowError::BatchShape { buffer, expected, found });
            }
        }
        let norm = self.normalisation.as_ref().ok_or(WindowError::NoNormalisation)?;
        let (width, inputs) = (self.frame_width(), self.config.input_width());
        let input_norm = match (inputs, self.input_normalisation.as_ref()) {
            (0, _) => None,
            (_, None) => return Err(WindowError::NoNormalisation),
            (_, Some(n)) => Some(n),
        };
        let map_bytes = self.config.map_bytes();
        for (i, &index) in windows.iter().enumerate() {
            let first = self.get(index)?.first_frame as usize;
            for k in 0..past {
                let f = first + k;
                if dense {
                    let packed = &self.maps[f * map_bytes..(f + 1) * map_bytes];
                    pia_window::unpack_grid(packed, &mut maps[(i * past + k) * bits..(i * past + k + 1) * bits]);
                }
                let s = (i * past + k) * width;
                scalars[s..s + N_SCALARS].copy_from_slice(&norm.apply(&self.scalars[f]));
                if let Some(n) = input_norm {
                    n.apply_into(&self.inputs[f * inputs..(f + 1) * inputs], &mut scalars[s + N_SCALARS..s + width]);
                }
            }
            let n = future * 2;
            targets[i * n..(i + 1) * n].copy_from_slice(&self.future_force[index * n..(index + 1) * n]);
            future_velocity[i * n..(i + 1) * n].copy_from_slice(&self.future_velocity[index * n..(index + 1) * n]);
        }
        Ok(())
    }

    /// Each past frame's occupied cells of `windows` (indices into the set), `B × past`
    /// lists in [`fill_batch`](WindowSet::fill_batch)'s order, read straight from the
    /// packed grids ([`pia_window::occupied_cells`]); `cells` is resized and its lists
    /// reused.
    ///
    /// # Errors
    /// [`WindowError::WindowIndex`].
    pub fn fill_cells(&self, windows: &[usize], cells: &mut Vec<Vec<usize>>) -> Result<(), WindowError> {
        let (past, bits, map_bytes) = (self.config.past, self.config.map_bits(), self.config.map_bytes());
        cells.resize_with(windows.len() * past, Vec::new);
        for (i, &index) in windows.iter().enumerate() {
            let first = self.get(index)?.first_frame as usize;
            for k in 0..past {
                let f = first + k;
                let list = &mut cells[i * past + k];
                list.clear();
                pia_window::occupied_cells(&self.maps[f * map_bytes..(f + 1) * map_bytes], bits, list);
            }
        }
        Ok(())
    }

    /// Values per frame in a batch's `scalars`: the [`N_SCALARS`] scalars, then the set's
    /// optional inputs ([`input_width`](WindowSet::input_width)).
    pub fn frame_width(&self) -> usize {
        N_SCALARS + self.config.input_width()
    }

    /// [`fill_batch`](WindowSet::fill_batch) into new buffers.
    ///
    /// # Errors
    /// As [`fill_batch`](WindowSet::fill_batch).
    pub fn batch(&self, windows: &[usize]) -> Result<Batch, WindowError> {
        let (past, future, b) = (self.config.past, self.config.future, windows.len());
        let mut batch = Batch {
            size: b,
            maps: vec![0.0; b * past * self.config.map_bits()],
            scalars: vec![0.0; b * past * self.frame_width()],
            targets: vec![0.0; b * future * 2],
            future_velocity: vec![0.0; b * future * 2],
        };
        self.fill_batch(windows, &mut batch.maps, &mut batch.scalars, &mut batch.targets, &mut batch.future_velocity)?;
        Ok(batch)
    }
}
