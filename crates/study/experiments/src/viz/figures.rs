//! Figures of many runs: a predictor's error over its horizon, and the A/B
//! report's force, role and trajectory figures — from plain series, so they draw any
//! study's results.

use std::path::Path;

use pia_forcemodel::Role;
use pia_sim::Scenario;
use plotters::prelude::*;

use crate::viz::map::{Bounds, Chart, draw_scenario, map_chart};
use crate::viz::style::{VizError, condition_colour, draw_err, font, predictor_colour, register_font, role_colour};

/// One predictor's curves over the horizon.
#[derive(Debug, Clone, PartialEq)]
pub struct HorizonSeries {
    /// The predictor (`cnn_lstm`, `linear`, `persistence`, ...).
    pub name: String,
    /// Mean absolute error of the force at each step \[N\].
    pub mae_n: Vec<f64>,
    /// Fraction of windows within the tolerance at each step (0–1).
    pub success_rate: Vec<f64>,
}

/// Each predictor's force error and success rate against the horizon (steps of
/// `dt_s`), side by side, titled `title` (`pia evaluate`'s `error_vs_horizon.png`).
///
/// # Errors
/// [`VizError`] if the figure cannot be drawn or written.
pub fn plot_horizon(series: &[HorizonSeries], dt_s: f64, title: &str, path: &Path) -> Result<(), VizError> {
    let what = path.display().to_string();
    let e = draw_err(&what);
    let (root, panels) = two_panels(path, title, &what)?;
    let steps = series.iter().map(|s| s.mae_n.len()).max().unwrap_or(0).max(1);
    let max_mae = series.iter().flat_map(|s| s.mae_n.iter().copied()).filter(|v| v.is_finite()).fold(0.1, f64::max) * 1.1;
    let x_end = (steps as f64 + 0.5) * dt_s;
    for (pi, (ylabel, ymax)) in [("MAE of the force [N]", max_mae), ("success rate [%]", 100.0)].into_iter().enumerate() {
        let mut chart = ChartBuilder::on(&panels[pi])
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(0.5 * dt_s..x_end, 0.0..ymax)
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc("horizon [s]")
            .y_desc(ylabel)
            .label_style(font(14))
            .axis_desc_style(font(15))
            .draw()
            .map_err(&e)?;
        for (i, s) in series.iter().enumerate() {
            let color = predictor_colour(&s.name, i);
            let ys = if pi == 0 { &s.mae_n } else { &s.success_rate };
            let scale = if pi == 0 { 1.0 } else { 100.0 };
            let values: Vec<(f64, f64)> = ys.iter().enumerate().map(|(k, v)| ((k + 1) as f64 * dt_s, v * scale)).collect();
            chart
                .draw_series(LineSeries::new(values.clone(), color.stroke_width(3)))
                .map_err(&e)?
                .label(s.name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3)));
            chart.draw_series(values.iter().map(|p| Circle::new(*p, 4, color.filled()))).map_err(&e)?;
        }
        chart
            .configure_series_labels()
            .label_font(font(14))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(&e)?;
    }
    root.present().map_err(&e)?;
    Ok(())
}

/// The series' legend in the chart's upper right corner (the report's figures).
fn legend_upper_right<'b>(chart: &mut Chart<'b, 'b>, what: &str) -> Result<(), VizError> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(font(14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(draw_err(what))
}

/// One condition's mean force over normalised time, with its standard deviation.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceCurve {
    /// The condition.
    pub condition: String,
    /// Runs it averages.
    pub runs: usize,
    /// Mean at each point of normalised time \[N\].
    pub mean: Vec<f64>,
    /// Standard deviation at each point \[N\].
    pub sd: Vec<f64>,
}

