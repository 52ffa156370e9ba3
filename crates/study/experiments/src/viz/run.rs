//! `pia plot`: one run file as a PNG figure — the map with both trajectories and the
//! button presses on the left, the human's wrist force over time with the roles on the
//! right, and below it the commanded linear speed (`/cmd_vel`): a pair that walks together
//! shows a steady speed, one that fights a swing.
//!
//! The map comes from the scenario in the first `/pia/run_info`'s `config_json` (a
//! simulated run). A run recorded on a real robot has none: its trajectories are then
//! drawn on axes fitted to them. Text uses the embedded DejaVu Sans (no system fonts).

use std::fmt;
use std::path::Path;

use pia_forcemodel::Role;
use pia_msgs::{RunInfo, RunMessage, Topics};
use pia_recordings::{OUTCOME_METADATA, ReadError, RunReader};
use pia_sim::Scenario;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::viz::map::{Bounds, draw_scenario, map_chart};
use crate::viz::style::{
    FORCE, GOAL, HUMAN, PRESS, ROBOT, Swatch, VizError, draw_err, draw_legend, font, register_font, role_colour_by_name,
};

/// Width of the figure [px].
pub const WIDTH: u32 = 1400;
/// Height of the figure [px].
pub const HEIGHT: u32 = 700;

/// Height of the title strip [px].
const TITLE_H: u32 = 40;
/// Height of the legend strip under each panel [px].
const LEGEND_H: u32 = 58;
/// Width of the map panel [px]; the force panel takes the rest.
const MAP_W: u32 = 760;

/// What [`plot_run`] drew.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotSummary {
    /// Poses drawn, robot and human together (`robot_poses + human_poses`).
    pub poses: usize,
    /// Robot poses drawn (from [`PlotSummary::robot_topic`]).
    pub robot_poses: usize,
    /// The topic the robot's poses came from: `/pia/robot_pose`, or odometry when the run has none (empty without either).
    pub robot_topic: String,
    /// Human poses drawn (`/pia/human_pose`).
    pub human_poses: usize,
    /// Button presses marked (`/pia/buttons`).
    pub presses: usize,
    /// Wrist force samples drawn (`/wrist_right_ft`).
    pub force_samples: usize,
    /// Role samples shaded (`role` of `/pia/diagnostics`).
    pub role_samples: usize,
    /// From the first to the last message recovered [s].
    pub duration_s: f64,
    /// The scenario whose map was drawn (`None`: no map in the run, axes fitted to the trajectories).
    pub map: Option<String>,
    /// The file was truncated or damaged; what was recovered was drawn.
    pub truncated: bool,
}

impl fmt::Display for PlotSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} robot poses ({}), {} human poses, {} presses, {} force samples, {} role samples over {:.1} s; map: {}{}",
            self.robot_poses,
            if self.robot_topic.is_empty() { "none" } else { &self.robot_topic },
            self.human_poses,
            self.presses,
            self.force_samples,
            self.role_samples,
            self.duration_s,
            self.map.as_deref().unwrap_or("none (axes fitted to the trajectories)"),
            if self.truncated { " (truncated file)" } else { "" }
        )
    }
}

/// A timed planar point `(t [s], x [m], y [m])`.
type TimedPoint = (f64, f64, f64);

/// Everything read from a run that the figure shows.
#[derive(Debug, Default)]
struct RunData {
    robot: Vec<TimedPoint>,
    odom: Vec<TimedPoint>,
    human: Vec<TimedPoint>,
    /// `(t, |f_xy|)`.
    force: Vec<(f64, f64)>,
    /// `(t, commanded linear speed [m/s])`.
    cmd: Vec<(f64, f64)>,
    /// `(t, button name)`.
    presses: Vec<(f64, String)>,
    /// `(t, role)`.
    roles: Vec<(f64, String)>,
    goal: Option<(f64, f64)>,
    /// The first `/pia/run_info` (it carries `config_json`).
    first_info: Option<RunInfo>,
    /// The last `/pia/run_info` with an outcome.
    final_info: Option<RunInfo>,
    /// Time of the last message [s] after the first.
    last_t: f64,
    truncated: bool,
}

