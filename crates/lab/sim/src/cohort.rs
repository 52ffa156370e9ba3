//! Simulated volunteers: a seeded cohort generator with hidden traits.
//!
//! Each trait is drawn uniformly from a documented, configurable range. None of the
//! ranges was tuned to reproduce the paper's numbers; they are plausible values for
//! people walking with a light bar.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::SimError;

/// A closed range `[lo, hi]` a trait is drawn from.
pub type Range = [f64; 2];

/// The ranges of every trait (`[trait_ranges]` in an experiment plan).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TraitRanges {
    /// Preferred walking speed of the object [m/s].
    pub preferred_speed_mps: Range,
    /// Force per velocity error of the object (N per m/s): how hard they push to correct.
    pub force_gain: Range,
    /// Strength: the most force they exert [N].
    pub strength_n: Range,
    /// Reaction delay: they act on what they saw this long ago [s].
    pub reaction_delay_s: Range,
    /// Standard deviation of the force's tremor noise [N].
    pub force_noise_n: Range,
    /// Patience: after this long against the robot, they push harder (up to 2×) [s].
    pub patience_s: Range,
    /// Preference for shorter routes: weight of each metre of extra length in the route choice.
    pub shortest_bias: Range,
    /// Probability of using a button when one would help.
    pub button_readiness: Range,
    /// Time from wanting to press to pressing [s].
    pub button_delay_s: Range,
    /// Probability that a press is the wrong button.
    pub wrong_button_rate: Range,
    /// How far they read a sign [m].
    pub sight_range_m: Range,
    /// Stiffness of their arm holding the bar's end [N/m] (human arm stiffness in
    /// cooperative manipulation: hundreds of N/m).
    pub arm_stiffness_n_m: Range,
    /// Damping of their arm [N·s/m].
    pub arm_damping_ns_m: Range,
    /// How long before a turn they start leading the object towards it [s] (people
    /// look and lean ahead of turns by one to two seconds).
    pub anticipation_s: Range,
    /// Their top walking speed forward [m/s].
    pub walk_speed_mps: Range,
    /// Their top walking speed sideways and backwards [m/s].
    pub sideways_speed_mps: Range,
    /// Their walking acceleration limit [m/s²].
    pub walk_accel_mps2: Range,
}

impl Default for TraitRanges {
    fn default() -> Self {
        Self {
            preferred_speed_mps: [0.30, 0.50],
            force_gain: [20.0, 45.0],
            strength_n: [10.0, 25.0],
            reaction_delay_s: [0.15, 0.40],
            force_noise_n: [0.2, 0.8],
            patience_s: [1.5, 5.0],
            shortest_bias: [0.5, 3.0],
            button_readiness: [0.6, 1.0],
            button_delay_s: [0.5, 2.5],
            wrong_button_rate: [0.0, 0.08],
            sight_range_m: [2.5, 3.5],
            arm_stiffness_n_m: [250.0, 600.0],
            arm_damping_ns_m: [15.0, 40.0],
            anticipation_s: [1.0, 2.0],
            walk_speed_mps: [1.2, 1.5],
            sideways_speed_mps: [0.6, 1.0],
            walk_accel_mps2: [1.5, 3.0],
        }
    }
}