/// The report's Fig. 10: each condition's mean force (± sd band) over normalised time.
///
/// # Errors
/// [`VizError`] if the figure cannot be drawn or written.
pub fn force_over_time(curves: &[ForceCurve], caption: &str, path: &Path) -> Result<(), VizError> {
    register_font()?;
    let what = path.display().to_string();
    let e = draw_err(&what);
    let ymax = curves
        .iter()
        .flat_map(|c| c.mean.iter().zip(&c.sd).map(|(a, b)| a + b))
        .filter(|v| v.is_finite())
        .fold(1.0_f64, f64::max)
        * 1.1;
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, font(18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..100.0, 0.0..ymax)
        .map_err(&e)?;
    chart
        .configure_mesh()
        .x_desc("normalised time [% of the run]")
        .y_desc("human force |f_h| [N]")
        .label_style(font(13))
        .axis_desc_style(font(14))
        .draw()
        .map_err(&e)?;
    for (i, c) in curves.iter().enumerate() {
        let n = c.mean.len().min(c.sd.len());
        if n < 2 || c.mean.iter().any(|v| !v.is_finite()) {
            continue;
        }
        let x = |k: usize| k as f64 / (n - 1) as f64 * 100.0;
        let col = condition_colour(&c.condition, i);
        let mut band: Vec<(f64, f64)> = (0..n).map(|k| (x(k), c.mean[k] + c.sd[k])).collect();
        band.extend((0..n).rev().map(|k| (x(k), (c.mean[k] - c.sd[k]).max(0.0))));
        chart.draw_series(std::iter::once(Polygon::new(band, col.mix(0.15).filled()))).map_err(&e)?;
        chart
            .draw_series(LineSeries::new((0..n).map(|k| (x(k), c.mean[k])), col.stroke_width(3)))
            .map_err(&e)?
            .label(format!("{} (n = {})", c.condition, c.runs))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(3)));
    }
    legend_upper_right(&mut chart, &what)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// The report's Fig. 14: per condition, the mean share of control ticks \[%\] of each
/// role, stacked in [`Role::ALL`] order. `shares[i]` belongs to `conditions[i]`; a
/// non-finite share is left out.
///
/// # Errors
/// [`VizError`] if the figure cannot be drawn or written.
pub fn role_shares(conditions: &[String], shares: &[[f64; 5]], caption: &str, path: &Path) -> Result<(), VizError> {
    register_font()?;
    let what = path.display().to_string();
    let e = draw_err(&what);
    let n = conditions.len();
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let names = conditions.to_vec();
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, font(18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.6..(n as f64 - 0.4 + 0.9), 0.0..100.0)
        .map_err(&e)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n * 4 + 4)
        .y_labels(11)
        .light_line_style(TRANSPARENT)
        .x_label_formatter(&|x: &f64| {
            let k = x.round();
            if (x - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < names.len() { names[k as usize].clone() } else { String::new() }
        })
        .y_desc("share of control ticks [%]")
        .label_style(font(13))
        .axis_desc_style(font(14))
        .draw()
        .map_err(&e)?;
    for (j, role) in Role::ALL.into_iter().enumerate() {
        let col = role_colour(role);
        let mut first = true;
        for (i, s) in shares.iter().enumerate().take(n) {
            let below: f64 = s[..j].iter().filter(|v| v.is_finite()).sum();
            let mu = s[j];
            if !mu.is_finite() {
                continue;
            }
            let x = i as f64;
            let series = chart
                .draw_series(std::iter::once(Rectangle::new([(x - 0.35, below), (x + 0.35, below + mu)], col.filled())))
                .map_err(&e)?;
            if first {
                series.label(role.as_str()).legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], col.filled()));
                first = false;
            }
        }
    }
    legend_upper_right(&mut chart, &what)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// One run's robot trajectory on a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryRun {
    /// `(x, y)` \[m\] in the map frame.
    pub points: Vec<(f64, f64)>,
    /// The run reached its goal (else its end is crossed out).
    pub reached_goal: bool,
}

/// One condition's panel: its scenario's map and its runs.
#[derive(Debug, Clone)]
pub struct TrajectoryPanel {
    /// The panel's title.
    pub title: String,
    /// The scenario whose map is drawn.
    pub scenario: Scenario,
    /// The runs.
    pub runs: Vec<TrajectoryRun>,
}