impl RunData {
    /// The robot's trajectory and where it came from.
    fn robot_track<'a>(&'a self, topics: &'a Topics) -> (&'a [TimedPoint], &'a str) {
        if !self.robot.is_empty() {
            (&self.robot, &topics.robot_pose)
        } else if !self.odom.is_empty() {
            (&self.odom, &topics.odom)
        } else {
            (&[], "")
        }
    }
}

/// Plots the run file `mcap` into the PNG `out` (about [`WIDTH`] × [`HEIGHT`] px).
///
/// Left: the scenario's map to scale (walls, boxes, stage, forbidden-pass signs, decision
/// points, start, goal) with the robot's and the human's trajectories and a marker where
/// each button was pressed. Right: the magnitude of the wrist force's x, y components over
/// time with a line at each press and the human's role as a coloured strip. The title names
/// scenario, volunteer, condition, seed and outcome, and says `(truncated)` for a file
/// whose writer died (what was recovered is drawn).
///
/// # Errors
/// The file cannot be read or a message does not decode; it has no poses at all (the
/// error names the pose topics and lists the topics it has); `out` is not a `.png` path
/// or cannot be written.
pub fn plot_run(mcap: &Path, out: &Path) -> Result<PlotSummary, VizError> {
    let is_png = out.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !is_png {
        return Err(VizError::NotPng(out.to_owned()));
    }
    register_font()?;
    let topics = Topics::default();
    let read_err = |source| VizError::Read { path: mcap.to_owned(), source };
    let reader = RunReader::open(mcap).map_err(read_err)?;
    let data = read_run(&reader, &topics).map_err(read_err)?;
    let (robot, robot_topic) = data.robot_track(&topics);
    if robot.is_empty() && data.human.is_empty() {
        let mut available: Vec<String> = reader.topics().into_iter().filter(|t| t.count > 0).map(|t| t.topic).collect();
        available.dedup();
        return Err(VizError::NoData(format!(
            "{} has no poses to plot: no messages on {}, {} or {}; topics with messages: [{}]{}",
            mcap.display(),
            topics.robot_pose,
            topics.odom,
            topics.human_pose,
            available.join(", "),
            if data.truncated { " (the file is truncated)" } else { "" }
        )));
    }
    let scenario = data.first_info.as_ref().and_then(|i| scenario_of(&i.config_json));
    let title = title(&reader, &data, mcap);

    let what = out.display().to_string();
    let e = draw_err(&what);
    let root = BitMapBackend::new(out, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let (title_area, body) = root.split_vertically(TITLE_H);
    title_area
        .draw_text(&title, &font(20).pos(Pos::new(HPos::Center, VPos::Center)), ((WIDTH / 2) as i32, (TITLE_H / 2) as i32))
        .map_err(&e)?;
    let (left, right) = body.split_horizontally(MAP_W);
    let presses = draw_map(&left, &data, robot, scenario.as_ref(), &what)?;
    let (_, rh) = right.dim_in_pixel();
    let (force_area, speed_area) = right.split_vertically(rh * 3 / 5);
    draw_force(&force_area, &data, &what)?;
    draw_speed(&speed_area, &data, &what)?;
    root.present().map_err(&e)?;
    drop(root);

    Ok(PlotSummary {
        poses: robot.len() + data.human.len(),
        robot_poses: robot.len(),
        robot_topic: robot_topic.to_owned(),
        human_poses: data.human.len(),
        presses,
        force_samples: data.force.len(),
        role_samples: data.roles.len(),
        duration_s: data.last_t,
        map: scenario.map(|s| s.name),
        truncated: data.truncated,
    })
}

/// Reads every message the figure needs. A truncated file's messages are kept and
/// `truncated` set; any other read error is returned.
fn read_run(reader: &RunReader, topics: &Topics) -> Result<RunData, ReadError> {
    let mut data = RunData::default();
    let mut t0: Option<u64> = None;
    for item in reader.messages(topics) {
        let s = match item {
            Ok(s) => s,
            Err(ReadError::Truncated { .. }) => {
                data.truncated = true;
                continue;
            }
            Err(e) => return Err(e),
        };
        let start = *t0.get_or_insert(s.log_time_ns);
        let t = s.log_time_ns.saturating_sub(start) as f64 * 1e-9;
        data.last_t = data.last_t.max(t);
        let finite = |x: f64, y: f64| x.is_finite() && y.is_finite();
        match s.msg {
            RunMessage::RobotPose(p) if finite(p.pose.position.x, p.pose.position.y) => {
                data.robot.push((t, p.pose.position.x, p.pose.position.y));
            }
            RunMessage::Odom(o) if finite(o.pose.pose.position.x, o.pose.pose.position.y) => {
                data.odom.push((t, o.pose.pose.position.x, o.pose.pose.position.y));
            }
            RunMessage::HumanPose(p) if finite(p.pose.position.x, p.pose.position.y) => {
                data.human.push((t, p.pose.position.x, p.pose.position.y));
            }
            RunMessage::WristFt(w) => {
                let f = w.wrench.force.x.hypot(w.wrench.force.y);
                if f.is_finite() {
                    data.force.push((t, f));
                }
            }
            RunMessage::CmdVel(tw) if tw.linear.x.is_finite() => data.cmd.push((t, tw.linear.x)),
            RunMessage::Buttons(b) => {
                let name = b.button().map_or_else(|_| format!("code {}", b.command), |b| b.as_str().to_owned());
                data.presses.push((t, name));
            }
            RunMessage::Diagnostics(d) => {
                if let Ok(v) = pia_msgs::TickDiagnostics::from_json(&d.data)
                    && let Some(state) = v.state
                {
                    data.roles.push((t, state.role.as_str().to_owned()));
                }
            }
            RunMessage::Goal(g) if finite(g.pose.position.x, g.pose.position.y) => {
                data.goal = Some((g.pose.position.x, g.pose.position.y));
            }
            RunMessage::RunInfo(info) => {
                if data.first_info.is_none() {
                    data.first_info = Some(info.clone());
                }
                if !info.outcome.is_empty() {
                    data.final_info = Some(info);
                }
            }
            _ => {}
        }
    }
    Ok(data)
}

/// The scenario in a `config_json` (`None` for a run without one, e.g. from a real robot).
fn scenario_of(config_json: &str) -> Option<Scenario> {
    if config_json.trim().is_empty() {
        return None;
    }
    let value: serde_json::Value = match serde_json::from_str(config_json) {
        Ok(v) => v,
        Err(e) => {
            tracing::warn!("run_info config_json is not JSON ({e}); plotting without the map");
            return None;
        }
    };
    let scenario = value.get("scenario")?.clone();
    match serde_json::from_value::<Scenario>(scenario) {
        Ok(s) => Some(s),
        Err(e) => {
            tracing::warn!("run_info config_json has no readable scenario ({e}); plotting without the map");
            None
        }
    }
}

/// `scenario · volunteer · condition · seed · outcome`, from `/pia/run_info`, else the
/// `pia_run` metadata (and `pia_outcome`), else the file name.
fn title(reader: &RunReader, data: &RunData, mcap: &Path) -> String {
    let info = data.final_info.as_ref().or(data.first_info.as_ref());
    let meta = reader.metadata();
    let pick = |from_info: Option<&str>, from_meta: Option<&str>| {
        from_info.filter(|s| !s.is_empty()).or(from_meta.filter(|s| !s.is_empty())).map(str::to_owned)
    };
    let scenario = pick(info.map(|i| i.scenario.as_str()), meta.map(|m| m.scenario.as_str()))
        .unwrap_or_else(|| mcap.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default());
    let volunteer = pick(info.map(|i| i.volunteer.as_str()), meta.map(|m| m.volunteer.as_str())).unwrap_or_else(|| "?".into());
    let condition = pick(info.map(|i| i.condition.as_str()), meta.map(|m| m.condition.as_str())).unwrap_or_else(|| "?".into());
    let seed = info.map(|i| i.seed).or(meta.map(|m| m.seed)).map_or_else(|| "?".into(), |s| s.to_string());
    let outcome = data
        .final_info
        .as_ref()
        .map(|i| i.outcome.clone())
        .or_else(|| reader.metadata_records().get(OUTCOME_METADATA).and_then(|m| m.get("outcome").cloned()))
        .filter(|o| !o.is_empty())
        .unwrap_or_else(|| "unknown".into());
    let mut t = format!(
        "{scenario} · volunteer {volunteer} · condition {condition} · seed {seed} · outcome {outcome} · {:.1} s",
        data.last_t
    );
    if data.truncated {
        t.push_str(" (truncated)");
    }
    t
}

/// The robot's (else the human's) position at time `t`: the last pose at or before it.
fn position_at(track: &[TimedPoint], t: f64) -> Option<(f64, f64)> {
    let i = track.partition_point(|p| p.0 <= t);
    track.get(i.saturating_sub(1)).map(|p| (p.1, p.2))
}

/// Draws the map panel; returns the number of presses marked.
fn draw_map(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    data: &RunData,
    robot: &[TimedPoint],
    scenario: Option<&Scenario>,
    what: &str,
) -> Result<usize, VizError> {
    let e = draw_err(what);
    let (_, h) = area.dim_in_pixel();
    let (chart_area, legend_area) = area.split_vertically(h.saturating_sub(LEGEND_H));

    // Extent: the stage (if known), the trajectories, start and goal.
    let track_points = robot.iter().chain(&data.human).map(|p| (p.1, p.2));
    let goal = scenario.map(|s| (s.task.goal[0], s.task.goal[1])).or(data.goal);
    let start = scenario.map(|s| (s.task.start[0], s.task.start[1])).or_else(|| robot.first().map(|p| (p.1, p.2)));
    let mut bounds = Bounds::of_points(track_points.chain(goal).chain(start));
    if let Some(s) = scenario {
        let stage = Bounds::stage(s);
        bounds = Some(bounds.map_or(stage, |b| b.union(stage)));
    }
    let bounds = bounds.unwrap_or(Bounds { x0: 0.0, x1: 1.0, y0: 0.0, y1: 1.0 });
    let span = (bounds.x1 - bounds.x0).max(bounds.y1 - bounds.y0);
    let pad = if scenario.is_some() { 0.25 } else { (0.08 * span).max(0.5) };
    let mut chart = map_chart(&chart_area, "map and trajectories (x, y in m, equal scale)", 16, bounds.padded(pad), what)?;
    let xr = chart.x_range();
    let right_quarter = xr.end - 0.25 * (xr.end - xr.start);

    let small = font(13);
    let mut legend: Vec<(Swatch, String)> = match scenario {
        Some(s) => draw_scenario(&mut chart, s, what)?,
        None => Vec::new(),
    };

    // Each step as its own segment: a thick polyline's miter joins turn the sharp
    // reversals of the human's swing around the bar into long spikes.
    fn segments(points: &[TimedPoint], color: RGBColor) -> impl Iterator<Item = PathElement<(f64, f64)>> + '_ {
        points.windows(2).map(move |w| PathElement::new(vec![(w[0].1, w[0].2), (w[1].1, w[1].2)], color.stroke_width(2)))
    }
    if !robot.is_empty() {
        chart.draw_series(segments(robot, ROBOT)).map_err(&e)?;
        legend.push((Swatch::Line(ROBOT), "robot".into()));
    }
    if !data.human.is_empty() {
        chart.draw_series(segments(&data.human, HUMAN)).map_err(&e)?;
        legend.push((Swatch::Line(HUMAN), "human".into()));
    }
    if let Some(p) = start {
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(p)
                    + Circle::new((0, 0), 6, ROBOT.filled())
                    + Text::new("start", (0, 9), small.clone().pos(Pos::new(HPos::Center, VPos::Top))),
            ))
            .map_err(&e)?;
        legend.push((Swatch::Dot(ROBOT), "start".into()));
    }
    if let Some(p) = goal {
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(p)
                    + Cross::new((0, 0), 9, GOAL.stroke_width(3))
                    + Text::new("goal", (0, 12), small.clone().color(&GOAL).pos(Pos::new(HPos::Center, VPos::Top))),
            ))
            .map_err(&e)?;
        legend.push((Swatch::Cross(GOAL), "goal".into()));
    }
    let track = if robot.is_empty() { data.human.as_slice() } else { robot };
    let mut marked = 0;
    for (i, (t, name)) in data.presses.iter().enumerate() {
        let Some(p) = position_at(track, *t) else { continue };
        let dy = -16 - 14 * (i % 3) as i32;
        // Labels near the right edge go to the left of their marker.
        let (dx, anchor) = if p.0 > right_quarter { (-8, HPos::Right) } else { (8, HPos::Left) };
        let label_style = small.clone().color(&PRESS).pos(Pos::new(anchor, VPos::Top));
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(p)
                    + TriangleMarker::new((0, 0), 7, PRESS.filled())
                    + Text::new(format!("{name} ({t:.1} s)"), (dx, dy), label_style),
            ))
            .map_err(&e)?;
        marked += 1;
    }
    if marked > 0 {
        legend.push((Swatch::Triangle(PRESS), "button press (robot position)".into()));
    }
    if scenario.is_none() {
        legend.push((Swatch::None, "no map in this run: axes fitted to the trajectories".into()));
    }
    draw_legend(&legend_area, &legend, 56, what)?;
    Ok(marked)
}

