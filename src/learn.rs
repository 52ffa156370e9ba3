//! `pia dataset`, `pia train`, `pia evaluate`: windows from runs, the CNN-LSTM, and its evaluation against both baselines.

use std::path::Path;

use anyhow::{Context, Result, bail};
use burn::tensor::Device;
use indicatif::{ProgressBar, ProgressStyle};
use pia_dataset::{LAYOUT_VERSION, Split, WindowConfig, WindowSet};
use pia_model::{Artifact, LinearArFit, Persistence, Predictor};
use pia_training::{Evaluation, TrainConfig, WindowSource, evaluate, train};

/// The compute device: `cpu` (Burn's flex backend) or, with the `cuda` feature, `cuda`.
pub fn device(name: &str) -> Result<Device> {
    match name {
        "cpu" | "flex" => Ok(Device::flex()),
        #[cfg(feature = "cuda")]
        "cuda" => Ok(Device::cuda(0)),
        other => bail!(
            "unknown device {other:?}: this build supports cpu{}",
            if cfg!(feature = "cuda") { " and cuda" } else { " (build with --features cuda for cuda)" }
        ),
    }
}

/// Reads a window config (TOML) or the defaults.
pub fn window_config(path: Option<&Path>) -> Result<WindowConfig> {
    let cfg: WindowConfig = match path {
        None => WindowConfig::default(),
        Some(p) => crate::cli::toml_file(p)?,
    };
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

/// `pia train`.
pub fn train_cmd(data: &Path, out: &Path, cfg: &TrainConfig, resume: bool, device_name: &str) -> Result<()> {
    let set = load_windows(data)?;
    let norm = set.normalisation().cloned().context("no normalisation")?;
    let device = device(device_name)?;
    std::fs::create_dir_all(out)?;
    let bar = ProgressBar::new(cfg.epochs as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} training [{bar:30}] epoch {pos}/{len} {elapsed} (eta {eta}) {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    outln!(
        "training on {} windows ({} validation) from {}; batch {}, lr {}, seed {}",
        set.len_split(Split::Train),
        set.len_split(Split::Val),
        data.display(),
        cfg.batch_size,
        cfg.learning_rate,
        cfg.seed
    )?;
    let rep = train(&set, &norm, LAYOUT_VERSION, cfg, out, resume, &device, &mut |r, _| {
        bar.set_position(r.epoch as u64);
        bar.set_message(format!(
            "loss {:.4} val MAE {:.3} N (1 s: {:.3} N){}",
            r.train_loss,
            r.val_mae_n,
            r.val_mae_1s_n,
            if r.best { " *" } else { "" }
        ));
        let line = format!(
            "epoch {:>3}: loss {:.4}, val MAE {:.3} N (at 1 s {:.3} N), {:.0} windows/s{}",
            r.epoch,
            r.train_loss,
            r.val_mae_n,
            r.val_mae_1s_n,
            r.windows_per_s,
            if r.best { ", best so far" } else { "" }
        );
        // A hidden bar (no terminal) prints nothing: log the epoch instead.
        if bar.is_hidden() {
            use std::io::Write as _;
            let _ = writeln!(std::io::stderr().lock(), "{line}");
        } else {
            bar.println(line)
        }
    })?;
    bar.finish_and_clear();
    outln!(
        "best epoch {} (val MAE {:.3} N){}; model in {}",
        rep.best_epoch,
        rep.best_val_mae_n,
        if rep.early_stopped { ", stopped early" } else { "" },
        out.display()
    )?;
    Ok(())
}

/// `pia evaluate`.
pub fn evaluate_cmd(
    model: Option<&Path>,
    data: &Path,
    split: Split,
    out: &Path,
    tolerance: f64,
    device_name: &str,
) -> Result<Evaluation> {
    let set = load_windows(data)?;
    let device = device(device_name)?;
    let artifact = match model {
        Some(m) => {
            Some(Artifact::load(m, LAYOUT_VERSION, &device).with_context(|| format!("loading the model {}", m.display()))?)
        }
        None => None,
    };
    // The linear baseline: the artifact's (fitted on its training split), or fitted now on this set's.
    let linear = match artifact.as_ref().and_then(|a| a.linear.clone()) {
        Some(l) => l,
        None => {
            let mut fit = LinearArFit::default();
            let mut buf = pia_training::BatchBuffers::default();
            for chunk in set.indices(Split::Train).chunks(256) {
                set.fill(chunk, &mut buf)?;
                fit.add(&buf.view(set.map_cells()), &buf.targets)?;
            }
            fit.finish(1e-4).context("fitting the linear baseline on the training split")?
        }
    };
    let mut points: Vec<&dyn Predictor> = Vec::new();
    if let Some(a) = &artifact {
        points.push(&a.predictor);
    }
    points.push(&Persistence);
    points.push(&linear);
    // Each point predictor as a Gaussian per step, fitted on held-out windows.
    let calibrated = pia_training::calibrate(&set, split, &points, 64).context("calibrating the predictors")?;
    let preds: Vec<&dyn Predictor> = match &calibrated {
        Some(c) => c.iter().map(|c| c as &dyn Predictor).collect(),
        None => {
            outln!("no validation or training windows to calibrate on: point predictions only")?;
            points
        }
    };
    let ev = evaluate(&set, split, &preds, tolerance, 64)?;
    std::fs::create_dir_all(out)?;
    std::fs::write(out.join("evaluation.json"), serde_json::to_string_pretty(&ev)?)?;
    plot_horizon(&ev, &out.join("error_vs_horizon.png"), data)?;
    plot_reliability(&ev, &out.join("reliability.png"), data)?;
    outln!("{} windows of the {} split, tolerance {} N", ev.windows, ev.split, ev.tolerance_n)?;
    outln!("{:<12} {:>10} {:>10} {:>12} {:>12}", "predictor", "MAE@0.1s", "MAE@1s", "RMSE@1s", "success@1s")?;
    for (name, m) in &ev.predictors {
        outln!(
            "{name:<12} {:>9.3}N {:>9.3}N {:>11.3}N {:>11.1}%",
            m.mae_n[0],
            m.mae_n[9],
            m.rmse_n[9],
            m.success_rate[9] * 100.0
        )?;
    }
    for (name, c) in &ev.calibration {
        let (a, b, nll) = (c.coverage_90[0] * 100.0, c.coverage_90[9] * 100.0, c.nll[9]);
        let own = c.fixed_coverage_90.get(9).map_or(String::new(), |f| format!(" (not adapted: {:.1}% at 1 s)", f * 100.0));
        outln!("{name:<12} 90 % region covers {a:.1}% at 0.1 s, {b:.1}% at 1 s; NLL@1s {nll:.2}{own}")?;
    }
    outln!(
        "{}, {} and {}",
        out.join("evaluation.json").display(),
        out.join("error_vs_horizon.png").display(),
        out.join("reliability.png").display()
    )?;
    Ok(ev)
}

/// `reliability.png`: each calibrated predictor's coverage against its nominal level,
/// and its 90 % region's coverage per horizon step.
fn plot_reliability(ev: &Evaluation, path: &Path, data: &Path) -> Result<()> {
    let title = format!("calibration on the {} split of {} · {} windows", ev.split, data.display(), ev.windows);
    let series: Vec<pia_viz::ReliabilitySeries> = ev
        .calibration
        .iter()
        .map(|(n, c)| pia_viz::ReliabilitySeries {
            name: n.clone(),
            levels: c.levels.clone(),
            coverage: c.coverage.clone(),
            coverage_90: c.coverage_90.clone(),
            fixed_coverage_90: c.fixed_coverage_90.clone(),
        })
        .collect();
    pia_viz::plot_reliability(&series, pia_window::DT_S, &title, path)?;
    Ok(())
}

/// `error_vs_horizon.png`: MAE and success rate per horizon step, one line per predictor.
pub fn plot_horizon(ev: &Evaluation, path: &Path, data: &Path) -> Result<()> {
    let title =
        format!("{} split of {} · {} windows · success within {} N", ev.split, data.display(), ev.windows, ev.tolerance_n);
    // The learned model first, then the baselines, then anything else.
    let order = ["cnn_lstm", "persistence", "linear"];
    let mut names: Vec<&String> = ev.predictors.keys().collect();
    names.sort_by_key(|n| order.iter().position(|o| o == n).unwrap_or(order.len()));
    let series: Vec<pia_viz::HorizonSeries> = names
        .into_iter()
        .map(|n| {
            let m = &ev.predictors[n];
            pia_viz::HorizonSeries { name: n.clone(), mae_n: m.mae_n.clone(), success_rate: m.success_rate.clone() }
        })
        .collect();
    pia_viz::plot_horizon(&series, pia_window::DT_S, &title, path)?;
    Ok(())
}
