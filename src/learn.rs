//! `pia dataset`, `pia train`, `pia evaluate`: windows from runs, the CNN-LSTM, and its evaluation against both baselines.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use indicatif::ProgressBar;

use crate::progress;
use pia_dataset::{LAYOUT_VERSION, Split, WindowConfig, WindowSet};
use pia_experiments::verdict::cv::{CvConfig, CvEvent, cross_validate};
use pia_experiments::verdict::job::Selection;
use pia_training::{TrainConfig, train};

pub use pia_model::DeviceName;

/// Reads a window config (TOML) or the defaults.
pub fn window_config(path: Option<&Path>) -> Result<WindowConfig> {
    let cfg: WindowConfig = match path {
        None => WindowConfig::default(),
        Some(p) => crate::cli::toml_file(p)?,
    };
    cfg.validate()?;
    Ok(cfg)
}

/// The window config of `pia dataset import-h5`: [`window_config`], except that a config
/// that does not name `target_frame` (or none given) imports the targets as the public
/// files hold them, each in its own tick's frame (`own`); a config that asks for `at_t`
/// is refused by the import, naming why.
pub fn import_window_config(path: Option<&Path>) -> Result<WindowConfig> {
    let (mut cfg, named) = match path {
        None => (WindowConfig::default(), false),
        Some(p) => {
            let table: toml::Table = crate::cli::toml_file(p)?;
            let named = table.contains_key("target_frame");
            (table.try_into().with_context(|| format!("in {}", p.display()))?, named)
        }
    };
    if !named {
        cfg.target_frame = pia_dataset::TargetFrame::Own;
    }
    cfg.validate()?;
    Ok(cfg)
}

/// `pia dataset build`.
pub fn dataset_build(runs: &Path, out: &Path, cfg: &WindowConfig) -> Result<()> {
    let report = pia_dataset::build_dir(runs, out, cfg)?;
    outln!("{report}")?;
    Ok(())
}

/// `pia dataset build --runs-table SHEET.csv`: each row's `scenario` (a built-in
/// name or a scenario file relative to the sheet) gives the map the environment force
/// is recomputed on, for recordings without one; a scenario that does not load is an
/// error naming its line.
pub fn dataset_build_sheet(sheet: &Path, out: &Path, cfg: &WindowConfig) -> Result<()> {
    let table = pia_dataset::Sheet::read(sheet)?;
    let base = sheet.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut maps = std::collections::BTreeMap::new();
    for row in table.rows.iter().filter(|r| !r.scenario.is_empty()) {
        if maps.contains_key(&row.scenario) {
            continue;
        }
        let relative = base.join(&row.scenario);
        let scn = pia_sim::Scenario::load(&row.scenario)
            .or_else(|_| pia_sim::Scenario::load(&relative.to_string_lossy()))
            .with_context(|| format!("log sheet {}, line {}: scenario {:?}", sheet.display(), row.line, row.scenario))?;
        let map = scn.build_map().with_context(|| format!("the map of scenario {:?}", row.scenario))?;
        maps.insert(row.scenario.clone(), map);
    }
    let report = pia_dataset::build_from_sheet_with_maps(sheet, out, cfg, &|s| maps.get(s).cloned())?;
    outln!("{report}")?;
    Ok(())
}

/// `pia dataset import-h5`.
pub fn dataset_import(file: &Path, split: Split, out: &Path, cfg: &WindowConfig) -> Result<()> {
    let report = pia_dataset::import_h5_to_dir(file, split, out, cfg)?;
    outln!("{report}")?;
    Ok(())
}

fn load_windows(dir: &Path) -> Result<WindowSet> {
    let set = WindowSet::load(dir).with_context(|| format!("loading windows from {}", dir.display()))?;
    if set.normalisation().is_none() {
        bail!("{}: the windows have no normalisation statistics (import a training split first)", dir.display());
    }
    Ok(set)
}

