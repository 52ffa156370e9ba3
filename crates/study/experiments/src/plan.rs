//! Experiment plans: which scenarios and conditions, in which order, for which cohort.
//!
//! A plan is a TOML file (`crates/study/experiments/plans/*.toml`); the shipped `round1` and `round2`
//! are embedded. [`schedule`] turns a plan into the list of runs, counterbalanced as the
//! plan says.
//!
//! ```
//! use pia_experiments::plan::{Plan, schedule};
//! let plan = Plan::load("round2")?;
//! let runs = schedule(&plan)?;
//! assert_eq!(runs.len(), 18 * 4);
//! // Volunteer 1 (index 0): baseline, predictor, buttons, both; volunteer 2: baseline, buttons, predictor, both.
//! let order: Vec<&str> = runs.iter().filter(|r| r.volunteer == "v02").map(|r| r.condition.as_str()).collect();
//! assert_eq!(order, ["baseline", "buttons", "predictor", "both"]);
//! # Ok::<(), pia_experiments::plan::PlanError>(())
//! ```

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use pia_sim::{Condition, EpisodeOptions, RunCondition, Scenario, TraitRanges};
use serde::{Deserialize, Serialize};

/// The shipped plans, by name.
pub const BUILTIN_PLANS: [(&str, &str); 3] = [
    ("round1", include_str!("../plans/round1.toml")),
    ("round2", include_str!("../plans/round2.toml")),
    ("ask", include_str!("../plans/ask.toml")),
];

/// Why a plan cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The plan file could not be read, or is not a bounded regular file.
    #[error("plan")]
    Read(#[from] pia_files::FileError),
    /// The plan's TOML does not parse (unknown key, wrong type, …).
    #[error("plan {name}: {source}")]
    Parse {
        /// The plan's name or file.
        name: String,
        /// What the parser said.
        #[source]
        source: Box<toml::de::Error>,
    },
    /// The plan parses but is inconsistent.
    #[error("plan {name}: {reason}")]
    Invalid {
        /// The plan's name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// Neither a shipped plan nor an existing file.
    #[error("no plan {0:?}: use round1, round2, ask or a path to a plan file")]
    NotFound(String),
}

/// How the conditions are ordered for each volunteer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OrderPolicy {
    /// Every volunteer does the conditions in plan order.
    #[default]
    Fixed,
    /// Plan order, except the `counterbalance` block (contiguous in plan order), which is
    /// rotated by the volunteer's index: volunteer *i* (0-based) starts the block at its
    /// (*i* mod *k*)-th condition. With two conditions this alternates (even index: plan
    /// order; odd index: swapped), so an even cohort is split exactly half and half and an
    /// odd cohort gives the plan order to one more volunteer.
    Counterbalanced,
}

/// One condition of a plan: what a run is called and what it runs.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanCondition {
    /// The name in `results.csv` (`baseline`, `predictor`, `buttons`, `both`, `exp1` … `exp5`).
    pub name: String,
    /// The scenario: `1`…`6`, `exp1`…`exp6`, or a scenario file.
    pub scenario: String,
    /// The sim's condition (`paper`, `baseline`, `predictor`, `buttons`, `both`, `leader`, `follower`).
    pub condition: String,
}

/// The simulated cohort.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CohortSpec {
    /// Number of volunteers.
    pub size: usize,
    /// Seed of the cohort (and, through each volunteer's seed, of every run).
    pub seed: u64,
    /// Ranges of the hidden traits.
    #[serde(default)]
    pub trait_ranges: TraitRanges,
}

/// An experiment plan (a TOML file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    /// The plan's name (shown in every figure).
    pub name: String,
    /// The paper's round: 1 (Sec. 5.2, Exp. 1–5) or 2 (Sec. 5.3, scenario 6).
    pub round: u32,
    /// What the plan is for.
    #[serde(default)]
    pub description: String,
    /// How conditions are ordered per volunteer.
    #[serde(default)]
    pub order: OrderPolicy,
    /// With [`OrderPolicy::Counterbalanced`]: the conditions whose order is rotated.
    #[serde(default)]
    pub counterbalance: Vec<String>,
    /// Runs of each condition per volunteer (consecutive).
    #[serde(default = "one")]
    pub runs_per_condition: usize,
    /// The predictor's model artifact folder (`pia train --out`), needed by the
    /// `predictor` and `both` conditions. Relative paths are relative to the working directory.
    #[serde(default)]
    pub model: String,
    /// The cohort.
    pub cohort: CohortSpec,
    /// The conditions, in plan order.
    pub conditions: Vec<PlanCondition>,
    /// Episode settings (defaults: the sim's).
    #[serde(default)]
    pub episode: EpisodeOptions,
}