/// The report's trajectories: one map panel per condition (the same map panel as a
/// run's figure, equal scale) with every run's robot path, start and goal.
///
/// # Errors
/// [`VizError`] if the figure cannot be drawn or written.
pub fn trajectories(panels: &[TrajectoryPanel], caption: &str, path: &Path) -> Result<(), VizError> {
    register_font()?;
    let what = path.display().to_string();
    let e = draw_err(&what);
    let n = panels.len().max(1);
    let cols = n.min(3);
    let rows = n.div_ceil(cols);
    let (pw, ph) = (520_u32, 420_u32);
    let root = BitMapBackend::new(path, (pw * cols as u32, ph * rows as u32 + 40)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let (top, body) = root.split_vertically(40);
    top.draw(&Text::new(caption.to_owned(), (10, 10), font(18))).map_err(&e)?;
    let areas = body.split_evenly((rows, cols));
    for (p, area) in panels.iter().zip(areas.iter()) {
        let scn = &p.scenario;
        let mut chart = map_chart(area, &p.title, 15, Bounds::stage(scn).padded(0.2), &what)?;
        draw_scenario(&mut chart, scn, &what)?;
        for (i, run) in p.runs.iter().enumerate() {
            let c = Palette99::pick(i).mix(0.7);
            chart.draw_series(LineSeries::new(run.points.iter().copied(), c.stroke_width(1))).map_err(&e)?;
            if !run.reached_goal
                && let Some(&end) = run.points.last()
            {
                chart.draw_series(std::iter::once(Cross::new(end, 6, RED.stroke_width(2)))).map_err(&e)?;
            }
        }
        let (sx, sy) = (scn.task.start[0], scn.task.start[1]);
        let (gx, gy) = (scn.task.goal[0], scn.task.goal[1]);
        chart
            .draw_series([
                EmptyElement::at((sx, sy)) + Circle::new((0, 0), 5, BLUE.filled()) + Text::new("start", (6, -6), font(11)),
                EmptyElement::at((gx, gy)) + Circle::new((0, 0), 5, GREEN.filled()) + Text::new("goal", (6, -6), font(11)),
            ])
            .map_err(&e)?;
    }
    root.present().map_err(&e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png_size(path: &Path) -> (u32, u32) {
        let bytes = std::fs::read(path).expect("png");
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "no PNG signature");
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        (be(&bytes[16..20]), be(&bytes[20..24]))
    }

    #[test]
    fn report_and_evaluation_figures_are_drawn_from_plain_series() {
        let dir = std::env::temp_dir().join(format!("pia-viz-fig-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let h = [
            HorizonSeries { name: "cnn_lstm".into(), mae_n: vec![1.0, 2.0, 3.0], success_rate: vec![0.9, 0.8, 0.7] },
            HorizonSeries { name: "persistence".into(), mae_n: vec![1.5, f64::NAN, 4.0], success_rate: vec![0.5; 3] },
        ];
        plot_horizon(&h, 0.1, "test", &dir.join("h.png")).expect("horizon");
        assert_eq!(png_size(&dir.join("h.png")), (1200, 500));
        let curve = ForceCurve { condition: "baseline".into(), runs: 2, mean: vec![1.0, 2.0, 1.5], sd: vec![0.1; 3] };
        force_over_time(&[curve], "force", &dir.join("f.png")).expect("force");
        assert_eq!(png_size(&dir.join("f.png")), (1000, 600));
        let shares = [[50.0, 30.0, 20.0, 0.0, 0.0], [f64::NAN, 100.0, 0.0, 0.0, 0.0]];
        role_shares(&["a".into(), "b".into()], &shares, "roles", &dir.join("r.png")).expect("roles");
        let scn = Scenario::load("3").expect("scenario");
        let run = TrajectoryRun { points: vec![(1.0, 1.0), (2.0, 1.5)], reached_goal: false };
        let panel = TrajectoryPanel { title: "p".into(), scenario: scn, runs: vec![run] };
        trajectories(&[panel.clone(), panel], "runs", &dir.join("t.png")).expect("trajectories");
        assert_eq!(png_size(&dir.join("t.png")), (1040, 460));
        let e = plot_horizon(&h, 0.1, "x", &dir.join("missing-dir").join("h.png")).expect_err("unwritable");
        assert!(e.to_string().contains("missing-dir"), "{e}");
        std::fs::remove_dir_all(&dir).expect("clean");
    }
}

/// A drawing area of a figure written to a PNG file.
type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// A 1200 × 500 figure at `path`: `title` on top, two panels side by side below.
fn two_panels<'a>(path: &'a Path, title: &str, what: &str) -> Result<(Area<'a>, Vec<Area<'a>>), VizError> {
    register_font()?;
    let e = draw_err(what);
    let root = BitMapBackend::new(path, (1200, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let (top, body) = root.split_vertically(40);
    top.draw(&Text::new(title.to_owned(), (20, 10), font(20))).map_err(&e)?;
    let panels = body.split_evenly((1, 2));
    Ok((root, panels))
}

/// One predictor's calibration (`evaluation.json`'s `calibration` object).
#[derive(Debug, Clone, PartialEq)]
pub struct ReliabilitySeries {
    /// The predictor.
    pub name: String,
    /// Nominal levels of its prediction regions (0–1).
    pub levels: Vec<f64>,
    /// Observed coverage at each level, all steps pooled (0–1).
    pub coverage: Vec<f64>,
    /// Coverage of the 90 % region at each horizon step (0–1).
    pub coverage_90: Vec<f64>,
    /// The same before the online calibration (the model's own covariance; drawn
    /// thin beside it; empty when there is none).
    pub fixed_coverage_90: Vec<f64>,
}

/// The reliability figure: observed against nominal coverage (a calibrated
/// predictor lies on the diagonal), and the 90 % region's coverage against the
/// horizon with the 0.85–0.95 goal shaded (`pia evaluate`'s `reliability.png`).
///
/// # Errors
/// [`VizError`] if the figure cannot be drawn or written.
pub fn plot_reliability(series: &[ReliabilitySeries], dt_s: f64, title: &str, path: &Path) -> Result<(), VizError> {
    let what = path.display().to_string();
    let e = draw_err(&what);
    let (root, panels) = two_panels(path, title, &what)?;
    let steps = series.iter().map(|s| s.coverage_90.len()).max().unwrap_or(0).max(1);
    for (pi, panel) in panels.iter().enumerate() {
        let (x_range, x_desc, y_desc) = if pi == 0 {
            (0.0..1.0, "nominal coverage of the prediction region", "observed coverage")
        } else {
            (0.5 * dt_s..(steps as f64 + 0.5) * dt_s, "horizon [s]", "coverage of the 90 % region")
        };
        let mut chart = ChartBuilder::on(panel)
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(x_range.clone(), if pi == 0 { 0.0..1.0 } else { 0.5..1.0 })
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .label_style(font(14))
            .axis_desc_style(font(15))
            .draw()
            .map_err(&e)?;
        if pi == 0 {
            chart.draw_series(LineSeries::new(vec![(0.0, 0.0), (1.0, 1.0)], BLACK.mix(0.4).stroke_width(1))).map_err(&e)?;
        } else {
            let band = Rectangle::new([(x_range.start, 0.85), (x_range.end, 0.95)], BLACK.mix(0.08).filled());
            chart.draw_series(std::iter::once(band)).map_err(&e)?;
        }
        for (i, s) in series.iter().enumerate() {
            let color = predictor_colour(&s.name, i);
            let values: Vec<(f64, f64)> = if pi == 0 {
                s.levels.iter().copied().zip(s.coverage.iter().copied()).collect()
            } else {
                s.coverage_90.iter().enumerate().map(|(k, v)| ((k + 1) as f64 * dt_s, *v)).collect()
            };
            chart
                .draw_series(LineSeries::new(values.clone(), color.stroke_width(3)))
                .map_err(&e)?
                .label(s.name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3)));
            chart.draw_series(values.iter().map(|p| Circle::new(*p, 4, color.filled()))).map_err(&e)?;
            if pi == 1 && !s.fixed_coverage_90.is_empty() {
                let fixed = s.fixed_coverage_90.iter().enumerate().map(|(k, v)| ((k + 1) as f64 * dt_s, v.clamp(0.5, 1.0)));
                chart
                    .draw_series(LineSeries::new(fixed, color.mix(0.6).stroke_width(1)))
                    .map_err(&e)?
                    .label(format!("{}, not adapted", s.name))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.mix(0.6).stroke_width(1)));
            }
        }
        chart
            .configure_series_labels()
            .label_font(font(14))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(&e)?;
    }
    root.present().map_err(&e)?;
    Ok(())
}

