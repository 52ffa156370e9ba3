//! Asking the person (the `ask` condition): near a decision point, when the
//! predicted force cannot tell which of the routes the person wants, the node asks
//! once, with a `pia_msgs/IntentionRequest`; the answer is a route button press that
//! names the request in `in_reply_to`.
//!
//! The predicted force over the next second is a Gaussian per step (its mean and
//! covariance, [`ForcePrediction`]). Its mean over the horizon, with the steps'
//! mean covariance (the steps' errors are close to fully correlated, so averaging
//! does not shrink it), is where the person will push. Each option of the decision
//! point lies in a direction from the robot; a force points to the option whose
//! direction is nearest to its own, and a force under the hint's minimum points to
//! none (it is spread over every option: it says nothing of the route). The
//! options' probabilities are the Gaussian's mass that points to each, integrated
//! by the midpoint rule on a fixed grid of 64 × 64 cells over ±4 σ. The node asks when the most
//! likely option's probability is below `1 − ask_threshold`.

use pia_forcemodel::{Button, Map, Pose2, Vec2};
use pia_msgs::{ForcePrediction, Header, IntentionRequest};

use crate::node::NodeCounters;

/// Grid points per axis of the probability integral.
const GRID: usize = 64;
/// Half-width of the grid, in standard deviations.
const GRID_SIGMAS: f64 = 4.0;

/// The probability that a force drawn from `N(mean, cov)` (`cov` = `[xx, xy, yy]`)
/// points to each of the directions `dirs` (unit vectors): to the one nearest in
/// angle, a force below `min_force_n` to each equally. `None` for no direction, a
/// covariance that is not positive semi-definite or a value that is not finite.
pub fn route_probabilities(mean: Vec2, cov: [f64; 3], dirs: &[Vec2], min_force_n: f64) -> Option<Vec<f64>> {
    let [xx, xy, yy] = cov;
    let finite = mean.iter().chain(&cov).chain(dirs.iter().flat_map(|d| d.iter())).all(|v| v.is_finite());
    if dirs.is_empty() || !finite || xx < 0.0 || yy < 0.0 || xx * yy - xy * xy < -1e-12 * (xx * yy).max(1.0) {
        return None;
    }
    // Σ = L Lᵀ.
    let l11 = xx.sqrt();
    let l21 = if l11 > 0.0 { xy / l11 } else { 0.0 };
    let l22 = (yy - l21 * l21).max(0.0).sqrt();
    let z = |i: usize| -GRID_SIGMAS + 2.0 * GRID_SIGMAS * (i as f64 + 0.5) / GRID as f64;
    let mut p = vec![0.0; dirs.len()];
    let mut total = 0.0;
    for i in 0..GRID {
        for j in 0..GRID {
            let (a, b) = (z(i), z(j));
            let w = (-0.5 * (a * a + b * b)).exp();
            let f = mean + Vec2::new(l11 * a, l21 * a + l22 * b);
            total += w;
            if f.norm() < min_force_n {
                p.iter_mut().for_each(|v| *v += w / dirs.len() as f64);
                continue;
            }
            // Nearest in angle = largest cosine; a force on a bisector goes half to each side.
            let cos: Vec<f64> = dirs.iter().map(|d| f.dot(d)).collect();
            let top = cos.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let tied = cos.iter().filter(|c| top - **c <= 1e-12 * f.norm()).count().max(1);
            for (pk, c) in p.iter_mut().zip(&cos) {
                if top - c <= 1e-12 * f.norm() {
                    *pk += w / tied as f64;
                }
            }
        }
    }
    Some(p.into_iter().map(|v| v / total).collect())
}

