//! Normalisation statistics of the scalar features: [`Normalisation`].

use serde::{Deserialize, Serialize};

use crate::window_config::N_SCALARS;

/// The smallest standard deviation used: a feature that is (nearly)
/// constant in the training data is divided by 1 instead.
pub const MIN_STD: f32 = 1e-6;

/// Mean and standard deviation of each scalar feature
/// ([`SCALAR_FEATURES`](crate::SCALAR_FEATURES) order), computed on the
/// training split only: over every distinct frame that is a past frame of
/// a training window (each frame counted once, however many windows share
/// it). `normalised = (raw − mean) / std`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalisation {
    /// Mean per feature.
    pub mean: [f32; N_SCALARS],
    /// Population standard deviation per feature (at least [`MIN_STD`], else 1).
    pub std: [f32; N_SCALARS],
    /// Frames the statistics were computed on.
    pub frames: u64,
}

impl Normalisation {
    /// Statistics of `frames` (each a frame's raw scalars); `None` without frames.
    pub fn from_frames<'a>(frames: impl IntoIterator<Item = &'a [f32; N_SCALARS]>) -> Option<Normalisation> {
        let mut n = 0u64;
        let mut sum = [0f64; N_SCALARS];
        let mut sum_sq = [0f64; N_SCALARS];
        let mut shift: Option<[f64; N_SCALARS]> = None;
        for f in frames {
            // Shifted sums (by the first frame) keep the variance accurate.
            let s = *shift.get_or_insert_with(|| f.map(f64::from));
            for j in 0..N_SCALARS {
                let d = f64::from(f[j]) - s[j];
                sum[j] += d;
                sum_sq[j] += d * d;
            }
            n += 1;
        }
        let s = shift?;
        let nf = n as f64;
        let mut mean = [0f32; N_SCALARS];
        let mut std = [0f32; N_SCALARS];
        for j in 0..N_SCALARS {
            let m = sum[j] / nf;
            mean[j] = (s[j] + m) as f32;
            let var = (sum_sq[j] / nf - m * m).max(0.0);
            let sd = var.sqrt() as f32;
            std[j] = if sd >= MIN_STD { sd } else { 1.0 };
        }
        Some(Normalisation { mean, std, frames: n })
    }

    /// `(raw − mean) / std` per feature.
    pub fn apply(&self, raw: &[f32; N_SCALARS]) -> [f32; N_SCALARS] {
        std::array::from_fn(|j| (raw[j] - self.mean[j]) / self.std[j])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_std_by_hand() {
        let frames = [[1.0; N_SCALARS], [3.0; N_SCALARS]];
        let mut frames = frames.to_vec();
        frames[1][7] = 1.0;
        let n = Normalisation::from_frames(&frames).unwrap();
        assert_eq!(n.frames, 2);
        assert_eq!(n.mean[0], 2.0);
        assert_eq!(n.std[0], 1.0);
        assert_eq!((n.mean[7], n.std[7]), (1.0, 1.0), "a constant feature is divided by 1");
        assert_eq!(n.apply(&[3.0; N_SCALARS])[0], 1.0);
        assert!(Normalisation::from_frames(&[]).is_none());
    }
}
