//! A followed clock that only moves by plausible steps.

/// Why a clock reading was not taken.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ClockJump {
    /// NaN or infinite.
    #[error("clock reading {0} is not a time")]
    NotATime(f64),
    /// Behind the clock followed so far.
    #[error("clock went back from {from_s:.3} s to {to_s:.3} s")]
    Backward {
        /// The clock followed [s].
        from_s: f64,
        /// The reading [s].
        to_s: f64,
    },
    /// Further ahead than one plausible step.
    #[error("clock jumped from {from_s:.3} s to {to_s:.3} s (more than {max_step_s} s)")]
    Forward {
        /// The clock followed [s].
        from_s: f64,
        /// The reading [s].
        to_s: f64,
        /// The largest step taken [s].
        max_step_s: f64,
    },
}

/// Follows a clock published by another process (a simulated `/clock`), taking only
/// readings within `max_step_s` ahead of the last one. One forged far-future (or
/// past) reading is refused and does not become the clock; a clock that really jumped
/// (a lab restarted, a bag replayed from elsewhere) is taken once `confirm` readings
/// in a row continue plausibly from the new time.
#[derive(Debug, Clone, PartialEq)]
pub struct ClockGuard {
    max_step_s: f64,
    confirm: u32,
    last: Option<f64>,
    /// Readings off the clock that continue one another: the newest and how many.
    candidate: Option<(f64, u32)>,
    refused: u64,
}

impl ClockGuard {
    /// A guard taking steps of at most `max_step_s` and re-anchoring after `confirm`
    /// consistent readings (at least 2).
    pub fn new(max_step_s: f64, confirm: u32) -> Self {
        let max_step_s = if max_step_s.is_finite() && max_step_s > 0.0 { max_step_s } else { 1.0 };
        Self { max_step_s, confirm: confirm.max(2), last: None, candidate: None, refused: 0 }
    }

    /// The clock followed, once any reading was taken [s].
    pub fn now(&self) -> Option<f64> {
        self.last
    }

    /// Readings refused so far.
    pub fn refused(&self) -> u64 {
        self.refused
    }

    /// Takes a reading `t` [s], returning it if it is the clock now.
    ///
    /// # Errors
    /// [`ClockJump`] for a reading that is not taken (counted).
    pub fn accept(&mut self, t: f64) -> Result<f64, ClockJump> {
        let r = self.judge(t);
        if r.is_err() {
            self.refused += 1;
        }
        r
    }

    fn judge(&mut self, t: f64) -> Result<f64, ClockJump> {
        if !t.is_finite() {
            return Err(ClockJump::NotATime(t));
        }
        let Some(last) = self.last else {
            self.last = Some(t);
            return Ok(t);
        };
        if t >= last && t - last <= self.max_step_s {
            self.last = Some(t);
            self.candidate = None;
            return Ok(t);
        }
        // Off the clock: a new timeline only if it continues a run of such readings.
        let n = match self.candidate {
            Some((c, n)) if t >= c && t - c <= self.max_step_s => n + 1,
            _ => 1,
        };
        if n >= self.confirm {
            self.last = Some(t);
            self.candidate = None;
            return Ok(t);
        }
        self.candidate = Some((t, n));
        if t < last {
            Err(ClockJump::Backward { from_s: last, to_s: t })
        } else {
            Err(ClockJump::Forward { from_s: last, to_s: t, max_step_s: self.max_step_s })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_forged_reading_is_refused_and_the_clock_goes_on() {
        let mut g = ClockGuard::new(1.0, 3);
        for k in 0..10 {
            assert_eq!(g.accept(k as f64 * 0.1), Ok(k as f64 * 0.1));
        }
        assert!(matches!(g.accept(2.0e9), Err(ClockJump::Forward { .. })));
        assert!(matches!(g.accept(-5.0), Err(ClockJump::Backward { .. })));
        assert!(matches!(g.accept(f64::NAN), Err(ClockJump::NotATime(_))));
        assert_eq!(g.accept(1.0), Ok(1.0));
        assert_eq!(g.now(), Some(1.0));
        assert_eq!(g.refused(), 3);
    }

    #[test]
    fn a_clock_that_really_jumped_is_taken_after_confirmation() {
        let mut g = ClockGuard::new(1.0, 3);
        assert!(g.accept(5.0).is_ok());
        // The lab restarted at 0: refused twice, taken at the third consistent reading.
        assert!(g.accept(0.0).is_err());
        assert!(g.accept(0.1).is_err());
        assert_eq!(g.accept(0.2), Ok(0.2));
        assert_eq!(g.accept(0.3), Ok(0.3));
        // Alternating forged readings never confirm one another.
        let mut g = ClockGuard::new(1.0, 3);
        assert!(g.accept(0.0).is_ok());
        for k in 0..20 {
            let forged = if k % 2 == 0 { 1.0e6 } else { 5.0e8 };
            assert!(g.accept(forged).is_err());
            assert!(g.accept(0.1 * f64::from(k + 1) / 20.0).is_ok());
        }
        assert!(g.now().is_some_and(|t| t < 1.0));
    }
}
