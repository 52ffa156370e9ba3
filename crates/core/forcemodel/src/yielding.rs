//! Yielding the route to a lasting push (`partnership.yield_route_after_s`): a person
//! who opposes the robot's route for seconds on end, near a decision point, is telling
//! it the other way. The robot then takes the decision's option the person's force
//! points to, as a route button would, instead of a tug of war that lasts until the
//! person wins by force or gives up. Force-negotiated role exchange beats equal
//! control (Kucukyilmaz et al., IEEE ToH 6(1), 2013). The paper has none: its robot
//! gives in only when the push outweighs the goal's pull.

use crate::geometry::Vec2;
use crate::human::Role;
use crate::map::Map;

/// The route yielded to, and how long the person has opposed the one followed.
#[derive(Debug, Clone, Default)]
pub(crate) struct RouteYield {
    opposed_since: Option<f64>,
    /// The option's name and its via points not yet passed.
    route: Option<(String, Vec<Vec2>)>,
    /// Routes yielded so far.
    pub(crate) yields: u64,
}

/// What a tick tells the yield: the role read, the force read, where the plan heads.
pub(crate) struct Opposition<'a> {
    pub time_s: f64,
    pub role: Role,
    /// The human's force as read (world frame) [N].
    pub force: Vec2,
    pub position: Vec2,
    /// The plan's next waypoint: the option it heads for is the one followed.
    pub waypoint: Option<Vec2>,
    /// A route the person chose with a button is in force: theirs wins, nothing to yield.
    pub explicit_route: bool,
    pub map: &'a Map,
}

impl RouteYield {
    /// The yielded route's via points still ahead: those within `reached_m` of
    /// `position` are passed, and so are those farther from the goal than the robot is
    /// (the pair went on another way); once none is left, the yield is over.
    pub(crate) fn vias(&mut self, position: &Vec2, goal: &Vec2, reached_m: f64) -> &[Vec2] {
        if let Some((_, vias)) = &mut self.route {
            let to_goal = (goal - position).norm();
            vias.retain(|v| (v - position).norm() >= reached_m && (goal - v).norm() <= to_goal);
            if vias.is_empty() {
                self.route = None;
            }
        }
        self.route.as_ref().map_or(&[], |(_, v)| v.as_slice())
    }

    /// The name of the option yielded to, while it lasts.
    pub(crate) fn route_name(&self) -> Option<&str> {
        self.route.as_ref().map(|(n, _)| n.as_str())
    }

    /// Forgets the yielded route (a button's route replaces it).
    pub(crate) fn clear(&mut self) {
        self.route = None;
        self.opposed_since = None;
    }

