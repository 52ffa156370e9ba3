//! Obstacle processing from LiDAR (Sec. 4.2.1): range limit `d_max`, merge of one
//! or several scans in the base frame, removal of the partner (human and bar),
//! statistical outlier removal on k neighbours, an occupancy grid, 8-neighbourhood
//! clustering with a minimum size, and the nearest point of each obstacle.
//!
//! All buffers are owned and reused: a step allocates nothing once warm.

use serde::Serialize;

use crate::geometry::{Pose2, Vec2, point_segment};
use crate::params::{EnvironmentParams, PerceptionParams};

/// The largest `k` of the outlier filter.
pub const MAX_SOR_K: usize = 32;

/// One LiDAR scan, as in `sensor_msgs/LaserScan`, with the sensor's mounting pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Scan {
    /// Angle of the first beam [rad], sensor frame.
    pub angle_min: f64,
    /// Angle between beams [rad].
    pub angle_increment: f64,
    /// Shorter ranges are invalid [m].
    pub range_min: f64,
    /// Longer ranges are invalid [m].
    pub range_max: f64,
    /// Ranges [m]; NaN / inf / out of `[range_min, range_max]` mean no return.
    pub ranges: Vec<f32>,
    /// The sensor's pose in the robot base frame.
    pub mount: Pose2,
}

/// Where the partner is, in the base frame, so its points are not obstacles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartnerZone {
    /// The human's position [m].
    pub human: Vec2,
    /// The robot's grasp point (one end of the bar) [m].
    pub grasp: Vec2,
    /// Radius around the human to remove [m].
    pub human_radius: f64,
    /// Distance around the bar (grasp → human) to remove [m].
    pub bar_margin: f64,
    /// The wrist's other end of its swing: the path from `grasp` to here is the robot's
    /// own arm (removed within `bar_margin` too).
    pub grasp_behind: Option<Vec2>,
}

/// A scan's beam directions `(cos a_i, sin a_i)`, `a_i = angle_min + i·increment`, computed
/// again only when the scan's angles change (a LiDAR's never do).
#[derive(Debug, Clone, Default)]
struct BeamDirections {
    angle_min: f64,
    increment: f64,
    cos_sin: Vec<(f64, f64)>,
}

impl BeamDirections {
    fn fit(&mut self, s: &Scan) {
        let same = self.cos_sin.len() == s.ranges.len()
            && self.angle_min.to_bits() == s.angle_min.to_bits()
            && self.increment.to_bits() == s.angle_increment.to_bits();
        if !same {
            self.angle_min = s.angle_min;
            self.increment = s.angle_increment;
            self.cos_sin.clear();
            self.cos_sin.extend((0..s.ranges.len()).map(|i| {
                let a = s.angle_min + s.angle_increment * i as f64;
                (a.cos(), a.sin())
            }));
        }
    }
}

/// The 3 × 3 buckets round a point's own, its own first.
const SOR_NEIGHBOURS: [(i64, i64); 9] = [(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (1, -1), (-1, 1), (1, 1)];

/// How far short of the human's centre their hand holds the bar [m] (the arm's reach,
/// less the body's radius: the sim's 0.25 m arm and 0.22 m body give about 0.3 m).
const HAND_SHORT_OF_BODY_M: f64 = 0.3;

impl PartnerZone {
    fn contains(&self, p: &Vec2) -> bool {
        (p - self.human).norm() <= self.human_radius || self.on_bar(p)
    }

    /// On the bar from the grasp to the human's hand: part of the pair, never in its way.
    fn on_bar(&self, p: &Vec2) -> bool {
        let to_human = self.human - self.grasp;
        let len = to_human.norm();
        let hand =
            if len > HAND_SHORT_OF_BODY_M { self.grasp + to_human * ((len - HAND_SHORT_OF_BODY_M) / len) } else { self.grasp };
        point_segment(p, &self.grasp, &hand).0 <= self.bar_margin
            || self.grasp_behind.is_some_and(|g| point_segment(p, &self.grasp, &g).0 <= self.bar_margin)
    }
}

/// One detected obstacle: a cluster of occupied cells and its nearest point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Obstacle {
    /// The nearest point of the obstacle, base frame [m].
    pub nearest: [f64; 2],
    /// Its distance from the base origin [m].
    pub distance_m: f64,
    /// Cells in the cluster.
    pub cells: usize,
}

