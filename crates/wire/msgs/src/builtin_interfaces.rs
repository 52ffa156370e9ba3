//! `builtin_interfaces/msg/Time`.

use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use crate::message::ros_message;

const NANOS_PER_SEC: u32 = 1_000_000_000;

/// `builtin_interfaces/msg/Time`: a point in time, seconds and nanoseconds
/// since the epoch (the Unix epoch for wall time, or the start of a
/// simulation for sim time).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds past `sec`, `0..1_000_000_000` when normalized.
    pub nanosec: u32,
}

/// Why a value could not become a [`Time`].
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum TimeError {
    /// NaN or infinite seconds.
    #[error("time {seconds} s is not finite")]
    NotFinite {
        /// The value given.
        seconds: f64,
    },
    /// A time before the epoch (ROS 2 times are never negative).
    #[error("time {seconds} s is negative")]
    Negative {
        /// The value given.
        seconds: f64,
    },
    /// Nanoseconds of a second or more: not a normalized time (read as extra seconds,
    /// it would let one message move its stamp anywhere).
    #[error("time {sec} s + {nanosec} ns: nanoseconds must be under 1,000,000,000")]
    BadNanos {
        /// The seconds field.
        sec: i32,
        /// The nanoseconds field.
        nanosec: u32,
    },
    /// A stamp before the epoch (negative seconds).
    #[error("time {sec} s is before the epoch")]
    BeforeEpoch {
        /// The seconds field.
        sec: i32,
    },
    /// More seconds than `builtin_interfaces/Time`'s `int32 sec` holds.
    #[error("time {seconds} s overflows builtin_interfaces/Time (int32 seconds)")]
    Overflow {
        /// The value given, in seconds.
        seconds: f64,
    },
}

impl Time {
    /// A time from its two fields, as given.
    pub const fn new(sec: i32, nanosec: u32) -> Self {
        Time { sec, nanosec }
    }

    /// The time `seconds` after the epoch, rounded to the nearest nanosecond.
    ///
    /// # Errors
    /// [`TimeError::NotFinite`] for NaN or infinity, [`TimeError::Negative`]
    /// below zero, [`TimeError::Overflow`] past `i32::MAX` seconds.
    pub fn from_secs_f64(seconds: f64) -> Result<Self, TimeError> {
        if !seconds.is_finite() {
            return Err(TimeError::NotFinite { seconds });
        }
        if seconds < 0.0 {
            return Err(TimeError::Negative { seconds });
        }
        let mut whole = seconds.floor();
        let mut nanos = ((seconds - whole) * f64::from(NANOS_PER_SEC)).round();
        if nanos >= f64::from(NANOS_PER_SEC) {
            whole += 1.0;
            nanos -= f64::from(NANOS_PER_SEC);
        }
        if whole > f64::from(i32::MAX) {
            return Err(TimeError::Overflow { seconds });
        }
        // Both casts are in range: checked above.
        Ok(Time { sec: whole as i32, nanosec: nanos as u32 })
    }

    /// The time if it is one a receiver may use: nanoseconds under 10⁹ and seconds not
    /// negative (ROS 2 stamps never are).
    ///
    /// # Errors
    /// [`TimeError::BadNanos`], [`TimeError::BeforeEpoch`].
    pub fn validate(self) -> Result<Self, TimeError> {
        if self.nanosec >= NANOS_PER_SEC {
            return Err(TimeError::BadNanos { sec: self.sec, nanosec: self.nanosec });
        }
        if self.sec < 0 {
            return Err(TimeError::BeforeEpoch { sec: self.sec });
        }
        Ok(self)
    }

