//! The learning rate over a training run: warm-up, then a cosine decay.

use crate::train::TrainConfig;

/// The learning rate per optimiser step: linear warm-up to the peak, then a cosine
/// decay to `final_lr_fraction` of it at the last step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Schedule {
    peak: f64,
    warmup: usize,
    total: usize,
    floor: f64,
}

impl Schedule {
    /// The schedule of a run of `total` steps.
    pub fn new(cfg: &TrainConfig, total: usize) -> Schedule {
        let total = total.max(1);
        Schedule {
            peak: cfg.learning_rate,
            warmup: cfg.warmup_steps.min(total / 10),
            total,
            floor: cfg.final_lr_fraction.clamp(0.0, 1.0),
        }
    }

    /// The rate of step `step` (0-based; past the end, the last rate).
    pub fn rate(&self, step: usize) -> f64 {
        if step < self.warmup {
            return self.peak * (step + 1) as f64 / self.warmup as f64;
        }
        let span = (self.total - self.warmup).max(1) as f64;
        let t = ((step - self.warmup) as f64 / span).min(1.0);
        self.peak * (self.floor + (1.0 - self.floor) * 0.5 * (1.0 + (std::f64::consts::PI * t).cos()))
    }
}