/// What each stage kept, for diagnostics (never silent data loss).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct PerceptionStats {
    /// Beams received.
    pub beams: usize,
    /// Beams with a valid return within `d_max`.
    pub in_range: usize,
    /// Points removed as the partner (human, bar).
    pub partner: usize,
    /// Points removed by the statistical outlier filter.
    pub outliers: usize,
    /// Clusters found.
    pub clusters: usize,
    /// Clusters dropped as smaller than the minimum.
    pub small_clusters: usize,
}

/// The obstacle pipeline with its reusable buffers.
#[derive(Debug, Clone)]
pub struct Perception {
    d_max: f64,
    sor_k: usize,
    sor_std_ratio: f64,
    sor_radius: f64,
    cell: f64,
    min_cluster: usize,
    // points and filter
    points: Vec<Vec2>,
    /// The partner's body as the scans see it (not obstacles for the forces, but
    /// something the base must not drive into).
    partner_body: Vec<Vec2>,
    /// `points` and `partner_body`: what the approach governor keeps clear of.
    guard: Vec<Vec2>,
    mean_knn: Vec<f64>,
    /// Each scan's beam directions, kept while its angles stay the same.
    beam_dirs: Vec<BeamDirections>,
    // SOR buckets
    nb: usize,
    bucket_of: Vec<u32>,
    bucket_start: Vec<u32>,
    bucket_items: Vec<u32>,
    bucket_fill: Vec<u32>,
    // occupancy grid
    n: usize,
    stamp: u32,
    cell_stamp: Vec<u32>,
    label: Vec<u32>,
    occupied: Vec<u32>,
    point_cell: Vec<u32>,
    stack: Vec<u32>,
    cluster_size: Vec<u32>,
    cluster_best: Vec<(f64, Vec2)>,
}

impl Perception {
    /// A pipeline for validated parameters (see [`crate::Params::validate`]).
    pub fn new(p: &PerceptionParams, env: &EnvironmentParams) -> Self {
        let d_max = env.d_max_m;
        let n = ((2.0 * d_max / p.cell_m).ceil() as usize).max(1);
        let nb = ((2.0 * d_max / p.sor_radius_m).ceil() as usize).max(1);
        Self {
            d_max,
            sor_k: p.sor_k.clamp(1, MAX_SOR_K),
            sor_std_ratio: p.sor_std_ratio,
            sor_radius: p.sor_radius_m,
            cell: p.cell_m,
            min_cluster: p.min_cluster_cells,
            points: Vec::new(),
            partner_body: Vec::new(),
            guard: Vec::new(),
            mean_knn: Vec::new(),
            beam_dirs: Vec::new(),
            nb,
            bucket_of: Vec::new(),
            bucket_start: vec![0; nb * nb + 1],
            bucket_items: Vec::new(),
            bucket_fill: Vec::new(),
            n,
            stamp: 0,
            cell_stamp: vec![0; n * n],
            label: vec![0; n * n],
            occupied: Vec::new(),
            point_cell: Vec::new(),
            stack: Vec::new(),
            cluster_size: Vec::new(),
            cluster_best: Vec::new(),
        }
    }

    /// The last [`Perception::process`]'s points after the range limit, the partner's
    /// removal and the outlier filter, base frame [m].
    pub fn points(&self) -> &[Vec2] {
        &self.points
    }

    /// What the base must keep clear of: [`Perception::points`] and the partner's body
    /// (the partner is no obstacle for the forces, but the base must not drive into
    /// them); only the bar the pair carries is left out. Base frame [m].
    pub fn guard_points(&self) -> &[Vec2] {
        &self.guard
    }

    /// Runs the pipeline on scans (merged in the base frame), writing obstacles into `out`.
    pub fn process(&mut self, scans: &[Scan], partner: Option<&PartnerZone>, out: &mut Vec<Obstacle>) -> PerceptionStats {
        let mut stats = PerceptionStats::default();
        self.points.clear();
        self.partner_body.clear();
        // 1. Range limit and merge in the base frame.
        for (si, s) in scans.iter().enumerate() {
            stats.beams += s.ranges.len();
            let (c, sn) = (s.mount.yaw.cos(), s.mount.yaw.sin());
            // A beam longer than d_max plus the mount's offset lands beyond d_max of the base.
            let beyond = self.d_max + s.mount.x.hypot(s.mount.y) + 1e-9;
            if self.beam_dirs.len() <= si {
                self.beam_dirs.push(BeamDirections::default());
            }
            let dirs = &mut self.beam_dirs[si];
            dirs.fit(s);
            for (i, r) in s.ranges.iter().enumerate() {
                let r = f64::from(*r);
                if !r.is_finite() || r < s.range_min || r > s.range_max {
                    continue;
                }
                if r > beyond {
                    continue;
                }
                let (ca, sa) = dirs.cos_sin[i];
                let ps = Vec2::new(r * ca, r * sa);
                let pb = Vec2::new(s.mount.x + c * ps.x - sn * ps.y, s.mount.y + sn * ps.x + c * ps.y);
                if pb.norm() > self.d_max {
                    continue;
                }
                stats.in_range += 1;
                // 2. The partner is not an obstacle.
                if let Some(z) = partner.filter(|z| z.contains(&pb)) {
                    stats.partner += 1;
                    if !z.on_bar(&pb) {
                        self.partner_body.push(pb);
                    }
                    continue;
                }
                self.points.push(pb);
            }
        }
        // 3. Statistical outlier removal.
        stats.outliers = self.remove_outliers();
        self.guard.clear();
        self.guard.extend_from_slice(&self.points);
        self.guard.extend_from_slice(&self.partner_body);
        // 4–6. Occupancy grid, clustering, nearest point per obstacle.
        self.cluster(out, &mut stats);
        stats
    }