/// Consecutive equal roles merged into `(from, to, role)`; the last lasts one sample period more.
fn role_segments(roles: &[(f64, String)]) -> Vec<(f64, f64, &str)> {
    let mut out: Vec<(f64, f64, &str)> = Vec::new();
    let period = if roles.len() > 1 { (roles[roles.len() - 1].0 - roles[0].0) / (roles.len() - 1) as f64 } else { 0.1 };
    for (i, (t, role)) in roles.iter().enumerate() {
        let next = roles.get(i + 1).map_or(t + period, |n| n.0);
        match out.last_mut() {
            Some(last) if last.2 == role => last.1 = next,
            _ => out.push((*t, next, role)),
        }
    }
    out
}

/// Draws the force panel.
fn draw_force(area: &DrawingArea<BitMapBackend<'_>, Shift>, data: &RunData, what: &str) -> Result<(), VizError> {
    let e = draw_err(what);
    let (_, h) = area.dim_in_pixel();
    let (chart_area, legend_area) = area.split_vertically(h.saturating_sub(LEGEND_H));
    let end = data.last_t.max(data.force.last().map_or(0.0, |f| f.0)).max(1e-3);
    let fmax = data.force.iter().map(|f| f.1).fold(1.0_f64, f64::max);
    let top = fmax * 1.12;
    // The role strip lies below zero, under the force.
    let (strip0, strip1) = (-0.075 * top, -0.02 * top);
    let mut chart = ChartBuilder::on(&chart_area)
        .caption("human force at the wrist, |(f_x, f_y)|", font(16))
        .margin(10)
        .margin_right(20)
        .x_label_area_size(36)
        .y_label_area_size(46)
        .build_cartesian_2d(0.0..end, strip0 - 0.01 * top..top)
        .map_err(&e)?;
    let hide_negative = |v: &f64| if *v < -1e-9 { String::new() } else { format!("{v:.0}") };
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc("force [N]")
        .label_style(font(13))
        .axis_desc_style(font(14))
        .y_label_formatter(&hide_negative)
        .bold_line_style(BLACK.mix(0.07))
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(&e)?;

    let mut legend: Vec<(Swatch, String)> = Vec::new();
    let segments = role_segments(&data.roles);
    chart
        .draw_series(
            segments.iter().map(|(a, b, r)| Rectangle::new([(*a, 0.0), (*b, top)], role_colour_by_name(r).mix(0.10).filled())),
        )
        .map_err(&e)?;
    chart
        .draw_series(
            segments.iter().map(|(a, b, r)| Rectangle::new([(*a, strip0), (*b, strip1)], role_colour_by_name(r).filled())),
        )
        .map_err(&e)?;
    if data.force.is_empty() {
        chart
            .draw_series(std::iter::once(Text::new(
                "no wrist force messages in this run",
                (end / 2.0, top / 2.0),
                font(15).pos(Pos::new(HPos::Center, VPos::Center)),
            )))
            .map_err(&e)?;
    } else {
        chart.draw_series(LineSeries::new(data.force.iter().copied(), FORCE.stroke_width(1))).map_err(&e)?;
        legend.push((Swatch::Line(FORCE), "|f_xy| (wrist F/T)".into()));
    }
    let small = font(12).color(&PRESS);
    for (i, (t, name)) in data.presses.iter().enumerate() {
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(*t, 0.0), (*t, top)], PRESS.mix(0.85).stroke_width(1))))
            .map_err(&e)?;
        // Labels near the right edge go to the left of their line.
        let (dx, anchor) = if *t > 0.85 * end { (-3, HPos::Right) } else { (3, HPos::Left) };
        let label = Text::new(name.clone(), (dx, 3 + 13 * (i % 3) as i32), small.clone().pos(Pos::new(anchor, VPos::Top)));
        chart.draw_series(std::iter::once(EmptyElement::at((*t, top)) + label)).map_err(&e)?;
    }
    if !data.presses.is_empty() {
        legend.push((Swatch::Line(PRESS), "button press".into()));
    }
    let mut seen: Vec<&str> = Vec::new();
    for (_, _, r) in &segments {
        if !seen.contains(r) {
            seen.push(r);
        }
    }
    if seen.is_empty() {
        legend.push((Swatch::None, "no role diagnostics in this run".into()));
    } else {
        // In the paper's order, then any other name.
        seen.sort_by_key(|r| Role::ALL.iter().position(|o| o.as_str() == *r).unwrap_or(Role::ALL.len()));
        for r in seen {
            legend.push((Swatch::Patch(role_colour_by_name(r)), format!("role: {r}")));
        }
    }
    draw_legend(&legend_area, &legend, 56, what)
}