/// One series of a grouped bar chart: a mean ± sd per group (a non-finite mean is
/// left out).
#[derive(Debug, Clone, PartialEq)]
pub struct BarSeries {
    /// Its name in the legend (a condition, a pair of conditions).
    pub name: String,
    /// `(mean, sd)` per group, in the groups' order.
    pub values: Vec<(f64, f64)>,
}

/// A questionnaire's figure (the paper's Fig. 11, 13, 15 and 16): for each group (an
/// item) one bar per series with its ± sd error bar, over `y_range`, with a dashed
/// line at `reference` (the scale's neutral value) and `marks[g]` (the significance
/// stars) written above group `g`.
///
/// # Errors
/// [`VizError`] if the figure cannot be drawn or written.
#[allow(clippy::too_many_arguments)]
pub fn grouped_bars(
    groups: &[String],
    series: &[BarSeries],
    y_range: (f64, f64),
    y_desc: &str,
    reference: Option<f64>,
    marks: &[String],
    caption: &str,
    path: &Path,
) -> Result<(), VizError> {
    register_font()?;
    let what = path.display().to_string();
    let e = draw_err(&what);
    let n = groups.len().max(1);
    let root = BitMapBackend::new(path, (1200, 620)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let names = groups.to_vec();
    let (lo, hi) = y_range;
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, font(18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.6..(n as f64 - 0.4), lo..hi + (hi - lo) * 0.12)
        .map_err(&e)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n * 4 + 4)
        .light_line_style(TRANSPARENT)
        .x_label_formatter(&|x: &f64| {
            let k = x.round();
            if (x - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < names.len() { names[k as usize].clone() } else { String::new() }
        })
        .y_desc(y_desc)
        .label_style(font(13))
        .axis_desc_style(font(14))
        .draw()
        .map_err(&e)?;
    if let Some(r) = reference {
        chart
            .draw_series(DashedLineSeries::new([(-0.6, r), (n as f64 - 0.4, r)], 6, 4, BLACK.mix(0.6).stroke_width(1)))
            .map_err(&e)?;
    }
    let k = series.len().max(1) as f64;
    let width = 0.8 / k;
    let base = if lo <= 0.0 && hi >= 0.0 { 0.0 } else { lo };
    for (j, s) in series.iter().enumerate() {
        let col = condition_colour(&s.name, j);
        let mut first = true;
        for (g, (mean, sd)) in s.values.iter().enumerate().take(n) {
            if !mean.is_finite() {
                continue;
            }
            let x0 = g as f64 - 0.4 + width * j as f64;
            let bar = Rectangle::new([(x0 + width * 0.08, base), (x0 + width * 0.92, *mean)], col.filled());
            let drawn = chart.draw_series(std::iter::once(bar)).map_err(&e)?;
            if first {
                drawn.label(s.name.clone()).legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], col.filled()));
                first = false;
            }
            if sd.is_finite() && *sd > 0.0 {
                let xc = x0 + width / 2.0;
                let (a, b) = ((mean - sd).max(lo), (mean + sd).min(hi));
                chart
                    .draw_series(std::iter::once(PathElement::new(vec![(xc, a), (xc, b)], BLACK.stroke_width(1))))
                    .map_err(&e)?;
            }
        }
    }
    for (g, m) in marks.iter().enumerate().take(n) {
        if !m.is_empty() {
            let style = font(16).pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Bottom,
            ));
            chart.draw_series(std::iter::once(Text::new(m.clone(), (g as f64, hi + (hi - lo) * 0.02), style))).map_err(&e)?;
        }
    }
    legend_upper_right(&mut chart, &what)?;
    root.present().map_err(&e)?;
    Ok(())
}