    fn bucket(&self, p: &Vec2) -> usize {
        let f = |v: f64| (((v + self.d_max) / self.sor_radius).floor().max(0.0) as usize).min(self.nb - 1);
        f(p.y) * self.nb + f(p.x)
    }

    /// Mean distance to the k nearest neighbours within `sor_radius` (missing ones
    /// count at `sor_radius`); points above `μ + std_ratio·σ` are removed.
    fn remove_outliers(&mut self) -> usize {
        let m = self.points.len();
        if m == 0 {
            return 0;
        }
        // counting sort into buckets
        self.bucket_of.clear();
        for i in 0..m {
            let b = self.bucket(&self.points[i]) as u32;
            self.bucket_of.push(b);
        }
        self.bucket_start.iter_mut().for_each(|v| *v = 0);
        for b in &self.bucket_of {
            self.bucket_start[*b as usize + 1] += 1;
        }
        for i in 1..self.bucket_start.len() {
            self.bucket_start[i] += self.bucket_start[i - 1];
        }
        self.bucket_items.clear();
        self.bucket_items.resize(m, 0);
        self.bucket_fill.clear();
        self.bucket_fill.extend_from_slice(&self.bucket_start[..self.bucket_start.len() - 1]);
        for (i, b) in self.bucket_of.iter().enumerate() {
            let slot = &mut self.bucket_fill[*b as usize];
            self.bucket_items[*slot as usize] = i as u32;
            *slot += 1;
        }
        let k = self.sor_k;
        let r2 = self.sor_radius * self.sor_radius;
        self.mean_knn.clear();
        let nb = self.nb as i64;
        for i in 0..m {
            let p = self.points[i];
            let mut best = [f64::INFINITY; MAX_SOR_K];
            let b = self.bucket_of[i] as i64;
            let (bx, by) = (b % nb, b / nb);
            // The point's distances to its own bucket's edges: a neighbouring bucket's
            // points are at least that far, so a bucket beyond the k-th best so far is
            // skipped (the same neighbours, found sooner). The own bucket goes first.
            let x0 = bx as f64 * self.sor_radius - self.d_max;
            let y0 = by as f64 * self.sor_radius - self.d_max;
            // (Less a nanometre, so rounding at a bucket's edge never skips a neighbour.)
            let gap = |d: i64, v: f64, lo: f64| match d {
                -1 => (v - lo - 1e-9).max(0.0),
                1 => (lo + self.sor_radius - v - 1e-9).max(0.0),
                _ => 0.0,
            };
            for (dx, dy) in SOR_NEIGHBOURS {
                let (x, y) = (bx + dx, by + dy);
                if x < 0 || y < 0 || x >= nb || y >= nb {
                    continue;
                }
                let (gx, gy) = (gap(dx, p.x, x0), gap(dy, p.y, y0));
                if gx * gx + gy * gy >= best[k - 1] {
                    continue;
                }
                let cb = (y * nb + x) as usize;
                for &j in &self.bucket_items[self.bucket_start[cb] as usize..self.bucket_start[cb + 1] as usize] {
                    if j as usize == i {
                        continue;
                    }
                    let d2 = (self.points[j as usize] - p).norm_squared();
                    if d2 < r2 && d2 < best[k - 1] {
                        // insertion into the sorted k best
                        let mut pos = k - 1;
                        while pos > 0 && best[pos - 1] > d2 {
                            best[pos] = best[pos - 1];
                            pos -= 1;
                        }
                        best[pos] = d2;
                    }
                }
            }
            let mean =
                best[..k].iter().map(|d2| if d2.is_finite() { d2.sqrt() } else { self.sor_radius }).sum::<f64>() / k as f64;
            self.mean_knn.push(mean);
        }
        let mu = self.mean_knn.iter().sum::<f64>() / m as f64;
        let var = self.mean_knn.iter().map(|v| (v - mu) * (v - mu)).sum::<f64>() / m as f64;
        let threshold = mu + self.sor_std_ratio * var.sqrt();
        let mut w = 0;
        for i in 0..m {
            if self.mean_knn[i] <= threshold {
                self.points[w] = self.points[i];
                w += 1;
            }
        }
        self.points.truncate(w);
        m - w
    }

