//! The known map (prior task knowledge, Sec. 4): walls as segments, columns as
//! boxes, named routes as via points; ray casting for virtual scans.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::MapError;
use crate::geometry::{Pose2, Vec2, point_segment};
use crate::perception::Scan;

fn default_true() -> bool {
    true
}
fn default_thickness() -> f64 {
    0.1
}
fn is_zero(v: &[f64; 2]) -> bool {
    v[0] == 0.0 && v[1] == 0.0
}

/// A map as written in a scenario file's `[map]` table. Coordinates in metres,
/// the stage spans `[0, width_m] × [0, height_m]`.
///
/// ```toml
/// [map]
/// width_m = 7.8
/// height_m = 5.7
/// wall_thickness_m = 0.1          # walls are built of modules this thick
/// walls = [[3.0, 0.0, 3.0, 4.0]]  # x1, y1, x2, y2 (centre line)
/// boxes = [[5.0, 2.0, 5.4, 2.4]]  # x_min, y_min, x_max, y_max (columns)
/// [map.routes]                    # via points a route must pass, for left/middle/right
/// left = [[3.5, 5.0]]
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapSpec {
    /// Stage width (x extent) [m].
    pub width_m: f64,
    /// Stage height (y extent) [m].
    pub height_m: f64,
    /// Where the stage's corner (0, 0) lies in the world frame [m]: the stage spans
    /// `origin .. origin + (width_m, height_m)` (a ROS map's origin; zero for a scenario).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub origin: [f64; 2],
    /// Add the four outer walls of the stage.
    #[serde(default = "default_true")]
    pub boundary_walls: bool,
    /// Wall thickness [m].
    #[serde(default = "default_thickness")]
    pub wall_thickness_m: f64,
    /// Wall centre lines `[x1, y1, x2, y2]`.
    #[serde(default)]
    pub walls: Vec<[f64; 4]>,
    /// Solid boxes `[x_min, y_min, x_max, y_max]`.
    #[serde(default)]
    pub boxes: Vec<[f64; 4]>,
    /// Named routes (`left`, `middle`, `right`, …) as via points, in order.
    #[serde(default)]
    pub routes: BTreeMap<String, Vec<[f64; 2]>>,
    /// Decision points, each with its named options (via points): where the pair
    /// chooses a route. A route button names an option of the nearest decision point.
    #[serde(default)]
    pub decisions: Vec<Decision>,
}

impl MapSpec {
    /// The walls' centre lines `[x0, y0, x1, y1]`, the stage's four boundary walls
    /// (counter-clockwise from the origin) after the listed ones when
    /// `boundary_walls` is set.
    pub fn all_walls(&self) -> Vec<[f64; 4]> {
        let mut walls = self.walls.clone();
        if self.boundary_walls {
            let ([x0, y0], (w, h)) = (self.origin, (self.width_m, self.height_m));
            let (x1, y1) = (x0 + w, y0 + h);
            walls.extend([[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]]);
        }
        walls
    }

