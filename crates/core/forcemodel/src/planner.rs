//! The global planner on the known map (Sec. 4.1.1): grid A* (crate `pathfinding`)
//! on a clearance mask, simplified to waypoints with line of sight between
//! consecutive ones, cached and re-planned only when something changed.

pub use pia_msgs::PlanStatus;
use serde::Serialize;

use crate::geometry::Vec2;
use crate::map::Map;
use crate::params::PlannerParams;

/// A disk the planner must keep out of (a virtual obstacle of an explicit intention).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Disk {
    /// Centre, world frame [m].
    pub center: Vec2,
    /// Radius [m].
    pub radius: f64,
}

/// What the planner needs this step.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRequest<'a> {
    /// Robot position [m].
    pub position: Vec2,
    /// Task goal [m].
    pub goal: Vec2,
    /// Via points the route must pass, in order (route choice, predictor hint).
    pub vias: &'a [Vec2],
    /// Clearance from walls for the current pair configuration [m].
    pub clearance_m: f64,
    /// Virtual obstacles to keep out of.
    pub virtual_obstacles: &'a [Disk],
    /// Current time [s].
    pub time_s: f64,
}

/// The planner's answer for this step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanOutcome {
    /// Route status.
    pub status: PlanStatus,
    /// The waypoint to attract towards, if any.
    pub waypoint: Option<Vec2>,
    /// Remaining path length to the goal along the waypoints [m].
    pub remaining_m: f64,
    /// True if this step ran A*.
    pub replanned: bool,
}

#[derive(Debug, Clone, PartialEq)]
struct Grid {
    res: f64,
    /// The world position of the grid's corner (the map's origin).
    origin: Vec2,
    nx: usize,
    ny: usize,
    /// Distance from each cell centre to the nearest solid [m].
    dist: Vec<f32>,
}

impl Grid {
    fn new(map: &Map, res: f64) -> Self {
        let nx = (map.spec().width_m / res).ceil().max(1.0) as usize;
        let ny = (map.spec().height_m / res).ceil().max(1.0) as usize;
        let origin = Vec2::new(map.spec().origin[0], map.spec().origin[1]);
        let mut dist = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                let c = origin + Vec2::new((i as f64 + 0.5) * res, (j as f64 + 0.5) * res);
                dist.push(map.distance_to_solid(&c) as f32);
            }
        }
        Self { res, origin, nx, ny, dist }
    }

    fn cell(&self, p: &Vec2) -> Option<usize> {
        let (i, j) = (((p.x - self.origin.x) / self.res).floor(), ((p.y - self.origin.y) / self.res).floor());
        if i < 0.0 || j < 0.0 || i >= self.nx as f64 || j >= self.ny as f64 {
            return None;
        }
        Some(j as usize * self.nx + i as usize)
    }

    fn center(&self, c: usize) -> Vec2 {
        self.origin + Vec2::new(((c % self.nx) as f64 + 0.5) * self.res, ((c / self.nx) as f64 + 0.5) * self.res)
    }
}

/// The planner: owns the map's distance grid, the current clearance mask and the cached plan.
#[derive(Debug, Clone)]
pub struct Planner {
    params: PlannerParams,
    grid: Option<Grid>,
    blocked: Vec<bool>,
    mask_key: Option<MaskKey>,
    clearance: f64,
    plan_key: Option<PlanKey>,
    waypoints: Vec<Vec2>,
    /// Waypoints that are via points: reached only by coming close, never skipped by sight.
    must_reach: Vec<bool>,
    index: usize,
    status: PlanStatus,
    last_plan_s: f64,
    /// Count of A* runs (for diagnostics and benchmarks).
    pub plans: u64,
}

/// What the clearance mask was built for: clearance bits and the virtual disks' bits.
type MaskKey = (u64, Vec<(u64, u64, u64)>);

#[derive(Debug, Clone, PartialEq)]
struct PlanKey {
    goal: (u64, u64),
    vias: Vec<(u64, u64)>,
}

fn bits(v: &Vec2) -> (u64, u64) {
    (v.x.to_bits(), v.y.to_bits())
}