    fn cluster(&mut self, out: &mut Vec<Obstacle>, stats: &mut PerceptionStats) {
        out.clear();
        if self.stamp == u32::MAX {
            self.cell_stamp.iter_mut().for_each(|v| *v = 0);
            self.stamp = 0;
        }
        self.stamp += 1;
        let stamp = self.stamp;
        let n = self.n;
        const UNLABELED: u32 = u32::MAX;
        self.occupied.clear();
        self.point_cell.clear();
        for p in &self.points {
            let f = |v: f64| (((v + self.d_max) / self.cell).floor().max(0.0) as usize).min(n - 1);
            let c = f(p.y) * n + f(p.x);
            self.point_cell.push(c as u32);
            if self.cell_stamp[c] != stamp {
                self.cell_stamp[c] = stamp;
                self.label[c] = UNLABELED;
                self.occupied.push(c as u32);
            }
        }
        self.cluster_size.clear();
        for idx in 0..self.occupied.len() {
            let start = self.occupied[idx] as usize;
            if self.label[start] != UNLABELED {
                continue;
            }
            let id = self.cluster_size.len() as u32;
            self.cluster_size.push(0);
            self.label[start] = id;
            self.stack.clear();
            self.stack.push(start as u32);
            while let Some(c) = self.stack.pop() {
                self.cluster_size[id as usize] += 1;
                let (ci, cj) = ((c as usize % n) as i64, (c as usize / n) as i64);
                for dj in -1..=1i64 {
                    for di in -1..=1i64 {
                        let (i, j) = (ci + di, cj + dj);
                        if (di == 0 && dj == 0) || i < 0 || j < 0 || i >= n as i64 || j >= n as i64 {
                            continue;
                        }
                        let nc = j as usize * n + i as usize;
                        if self.cell_stamp[nc] == stamp && self.label[nc] == UNLABELED {
                            self.label[nc] = id;
                            self.stack.push(nc as u32);
                        }
                    }
                }
            }
        }
        stats.clusters = self.cluster_size.len();
        self.cluster_best.clear();
        self.cluster_best.resize(self.cluster_size.len(), (f64::INFINITY, Vec2::zeros()));
        for (p, c) in self.points.iter().zip(&self.point_cell) {
            let id = self.label[*c as usize] as usize;
            let d = p.norm();
            if d < self.cluster_best[id].0 {
                self.cluster_best[id] = (d, *p);
            }
        }
        for (id, size) in self.cluster_size.iter().enumerate() {
            if (*size as usize) < self.min_cluster {
                stats.small_clusters += 1;
                continue;
            }
            let (d, p) = self.cluster_best[id];
            out.push(Obstacle { nearest: [p.x, p.y], distance_m: d, cells: *size as usize });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::Map;
    use crate::params::Params;

    fn scan_from(map: &Map, pose: &Pose2) -> Scan {
        map.tiago_scan(pose)
    }

    /// The outlier filter's k-nearest-neighbour means equal a brute-force search's, bit
    /// for bit: the buckets it skips cannot hold a nearer neighbour.
    #[test]
    fn outlier_filter_finds_the_same_neighbours_as_brute_force() {
        let p = Params::default();
        let mut per = Perception::new(&p.perception, &p.environment);
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        // Dense lines (a scan's walls), sparse noise and points on bucket edges.
        let mut pts = Vec::new();
        for i in 0..400 {
            let t = f64::from(i) / 400.0;
            pts.push(Vec2::new(-1.5 + 3.0 * t, 0.8 + 0.01 * next()));
            pts.push(Vec2::new(1.2 + 0.003 * next(), -1.4 + 2.0 * t));
        }
        for _ in 0..150 {
            pts.push(Vec2::new(4.0 * next() - 2.0, 4.0 * next() - 2.0));
        }
        for k in -8..8 {
            pts.push(Vec2::new(f64::from(k) * per.sor_radius, 0.3));
        }
        pts.retain(|q| q.norm() <= per.d_max);
        per.points = pts.clone();
        per.remove_outliers();
        let (k, r) = (per.sor_k, per.sor_radius);
        for (i, q) in pts.iter().enumerate() {
            let mut d2: Vec<f64> = pts.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, o)| (o - q).norm_squared()).collect();
            d2.retain(|d| *d < r * r);
            d2.sort_by(f64::total_cmp);
            let mean = (0..k).map(|n| d2.get(n).map_or(r, |d| d.sqrt())).sum::<f64>() / k as f64;
            assert_eq!(per.mean_knn[i], mean, "point {i} at {q:?}");
        }
    }