    /// A map of an occupancy grid (a ROS `nav_msgs/OccupancyGrid`): its occupied cells
    /// — and its unknown ones, which nothing may plan through — as solid boxes, each
    /// row's runs merged with the identical runs of the rows above, the stage the grid's
    /// extent from its origin. No boundary walls, no routes.
    ///
    /// # Errors
    /// [`MapError::Invalid`] for a grid whose size does not match its cells, a
    /// resolution or origin that is not finite and positive, a rotated origin, or more
    /// boxes than a map may have.
    pub fn from_occupancy(grid: &OccupancyView<'_>) -> Result<MapSpec, MapError> {
        let (w, h) = (grid.width, grid.height);
        let bad = |m: String| Err(MapError::Invalid(m));
        if w == 0 || h == 0 || w.checked_mul(h) != Some(grid.cells.len()) {
            return bad(format!("a {w} × {h} grid with {} cells", grid.cells.len()));
        }
        if !(grid.resolution.is_finite() && grid.resolution > 0.0) {
            return bad(format!("grid resolution {}", grid.resolution));
        }
        if grid.origin.iter().any(|v| !v.is_finite()) {
            return bad("grid origin is not finite".into());
        }
        if grid.origin[2].abs() > 1e-6 {
            return bad(format!("a grid origin rotated by {} rad (only axis-aligned maps are supported)", grid.origin[2]));
        }
        let solid = |c: i8| c < 0 || c >= grid.occupied_threshold;
        let r = grid.resolution;
        // Open rectangles: (first column, end column) → first row.
        let mut open: BTreeMap<(usize, usize), usize> = BTreeMap::new();
        let mut boxes = Vec::new();
        let close = |(i0, i1): (usize, usize), j0: usize, j1: usize, boxes: &mut Vec<[f64; 4]>| {
            boxes.push([
                grid.origin[0] + i0 as f64 * r,
                grid.origin[1] + j0 as f64 * r,
                grid.origin[0] + i1 as f64 * r,
                grid.origin[1] + j1 as f64 * r,
            ]);
        };
        for j in 0..=h {
            let mut runs = Vec::new();
            if j < h {
                let row = &grid.cells[j * w..(j + 1) * w];
                let mut i = 0;
                while i < w {
                    if solid(row[i]) {
                        let start = i;
                        while i < w && solid(row[i]) {
                            i += 1;
                        }
                        runs.push((start, i));
                    } else {
                        i += 1;
                    }
                }
            }
            let ended: Vec<(usize, usize)> = open.keys().filter(|k| !runs.contains(k)).copied().collect();
            for k in ended {
                if let Some(j0) = open.remove(&k) {
                    close(k, j0, j, &mut boxes);
                }
            }
            for run in runs {
                open.entry(run).or_insert(j);
            }
            if boxes.len() > crate::limits::LIMITS.map_segments {
                return bad(format!(
                    "the grid makes more than {} boxes: coarsen it (a larger resolution)",
                    crate::limits::LIMITS.map_segments
                ));
            }
        }
        Ok(MapSpec {
            width_m: w as f64 * r,
            height_m: h as f64 * r,
            origin: [grid.origin[0], grid.origin[1]],
            boundary_walls: false,
            wall_thickness_m: 0.0,
            walls: Vec::new(),
            boxes,
            routes: BTreeMap::new(),
            decisions: Vec::new(),
        })
    }
}

/// An occupancy grid as ROS has it, borrowed (see [`MapSpec::from_occupancy`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OccupancyView<'a> {
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    /// Cell size [m].
    pub resolution: f64,
    /// Cell (0, 0)'s corner in the world frame: x, y [m] and yaw [rad].
    pub origin: [f64; 3],
    /// Row-major cells: `-1` unknown, else the occupancy 0–100.
    pub cells: &'a [i8],
    /// From this occupancy up a cell is solid (map_server: 65).
    pub occupied_threshold: i8,
}

/// A place where the pair chooses among routes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Decision {
    /// Where the choice is made [m].
    pub at: [f64; 2],
    /// Options by name (`left`, `middle`, `right`, …): the via points of each.
    pub options: BTreeMap<String, Vec<[f64; 2]>>,
}

#[derive(Deserialize)]
struct MapFile {
    map: MapSpec,
}

/// A validated map, ready for ray casting and planning.
#[derive(Debug, Clone, PartialEq)]
pub struct Map {
    spec: MapSpec,
    /// Solid shapes' outlines (for ray casting).
    outline: Vec<(Vec2, Vec2)>,
    /// Wall centre lines with their half thickness; boxes as zero-thickness outlines (for distances).
    solids: Vec<(Vec2, Vec2, f64)>,
}