impl TraitRanges {
    fn all(&self) -> [(&'static str, Range); 17] {
        [
            ("preferred_speed_mps", self.preferred_speed_mps),
            ("force_gain", self.force_gain),
            ("strength_n", self.strength_n),
            ("reaction_delay_s", self.reaction_delay_s),
            ("force_noise_n", self.force_noise_n),
            ("patience_s", self.patience_s),
            ("shortest_bias", self.shortest_bias),
            ("button_readiness", self.button_readiness),
            ("button_delay_s", self.button_delay_s),
            ("wrong_button_rate", self.wrong_button_rate),
            ("sight_range_m", self.sight_range_m),
            ("arm_stiffness_n_m", self.arm_stiffness_n_m),
            ("arm_damping_ns_m", self.arm_damping_ns_m),
            ("anticipation_s", self.anticipation_s),
            ("walk_speed_mps", self.walk_speed_mps),
            ("sideways_speed_mps", self.sideways_speed_mps),
            ("walk_accel_mps2", self.walk_accel_mps2),
        ]
    }

    /// Checks every range is finite, ordered and physically meaningful.
    pub fn validate(&self) -> Result<(), SimError> {
        for (name, [lo, hi]) in self.all() {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi && lo >= 0.0) {
                return Err(SimError::Cohort(format!("trait_ranges.{name} must be finite with 0 <= lo <= hi, got [{lo}, {hi}]")));
            }
        }
        for (name, [_, hi]) in [("button_readiness", self.button_readiness), ("wrong_button_rate", self.wrong_button_rate)] {
            if hi > 1.0 {
                return Err(SimError::Cohort(format!("trait_ranges.{name} is a probability: at most 1, got {hi}")));
            }
        }
        for (name, [lo, _]) in [
            ("preferred_speed_mps", self.preferred_speed_mps),
            ("strength_n", self.strength_n),
            ("arm_stiffness_n_m", self.arm_stiffness_n_m),
            ("arm_damping_ns_m", self.arm_damping_ns_m),
            ("walk_speed_mps", self.walk_speed_mps),
            ("sideways_speed_mps", self.sideways_speed_mps),
            ("walk_accel_mps2", self.walk_accel_mps2),
        ] {
            if lo <= 0.0 {
                return Err(SimError::Cohort(format!("trait_ranges.{name} must be positive, got {lo}")));
            }
        }
        // A person walking with a bar: beyond these the "volunteer" is not a person.
        for (name, [_, hi], max) in [
            ("walk_speed_mps", self.walk_speed_mps, 2.5),
            ("sideways_speed_mps", self.sideways_speed_mps, 1.5),
            ("walk_accel_mps2", self.walk_accel_mps2, 6.0),
            ("preferred_speed_mps", self.preferred_speed_mps, 2.0),
        ] {
            if hi > max {
                return Err(SimError::Cohort(format!("trait_ranges.{name} above what people walk: at most {max}, got {hi}")));
            }
        }
        Ok(())
    }
}

/// One volunteer's hidden traits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Traits {
    /// See [`TraitRanges::preferred_speed_mps`].
    pub preferred_speed_mps: f64,
    /// See [`TraitRanges::force_gain`].
    pub force_gain: f64,
    /// See [`TraitRanges::strength_n`].
    pub strength_n: f64,
    /// See [`TraitRanges::reaction_delay_s`].
    pub reaction_delay_s: f64,
    /// See [`TraitRanges::force_noise_n`].
    pub force_noise_n: f64,
    /// See [`TraitRanges::patience_s`].
    pub patience_s: f64,
    /// See [`TraitRanges::shortest_bias`].
    pub shortest_bias: f64,
    /// See [`TraitRanges::button_readiness`].
    pub button_readiness: f64,
    /// See [`TraitRanges::button_delay_s`].
    pub button_delay_s: f64,
    /// See [`TraitRanges::wrong_button_rate`].
    pub wrong_button_rate: f64,
    /// See [`TraitRanges::sight_range_m`].
    pub sight_range_m: f64,
    /// See [`TraitRanges::arm_stiffness_n_m`].
    pub arm_stiffness_n_m: f64,
    /// See [`TraitRanges::arm_damping_ns_m`].
    pub arm_damping_ns_m: f64,
    /// See [`TraitRanges::anticipation_s`].
    pub anticipation_s: f64,
    /// See [`TraitRanges::walk_speed_mps`].
    pub walk_speed_mps: f64,
    /// See [`TraitRanges::sideways_speed_mps`].
    pub sideways_speed_mps: f64,
    /// See [`TraitRanges::walk_accel_mps2`].
    pub walk_accel_mps2: f64,
    /// One uniform number per decision point: which route they prefer there (with `shortest_bias`).
    pub route_draws: Vec<f64>,
}

impl Traits {
    /// A typical volunteer: every trait at the middle of its range, route draws at 0.5.
    pub fn typical(r: &TraitRanges) -> Self {
        let m = |x: Range| (x[0] + x[1]) / 2.0;
        Traits {
            preferred_speed_mps: m(r.preferred_speed_mps),
            force_gain: m(r.force_gain),
            strength_n: m(r.strength_n),
            reaction_delay_s: m(r.reaction_delay_s),
            force_noise_n: m(r.force_noise_n),
            patience_s: m(r.patience_s),
            shortest_bias: m(r.shortest_bias),
            button_readiness: m(r.button_readiness),
            button_delay_s: m(r.button_delay_s),
            wrong_button_rate: m(r.wrong_button_rate),
            sight_range_m: m(r.sight_range_m),
            arm_stiffness_n_m: m(r.arm_stiffness_n_m),
            arm_damping_ns_m: m(r.arm_damping_ns_m),
            anticipation_s: m(r.anticipation_s),
            walk_speed_mps: m(r.walk_speed_mps),
            sideways_speed_mps: m(r.sideways_speed_mps),
            walk_accel_mps2: m(r.walk_accel_mps2),
            route_draws: vec![0.5; MAX_DECISIONS],
        }
    }
}