/// The force's mean over the horizon and the steps' mean covariance, in the world
/// frame (a prediction in frame C is turned by the robot's heading); `None` without
/// a covariance.
pub fn horizon_mean(pred: &ForcePrediction, pose: &Pose2, world_frame: bool) -> Option<(Vec2, [f64; 3])> {
    let cov = pred.covariance()?;
    let n = pred.force_x.len().min(cov.len());
    if n == 0 {
        return None;
    }
    let mean =
        (0..n).fold(Vec2::zeros(), |m, k| m + Vec2::new(f64::from(pred.force_x[k]), f64::from(pred.force_y[k]))) / n as f64;
    let c = cov.iter().take(n).fold([0.0; 3], |s, c| [s[0] + f64::from(c[0]), s[1] + f64::from(c[1]), s[2] + f64::from(c[2])]);
    let c = c.map(|v| v / n as f64);
    if world_frame {
        return Some((mean, c));
    }
    // R Σ Rᵀ for the rotation by the heading.
    let (s, co) = pose.yaw.sin_cos();
    let [xx, xy, yy] = c;
    let rxx = co * co * xx - 2.0 * s * co * xy + s * s * yy;
    let rxy = s * co * (xx - yy) + (co * co - s * s) * xy;
    let ryy = s * s * xx + 2.0 * s * co * xy + co * co * yy;
    Some((pose.vector_to_world(mean), [rxx, rxy, ryy]))
}

/// How far the most likely option's probability must lead the next for the
/// prediction to have favoured it.
pub const FAVOURITE_MARGIN: f64 = 0.1;

/// The index of the option `p` favours: the most likely, leading the next by at least
/// [`FAVOURITE_MARGIN`]; `None` when the two are about level.
pub fn favourite(p: &[f64]) -> Option<usize> {
    let (best, pb) = p.iter().copied().enumerate().max_by(|a, b| a.1.total_cmp(&b.1))?;
    let next = p.iter().enumerate().filter(|(k, _)| *k != best).map(|(_, v)| *v).fold(0.0, f64::max);
    (pb - next >= FAVOURITE_MARGIN).then_some(best)
}

/// When and how the node asks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AskSettings {
    /// Ask when the most likely route's probability is below `1 − threshold`.
    pub threshold: f64,
    /// Ask only within this distance of a decision point ahead [m].
    pub radius_m: f64,
    /// How long an answer is waited for [s].
    pub deadline_s: f64,
    /// A force under this has no direction [N] (the hint's minimum).
    pub min_force_n: f64,
}

#[derive(Debug, Clone, PartialEq)]
struct Open {
    id: u32,
    asked_at: f64,
    deadline_s: f64,
    /// The option the prediction favoured when asking: the most likely, by at least
    /// [`FAVOURITE_MARGIN`] over the next (none when they were about level).
    likely: Option<Button>,
    answered: bool,
    lapsed: bool,
}

/// The node's requests: at most one per decision point, answers matched by id.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Asker {
    asked: Vec<usize>,
    requests: Vec<Open>,
}

/// The nearest decision point ahead of `pose` (in front of its heading) within
/// `radius_m` of it.
pub fn nearest_ahead(map: &Map, pose: &Pose2, radius_m: f64) -> Option<usize> {
    let here = pose.position();
    let heading = Vec2::new(pose.yaw.cos(), pose.yaw.sin());
    map.spec()
        .decisions
        .iter()
        .enumerate()
        .filter(|(_, dec)| {
            let to = Vec2::from(dec.at) - here;
            to.norm() <= radius_m && to.dot(&heading) > 0.0
        })
        .min_by(|a, b| (Vec2::from(a.1.at) - here).norm().total_cmp(&(Vec2::from(b.1.at) - here).norm()))
        .map(|(d, _)| d)
}

/// A decision point's options that a route button names, with their directions from `from`.
fn options(map: &Map, d: usize, from: Vec2) -> Vec<(Button, Vec2)> {
    let Some(dec) = map.spec().decisions.get(d) else { return Vec::new() };
    dec.options
        .iter()
        .filter_map(|(name, vias)| {
            let button = name.parse::<Button>().ok().filter(|b| matches!(b, Button::Left | Button::Middle | Button::Right))?;
            let first = vias.first()?;
            let dir = (Vec2::from(*first) - from).try_normalize(1e-9)?;
            Some((button, dir))
        })
        .collect()
}