impl Map {
    /// Validates a spec and builds the map.
    pub fn new(spec: MapSpec) -> Result<Self, MapError> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(MapError::Invalid(format!("{name} must be positive and finite, got {v}")))
            }
        };
        pos("width_m", spec.width_m)?;
        pos("height_m", spec.height_m)?;
        if spec.origin.iter().any(|v| !v.is_finite() || v.abs() > 1e4) {
            return Err(MapError::Invalid(format!("origin {:?} must be finite and within 10 km", spec.origin)));
        }
        if spec.width_m > 200.0 || spec.height_m > 200.0 {
            return Err(MapError::Invalid("maps larger than 200 m are not supported".into()));
        }
        let segments = spec.walls.len() + spec.boxes.len();
        if segments > crate::limits::LIMITS.map_segments {
            return Err(MapError::Invalid(format!("{segments} walls and boxes, at most {}", crate::limits::LIMITS.map_segments)));
        }
        let vias: usize = spec.routes.values().map(Vec::len).sum::<usize>()
            + spec.decisions.iter().flat_map(|d| d.options.values()).map(Vec::len).sum::<usize>();
        if vias > crate::limits::LIMITS.map_segments {
            return Err(MapError::Invalid(format!("{vias} via points, at most {}", crate::limits::LIMITS.map_segments)));
        }
        if !(spec.wall_thickness_m.is_finite() && spec.wall_thickness_m >= 0.0) {
            return Err(MapError::Invalid("wall_thickness_m must be finite and >= 0".into()));
        }
        for (i, w) in spec.walls.iter().enumerate() {
            if w.iter().any(|v| !v.is_finite()) {
                return Err(MapError::Invalid(format!("walls[{i}] has a non-finite coordinate")));
            }
        }
        for (i, b) in spec.boxes.iter().enumerate() {
            if b.iter().any(|v| !v.is_finite()) || b[0] >= b[2] || b[1] >= b[3] {
                return Err(MapError::Invalid(format!("boxes[{i}] must be finite with x_min < x_max and y_min < y_max")));
            }
        }
        for (name, vias) in &spec.routes {
            if vias.is_empty() || vias.iter().flatten().any(|v| !v.is_finite()) {
                return Err(MapError::Invalid(format!("routes.{name} must list finite via points")));
            }
        }
        for (i, d) in spec.decisions.iter().enumerate() {
            if d.at.iter().any(|v| !v.is_finite()) || d.options.is_empty() {
                return Err(MapError::Invalid(format!("decisions[{i}] needs a finite `at` and at least one option")));
            }
            for (name, vias) in &d.options {
                if vias.is_empty() || vias.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(MapError::Invalid(format!("decisions[{i}].options.{name} must list finite via points")));
                }
            }
        }
        let half = spec.wall_thickness_m / 2.0;
        let centre: Vec<(Vec2, Vec2)> = spec.all_walls().iter().map(|w| (Vec2::new(w[0], w[1]), Vec2::new(w[2], w[3]))).collect();
        let mut outline = Vec::new();
        let mut solids = Vec::new();
        for (a, b) in &centre {
            solids.push((*a, *b, half));
            let d = b - a;
            match d.try_normalize(1e-12) {
                Some(u) if half > 0.0 => {
                    let n = Vec2::new(-u.y, u.x) * half;
                    let (a0, b0) = (a - u * half, b + u * half);
                    let q = [a0 + n, b0 + n, b0 - n, a0 - n];
                    for i in 0..4 {
                        outline.push((q[i], q[(i + 1) % 4]));
                    }
                }
                _ => outline.push((*a, *b)),
            }
        }
        for b in &spec.boxes {
            let q = [Vec2::new(b[0], b[1]), Vec2::new(b[2], b[1]), Vec2::new(b[2], b[3]), Vec2::new(b[0], b[3])];
            for i in 0..4 {
                outline.push((q[i], q[(i + 1) % 4]));
                solids.push((q[i], q[(i + 1) % 4], 0.0));
            }
        }
        Ok(Self { spec, outline, solids })
    }

    /// Parses the `[map]` table of a scenario file (TOML; other tables are ignored).
    pub fn from_toml_str(text: &str) -> Result<Self, MapError> {
        let f: MapFile = toml::from_str(text).map_err(|e| MapError::Parse(Box::new(e)))?;
        Self::new(f.map)
    }

    /// Reads a scenario file's `[map]` table.
    pub fn from_file(path: &Path) -> Result<Self, MapError> {
        // A device or a pipe would read forever: only a regular file, of a bounded size.
        let text = pia_files::read_text(path, pia_files::Kind::Map)?;
        Self::from_toml_str(&text)
    }

    /// The spec it was built from.
    pub fn spec(&self) -> &MapSpec {
        &self.spec
    }

    /// A named route's via points.
    pub fn route(&self, name: &str) -> Option<Vec<Vec2>> {
        self.spec.routes.get(name).map(|v| v.iter().map(|p| Vec2::new(p[0], p[1])).collect())
    }

    /// The via points of option `name` at the decision point nearest to `position`
    /// that offers it; else the global route of that name.
    pub fn route_at(&self, name: &str, position: &Vec2) -> Option<Vec<Vec2>> {
        let best = self.spec.decisions.iter().filter(|d| d.options.contains_key(name)).min_by(|a, b| {
            let da = (Vec2::from(a.at) - position).norm();
            let db = (Vec2::from(b.at) - position).norm();
            da.total_cmp(&db)
        });
        match best.and_then(|d| d.options.get(name)) {
            Some(v) => Some(v.iter().map(|p| Vec2::new(p[0], p[1])).collect()),
            None => self.route(name),
        }
    }

    /// Distance from `p` to the nearest solid surface [m] (0 inside a wall).
    pub fn distance_to_solid(&self, p: &Vec2) -> f64 {
        let mut best = f64::INFINITY;
        for (a, b, half) in &self.solids {
            let (d, _) = point_segment(p, a, b);
            best = best.min((d - half).max(0.0));
        }
        for b in &self.spec.boxes {
            if p.x >= b[0] && p.x <= b[2] && p.y >= b[1] && p.y <= b[3] {
                return 0.0;
            }
        }
        best
    }

    /// The range along a ray from `origin` in direction `angle` (world) to the first
    /// solid surface, if any within `max_range`.
    pub fn raycast(&self, origin: &Vec2, angle: f64, max_range: f64) -> Option<f64> {
        let dir = Vec2::new(angle.cos(), angle.sin());
        let mut best = max_range;
        let mut hit = false;
        for (a, b) in &self.outline {
            if let Some(t) = ray_segment(origin, &dir, a, b)
                && t < best
            {
                best = t;
                hit = true;
            }
        }
        hit.then_some(best)
    }

    /// Points every `spacing` metres along the solids' outlines within `radius` of `centre`
    /// (world frame), appended to `out`: the known walls near a point, whatever a sensor
    /// sees. A `spacing` or `radius` that is not finite and positive adds nothing.
    pub fn outline_points_near(&self, centre: &Vec2, radius: f64, spacing: f64, out: &mut Vec<Vec2>) {
        if !(spacing.is_finite() && spacing > 0.0 && radius.is_finite() && radius > 0.0) {
            return;
        }
        for (a, b) in &self.outline {
            // The part of a→b within the disc: |a + t·d − c| ≤ r, t ∈ [0, 1].
            let d = b - a;
            let len2 = d.norm_squared();
            if len2 < 1e-18 {
                if (a - centre).norm() <= radius {
                    out.push(*a);
                }
                continue;
            }
            let f = a - centre;
            let (bq, cq) = (f.dot(&d) / len2, (f.norm_squared() - radius * radius) / len2);
            let disc = bq * bq - cq;
            if disc < 0.0 {
                continue;
            }
            let (t0, t1) = ((-bq - disc.sqrt()).max(0.0), (-bq + disc.sqrt()).min(1.0));
            if t0 > t1 {
                continue;
            }
            let len = len2.sqrt();
            let n = ((t1 - t0) * len / spacing).ceil().max(1.0) as usize;
            for k in 0..=n {
                out.push(a + d * (t0 + (t1 - t0) * k as f64 / n as f64));
            }
        }
    }

    /// A TIAGo-like virtual LiDAR (666 beams over 190°, 25 m) at `pose`, as a [`Scan`]
    /// mounted at the base origin: what `pia step` and the tests ray-cast from a map.
    pub fn tiago_scan(&self, pose: &Pose2) -> Scan {
        let inc = 190f64.to_radians() / 665.0;
        let amin = -95f64.to_radians();
        Scan {
            angle_min: amin,
            angle_increment: inc,
            range_min: 0.05,
            range_max: 25.0,
            ranges: self.scan(pose, amin, inc, 666, 25.0),
            mount: Pose2::default(),
        }
    }

    /// A virtual LiDAR scan from `pose` (world) with `beams` rays over `[angle_min, angle_min + (beams−1)·inc]`
    /// (sensor frame = pose frame); misses read `f32::INFINITY`, as ROS 2 drivers report them.
    pub fn scan(&self, pose: &Pose2, angle_min: f64, angle_increment: f64, beams: usize, max_range: f64) -> Vec<f32> {
        let mut fan = Vec::new();
        self.cast_fan(pose, angle_min, angle_increment, beams, max_range, &mut fan);
        fan.iter().map(|(_, r)| *r as f32).collect()
    }

    /// Casts a fan of `beams` rays from `pose` (world) at the angles
    /// `pose.yaw + angle_min + i·angle_increment`, writing each ray's unit direction and
    /// range to the first solid surface nearer than `max_range` (`f64::INFINITY` where
    /// none) into `out`: per ray the value [`Map::raycast`] gives. Each outline segment
    /// is tested only against the rays within its angular span as seen from the pose
    /// (and one ray either side), so a fan costs about its rays times the surfaces
    /// along one ray, not times all the map's surfaces.
    pub fn cast_fan(
        &self,
        pose: &Pose2,
        angle_min: f64,
        angle_increment: f64,
        beams: usize,
        max_range: f64,
        out: &mut Vec<(Vec2, f64)>,
    ) {
        out.clear();
        out.extend((0..beams).map(|i| {
            let angle = pose.yaw + angle_min + angle_increment * i as f64;
            (Vec2::new(angle.cos(), angle.sin()), f64::INFINITY)
        }));
        if beams == 0 || max_range.is_nan() || max_range <= 0.0 {
            return;
        }
        let o = pose.position();
        let start = pose.yaw + angle_min;
        for (a, b) in &self.outline {
            if point_segment(&o, a, b).0 >= max_range {
                continue;
            }
            let mut test = |lo: usize, hi: usize| {
                for (dir, r) in &mut out[lo..=hi] {
                    if let Some(t) = ray_segment(&o, dir, a, b)
                        && t < max_range
                        && t < *r
                    {
                        *r = t;
                    }
                }
            };
            match fan_span(&o, a, b, start, angle_increment, beams) {
                Span::All => test(0, beams - 1),
                Span::Ranges(ranges) => {
                    for (lo, hi) in ranges.into_iter().flatten() {
                        test(lo, hi);
                    }
                }
            }
        }
    }
}