fn one() -> usize {
    1
}

/// One run of a schedule.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ScheduledRun {
    /// Volunteer id (`v01`, …), as [`pia_sim::cohort`] names them.
    pub volunteer: String,
    /// The volunteer's 0-based index in the cohort.
    pub volunteer_index: usize,
    /// The condition's name in the plan (`baseline`, `exp3`, …).
    pub condition: String,
    /// 1-based position of this run in the volunteer's sequence.
    pub order: usize,
    /// 0-based repetition of this condition for this volunteer.
    pub repetition: usize,
    /// The scenario, as the plan names it.
    pub scenario: String,
}

impl ScheduledRun {
    /// The run's MCAP file name (relative to `runs/`).
    pub fn file_name(&self) -> String {
        format!("{}_{:02}_{}_r{}.mcap", self.volunteer, self.order, self.condition, self.repetition)
    }
}

impl Plan {
    /// Parses and validates a plan's text; `name` names it in errors.
    ///
    /// # Errors
    /// [`PlanError::Parse`] for bad TOML, [`PlanError::Invalid`] for an inconsistent plan.
    pub fn from_toml_str(text: &str, name: &str) -> Result<Self, PlanError> {
        let plan: Plan = toml::from_str(text).map_err(|e| PlanError::Parse { name: name.to_owned(), source: Box::new(e) })?;
        plan.validate()?;
        Ok(plan)
    }

    /// A shipped plan (`round1`, `round2`, `ask`) by name, else a plan file.
    ///
    /// # Errors
    /// [`PlanError::NotFound`] when it is neither; parse and validation errors otherwise.
    pub fn load(name_or_path: &str) -> Result<Self, PlanError> {
        if let Some((_, text)) = BUILTIN_PLANS.iter().find(|(n, _)| *n == name_or_path) {
            return Self::from_toml_str(text, name_or_path);
        }
        let p = Path::new(name_or_path);
        // A path that exists is read as a plan file (a folder or a device is refused by name).
        if p.exists() {
            let text = pia_files::read_text(p, pia_files::Kind::Config)?;
            return Self::from_toml_str(&text, &p.display().to_string());
        }
        Err(PlanError::NotFound(name_or_path.to_owned()))
    }

    /// The plan as TOML (written as `plan.toml` next to the results).
    ///
    /// # Errors
    /// [`PlanError::Invalid`] if it cannot be serialised (not expected).
    pub fn to_toml_string(&self) -> Result<String, PlanError> {
        toml::to_string_pretty(self).map_err(|e| self.invalid(format!("cannot serialise: {e}")))
    }

    fn invalid(&self, reason: impl Into<String>) -> PlanError {
        PlanError::Invalid { name: self.name.clone(), reason: reason.into() }
    }

    /// Checks the plan's consistency (round, names, scenarios, counterbalancing block).
    ///
    /// # Errors
    /// [`PlanError::Invalid`] naming the first problem.
    pub fn validate(&self) -> Result<(), PlanError> {
        if self.name.trim().is_empty() {
            return Err(self.invalid("name is empty"));
        }
        if !(self.round == 1 || self.round == 2) {
            return Err(self.invalid(format!("round must be 1 or 2, got {}", self.round)));
        }
        if self.cohort.size == 0 {
            return Err(self.invalid("cohort.size must be at least 1"));
        }
        if self.runs_per_condition == 0 {
            return Err(self.invalid("runs_per_condition must be at least 1"));
        }
        self.cohort.trait_ranges.validate().map_err(|e| self.invalid(e.to_string()))?;
        if self.conditions.is_empty() {
            return Err(self.invalid("no conditions"));
        }
        let mut names = BTreeSet::new();
        for c in &self.conditions {
            let ok = !c.name.is_empty() && c.name.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-');
            if !ok {
                return Err(self.invalid(format!("condition name {:?}: use letters, digits, '_' or '-'", c.name)));
            }
            if !names.insert(c.name.as_str()) {
                return Err(self.invalid(format!("condition {:?} listed twice", c.name)));
            }
            Condition::from_str(&c.condition).map_err(|e| self.invalid(format!("condition {:?}: {e}", c.name)))?;
            Scenario::load(&c.scenario).map_err(|e| self.invalid(format!("condition {:?}: {e}", c.name)))?;
        }
        match self.order {
            OrderPolicy::Fixed => {
                if !self.counterbalance.is_empty() {
                    return Err(self.invalid("counterbalance is set but order = \"fixed\""));
                }
            }
            OrderPolicy::Counterbalanced => {
                self.block_range()?;
            }
        }
        if let Some(t) = self.episode.timeout_s
            && !(t.is_finite() && t > 0.0)
        {
            return Err(self.invalid(format!("episode.timeout_s must be positive, got {t}")));
        }
        Ok(())
    }