impl Planner {
    /// A planner on `map` (or none: the goal is then the only waypoint).
    pub fn new(map: Option<&Map>, params: &PlannerParams) -> Self {
        let grid = map.map(|m| Grid::new(m, params.resolution_m));
        Self {
            params: params.clone(),
            grid,
            blocked: Vec::new(),
            mask_key: None,
            clearance: 0.0,
            plan_key: None,
            waypoints: Vec::new(),
            must_reach: Vec::new(),
            index: 0,
            status: PlanStatus::NoMap,
            last_plan_s: f64::NEG_INFINITY,
            plans: 0,
        }
    }

    /// The current plan's waypoints (world frame).
    pub fn waypoints(&self) -> &[Vec2] {
        &self.waypoints
    }

    /// The index of the waypoint being followed.
    pub fn index(&self) -> usize {
        self.index
    }

    /// A point `ahead_m` along the current plan from `position`, if there is a plan.
    pub fn point_ahead(&self, position: &Vec2, ahead_m: f64) -> Option<Vec2> {
        if self.status != PlanStatus::Ok || self.waypoints.is_empty() {
            return None;
        }
        let mut prev = *position;
        let mut left = ahead_m;
        for w in &self.waypoints[self.index.min(self.waypoints.len() - 1)..] {
            let seg = w - prev;
            let l = seg.norm();
            if l >= left && l > 0.0 {
                return Some(prev + seg * (left / l));
            }
            left -= l;
            prev = *w;
        }
        Some(prev)
    }

    /// Forces a re-plan at the next step.
    pub fn invalidate(&mut self) {
        self.plan_key = None;
    }

    /// Updates the plan if needed and returns the waypoint to follow.
    pub fn update(&mut self, req: &PlanRequest<'_>) -> PlanOutcome {
        let Some(grid) = self.grid.take() else {
            self.status = PlanStatus::NoMap;
            self.waypoints.clear();
            self.waypoints.extend_from_slice(req.vias);
            self.waypoints.push(req.goal);
            self.must_reach.clear();
            self.must_reach.resize(self.waypoints.len(), true);
            self.index = 0;
            let wp = self.waypoints[0];
            let remaining = path_length(&req.position, &self.waypoints);
            return PlanOutcome { status: PlanStatus::NoMap, waypoint: Some(wp), remaining_m: remaining, replanned: false };
        };
        let out = self.update_on(&grid, req);
        self.grid = Some(grid);
        out
    }

    fn update_on(&mut self, grid: &Grid, req: &PlanRequest<'_>) -> PlanOutcome {
        let mkey = (
            req.clearance_m.to_bits(),
            req.virtual_obstacles.iter().map(|d| (d.center.x.to_bits(), d.center.y.to_bits(), d.radius.to_bits())).collect(),
        );
        let mut mask_changed = false;
        if self.mask_key.as_ref() != Some(&mkey) {
            self.build_mask(grid, req.clearance_m, req.virtual_obstacles);
            self.mask_key = Some(mkey);
            mask_changed = true;
        }
        let pkey = PlanKey { goal: bits(&req.goal), vias: req.vias.iter().map(bits).collect() };
        let periodic = req.time_s - self.last_plan_s >= self.params.replan_period_s;
        let key_changed = self.plan_key.as_ref() != Some(&pkey);
        // Advance along the plan, then check we still see the waypoint.
        self.advance(grid, &req.position);
        let lost = self.status == PlanStatus::Ok
            && self.waypoints.get(self.index).is_some_and(|w| !self.line_of_sight(grid, &req.position, w));
        let mut replanned = false;
        if mask_changed || key_changed || periodic || lost {
            self.plan(grid, req);
            self.plan_key = Some(pkey);
            self.last_plan_s = req.time_s;
            replanned = true;
            self.advance(grid, &req.position);
        }
        match self.status {
            PlanStatus::Ok => {
                let rest = &self.waypoints[self.index.min(self.waypoints.len().saturating_sub(1))..];
                PlanOutcome {
                    status: PlanStatus::Ok,
                    waypoint: rest.first().copied(),
                    remaining_m: path_length(&req.position, rest),
                    replanned,
                }
            }
            s => PlanOutcome { status: s, waypoint: None, remaining_m: f64::INFINITY, replanned },
        }
    }