    /// The time as seconds after the epoch (nanosecond precision is lost
    /// past about 2^22 s, as with any `f64`).
    pub fn to_secs_f64(self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    /// The time `nanos` nanoseconds after the epoch (MCAP's time unit).
    ///
    /// # Errors
    /// [`TimeError::Overflow`] past `i32::MAX` seconds.
    pub fn from_nanos(nanos: u64) -> Result<Self, TimeError> {
        let whole = nanos / u64::from(NANOS_PER_SEC);
        let sec = i32::try_from(whole).map_err(|_| TimeError::Overflow { seconds: nanos as f64 * 1e-9 })?;
        Ok(Time {
            sec,
            // Below 1e9: fits a u32.
            nanosec: (nanos % u64::from(NANOS_PER_SEC)) as u32,
        })
    }

    /// The time in nanoseconds after the epoch (negative for a negative `sec`).
    pub fn to_nanos(self) -> i64 {
        i64::from(self.sec) * i64::from(NANOS_PER_SEC) + i64::from(self.nanosec)
    }

    /// A wall-clock time.
    ///
    /// # Errors
    /// [`TimeError::Negative`] before 1970, [`TimeError::Overflow`] after 2038.
    pub fn from_system_time(time: SystemTime) -> Result<Self, TimeError> {
        match time.duration_since(UNIX_EPOCH) {
            Ok(since) => {
                let sec = i32::try_from(since.as_secs()).map_err(|_| TimeError::Overflow { seconds: since.as_secs_f64() })?;
                Ok(Time { sec, nanosec: since.subsec_nanos() })
            }
            Err(before) => Err(TimeError::Negative { seconds: -before.duration().as_secs_f64() }),
        }
    }

    /// The wall-clock time now.
    ///
    /// # Errors
    /// As [`Time::from_system_time`].
    pub fn now() -> Result<Self, TimeError> {
        Self::from_system_time(SystemTime::now())
    }
}

ros_message!(Time, "builtin_interfaces/msg/Time", "int32 sec\nuint32 nanosec\n", []);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_secs_f64_splits_and_rounds() {
        assert_eq!(Time::from_secs_f64(1.5), Ok(Time::new(1, 500_000_000)));
        assert_eq!(Time::from_secs_f64(0.0), Ok(Time::new(0, 0)));
        assert_eq!(Time::from_secs_f64(-0.0), Ok(Time::new(0, 0)));
        // Rounds up into the next second.
        assert_eq!(Time::from_secs_f64(2.999_999_999_9), Ok(Time::new(3, 0)));
        assert_eq!(Time::from_secs_f64(f64::from(i32::MAX)), Ok(Time::new(i32::MAX, 0)));
    }

    #[test]
    fn from_secs_f64_rejects_bad_values() {
        assert!(matches!(Time::from_secs_f64(f64::NAN), Err(TimeError::NotFinite { .. })));
        assert!(matches!(Time::from_secs_f64(f64::INFINITY), Err(TimeError::NotFinite { .. })));
        assert!(matches!(Time::from_secs_f64(-1e-9), Err(TimeError::Negative { .. })));
        assert!(matches!(Time::from_secs_f64(f64::from(i32::MAX) + 1.0), Err(TimeError::Overflow { .. })));
        assert!(matches!(Time::from_secs_f64(1e300), Err(TimeError::Overflow { .. })));
    }

    #[test]
    fn secs_round_trip() {
        let t = Time::new(1_700_000_000, 123_456_789);
        let back = Time::from_secs_f64(t.to_secs_f64()).unwrap();
        assert_eq!(back.sec, t.sec);
        assert!(back.nanosec.abs_diff(t.nanosec) < 1_000);
    }

    #[test]
    fn nanos() {
        assert_eq!(Time::from_nanos(1_500_000_001), Ok(Time::new(1, 500_000_001)));
        assert_eq!(Time::new(1, 500_000_001).to_nanos(), 1_500_000_001);
        assert_eq!(Time::new(-1, 0).to_nanos(), -1_000_000_000);
        assert!(matches!(Time::from_nanos(u64::MAX), Err(TimeError::Overflow { .. })));
        let max = u64::try_from(i32::MAX).unwrap() * 1_000_000_000 + 999_999_999;
        assert_eq!(Time::from_nanos(max), Ok(Time::new(i32::MAX, 999_999_999)));
    }

    #[test]
    fn system_time() {
        let t = UNIX_EPOCH + std::time::Duration::new(42, 7);
        assert_eq!(Time::from_system_time(t), Ok(Time::new(42, 7)));
        let before = UNIX_EPOCH - std::time::Duration::new(1, 0);
        assert!(matches!(Time::from_system_time(before), Err(TimeError::Negative { .. })));
        assert!(Time::now().is_ok());
    }
}