    #[test]
    fn one_wall_is_one_obstacle_with_its_nearest_point() {
        let p = Params::default();
        let map = Map::from_toml_str("[map]\nwidth_m = 10.0\nheight_m = 10.0\nboundary_walls = false\nwall_thickness_m = 0.0\nwalls = [[6.0, 3.0, 6.0, 7.0]]\n").unwrap();
        let pose = Pose2::new(5.0, 5.0, 0.0);
        let mut per = Perception::new(&p.perception, &p.environment);
        let mut out = Vec::new();
        let st = per.process(&[scan_from(&map, &pose)], None, &mut out);
        assert_eq!(out.len(), 1, "{out:?} {st:?}");
        // nearest point of the wall x = 6 from (5, 5) is (1, 0) in the base frame
        assert!((out[0].nearest[0] - 1.0).abs() < 0.01 && out[0].nearest[1].abs() < 0.01, "{:?}", out[0]);
        assert!(st.outliers < st.in_range / 10, "{st:?}");
    }

    #[test]
    fn isolated_noise_and_partner_are_removed() {
        let p = Params::default();
        let mut per = Perception::new(&p.perception, &p.environment);
        // A dense wall segment at x = 1.5 plus one isolated return at (−1, 1) and legs at (0.3, −1.3).
        let mut pts: Vec<(f64, f64)> = (0..40).map(|i| (1.5, -0.5 + i as f64 * 0.025)).collect();
        pts.push((-1.0, 1.0));
        pts.extend((0..10).map(|i| (0.3 + i as f64 * 0.01, -1.3)));
        let ranges: Vec<f32> = pts.iter().map(|(x, y)| (x * x + y * y).sqrt() as f32).collect();
        // Build as several one-beam scans so any point set can be fed.
        let scans: Vec<Scan> = pts
            .iter()
            .zip(&ranges)
            .map(|((x, y), r)| Scan {
                angle_min: y.atan2(*x),
                angle_increment: 0.0,
                range_min: 0.05,
                range_max: 10.0,
                ranges: vec![*r],
                mount: Pose2::default(),
            })
            .collect();
        let zone = PartnerZone {
            human: Vec2::new(0.35, -1.3),
            grasp: Vec2::new(0.35, -0.25),
            human_radius: 0.45,
            bar_margin: 0.12,
            grasp_behind: None,
        };
        let mut out = Vec::new();
        let st = per.process(&scans, Some(&zone), &mut out);
        assert_eq!(st.partner, 10, "{st:?}");
        assert!(st.outliers >= 1, "{st:?}");
        assert_eq!(out.len(), 1, "{out:?}");
        assert!((out[0].distance_m - 1.5).abs() < 0.03, "{:?}", out[0]);
    }

    #[test]
    fn two_scans_merge_in_base_frame() {
        let p = Params::default();
        let mut per = Perception::new(&p.perception, &p.environment);
        // The same wall seen by a front LiDAR and a rear LiDAR (yaw π) mounted 0.2 m back.
        let map = Map::from_toml_str("[map]\nwidth_m = 10.0\nheight_m = 10.0\nboundary_walls = false\nwall_thickness_m = 0.0\nwalls = [[6.0, 3.0, 6.0, 7.0], [3.6, 3.0, 3.6, 7.0]]\n").unwrap();
        let front = scan_from(&map, &Pose2::new(5.0, 5.0, 0.0));
        let mut rear = scan_from(&map, &Pose2::new(4.8, 5.0, std::f64::consts::PI));
        rear.mount = Pose2::new(-0.2, 0.0, std::f64::consts::PI);
        let mut out = Vec::new();
        per.process(&[front, rear], None, &mut out);
        out.sort_by(|a, b| a.nearest[0].total_cmp(&b.nearest[0]));
        assert_eq!(out.len(), 2, "{out:?}");
        assert!((out[0].nearest[0] + 1.4).abs() < 0.02, "{out:?}");
        assert!((out[1].nearest[0] - 1.0).abs() < 0.02, "{out:?}");
    }
}