    fn build_mask(&mut self, grid: &Grid, clearance: f64, virtuals: &[Disk]) {
        self.clearance = clearance;
        self.blocked.clear();
        self.blocked.extend(grid.dist.iter().map(|d| (*d as f64) < clearance));
        for d in virtuals {
            let r = d.radius + clearance;
            let (cx, cy) = (d.center.x - grid.origin.x, d.center.y - grid.origin.y);
            let (i0, i1) = (((cx - r) / grid.res).floor().max(0.0) as usize, ((cx + r) / grid.res).ceil().max(0.0) as usize);
            let (j0, j1) = (((cy - r) / grid.res).floor().max(0.0) as usize, ((cy + r) / grid.res).ceil().max(0.0) as usize);
            for j in j0..j1.min(grid.ny) {
                for i in i0..i1.min(grid.nx) {
                    let c = j * grid.nx + i;
                    if (grid.center(c) - d.center).norm() <= r {
                        self.blocked[c] = true;
                    }
                }
            }
        }
    }

    /// The nearest free cell to `p` within 1 m (the robot may stand inside the clearance band).
    fn nearest_free(&self, grid: &Grid, p: &Vec2) -> Option<usize> {
        let c = grid.cell(p)?;
        if !self.blocked[c] {
            return Some(c);
        }
        let reach = (1.0 / grid.res).ceil() as i64;
        let (ci, cj) = ((c % grid.nx) as i64, (c / grid.nx) as i64);
        let mut best: Option<(f64, usize)> = None;
        for dj in -reach..=reach {
            for di in -reach..=reach {
                let (i, j) = (ci + di, cj + dj);
                if i < 0 || j < 0 || i >= grid.nx as i64 || j >= grid.ny as i64 {
                    continue;
                }
                let n = j as usize * grid.nx + i as usize;
                if self.blocked[n] {
                    continue;
                }
                let d = (grid.center(n) - p).norm();
                if best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, n));
                }
            }
        }
        best.map(|(_, n)| n)
    }

    fn astar(&self, grid: &Grid, from: usize, to: usize) -> Option<Vec<usize>> {
        let (nx, ny) = (grid.nx as i64, grid.ny as i64);
        let blocked = &self.blocked;
        let heuristic = |c: &usize| -> u32 {
            let (dx, dy) =
                (((*c % grid.nx) as i64 - (to % grid.nx) as i64).abs(), ((*c / grid.nx) as i64 - (to / grid.nx) as i64).abs());
            let (lo, hi) = (dx.min(dy), dx.max(dy));
            (14 * lo + 10 * (hi - lo)) as u32
        };
        pathfinding::directed::astar::astar(
            &from,
            |c| {
                let (ci, cj) = ((*c % grid.nx) as i64, (*c / grid.nx) as i64);
                let mut v = Vec::with_capacity(8);
                for (di, dj, cost) in
                    [(1, 0, 10), (-1, 0, 10), (0, 1, 10), (0, -1, 10), (1, 1, 14), (1, -1, 14), (-1, 1, 14), (-1, -1, 14)]
                {
                    let (i, j) = (ci + di, cj + dj);
                    if i < 0 || j < 0 || i >= nx || j >= ny {
                        continue;
                    }
                    let n = (j * nx + i) as usize;
                    // no corner cutting through blocked cells
                    let side_a = (cj * nx + i) as usize;
                    let side_b = (j * nx + ci) as usize;
                    if !blocked[n] && !blocked[side_a] && !blocked[side_b] {
                        v.push((n, cost));
                    }
                }
                v
            },
            heuristic,
            |c| *c == to,
        )
        .map(|(p, _)| p)
    }

    fn plan(&mut self, grid: &Grid, req: &PlanRequest<'_>) {
        self.plans += 1;
        self.waypoints.clear();
        self.must_reach.clear();
        self.index = 0;
        let mut points = Vec::with_capacity(req.vias.len() + 2);
        points.push(req.position);
        points.extend_from_slice(req.vias);
        points.push(req.goal);
        for leg in points.windows(2) {
            let (Some(a), Some(b)) = (self.nearest_free(grid, &leg[0]), self.nearest_free(grid, &leg[1])) else {
                self.status = PlanStatus::NoRoute;
                self.waypoints.clear();
                return;
            };
            let Some(cells) = self.astar(grid, a, b) else {
                self.status = PlanStatus::NoRoute;
                self.waypoints.clear();
                return;
            };
            // String pulling within the leg: keep a cell only when the next one is not visible from the anchor.
            let centres: Vec<Vec2> = cells.iter().map(|c| grid.center(*c)).collect();
            let mut anchor = leg[0];
            let mut k = 0;
            while k < centres.len() {
                let mut j = k;
                while j + 1 < centres.len() && self.line_of_sight(grid, &anchor, &centres[j + 1]) {
                    j += 1;
                }
                self.waypoints.push(centres[j]);
                self.must_reach.push(false);
                anchor = centres[j];
                k = j + 1;
            }
            // The leg ends exactly on its via point (or the goal), which must be reached.
            if let (Some(last), Some(m)) = (self.waypoints.last_mut(), self.must_reach.last_mut()) {
                *last = leg[1];
                *m = true;
            }
        }
        self.status = PlanStatus::Ok;
    }

    fn advance(&mut self, grid: &Grid, position: &Vec2) {
        if self.status != PlanStatus::Ok {
            return;
        }
        while self.index + 1 < self.waypoints.len() {
            let d = (self.waypoints[self.index] - position).norm();
            let must = self.must_reach.get(self.index).copied().unwrap_or(false);
            let close = d < if must { self.params.via_reached_m } else { self.params.waypoint_reached_m };
            if close || (!must && self.line_of_sight(grid, position, &self.waypoints[self.index + 1])) {
                self.index += 1;
            } else {
                break;
            }
        }
    }

    /// True if the straight segment stays on free cells. Blocked cells are tolerated
    /// only at its start, within one clearance of `a` (the robot may stand inside the
    /// clearance band), and never closer than `HARD_M` to a solid.
    fn line_of_sight(&self, grid: &Grid, a: &Vec2, b: &Vec2) -> bool {
        const HARD_M: f32 = 0.25;
        let d = b - a;
        let len = d.norm();
        let steps = ((len / (grid.res * 0.5)).ceil() as usize).max(1);
        let mut left_start = false;
        for s in 0..=steps {
            let f = s as f64 / steps as f64;
            let p = a + d * f;
            let Some(c) = grid.cell(&p) else { return false };
            if self.blocked[c] {
                if left_start || grid.dist[c] < HARD_M || len * f > self.clearance {
                    return false;
                }
            } else {
                left_start = true;
            }
        }
        left_start
    }
}

