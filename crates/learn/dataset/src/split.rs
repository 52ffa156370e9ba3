//! Splits by volunteer: [`Splits`].

use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};

use crate::window_error::WindowError;
use pia_window::{Split, WindowConfig};

/// The volunteers of each split. Windows are split by their run's volunteer,
/// never one by one: the windows of a run overlap, so a split by window would
/// put nearly the same sample in training and test.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Splits {
    /// Training volunteers, sorted.
    pub train: Vec<String>,
    /// Validation volunteers, sorted.
    pub val: Vec<String>,
    /// Test volunteers, sorted.
    pub test: Vec<String>,
}

/// SplitMix64: the shuffle's generator (fixed here so a seed gives the same
/// split on every platform and version).
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`), by rejection.
    fn below(&mut self, n: u64) -> u64 {
        let zone = u64::MAX - u64::MAX % n;
        loop {
            let v = self.next();
            if v < zone {
                return v % n;
            }
        }
    }
}

impl Splits {
    /// Splits the distinct `volunteers` by the config's fractions: sorted,
    /// shuffled with `split_seed` (Fisher–Yates, SplitMix64), then the first
    /// `n − n_val − n_test` to training, the next `n_val` to validation, the
    /// rest to test, where `n_val = round(n · val_fraction)` and likewise
    /// for test, each at least 1 when its fraction is positive. With 3 or
    /// more volunteers and the default fractions every split has at least one.
    ///
    /// # Errors
    /// [`WindowError::EmptySplit`] when a split whose fraction is positive
    /// (training always) would get no volunteer.
    pub fn by_volunteer<S: AsRef<str>>(volunteers: &[S], cfg: &WindowConfig) -> Result<Splits, WindowError> {
        let set: BTreeSet<&str> = volunteers.iter().map(AsRef::as_ref).collect();
        let mut order: Vec<&str> = set.into_iter().collect();
        let mut rng = SplitMix64(cfg.split_seed);
        for i in (1..order.len()).rev() {
            let j = rng.below(i as u64 + 1) as usize;
            order.swap(i, j);
        }
        let n = order.len();
        let fractions = [cfg.train_fraction, cfg.val_fraction, cfg.test_fraction];
        let count = |f: f64| if f > 0.0 { ((n as f64 * f).round() as usize).max(1) } else { 0 };
        if n == 0 {
            return Err(WindowError::EmptySplit { split: Split::Train, volunteers: n, fractions });
        }
        let (mut n_val, mut n_test) = (count(cfg.val_fraction), count(cfg.test_fraction));
        // Leave at least one volunteer for training, taking from the larger split first.
        while n_val + n_test >= n {
            if n_test >= n_val {
                n_test -= 1;
            } else {
                n_val -= 1;
            }
        }
        for (split, fraction, k) in [(Split::Val, cfg.val_fraction, n_val), (Split::Test, cfg.test_fraction, n_test)] {
            if fraction > 0.0 && k == 0 {
                return Err(WindowError::EmptySplit { split, volunteers: n, fractions });
            }
        }
        let n_train = n - n_val - n_test;
        let sorted = |s: &[&str]| {
            let mut v: Vec<String> = s.iter().map(|x| (*x).to_owned()).collect();
            v.sort();
            v
        };
        Ok(Splits {
            train: sorted(&order[..n_train]),
            val: sorted(&order[n_train..n_train + n_val]),
            test: sorted(&order[n_train + n_val..]),
        })
    }

    /// The split of `volunteer`, if it is in one.
    pub fn of(&self, volunteer: &str) -> Option<Split> {
        Split::ALL.into_iter().find(|s| self.get(*s).iter().any(|v| v == volunteer))
    }

    /// The volunteers of `split`.
    pub fn get(&self, split: Split) -> &[String] {
        match split {
            Split::Train => &self.train,
            Split::Val => &self.val,
            Split::Test => &self.test,
        }
    }

    pub(crate) fn get_mut(&mut self, split: Split) -> &mut Vec<String> {
        match split {
            Split::Train => &mut self.train,
            Split::Val => &mut self.val,
            Split::Test => &mut self.test,
        }
    }

    /// Adds `volunteer` to `split` (kept sorted, no duplicates).
    pub(crate) fn insert(&mut self, split: Split, volunteer: &str) {
        let list = self.get_mut(split);
        if let Err(at) = list.binary_search_by(|v| v.as_str().cmp(volunteer)) {
            list.insert(at, volunteer.to_owned());
        }
    }
}