    /// Takes this tick's opposition into account: once the person has been adversarial
    /// for `after_s` within `radius_m` of a decision point, and the robot is still
    /// nearer the decision point than the first via of the option its plan heads for,
    /// it takes, of the decision's other options, the one whose first via point lies
    /// most in the direction of the person's force.
    pub(crate) fn observe(&mut self, o: &Opposition<'_>, after_s: f64, radius_m: f64) {
        if o.role != Role::Adversarial || o.explicit_route || after_s <= 0.0 {
            self.opposed_since = None;
            return;
        }
        let since = *self.opposed_since.get_or_insert(o.time_s);
        if o.time_s - since < after_s {
            return;
        }
        let pos = o.position;
        let dist = |at: &[f64; 2]| (Vec2::from(*at) - pos).norm();
        let Some(decision) =
            o.map.spec().decisions.iter().filter(|d| dist(&d.at) <= radius_m).min_by(|a, b| dist(&a.at).total_cmp(&dist(&b.at)))
        else {
            return;
        };
        let toward = |vias: &[[f64; 2]]| vias.first().and_then(|v| (Vec2::from(*v) - pos).try_normalize(1e-9));
        let best_along = |dir: Vec2, skip: Option<&str>| {
            decision
                .options
                .iter()
                .filter(|(name, _)| Some(name.as_str()) != skip)
                .filter_map(|(name, vias)| toward(vias).map(|u| (name, vias, u.dot(&dir))))
                .max_by(|a, b| a.2.total_cmp(&b.2))
        };
        let followed = o.waypoint.and_then(|w| (w - pos).try_normalize(1e-9)).and_then(|h| best_along(h, None));
        // Only before the pair is on its way: nearer the decision point than the followed
        // option's first via (past it, the other way is back round).
        if let Some((_, vias, _)) = followed
            && vias.first().is_some_and(|v| dist(v) < dist(&decision.at))
        {
            self.opposed_since = None;
            return;
        }
        let followed = followed.map(|(name, _, _)| name.as_str());
        let Some(push) = o.force.try_normalize(1e-9) else {
            return;
        };
        if let Some((name, vias, _)) = best_along(push, followed) {
            self.route = Some((name.clone(), vias.iter().map(|v| Vec2::from(*v)).collect()));
            self.yields += 1;
        }
        self.opposed_since = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exp3() -> Map {
        Map::from_toml_str(
            "[map]\nwidth_m = 7.8\nheight_m = 5.7\nboxes = [[2.6, 2.1, 5.2, 3.6]]\n\
             [[map.decisions]]\nat = [1.8, 2.85]\noptions = { left = [[3.9, 4.6]], right = [[3.9, 1.1]] }\n",
        )
        .unwrap()
    }

    fn tick<'a>(map: &'a Map, t: f64, role: Role, force: Vec2, position: Vec2) -> Opposition<'a> {
        Opposition { time_s: t, role, force, position, waypoint: Some(Vec2::new(3.0, 4.2)), explicit_route: false, map }
    }

    #[test]
    fn a_lasting_push_back_on_the_left_route_yields_the_right_one() {
        let map = exp3();
        let mut y = RouteYield::default();
        let pos = Vec2::new(2.4, 3.6);
        // Pushed back for 2.9 s: not yet.
        for k in 0..30 {
            y.observe(&tick(&map, f64::from(k) * 0.1, Role::Adversarial, Vec2::new(-8.0, -1.0), pos), 3.0, 3.0);
        }
        assert_eq!(y.route_name(), None);
        y.observe(&tick(&map, 3.0, Role::Adversarial, Vec2::new(-8.0, -1.0), pos), 3.0, 3.0);
        assert_eq!(y.route_name(), Some("right"));
        assert_eq!(y.yields, 1);
        let goal = Vec2::new(7.0, 2.85);
        assert_eq!(y.vias(&pos, &goal, 0.6), &[Vec2::new(3.9, 1.1)]);
        // Reached: the yield is over.
        assert!(y.vias(&Vec2::new(3.8, 1.2), &goal, 0.6).is_empty());
        assert_eq!(y.route_name(), None);
        // Or the pair went on the other way, past the via's distance from the goal.
        let mut y = RouteYield::default();
        for k in 0..=30 {
            y.observe(&tick(&map, f64::from(k) * 0.1, Role::Adversarial, Vec2::new(-8.0, -1.0), pos), 3.0, 3.0);
        }
        assert_eq!(y.vias(&Vec2::new(3.0, 1.9), &goal, 0.6).len(), 1);
        assert!(y.vias(&Vec2::new(4.6, 4.3), &goal, 0.6).is_empty(), "on the top route, nearer the goal than the via");
    }

    #[test]
    fn no_yield_to_a_short_push_a_button_far_from_a_decision_or_without_a_force() {
        let map = exp3();
        let pos = Vec2::new(2.4, 3.6);
        let push = Vec2::new(-8.0, -1.0);
        // Interrupted by a collaborative tick: the count starts again.
        let mut y = RouteYield::default();
        for k in 0..60 {
            let role = if k == 25 { Role::Collaborative } else { Role::Adversarial };
            y.observe(&tick(&map, f64::from(k) * 0.05, role, push, pos), 3.0, 3.0);
        }
        assert_eq!(y.route_name(), None);
        // A button's route is in force.
        let mut y = RouteYield::default();
        for k in 0..50 {
            y.observe(
                &Opposition { explicit_route: true, ..tick(&map, f64::from(k) * 0.1, Role::Adversarial, push, pos) },
                3.0,
                3.0,
            );
        }
        assert_eq!(y.route_name(), None);
        // Far from the decision point, on the way along the left route (nearer its via
        // than the decision point), no force to read, or yielding off.
        for (p, f, after) in
            [(Vec2::new(6.5, 2.85), push, 3.0), (Vec2::new(3.2, 4.3), push, 3.0), (pos, Vec2::zeros(), 3.0), (pos, push, 0.0)]
        {
            let mut y = RouteYield::default();
            for k in 0..50 {
                // The plan heads on along the left route.
                let o = Opposition {
                    waypoint: Some(p + Vec2::new(0.5, 0.2)),
                    ..tick(&map, f64::from(k) * 0.1, Role::Adversarial, f, p)
                };
                y.observe(&o, after, 3.0);
            }
            assert_eq!(y.route_name(), None, "{p:?} {f:?} {after}");
        }
    }

    #[test]
    fn of_three_options_the_push_picks_the_one_it_points_to() {
        let map = Map::from_toml_str(
            "[map]\nwidth_m = 7.8\nheight_m = 5.7\n\
             [[map.decisions]]\nat = [1.6, 2.85]\noptions = { left = [[2.6, 4.85]], middle = [[2.6, 2.85]], right = [[2.6, 0.85]] }\n",
        )
        .unwrap();
        let pos = Vec2::new(1.7, 2.85);
        for (push, want) in [(Vec2::new(-2.0, 6.0), "left"), (Vec2::new(-2.0, -6.0), "right")] {
            let mut y = RouteYield::default();
            for k in 0..=30 {
                let o = Opposition {
                    waypoint: Some(Vec2::new(2.3, 2.85)),
                    ..tick(&map, f64::from(k) * 0.1, Role::Adversarial, push, pos)
                };
                y.observe(&o, 3.0, 3.0);
            }
            assert_eq!(y.route_name(), Some(want), "{push:?}");
        }
    }
}