/// Length of the path `from → points[0] → points[1] → …`.
pub fn path_length(from: &Vec2, points: &[Vec2]) -> f64 {
    let mut prev = *from;
    let mut total = 0.0;
    for p in points {
        total += (p - prev).norm();
        prev = *p;
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 6 × 4 m with a wall from (3, 0) to (3, 3): the route goes over its top end.
    fn map() -> Map {
        Map::from_toml_str("[map]\nwidth_m = 6.0\nheight_m = 4.0\nwalls = [[3.0, 0.0, 3.0, 3.0]]\n").unwrap()
    }

    fn req<'a>(vias: &'a [Vec2], disks: &'a [Disk], t: f64) -> PlanRequest<'a> {
        PlanRequest {
            position: Vec2::new(1.0, 1.0),
            goal: Vec2::new(5.0, 1.0),
            vias,
            clearance_m: 0.3,
            virtual_obstacles: disks,
            time_s: t,
        }
    }

    /// The same map moved to origin (-10, 5) (a ROS map's frame) plans the same route, moved.
    #[test]
    fn a_map_with_an_origin_plans_in_its_frame() {
        let shift = Vec2::new(-10.0, 5.0);
        let moved =
            Map::from_toml_str("[map]\nwidth_m = 6.0\nheight_m = 4.0\norigin = [-10.0, 5.0]\nwalls = [[-7.0, 5.0, -7.0, 8.0]]\n")
                .unwrap();
        let mut a = Planner::new(Some(&map()), &PlannerParams::default());
        let mut b = Planner::new(Some(&moved), &PlannerParams::default());
        let ra = a.update(&req(&[], &[], 0.0));
        let rb = b.update(&PlanRequest {
            position: Vec2::new(1.0, 1.0) + shift,
            goal: Vec2::new(5.0, 1.0) + shift,
            ..req(&[], &[], 0.0)
        });
        assert_eq!((ra.status, rb.status), (PlanStatus::Ok, PlanStatus::Ok));
        assert!((ra.remaining_m - rb.remaining_m).abs() < 1e-6, "{} vs {}", ra.remaining_m, rb.remaining_m);
        for (wa, wb) in a.waypoints().iter().zip(b.waypoints()) {
            assert!((wa + shift - wb).norm() < 1e-9, "{wa} + shift vs {wb}");
        }
        // A virtual disk given in the moved frame blocks more of the moved grid.
        let before = b.blocked.iter().filter(|&&x| x).count();
        let disks = [Disk { center: Vec2::new(2.0, 2.0) + shift, radius: 0.5 }];
        let _ = b.update(&PlanRequest {
            position: Vec2::new(1.0, 1.0) + shift,
            goal: Vec2::new(5.0, 1.0) + shift,
            virtual_obstacles: &disks,
            ..req(&[], &[], 1.0)
        });
        assert!(b.blocked.iter().filter(|&&x| x).count() > before);
    }

    #[test]
    fn plans_around_wall_with_visible_consecutive_waypoints() {
        let m = map();
        let mut p = Planner::new(Some(&m), &PlannerParams::default());
        let out = p.update(&req(&[], &[], 0.0));
        assert_eq!(out.status, PlanStatus::Ok);
        assert!(out.replanned);
        let wps = p.waypoints().to_vec();
        assert_eq!(*wps.last().unwrap(), Vec2::new(5.0, 1.0));
        // the route must climb above the wall's end (y > 3)
        assert!(wps.iter().any(|w| w.y > 3.0), "{wps:?}");
        // consecutive waypoints see each other
        let grid = p.grid.clone().unwrap();
        let mut prev = Vec2::new(1.0, 1.0);
        for w in &wps {
            assert!(p.line_of_sight(&grid, &prev, w), "{prev} → {w}");
            prev = *w;
        }
        // longer than the straight line (4 m), shorter than a silly detour
        assert!(out.remaining_m > 5.0 && out.remaining_m < 8.0, "{}", out.remaining_m);
        // cached: the same request a moment later does not re-plan
        let out2 = p.update(&req(&[], &[], 0.1));
        assert!(!out2.replanned);
        assert_eq!(p.plans, 1);
    }

    #[test]
    fn no_route_is_a_value() {
        // Close the gap above the wall with a virtual obstacle: no route.
        let m = map();
        let mut p = Planner::new(Some(&m), &PlannerParams::default());
        let d = [Disk { center: Vec2::new(3.0, 3.5), radius: 0.6 }];
        let out = p.update(&req(&[], &d, 0.0));
        assert_eq!(out.status, PlanStatus::NoRoute);
        assert!(out.waypoint.is_none());
        // goal outside the map
        let mut r = req(&[], &[], 0.0);
        r.goal = Vec2::new(50.0, 1.0);
        assert_eq!(p.update(&r).status, PlanStatus::NoRoute);
    }

    #[test]
    fn vias_are_visited() {
        let m = Map::from_toml_str("[map]\nwidth_m = 6.0\nheight_m = 4.0\n").unwrap();
        let mut p = Planner::new(Some(&m), &PlannerParams::default());
        let vias = [Vec2::new(3.0, 3.2)];
        let out = p.update(&req(&vias, &[], 0.0));
        assert_eq!(out.status, PlanStatus::Ok);
        // In open space the straight line would not go near y = 3.2; through the via it must.
        let near = p.waypoints().iter().any(|w| (w - vias[0]).norm() < 0.2);
        assert!(near, "{:?}", p.waypoints());
    }

    #[test]
    fn without_map_goal_is_the_waypoint() {
        let mut p = Planner::new(None, &PlannerParams::default());
        let out = p.update(&req(&[], &[], 0.0));
        assert_eq!(out.status, PlanStatus::NoMap);
        assert_eq!(out.waypoint, Some(Vec2::new(5.0, 1.0)));
        assert!((out.remaining_m - 4.0).abs() < 1e-12);
    }
}