/// The rays of a fan a segment can meet.
enum Span {
    /// Every ray (the fan's origin is on or next to the segment's line, or the fan's
    /// angles are not usable).
    All,
    /// Up to two inclusive ranges of ray indices (two when the span wraps past the
    /// fan's start).
    Ranges([Option<(usize, usize)>; 2]),
}

/// The indices of a fan's rays (from `start`, `inc` apart, `n` of them) within the
/// angular span of segment a–b seen from `o`, widened by one ray each side.
fn fan_span(o: &Vec2, a: &Vec2, b: &Vec2, start: f64, inc: f64, n: usize) -> Span {
    let tau = std::f64::consts::TAU;
    let (da, db) = (a - o, b - o);
    // Seen edge-on or from (nearly) on it, the span is ill-defined: test every ray.
    let margin = 1.5 * inc;
    // (A fan that closes on itself meets a direction twice: no ranges for it either.)
    let closes = (n - 1) as f64 * inc + 2.0 * margin >= tau;
    if !(inc.is_finite() && inc > 1e-9 && start.is_finite()) || closes || (da.x * db.y - da.y * db.x).abs() < 1e-9 {
        return Span::All;
    }
    let rel = |d: &Vec2| (d.y.atan2(d.x) - start).rem_euclid(tau);
    let (ta, tb) = (rel(&da), rel(&db));
    let (lo, hi) = if ta <= tb { (ta, tb) } else { (tb, ta) };
    let last = n - 1;
    // Rays at angles [x0, x1] from the start (angles beyond the fan's last ray clamp).
    let range = |x0: f64, x1: f64| {
        let i0 = (x0 / inc).ceil().max(0.0);
        let i1 = (x1 / inc).floor().min(last as f64);
        (i0 <= i1).then_some((i0 as usize, i1 as usize))
    };
    if hi - lo <= std::f64::consts::PI {
        // One arc from lo to hi (a fan that does not close has no ray just below tau).
        Span::Ranges([range(lo - margin, hi + margin), None])
    } else {
        // The short way runs from hi through the start (tau ≡ 0) to lo.
        Span::Ranges([range(hi - margin, tau), range(-margin, lo + margin)])
    }
}

/// Ray (origin o, unit direction d) against segment a–b: the ray parameter t ≥ 0 of the hit.
pub fn ray_segment(o: &Vec2, d: &Vec2, a: &Vec2, b: &Vec2) -> Option<f64> {
    let e = b - a;
    let denom = d.x * e.y - d.y * e.x;
    if denom.abs() < 1e-12 {
        return None;
    }
    let w = a - o;
    let t = (w.x * e.y - w.y * e.x) / denom;
    let s = (w.x * d.y - w.y * d.x) / denom;
    (t >= 0.0 && (0.0..=1.0).contains(&s)).then_some(t)
}

#[cfg(test)]
mod fan_tests;
#[cfg(test)]
mod occupancy_tests;
#[cfg(test)]
mod tests;
