//! The one font, the one palette, the legend and the error type of every figure.

use std::sync::OnceLock;

use pia_forcemodel::Role;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use thiserror::Error;

/// Why a figure could not be made.
#[derive(Debug, Error)]
pub enum VizError {
    /// The output is not a `.png` path.
    #[error("plot output {} must be a .png file", .0.display())]
    NotPng(std::path::PathBuf),
    /// The run file could not be read.
    #[error("reading {}", path.display())]
    Read {
        /// The file.
        path: std::path::PathBuf,
        /// What the reader said.
        #[source]
        source: pia_recordings::ReadError,
    },
    /// The input has nothing the figure can show.
    #[error("{0}")]
    NoData(String),
    /// Drawing or writing the figure failed.
    #[error("drawing {what}")]
    Draw {
        /// The figure (its file).
        what: String,
        /// What the drawing backend said.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The embedded font does not load.
    #[error("the embedded font assets/DejaVuSans.ttf does not load")]
    Font,
}

/// The font family name the embedded font is registered under.
pub(crate) const FONT: &str = "sans-serif";

/// Registers the embedded DejaVu Sans as `sans-serif` (once per process; every
/// figure calls it).
///
/// # Errors
/// [`VizError::Font`] if the embedded font does not load.
pub fn register_font() -> Result<(), VizError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, include_bytes!("../../../../../assets/DejaVuSans.ttf")).is_ok()
    });
    if ok { Ok(()) } else { Err(VizError::Font) }
}

/// The embedded font at `size` px, black.
pub fn font(size: u32) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font()).color(&BLACK)
}

/// A drawing error of the figure `what`.
pub(crate) fn draw_err<E: std::error::Error + Send + Sync + 'static>(
    what: &str,
) -> impl Fn(DrawingAreaErrorKind<E>) -> VizError + '_ {
    move |e| VizError::Draw { what: what.to_owned(), source: Box::new(e) }
}

/// The colour of a role (Sec. 4.1.3), the same in every figure.
pub fn role_colour(role: Role) -> RGBColor {
    match role {
        Role::Collaborative => RGBColor(44, 160, 44),
        Role::Neutral => RGBColor(160, 160, 160),
        Role::Adversarial => RGBColor(214, 39, 40),
        Role::Leader => RGBColor(31, 119, 180),
        Role::Follower => RGBColor(148, 103, 189),
    }
}

/// The colour of a role by its wire name (a recording's diagnostics); a name that is
/// no role gets a neutral tan.
pub fn role_colour_by_name(name: &str) -> RGBColor {
    Role::ALL.into_iter().find(|r| r.as_str() == name).map_or(RGBColor(210, 180, 140), role_colour)
}

/// The colour of an A/B condition (the paper's round-2 four and round 1's Exp. 3/4
/// by name; any other by its position).
pub fn condition_colour(condition: &str, index: usize) -> RGBColor {
    use crate::labels::{BASELINE, BOTH, BUTTONS, PREDICTOR};
    match condition {
        BASELINE => RGBColor(110, 110, 110),
        PREDICTOR => RGBColor(31, 119, 180),
        BUTTONS => RGBColor(230, 120, 20),
        BOTH => RGBColor(44, 160, 44),
        "exp3" => RGBColor(214, 39, 40),
        "exp4" => RGBColor(31, 119, 180),
        _ => {
            let c = Palette99::pick(index).to_rgba();
            RGBColor(c.0, c.1, c.2)
        }
    }
}

/// The colour of a predictor in evaluation figures.
pub fn predictor_colour(name: &str, index: usize) -> RGBColor {
    match name {
        "cnn_lstm" => RGBColor(31, 119, 180),
        "persistence" => RGBColor(214, 39, 40),
        "linear" => RGBColor(44, 160, 44),
        _ => condition_colour(name, index + 4),
    }
}

pub(crate) const ROBOT: RGBColor = RGBColor(31, 90, 200);
pub(crate) const HUMAN: RGBColor = RGBColor(235, 120, 0);
pub(crate) const PRESS: RGBColor = RGBColor(200, 0, 160);
pub(crate) const GOAL: RGBColor = RGBColor(0, 160, 0);
pub(crate) const SIGN: RGBColor = RGBColor(214, 39, 40);
pub(crate) const WALL: RGBColor = RGBColor(70, 70, 70);
pub(crate) const BOX: RGBColor = RGBColor(160, 160, 160);
pub(crate) const FORCE: RGBColor = RGBColor(40, 40, 40);

/// A legend entry's symbol.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Swatch {
    /// A line.
    Line(RGBColor),
    /// A filled square.
    Patch(RGBColor),
    /// An outlined circle.
    Ring(RGBColor),
    /// A filled circle.
    Dot(RGBColor),
    /// A diamond.
    Diamond(RGBColor),
    /// A triangle.
    Triangle(RGBColor),
    /// A cross.
    Cross(RGBColor),
    /// No symbol (a note).
    None,
}

/// Draws `entries` left to right from `x0` px, wrapping into rows.
pub(crate) fn draw_legend(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    entries: &[(Swatch, String)],
    x0: i32,
    what: &str,
) -> Result<(), VizError> {
    let e = draw_err(what);
    let (w, _) = area.dim_in_pixel();
    let style = font(13).pos(Pos::new(HPos::Left, VPos::Center));
    let (mut x, mut y) = (x0, 14);
    for (swatch, label) in entries {
        let (tw, _) = area.estimate_text_size(label, &style).map_err(&e)?;
        let sw = if matches!(swatch, Swatch::None) { 0 } else { 26 };
        let need = sw + tw as i32;
        if x > x0 && x + need > w as i32 - 10 {
            x = x0;
            y += 22;
        }
        let c = (x + 10, y);
        let r = match *swatch {
            Swatch::Line(col) => area.draw(&PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(3))),
            Swatch::Patch(col) => area.draw(&Rectangle::new([(x + 2, y - 7), (x + 18, y + 7)], col.filled())),
            Swatch::Ring(col) => area.draw(&Circle::new(c, 7, col.stroke_width(2))),
            Swatch::Dot(col) => area.draw(&Circle::new(c, 6, col.filled())),
            Swatch::Diamond(col) => {
                area.draw(&Polygon::new(vec![(c.0, c.1 - 6), (c.0 + 6, c.1), (c.0, c.1 + 6), (c.0 - 6, c.1)], col.filled()))
            }
            Swatch::Triangle(col) => area.draw(&TriangleMarker::new(c, 7, col.filled())),
            Swatch::Cross(col) => area.draw(&Cross::new(c, 6, col.stroke_width(3))),
            Swatch::None => Ok(()),
        };
        r.map_err(&e)?;
        area.draw_text(label, &style, (x + sw, y)).map_err(&e)?;
        x += need + 22;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_role_has_its_own_colour_by_enum_and_by_name() {
        let colours: Vec<RGBColor> = Role::ALL.into_iter().map(role_colour).collect();
        for (i, a) in colours.iter().enumerate() {
            assert!(colours[i + 1..].iter().all(|b| b != a), "{:?} repeats", Role::ALL[i]);
        }
        for r in Role::ALL {
            assert_eq!(role_colour_by_name(r.as_str()), role_colour(r));
        }
        assert!(!colours.contains(&role_colour_by_name("dancer")));
    }
}
