//! The map panel: a scenario's stage, walls, boxes, signs and decision points on an
//! equal-scale chart — the same in a run's figure and in the report.

use std::ops::Range;

use pia_sim::Scenario;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::viz::style::{BOX, SIGN, Swatch, VizError, WALL, draw_err, font};

/// `[x0, x1] × [y0, y1]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Bounds {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub y1: f64,
}

impl Bounds {
    pub fn of_points(points: impl IntoIterator<Item = (f64, f64)>) -> Option<Bounds> {
        let mut b: Option<Bounds> = None;
        for (x, y) in points {
            b = Some(match b {
                None => Bounds { x0: x, x1: x, y0: y, y1: y },
                Some(b) => Bounds { x0: b.x0.min(x), x1: b.x1.max(x), y0: b.y0.min(y), y1: b.y1.max(y) },
            });
        }
        b
    }

    /// The scenario's stage.
    pub fn stage(s: &Scenario) -> Bounds {
        Bounds { x0: 0.0, x1: s.map.width_m, y0: 0.0, y1: s.map.height_m }
    }

    pub fn union(self, o: Bounds) -> Bounds {
        Bounds { x0: self.x0.min(o.x0), x1: self.x1.max(o.x1), y0: self.y0.min(o.y0), y1: self.y1.max(o.y1) }
    }

    /// Grown by `pad` on every side.
    pub fn padded(self, pad: f64) -> Bounds {
        Bounds { x0: self.x0 - pad, x1: self.x1 + pad, y0: self.y0 - pad, y1: self.y1 + pad }
    }

    /// The ranges with the same metres per pixel on both axes for a `w × h` px plotting area, centred on `self`.
    pub fn equal_scale(self, (w, h): (u32, u32)) -> (Range<f64>, Range<f64>) {
        let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
        let dx = (self.x1 - self.x0).max(1e-6);
        let dy = (self.y1 - self.y0).max(1e-6);
        let m_per_px = (dx / w).max(dy / h);
        let (cx, cy) = ((self.x0 + self.x1) / 2.0, (self.y0 + self.y1) / 2.0);
        let (hx, hy) = (m_per_px * w / 2.0, m_per_px * h / 2.0);
        (cx - hx..cx + hx, cy - hy..cy + hy)
    }
}

/// The chart type of map panels.
pub(crate) type Chart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A map chart on `area` showing `bounds` at equal scale, captioned `caption`
/// (`caption_px` high), its mesh drawn.
pub(crate) fn map_chart<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    caption: &str,
    caption_px: u32,
    bounds: Bounds,
    what: &str,
) -> Result<Chart<'a, 'b>, VizError> {
    let e = draw_err(what);
    let build = |x: Range<f64>, y: Range<f64>| {
        ChartBuilder::on(area)
            .caption(caption, font(caption_px))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(46)
            .build_cartesian_2d(x, y)
    };
    let probe = build(0.0..1.0, 0.0..1.0).map_err(&e)?;
    let dims = probe.plotting_area().dim_in_pixel();
    drop(probe);
    let (xr, yr) = bounds.equal_scale(dims);
    let mut chart = build(xr, yr).map_err(&e)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .label_style(font(13))
        .axis_desc_style(font(14))
        .bold_line_style(BLACK.mix(0.07))
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(&e)?;
    Ok(chart)
}

/// The outline of a wall of half thickness `half` around centre line `w` (ends capped by `half`).
fn wall_quad(w: [f64; 4], half: f64) -> Vec<(f64, f64)> {
    let (dx, dy) = (w[2] - w[0], w[3] - w[1]);
    let len = dx.hypot(dy);
    let (ux, uy) = if len > 1e-12 { (dx / len, dy / len) } else { (1.0, 0.0) };
    let (nx, ny) = (-uy * half, ux * half);
    let a = (w[0] - ux * half, w[1] - uy * half);
    let b = (w[2] + ux * half, w[3] + uy * half);
    vec![(a.0 + nx, a.1 + ny), (b.0 + nx, b.1 + ny), (b.0 - nx, b.1 - ny), (a.0 - nx, a.1 - ny)]
}