    /// The plan-order index range of the counterbalanced block.
    fn block_range(&self) -> Result<std::ops::Range<usize>, PlanError> {
        if self.counterbalance.len() < 2 {
            return Err(self.invalid("order = \"counterbalanced\" needs at least two conditions in counterbalance"));
        }
        let idx: Vec<usize> = self
            .counterbalance
            .iter()
            .map(|n| {
                self.conditions
                    .iter()
                    .position(|c| &c.name == n)
                    .ok_or_else(|| self.invalid(format!("counterbalance names {n:?}, which is not a condition")))
            })
            .collect::<Result<_, _>>()?;
        let start = idx[0];
        if idx.iter().enumerate().any(|(k, &i)| i != start + k) {
            return Err(self.invalid("counterbalance must list contiguous conditions in plan order"));
        }
        Ok(start..start + idx.len())
    }

    /// The condition called `name`.
    pub fn condition(&self, name: &str) -> Option<&PlanCondition> {
        self.conditions.iter().find(|c| c.name == name)
    }

    /// The condition names in plan order.
    pub fn condition_names(&self) -> Vec<String> {
        self.conditions.iter().map(|c| c.name.clone()).collect()
    }

    /// The model folder, if the plan names one.
    pub fn model_path(&self) -> Option<PathBuf> {
        let m = self.model.trim();
        (!m.is_empty()).then(|| PathBuf::from(m))
    }

    /// Resolves a plan condition to its scenario and the sim's run condition.
    ///
    /// # Errors
    /// [`PlanError::Invalid`] for an unknown condition or scenario.
    pub fn resolve(&self, condition: &str) -> Result<(Scenario, RunCondition), PlanError> {
        let c = self.condition(condition).ok_or_else(|| self.invalid(format!("no condition {condition:?}")))?;
        let scn = Scenario::load(&c.scenario).map_err(|e| self.invalid(e.to_string()))?;
        let name = Condition::from_str(&c.condition).map_err(|e| self.invalid(e.to_string()))?;
        let rc = RunCondition::resolve(name, &scn);
        Ok((scn, rc))
    }

    /// True if any condition puts the predictor in the loop.
    pub fn needs_predictor(&self) -> Result<bool, PlanError> {
        for c in &self.conditions {
            if self.resolve(&c.name)?.1.predictor {
                return Ok(true);
            }
        }
        Ok(false)
    }
}

/// The condition order for the volunteer with 0-based index `volunteer` (plan indices).
///
/// # Errors
/// [`PlanError::Invalid`] for a bad counterbalancing block.
pub fn condition_order(plan: &Plan, volunteer: usize) -> Result<Vec<usize>, PlanError> {
    let mut order: Vec<usize> = (0..plan.conditions.len()).collect();
    if plan.order == OrderPolicy::Counterbalanced {
        let block = plan.block_range()?;
        let k = block.len();
        let shift = volunteer % k;
        order[block].rotate_left(shift);
    }
    Ok(order)
}

/// Every run of the plan, volunteer by volunteer, each volunteer's runs in their order.
///
/// # Errors
/// [`PlanError::Invalid`] for an inconsistent plan.
pub fn schedule(plan: &Plan) -> Result<Vec<ScheduledRun>, PlanError> {
    plan.validate()?;
    let mut runs = Vec::with_capacity(plan.cohort.size * plan.conditions.len() * plan.runs_per_condition);
    for v in 0..plan.cohort.size {
        let mut position = 0;
        for ci in condition_order(plan, v)? {
            let c = &plan.conditions[ci];
            for repetition in 0..plan.runs_per_condition {
                position += 1;
                runs.push(ScheduledRun {
                    volunteer: format!("v{:02}", v + 1),
                    volunteer_index: v,
                    condition: c.name.clone(),
                    order: position,
                    repetition,
                    scenario: c.scenario.clone(),
                });
            }
        }
    }
    Ok(runs)
}