/// The training flags `pia train` and `pia cv` share.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// The windows folder (`pia dataset build` / `import-h5`).
    #[arg(long, value_name = "DIR")]
    pub data: PathBuf,
    /// Where the model artifact goes (weights, configs, normalisation, checkpoints); for `pia cv`, the
    /// folder of cv.json, cv.md and each fold's model.
    #[arg(long, value_name = "DIR", default_value = "trained-model")]
    pub out: PathBuf,
    /// Training config (JSON, as saved in train_config.json); flags below override it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub set: TrainOverrides,
    /// Also predict the next 10 velocities.
    #[arg(long)]
    pub predict_velocity: bool,
    /// Run Burn's autodiff on the whole network (the stock operations) instead of pia's CPU kernels
    /// for the encoder: about 10× slower on the CPU, the same gradients up to float rounding; for
    /// comparison. Other devices always do.
    #[arg(long)]
    pub burn_autodiff: bool,
    /// Also train the uncertainty head: each step's force covariance from the network (the Gaussian
    /// negative log-likelihood, on the trunk's features detached), scaled after training on the
    /// training and validation windows. Without it the model's covariance is one per step, its
    /// residuals' on those windows (scaled likewise). Either way every served prediction carries a
    /// covariance, which `--condition ask` reads.
    #[arg(long)]
    pub uncertainty: bool,
    /// Continue from OUT/checkpoint after an interruption (`pia train`; `pia cv` always resumes).
    #[arg(long)]
    pub resume: bool,
    /// Where Burn runs: the CPU, or an NVIDIA GPU in a build with the `cuda` feature.
    #[arg(long, value_enum, default_value_t = DeviceName::Cpu)]
    pub device: DeviceName,
}

/// The training flags that set the config's field of the same name (merged by name; unset: the config's).
#[derive(Debug, clap::Args, serde::Serialize)]
pub struct TrainOverrides {
    /// Maximum epochs (default 12, each of --max-train-windows windows; early stopping may end sooner).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Windows per batch (default 32).
    #[arg(long)]
    pub batch_size: Option<usize>,
    /// AdamW's peak learning rate (default 1e-3), reached after --warmup-steps and decayed by a cosine
    /// to 5 % of it at the last step.
    #[arg(long = "lr")]
    pub learning_rate: Option<f64>,
    /// Optimiser steps of the linear warm-up (default 100; at most a tenth of the run).
    #[arg(long)]
    pub warmup_steps: Option<usize>,
    /// Seed of the weights and the batch order (default 7; same seed and data → same model).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Stop after this many epochs without a better validation MAE at 1 s (default 4; with
    /// `--keep best` only).
    #[arg(long)]
    pub patience: Option<usize>,
    /// Which epoch is the model: `best` (default: the lowest validation MAE at 1 s, stopping after
    /// --patience epochs without a better one) or `last` (the whole budget; the last epoch unless it
    /// is worse on validation than the model before training, which is then kept).
    #[arg(long, value_enum)]
    pub keep: Option<pia_training::Keep>,
    /// What picks the kept epoch and the ridge's λ: `volunteers` (default: each validation run's MAE at
    /// 1 s, a volunteer's runs averaged, the geometric mean over them) or `windows` (the MAE over windows).
    #[arg(long, value_enum)]
    pub select_by: Option<pia_training::SelectBy>,
    /// Use at most this many training windows per epoch, a new random draw each epoch (default 4096;
    /// 0 = all).
    #[arg(long)]
    pub max_train_windows: Option<usize>,
    /// Validate on at most this many windows per epoch, evenly spaced (default 1024; 0 = all).
    #[arg(long)]
    pub max_val_windows: Option<usize>,
    /// What the network learns a residual over: `linear` (default: the ridge over the whole history
    /// fitted on the same training split, λ chosen on validation, which the network starts at and
    /// corrects) or `persistence` (the last force; the network alone).
    #[arg(long = "residual", value_enum)]
    pub residual_base: Option<pia_model::ResidualBase>,
}

impl TrainOverrides {
    /// `cfg` with every flag given set over it.
    pub fn apply(&self, cfg: TrainConfig) -> Result<TrainConfig> {
        let mut value = serde_json::to_value(&cfg)?;
        let serde_json::Value::Object(flags) = serde_json::to_value(self)? else { bail!("flags are not a map") };
        for (key, flag) in flags.into_iter().filter(|(_, v)| !v.is_null()) {
            *value.get_mut(&key).with_context(|| format!("the flag {key} names no training setting"))? = flag;
        }
        Ok(serde_json::from_value(value)?)
    }
}

impl TrainArgs {
    /// The training configuration: the file's (or the defaults), the flags over it.
    pub fn config(&self) -> Result<TrainConfig> {
        let defaults = TrainConfig::new(pia_model::CnnLstmConfig::new());
        let mut cfg = match &self.config {
            Some(p) => {
                let text = pia_files::read_text(p, pia_files::Kind::Config)?;
                pia_model::config_with_defaults(&text, &defaults).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?
            }
            None => defaults,
        };
        cfg.model.uncertainty |= self.uncertainty;
        cfg.model.predict_velocity |= self.predict_velocity;
        cfg.cpu_kernels &= !self.burn_autodiff;
        let cfg = self.set.apply(cfg)?;
        if cfg.batch_size == 0 || cfg.epochs == 0 || !(cfg.learning_rate.is_finite() && cfg.learning_rate > 0.0) {
            bail!("--epochs and --batch-size must be at least 1 and --lr positive");
        }
        Ok(cfg)
    }
}