/// A circle of radius `r` around `c` as a closed polyline.
fn circle_points(c: [f64; 2], r: f64) -> Vec<(f64, f64)> {
    (0..=72)
        .map(|i| {
            let a = f64::from(i) / 72.0 * std::f64::consts::TAU;
            (c[0] + r * a.cos(), c[1] + r * a.sin())
        })
        .collect()
}

/// Draws the scenario's stage outline, forbidden-pass signs, walls (to their
/// thickness; the boundary walls from the map, [`pia_forcemodel::MapSpec`]'s
/// `boundary_walls`), boxes and decision points; returns their legend entries.
pub(crate) fn draw_scenario(chart: &mut Chart<'_, '_>, s: &Scenario, what: &str) -> Result<Vec<(Swatch, String)>, VizError> {
    let e = draw_err(what);
    let small = font(13);
    let mut legend = Vec::new();
    let m = &s.map;
    chart
        .draw_series(std::iter::once(Rectangle::new([(0.0, 0.0), (m.width_m, m.height_m)], BLACK.mix(0.45).stroke_width(1))))
        .map_err(&e)?;
    for sign in &s.signs {
        let ring = circle_points(sign.position, sign.radius_m);
        chart.draw_series(std::iter::once(Polygon::new(ring.clone(), SIGN.mix(0.10).filled()))).map_err(&e)?;
        chart.draw_series(std::iter::once(PathElement::new(ring, SIGN.stroke_width(2)))).map_err(&e)?;
        let p = (sign.position[0], sign.position[1]);
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(p)
                    + Circle::new((0, 0), 4, SIGN.filled())
                    + Text::new(
                        format!("no pass ({})", sign.option),
                        (0, 8),
                        small.clone().color(&SIGN).pos(Pos::new(HPos::Center, VPos::Top)),
                    ),
            ))
            .map_err(&e)?;
    }
    let half = m.wall_thickness_m / 2.0;
    let walls = m.all_walls();
    for w in &walls {
        if half > 0.0 {
            chart.draw_series(std::iter::once(Polygon::new(wall_quad(*w, half), WALL.filled()))).map_err(&e)?;
        } else {
            chart
                .draw_series(std::iter::once(PathElement::new(vec![(w[0], w[1]), (w[2], w[3])], WALL.stroke_width(2))))
                .map_err(&e)?;
        }
    }
    chart.draw_series(m.boxes.iter().map(|b| Rectangle::new([(b[0], b[1]), (b[2], b[3])], BOX.filled()))).map_err(&e)?;
    chart.draw_series(m.boxes.iter().map(|b| Rectangle::new([(b[0], b[1]), (b[2], b[3])], WALL.stroke_width(1)))).map_err(&e)?;
    for (i, d) in m.decisions.iter().enumerate() {
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((d.at[0], d.at[1]))
                    + Polygon::new(vec![(0, -6), (6, 0), (0, 6), (-6, 0)], BLACK.filled())
                    + Text::new(format!("D{i}"), (7, -18), small.clone()),
            ))
            .map_err(&e)?;
    }
    if !walls.is_empty() || !m.boxes.is_empty() {
        legend.push((Swatch::Patch(BOX), "wall / box".into()));
    }
    if !s.signs.is_empty() {
        legend.push((Swatch::Ring(SIGN), "forbidden-pass sign".into()));
    }
    if !m.decisions.is_empty() {
        legend.push((Swatch::Diamond(BLACK), "decision point".into()));
    }
    Ok(legend)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_scale_keeps_metres_per_pixel() {
        let b = Bounds { x0: 0.0, x1: 8.0, y0: 0.0, y1: 2.0 };
        let (x, y) = b.equal_scale((400, 400));
        assert!(((x.end - x.start) / 400.0 - (y.end - y.start) / 400.0).abs() < 1e-12);
        assert!(x.start <= 0.0 && x.end >= 8.0 && y.start <= 0.0 && y.end >= 2.0);
    }
}
