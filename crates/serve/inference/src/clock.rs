//! The clock the predictor service reads: injected, so tests and simulations give their own.

use std::sync::Arc;
use std::time::Instant;

use pia_msgs::Time;

/// The monotonic clock the service reads (injected: tests and simulations give their own).
#[derive(Clone)]
pub struct ServiceClock {
    mono: Arc<dyn Fn() -> Instant + Send + Sync>,
    wall: Arc<dyn Fn() -> Option<i64> + Send + Sync>,
}

fn system_wall_ns() -> Option<i64> {
    Time::now().ok().map(Time::to_nanos)
}

impl ServiceClock {
    /// The system's monotonic clock (and its wall clock for stamps).
    pub fn system() -> Self {
        ServiceClock { mono: Arc::new(Instant::now), wall: Arc::new(system_wall_ns) }
    }

    /// A clock whose monotonic time reads `f` (the wall clock stays the system's).
    pub fn from_fn(f: impl Fn() -> Instant + Send + Sync + 'static) -> Self {
        ServiceClock { mono: Arc::new(f), wall: Arc::new(system_wall_ns) }
    }

    /// This clock with its wall time (ROS time, ns since the epoch; `None`: unknown)
    /// read from `f`: the time a real-time robot's stamps are judged against.
    pub fn with_wall(mut self, f: impl Fn() -> Option<i64> + Send + Sync + 'static) -> Self {
        self.wall = Arc::new(f);
        self
    }

    pub(crate) fn now(&self) -> Instant {
        (self.mono)()
    }

    pub(crate) fn wall_ns(&self) -> Option<i64> {
        (self.wall)()
    }
}

impl std::fmt::Debug for ServiceClock {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ServiceClock")
    }
}