/// `pia cv`'s flags.
#[derive(Debug, clap::Args)]
pub struct CvArgs {
    /// The training flags (--out is the cross-validation's folder).
    #[command(flatten)]
    pub train: TrainArgs,
    /// Folds of held-out volunteers.
    #[arg(long, default_value_t = 6)]
    pub folds: usize,
    /// Training seeds, comma-separated: each fold is trained once per seed. The validation block
    /// goes by the seed's place in the list (the k-th seed validates on the k-th block), so a
    /// campaign's seed reruns alone only in the same place.
    #[arg(long, value_delimiter = ',', default_value = "7,8,9")]
    pub seeds: Vec<u64>,
    /// Validation volunteers per fold and seed (0: a sixth of those left after the fold's).
    #[arg(long, default_value_t = 0)]
    pub val_volunteers: usize,
    /// Seed of the shuffle that deals the volunteers into folds.
    #[arg(long, default_value_t = 0)]
    pub shuffle_seed: u64,
}

/// Prints a line above the bar, or on stderr when the bar is hidden (no terminal).
fn log_line(bar: &ProgressBar, line: String) {
    if bar.is_hidden() {
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), "{line}");
    } else {
        bar.println(line)
    }
}

/// `pia train`.
pub fn train_cmd(data: &Path, out: &Path, cfg: &TrainConfig, resume: bool, device_name: DeviceName) -> Result<()> {
    let set = load_windows(data)?;
    let norm = set.normalisation().cloned().context("no normalisation")?;
    let device = device_name.device()?;
    std::fs::create_dir_all(out)?;
    let bar = progress(cfg.epochs as u64, "training, epoch");
    outln!(
        "training on {} windows ({} validation) from {}; batch {}, peak lr {}, seed {}",
        set.len_split(Split::Train),
        set.len_split(Split::Val),
        data.display(),
        cfg.batch_size,
        cfg.learning_rate,
        cfg.seed
    )?;
    let rep = train(&set, &norm, LAYOUT_VERSION, cfg, out, resume, &device, &mut |r, _| {
        bar.set_position(r.epoch as u64);
        bar.set_message(format!("val MAE at 1 s {:.3} N{}", r.val_mae_1s_n, if r.best { " *" } else { "" }));
        log_line(&bar, r.to_string());
    })?;
    bar.finish_and_clear();
    outln!(
        "kept epoch {} (val MAE {:.3} N, at 1 s {:.3} N; epoch 0 is the ridge itself), {} steps{}; model in {}",
        rep.best_epoch,
        rep.best_val_mae_n,
        rep.best_val_mae_1s_n,
        rep.steps,
        if rep.early_stopped { ", stopped early" } else { "" },
        out.display()
    )?;
    Ok(())
}

/// `pia cv`.
pub fn cv_cmd(a: &CvArgs) -> Result<()> {
    let cfg = a.train.config()?;
    let set = load_windows(&a.train.data)?;
    let device = a.train.device.device()?;
    let cv = CvConfig { folds: a.folds, seeds: a.seeds.clone(), val_volunteers: a.val_volunteers, shuffle_seed: a.shuffle_seed };
    let bar = progress((a.folds * a.seeds.len()) as u64, "cross-validating, fold × seed");
    let report = cross_validate(&set, &cfg, &cv, &a.train.out, &device, &mut |e| match e {
        CvEvent::Start { fold, seed, done, .. } => {
            bar.set_position(done as u64);
            bar.set_message(format!("fold {fold}, seed {seed}"));
        }
        CvEvent::Resumed { fold, seed } => {
            bar.inc(1);
            log_line(&bar, format!("fold {fold}, seed {seed}: done before, kept"));
        }
        CvEvent::Epoch(r) => log_line(&bar, r.to_string()),
    })?;
    bar.finish_and_clear();
    outln!("{}", pia_experiments::verdict::cv::render(&report))?;
    outln!("{}", a.train.out.join("cv.json").display())?;
    Ok(())
}

/// `pia evaluate`.
pub fn evaluate_cmd(
    model: Option<&Path>,
    data: &Path,
    selection: Selection,
    out: &Path,
    tolerance: f64,
    device_name: DeviceName,
) -> Result<pia_experiments::verdict::job::EvaluationFile> {
    let device = device_name.device()?;
    let ev = pia_experiments::verdict::job::evaluate(model, data, selection, out, tolerance, &device)
        .with_context(|| format!("evaluating on {}", data.display()))?;
    outln!("{}", pia_experiments::verdict::job::render(&ev.file))?;
    let files: Vec<String> = ev.written.iter().map(|p| p.display().to_string()).collect();
    outln!("{}", files.join(", "))?;
    Ok(ev.file)
}