/// The commanded linear speed over time, on the roles' shading.
fn draw_speed(area: &DrawingArea<BitMapBackend<'_>, Shift>, data: &RunData, what: &str) -> Result<(), VizError> {
    let e = draw_err(what);
    let end = data.last_t.max(1e-3);
    let lo = data.cmd.iter().map(|c| c.1).fold(0.0_f64, f64::min) - 0.05;
    let hi = data.cmd.iter().map(|c| c.1).fold(0.1_f64, f64::max) * 1.12;
    let mut chart = ChartBuilder::on(area)
        .caption("commanded linear speed (/cmd_vel)", font(16))
        .margin(10)
        .margin_right(20)
        .x_label_area_size(36)
        .y_label_area_size(46)
        .build_cartesian_2d(0.0..end, lo..hi)
        .map_err(&e)?;
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc("speed [m/s]")
        .label_style(font(13))
        .axis_desc_style(font(14))
        .bold_line_style(BLACK.mix(0.07))
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(&e)?;
    let segments = role_segments(&data.roles);
    let shade = segments.iter().map(|(a, b, r)| Rectangle::new([(*a, lo), (*b, hi)], role_colour_by_name(r).mix(0.10).filled()));
    chart.draw_series(shade).map_err(&e)?;
    if data.cmd.is_empty() {
        chart
            .draw_series(std::iter::once(Text::new(
                "no /cmd_vel messages in this run",
                (end / 2.0, (lo + hi) / 2.0),
                font(15).pos(Pos::new(HPos::Center, VPos::Center)),
            )))
            .map_err(&e)?;
    } else {
        chart.draw_series(LineSeries::new(data.cmd.iter().copied(), ROBOT.stroke_width(1))).map_err(&e)?;
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use std::path::PathBuf;
    use std::sync::OnceLock;

    use pia_msgs::Twist;
    use pia_recordings::{Recorder, RecorderOptions, RunMetadata};
    use pia_sim::{Condition, EpisodeOptions, RunCondition, RunId, TraitRanges, cohort, run_episode};

    use super::*;

    /// A fresh folder for one test, removed when the test ends (passed or failed).
    fn temp_dir(name: &str) -> tempfile::TempDir {
        tempfile::Builder::new().prefix(&format!("pia-viz-{name}-")).tempdir().unwrap()
    }

    /// One simulated run of scenario 4, recorded once per test process: (file, presses).
    fn fixture() -> &'static (PathBuf, usize) {
        static RUN: OnceLock<(PathBuf, usize)> = OnceLock::new();
        RUN.get_or_init(|| {
            // Shared by the tests of this process: kept (a static is never dropped).
            let dir = temp_dir("fixture").keep();
            let path = dir.join("run.mcap");
            let scn = Scenario::load("4").unwrap();
            let v = &cohort(1, 7, &TraitRanges::default()).unwrap()[0];
            let cond = RunCondition::resolve(Condition::Paper, &scn);
            let id = RunId { volunteer: v.id.clone(), condition: cond.label(&scn), seed: 1 };
            let meta = RunMetadata {
                scenario: scn.name.clone(),
                volunteer: v.id.clone(),
                condition: id.condition.clone(),
                seed: id.seed,
                ..RunMetadata::default()
            };
            let topics = Topics::default();
            let mut recorder = Recorder::create(&path, &meta, RecorderOptions::default()).unwrap();
            let r = run_episode(&scn, v, &cond, &id, &EpisodeOptions::default(), None, &mut |t, m| {
                recorder.write_run(&topics, t, &m).unwrap();
            })
            .unwrap();
            recorder.finish().unwrap();
            (path, r.presses.len())
        })
    }

    /// Checks the PNG signature and returns the IHDR width and height.
    fn png_size(path: &Path) -> (u32, u32) {
        let bytes = std::fs::read(path).unwrap();
        assert!(bytes.len() > 33, "PNG too short");
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "no PNG signature");
        assert_eq!(&bytes[12..16], b"IHDR");
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        (be(&bytes[16..20]), be(&bytes[20..24]))
    }

    #[test]
    fn plot_a_simulated_run() {
        let (run, presses) = fixture();
        let out_tmp = temp_dir("full");
        let out = out_tmp.path().join("run.png");
        let s = plot_run(run, &out).unwrap();
        assert_eq!(png_size(&out), (WIDTH, HEIGHT));
        assert!(s.robot_poses > 0 && s.human_poses > 0 && s.force_samples > 0 && s.role_samples > 0, "{s:?}");
        assert_eq!(s.poses, s.robot_poses + s.human_poses);
        assert_eq!(s.robot_topic, "/pia/robot_pose");
        assert!(s.duration_s > 1.0, "{s:?}");
        assert_eq!(s.presses, *presses, "{s:?}");
        assert_eq!(s.map.as_deref(), Some("exp4"));
        assert!(!s.truncated);
        assert!(s.to_string().contains("robot poses"));
    }

    #[test]
    fn plot_a_truncated_run() {
        let (run, _) = fixture();
        let dir_tmp = temp_dir("truncated");
        let dir = dir_tmp.path().to_path_buf();
        let bytes = std::fs::read(run).unwrap();
        let cut = dir.join("cut.mcap");
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        let out = dir.join("cut.png");
        let s = plot_run(&cut, &out).unwrap();
        assert!(s.truncated, "{s:?}");
        assert!(s.robot_poses > 0, "{s:?}");
        assert_eq!(png_size(&out), (WIDTH, HEIGHT));
        let full = plot_run(run, &dir.join("full.png")).unwrap();
        assert!(s.robot_poses < full.robot_poses);
    }

    #[test]
    fn a_run_without_poses_is_an_error_naming_the_topics() {
        let dir_tmp = temp_dir("no-poses");
        let dir = dir_tmp.path().to_path_buf();
        let path = dir.join("cmd_vel.mcap");
        let topics = Topics::default();
        let mut recorder = Recorder::create(&path, &RunMetadata::default(), RecorderOptions::default()).unwrap();
        recorder.write(&topics.cmd_vel, 100_000_000, &Twist::planar(0.2, 0.0)).unwrap();
        recorder.finish().unwrap();
        let err = format!("{:#}", plot_run(&path, &dir.join("x.png")).unwrap_err());
        assert!(err.contains("/pia/robot_pose") && err.contains("/pia/human_pose"), "{err}");
        assert!(err.contains("/mobile_base_controller/odom"), "{err}");
        assert!(err.contains("topics with messages: [/cmd_vel]"), "{err}");
        assert!(!dir.join("x.png").exists());
    }

    #[test]
    fn bad_inputs_are_errors() {
        let dir_tmp = temp_dir("bad");
        let dir = dir_tmp.path().to_path_buf();
        let missing = plot_run(&dir.join("nope.mcap"), &dir.join("x.png")).unwrap_err();
        assert!(format!("{missing:#}").contains("nope.mcap"), "{missing:#}");
        let not_png = plot_run(&dir.join("nope.mcap"), &dir.join("x.jpg")).unwrap_err();
        assert!(not_png.to_string().contains(".png"), "{not_png}");
    }

    #[test]
    fn roles_merge_into_segments() {
        let roles: Vec<(f64, String)> =
            [(0.0, "neutral"), (0.1, "neutral"), (0.2, "collaborative")].iter().map(|(t, r)| (*t, (*r).to_owned())).collect();
        let s = role_segments(&roles);
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].2, "neutral");
        assert!((s[0].1 - 0.2).abs() < 1e-12);
        assert!((s[1].1 - 0.3).abs() < 1e-9);
        assert_eq!(position_at(&[(0.0, 1.0, 2.0), (1.0, 3.0, 4.0)], 0.5), Some((1.0, 2.0)));
        assert_eq!(position_at(&[], 0.5), None);
    }
}