/// A simulated volunteer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Volunteer {
    /// Pseudonymous id (`v01`, `v02`, …).
    pub id: String,
    /// The volunteer's own seed (runs derive theirs from it).
    pub seed: u64,
    /// Hidden traits.
    pub traits: Traits,
}

/// The maximum number of decision points a volunteer has preferences for.
pub const MAX_DECISIONS: usize = 16;

/// Draws `n` volunteers from `ranges` with `seed`; the same arguments give the same cohort.
pub fn cohort(n: usize, seed: u64, ranges: &TraitRanges) -> Result<Vec<Volunteer>, SimError> {
    ranges.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let draw = |r: Range, rng: &mut ChaCha8Rng| if r[1] > r[0] { rng.random_range(r[0]..=r[1]) } else { r[0] };
    (0..n)
        .map(|i| {
            // The order of the draws is the cohort's contract: the body's traits come last.
            let mut d = |r: Range| draw(r, &mut rng);
            let (preferred_speed_mps, force_gain, strength_n) =
                (d(ranges.preferred_speed_mps), d(ranges.force_gain), d(ranges.strength_n));
            let (reaction_delay_s, force_noise_n, patience_s) =
                (d(ranges.reaction_delay_s), d(ranges.force_noise_n), d(ranges.patience_s));
            let (shortest_bias, button_readiness, button_delay_s) =
                (d(ranges.shortest_bias), d(ranges.button_readiness), d(ranges.button_delay_s));
            let (wrong_button_rate, sight_range_m) = (d(ranges.wrong_button_rate), d(ranges.sight_range_m));
            let route_draws = (0..MAX_DECISIONS).map(|_| rng.random::<f64>()).collect();
            let mut d = |r: Range| draw(r, &mut rng);
            let traits = Traits {
                preferred_speed_mps,
                force_gain,
                strength_n,
                reaction_delay_s,
                force_noise_n,
                patience_s,
                shortest_bias,
                button_readiness,
                button_delay_s,
                wrong_button_rate,
                sight_range_m,
                route_draws,
                arm_stiffness_n_m: d(ranges.arm_stiffness_n_m),
                arm_damping_ns_m: d(ranges.arm_damping_ns_m),
                anticipation_s: d(ranges.anticipation_s),
                walk_speed_mps: d(ranges.walk_speed_mps),
                sideways_speed_mps: d(ranges.sideways_speed_mps),
                walk_accel_mps2: d(ranges.walk_accel_mps2),
            };
            Ok(Volunteer { id: format!("v{:02}", i + 1), seed: rng.random(), traits })
        })
        .collect()
}

/// SplitMix64: a run's seed from the volunteer's seed, the run and the scenario
/// (`pia simulate`, `pia sim` and the A/B runner derive every run's seed with it).
pub fn run_seed(volunteer_seed: u64, run: usize, scenario: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in scenario.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    let mut z = volunteer_seed ^ h ^ (run as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_cohort_and_traits_in_range() {
        let r = TraitRanges::default();
        let a = cohort(13, 7, &r).unwrap();
        assert_eq!(a, cohort(13, 7, &r).unwrap());
        assert_ne!(a, cohort(13, 8, &r).unwrap());
        assert_eq!(a[12].id, "v13");
        for v in &a {
            let t = &v.traits;
            assert!((0.30..=0.50).contains(&t.preferred_speed_mps));
            assert!((10.0..=25.0).contains(&t.strength_n));
            assert!((0.0..=0.08).contains(&t.wrong_button_rate));
            assert!((250.0..=600.0).contains(&t.arm_stiffness_n_m));
            assert!((1.2..=1.5).contains(&t.walk_speed_mps));
        }
    }

    #[test]
    fn bad_ranges_are_named() {
        let r = TraitRanges { strength_n: [5.0, 1.0], ..TraitRanges::default() };
        assert!(cohort(1, 0, &r).unwrap_err().to_string().contains("strength_n"));
        let r = TraitRanges { button_readiness: [0.5, 1.5], ..TraitRanges::default() };
        assert!(cohort(1, 0, &r).unwrap_err().to_string().contains("button_readiness"));
        let r = TraitRanges { walk_speed_mps: [1.2, 7.0], ..TraitRanges::default() };
        assert!(cohort(1, 0, &r).unwrap_err().to_string().contains("walk_speed_mps"));
        let r = TraitRanges { arm_stiffness_n_m: [0.0, 300.0], ..TraitRanges::default() };
        assert!(cohort(1, 0, &r).unwrap_err().to_string().contains("arm_stiffness_n_m"));
    }
}
