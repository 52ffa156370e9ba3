//! Window sets from window sets: two merged, the splits reassigned by volunteer, a volunteer left out (the normalisation recomputed on the new training split).

use super::*;

impl WindowSet {
    /// Both sets in one: `a`'s windows, then `b`'s (indices shift by
    /// `a.len()`). The normalisation is recomputed on the merged training
    /// split when it has windows, else `a`'s (or `b`'s) is kept. The config is `a`'s.
    ///
    /// # Errors
    /// [`WindowError::Incompatible`] for another window layout (past,
    /// future, dt, map size or resolution, optional inputs); [`WindowError::VolunteerInTwoSplits`].
    pub fn merge(a: WindowSet, b: WindowSet) -> Result<WindowSet, WindowError> {
        let mut a = a;
        if !a.config.same_layout(&b.config) {
            let (x, y) = (&a.config, &b.config);
            return Err(WindowError::Incompatible {
                detail: format!(
                    "past/future {}/{} vs {}/{}, dt {} vs {} s, map {} x {} m vs {} x {} m, inputs {:?} vs {:?}",
                    x.past,
                    x.future,
                    y.past,
                    y.future,
                    x.dt_s,
                    y.dt_s,
                    x.map_cells,
                    x.map_resolution_m,
                    y.map_cells,
                    y.map_resolution_m,
                    x.inputs,
                    y.inputs
                ),
            });
        }
        for split in Split::ALL {
            for v in b.splits.get(split) {
                match a.splits.of(v) {
                    Some(first) if first != split => {
                        return Err(WindowError::VolunteerInTwoSplits { volunteer: v.clone(), first, second: split });
                    }
                    _ => a.splits.insert(split, v),
                }
            }
        }
        let too_many = || WindowError::TooManyFrames {
            run: "merged set".into(),
            frames: (a.scalars.len() + b.scalars.len()) as u64,
            max: u64::from(u32::MAX),
        };
        let frame_offset = u32::try_from(a.scalars.len()).map_err(|_| too_many())?;
        let run_offset = u32::try_from(a.runs.len()).map_err(|_| too_many())?;
        u32::try_from(a.scalars.len() + b.scalars.len()).map_err(|_| too_many())?;
        a.maps.extend_from_slice(&b.maps);
        a.scalars.extend_from_slice(&b.scalars);
        a.inputs.extend_from_slice(&b.inputs);
        a.windows.extend(b.windows.iter().map(|w| Window {
            first_frame: w.first_frame + frame_offset,
            run: w.run + run_offset,
            split: w.split,
        }));
        a.future_force.extend_from_slice(&b.future_force);
        a.future_velocity.extend_from_slice(&b.future_velocity);
        a.runs.extend(b.runs);
        a.normalisation = a.compute_normalisation().or(a.normalisation).or(b.normalisation);
        a.input_normalisation = a.compute_input_normalisation().or(a.input_normalisation).or(b.input_normalisation);
        Ok(a)
    }

    /// The same windows split anew by volunteer (cross-validation's folds): each
    /// run's and window's split from `splits`; the normalisation recomputed on the
    /// new training split.
    ///
    /// # Errors
    /// [`WindowError::BadSplits`] when `splits` names a volunteer twice or leaves out
    /// one the set has runs of; [`WindowError::EmptySplit`] when no training
    /// volunteer of `splits` has windows.
    pub fn with_splits(mut self, splits: Splits) -> Result<WindowSet, WindowError> {
        let mut seen = std::collections::BTreeSet::new();
        for v in Split::ALL.into_iter().flat_map(|s| splits.get(s)) {
            if !seen.insert(v.as_str()) {
                return Err(WindowError::BadSplits { detail: format!("volunteer {v} is in two splits") });
            }
        }
        if let Some(r) = self.runs.iter().find(|r| !seen.contains(r.volunteer.as_str())) {
            return Err(WindowError::BadSplits { detail: format!("volunteer {} is in no split", r.volunteer) });
        }
        for run in &mut self.runs {
            run.split = splits.of(&run.volunteer).unwrap_or(Split::Train);
        }
        for w in &mut self.windows {
            w.split = self.runs[w.run as usize].split;
        }
        self.splits = splits;
        self.normalisation = self.compute_normalisation();
        self.input_normalisation = self.compute_input_normalisation();
        if self.normalisation.is_none() {
            let c = &self.config;
            return Err(WindowError::EmptySplit {
                split: Split::Train,
                volunteers: self.splits.train.len(),
                fractions: [c.train_fraction, c.val_fraction, c.test_fraction],
            });
        }
        Ok(self)
    }

    /// The set without the runs of `volunteer` (their windows and the frames
    /// only they use). The normalisation is recomputed when training windows remain.
    pub fn without_volunteer(self, volunteer: &str) -> WindowSet {
        let mut out = WindowSet::empty(self.config.clone());
        let mut run_index = vec![None; self.runs.len()];
        for (i, r) in self.runs.iter().enumerate() {
            if r.volunteer != volunteer {
                run_index[i] = Some(out.runs.len() as u32);
                out.runs.push(r.clone());
            }
        }
        let past = self.config.past;
        let mut used = vec![false; self.scalars.len()];
        let keep: Vec<usize> = (0..self.windows.len())
            .filter(|&i| run_index.get(self.windows[i].run as usize).copied().flatten().is_some())
            .collect();
        for &i in &keep {
            let first = self.windows[i].first_frame as usize;
            used[first..first + past].fill(true);
        }
        let (map_bytes, width) = (self.config.map_bytes(), self.config.input_width());
        let mut new_index = vec![0u32; self.scalars.len()];
        for f in (0..self.scalars.len()).filter(|&f| used[f]) {
            new_index[f] = out.scalars.len() as u32;
            out.maps.extend_from_slice(&self.maps[f * map_bytes..(f + 1) * map_bytes]);
            out.scalars.push(self.scalars[f]);
            out.inputs.extend_from_slice(&self.inputs[f * width..(f + 1) * width]);
        }
        let n = self.config.future * 2;
        for &i in &keep {
            let w = self.windows[i];
            let run = run_index[w.run as usize].unwrap_or_default();
            out.windows.push(Window { first_frame: new_index[w.first_frame as usize], run, split: w.split });
            out.future_force.extend_from_slice(&self.future_force[i * n..(i + 1) * n]);
            out.future_velocity.extend_from_slice(&self.future_velocity[i * n..(i + 1) * n]);
        }
        out.splits = self.splits;
        for split in Split::ALL {
            out.splits.get_mut(split).retain(|v| v != volunteer);
        }
        out.normalisation = out.compute_normalisation().or(self.normalisation);
        out.input_normalisation = out.compute_input_normalisation().or(self.input_normalisation);
        out
    }
}
