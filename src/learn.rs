//! `pia dataset`, `pia train`, `pia evaluate`: windows from runs, the CNN-LSTM, and its evaluation against both baselines.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use burn::tensor::Device;
use indicatif::{ProgressBar, ProgressStyle};
use pia_dataset::{LAYOUT_VERSION, Split, WindowConfig, WindowSet};
use pia_model::{Artifact, LinearArFit, Persistence, Predictor};
use pia_training::{Evaluation, TrainConfig, WindowSource, evaluate, model_normalisation, train};
use plotters::prelude::*;

use crate::plot::{draw_err, font, register_font};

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
        Some(p) => toml::from_str(&std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?)
            .with_context(|| format!("in {}", p.display()))?,
    };
    cfg.validate()?;
    Ok(cfg)
}

/// `pia dataset build`.
pub fn dataset_build(runs: &Path, out: &Path, cfg: &WindowConfig) -> Result<()> {
    let report = pia_dataset::build_dir(runs, out, cfg)?;
    println!("{report}");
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
    println!("{report}");
    Ok(())
}

/// `pia dataset import-h5`.
pub fn dataset_import(file: &Path, split: Split, out: &Path, cfg: &WindowConfig) -> Result<()> {
    let report = pia_dataset::import_h5_to_dir(file, split, out, cfg)?;
    println!("{report}");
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
    let norm = set.normalisation().map(model_normalisation).context("no normalisation")?;
    let device = device(device_name)?;
    std::fs::create_dir_all(out)?;
    std::fs::copy(data.join(pia_dataset::MANIFEST_FILE), out.join("dataset_manifest.json"))
        .context("copying the dataset manifest")?;
    let bar = ProgressBar::new(cfg.epochs as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} training [{bar:30}] epoch {pos}/{len} {elapsed} (eta {eta}) {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    println!(
        "training on {} windows ({} validation) from {}; batch {}, lr {}, seed {}",
        set.len_split(Split::Train),
        set.len_split(Split::Val),
        data.display(),
        cfg.batch_size,
        cfg.learning_rate,
        cfg.seed
    );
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
        if bar.is_hidden() { eprintln!("{line}") } else { bar.println(line) }
    })?;
    bar.finish_and_clear();
    println!(
        "best epoch {} (val MAE {:.3} N){}; model in {}",
        rep.best_epoch,
        rep.best_val_mae_n,
        if rep.early_stopped { ", stopped early" } else { "" },
        out.display()
    );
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
                set.fill(chunk, &mut buf).map_err(anyhow::Error::msg)?;
                fit.add(&buf.view(set.map_cells()), &buf.targets)?;
            }
            fit.finish(1e-4).context("fitting the linear baseline on the training split")?
        }
    };
    let mut preds: Vec<&dyn Predictor> = Vec::new();
    if let Some(a) = &artifact {
        preds.push(&a.predictor);
    }
    preds.push(&Persistence);
    preds.push(&linear);
    let ev = evaluate(&set, split, &preds, tolerance, 64)?;
    std::fs::create_dir_all(out)?;
    std::fs::write(out.join("evaluation.json"), serde_json::to_string_pretty(&ev)?)?;
    plot_horizon(&ev, &out.join("error_vs_horizon.png"), data)?;
    println!("{} windows of the {} split, tolerance {} N", ev.windows, ev.split, ev.tolerance_n);
    println!("{:<12} {:>10} {:>10} {:>12} {:>12}", "predictor", "MAE@0.1s", "MAE@1s", "RMSE@1s", "success@1s");
    for (name, m) in &ev.predictors {
        println!(
            "{name:<12} {:>9.3}N {:>9.3}N {:>11.3}N {:>11.1}%",
            m.mae_n[0],
            m.mae_n[9],
            m.rmse_n[9],
            m.success_rate[9] * 100.0
        );
    }
    println!("{} and {}", out.join("evaluation.json").display(), out.join("error_vs_horizon.png").display());
    Ok(ev)
}

/// `error_vs_horizon.png`: MAE and success rate per horizon step, one line per predictor.
pub fn plot_horizon(ev: &Evaluation, path: &PathBuf, data: &Path) -> Result<()> {
    register_font()?;
    let root = BitMapBackend::new(path, (1200, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let title =
        format!("{} split of {} · {} windows · success within {} N", ev.split, data.display(), ev.windows, ev.tolerance_n);
    let (top, body) = root.split_vertically(40);
    top.draw(&Text::new(title, (20, 10), font(20))).map_err(draw_err)?;
    let panels = body.split_evenly((1, 2));
    let colors =
        [("cnn_lstm", RGBColor(31, 119, 180)), ("persistence", RGBColor(214, 39, 40)), ("linear", RGBColor(44, 160, 44))];
    let max_mae = ev.predictors.values().flat_map(|m| m.mae_n.iter().copied()).fold(0.1, f64::max) * 1.1;
    for (pi, (ylabel, ymax)) in [("MAE of the force [N]", max_mae), ("success rate [%]", 100.0)].into_iter().enumerate() {
        let mut chart = ChartBuilder::on(&panels[pi])
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(0.05f64..1.05, 0.0..ymax)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc("horizon [s]")
            .y_desc(ylabel)
            .label_style(font(14))
            .axis_desc_style(font(15))
            .draw()
            .map_err(draw_err)?;
        for (name, color) in colors {
            let Some(m) = ev.predictors.get(name) else { continue };
            let values: Vec<(f64, f64)> = (0..m.mae_n.len())
                .map(|k| ((k + 1) as f64 * 0.1, if pi == 0 { m.mae_n[k] } else { m.success_rate[k] * 100.0 }))
                .collect();
            chart
                .draw_series(LineSeries::new(values.clone(), color.stroke_width(3)))
                .map_err(draw_err)?
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3)));
            chart.draw_series(values.iter().map(|p| Circle::new(*p, 4, color.filled()))).map_err(draw_err)?;
        }
        chart
            .configure_series_labels()
            .label_font(font(14))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(draw_err)?;
    }
    root.present().map_err(draw_err)?;
    Ok(())
}