impl Asker {
    /// The request to make now (`header`'s stamp), if any: the nearest decision point ahead within the
    /// radius, not asked about before, whose options' probabilities under `pred` leave
    /// the most likely below `1 − threshold`. A decision point the person has pressed a
    /// route for unasked is settled ([`Asker::settle`]) and not asked about.
    pub fn consider(
        &mut self,
        pose: &Pose2,
        map: &Map,
        pred: &ForcePrediction,
        world_frame: bool,
        s: &AskSettings,
        header: Header,
    ) -> Option<IntentionRequest> {
        let now = header.stamp.to_secs_f64();
        let here = pose.position();
        let d = self.decision_ahead(map, pose, s.radius_m)?;
        let opts = options(map, d, here);
        if opts.len() < 2 {
            return None;
        }
        let (mean, cov) = horizon_mean(pred, pose, world_frame)?;
        let dirs: Vec<Vec2> = opts.iter().map(|o| o.1).collect();
        let p = route_probabilities(mean, cov, &dirs, s.min_force_n)?;
        let p_best = p.iter().copied().fold(0.0, f64::max);
        if p_best >= 1.0 - s.threshold {
            return None;
        }
        self.asked.push(d);
        let id = self.requests.len() as u32 + 1;
        self.requests.push(Open {
            id,
            asked_at: now,
            deadline_s: s.deadline_s,
            likely: favourite(&p).map(|k| opts[k].0),
            answered: false,
            lapsed: false,
        });
        let names: Vec<String> = opts.iter().map(|o| o.0.as_str().to_string()).collect();
        Some(IntentionRequest {
            header,
            id,
            question: format!("Which way: {}?", names.join(" or ")),
            options: names,
            deadline_s: s.deadline_s as f32,
        })
    }

    /// The decision point the robot is nearing: the nearest ahead of `pose` within
    /// `radius_m`, if it has not been asked about or settled yet (one question at a
    /// time, about the next choice: never about one further on).
    fn decision_ahead(&self, map: &Map, pose: &Pose2, radius_m: f64) -> Option<usize> {
        let d = nearest_ahead(map, pose, radius_m)?;
        (!self.asked.contains(&d)).then_some(d)
    }

    /// The person pressed a route button unasked at `pose`: the decision point ahead
    /// within `radius_m` is settled, and is not asked about later (when the press's
    /// validity has run out, the person has still said it).
    pub fn settle(&mut self, map: &Map, pose: &Pose2, radius_m: f64) {
        if let Some(d) = self.decision_ahead(map, pose, radius_m) {
            self.asked.push(d);
        }
    }

    /// A press that names request `id` (`in_reply_to`), pressed at `at` [s]: counted as
    /// answered in time or late, and as unneeded when it chose the option the
    /// prediction favoured ([`favourite`]); a second answer to one request, or an id never asked, as
    /// a stray reply.
    pub fn on_reply(&mut self, id: u32, button: Button, at: f64, c: &mut NodeCounters) {
        let Some(r) = self.requests.iter_mut().find(|r| r.id == id && !r.answered) else {
            c.stray_replies += 1;
            return;
        };
        r.answered = true;
        if at <= r.asked_at + r.deadline_s + 1e-9 {
            c.answered += 1;
        } else {
            c.late_answers += 1;
        }
        if Some(button) == r.likely {
            c.unneeded += 1;
        }
    }

    /// Counts the requests whose deadline passed at `now` without an answer.
    pub fn expire(&mut self, now: f64, c: &mut NodeCounters) {
        for r in self.requests.iter_mut().filter(|r| !r.answered && !r.lapsed && now > r.asked_at + r.deadline_s) {
            r.lapsed = true;
            c.lapsed += 1;
        }
    }
}
