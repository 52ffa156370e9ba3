//! Explicit intentions (eq. 12): each button command becomes a timed change of the
//! environment — a raised `w_H`, a virtual obstacle, a change of the pair's
//! configuration, or a route restriction — valid for a limited time.

use serde::{Deserialize, Serialize};

use crate::geometry::Vec2;
use crate::params::IntentionParams;
use crate::planner::Disk;

/// The buttons on the handle (Sec. 5.2: round 1; Sec. 5.3: round 2): the wire's own
/// enum (`pia_msgs/ButtonCommand`), so a code, a name and a button are mapped once.
/// `TakeControl` ("I take control": the human leads, `w_H` raised), `NotThisPath`
/// ("don't continue along this path": a virtual obstacle on the current path),
/// `ChangeConfiguration` (the human walks behind the robot through narrow corridors),
/// and round 2's `Left`, `Middle`, `Right` (take that route).
pub use pia_msgs::{Button, Configuration};

/// A press of a button, as the controller receives it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ButtonPress {
    /// Which button.
    pub button: Button,
    /// Validity [s]; `None` uses the configured default.
    pub validity_s: Option<f64>,
}

/// What an explicit intention changes in the environment.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Effect {
    /// `w_H` raised; the human is the leader.
    TakeControl,
    /// A virtual obstacle: repels and blocks the planner.
    VirtualObstacle {
        /// The disk.
        disk: Disk,
    },
    /// The pair's configuration changed.
    Configuration {
        /// The new configuration.
        configuration: Configuration,
    },
    /// The planner is restricted to a named route (its remaining via points).
    Route {
        /// The route's name.
        name: String,
        /// Via points not yet passed.
        vias: Vec<Vec2>,
    },
}

/// An explicit intention in force.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActiveIntention {
    /// The button that created it.
    pub button: Button,
    /// When it was pressed [s].
    pub since_s: f64,
    /// When it expires [s].
    pub until_s: f64,
    /// Its effect.
    pub effect: Effect,
}

/// A press that had no effect, and why (reported, never dropped silently).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RejectedPress {
    /// The button.
    pub button: Button,
    /// Why it was not applied.
    pub reason: String,
}

/// The set of explicit intentions in force.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Intentions {
    active: Vec<ActiveIntention>,
}

/// What the environment needs to know to turn a press into an effect.
#[derive(Clone, Copy)]
pub struct PressContext<'a> {
    /// Current time [s].
    pub time_s: f64,
    /// A point ahead on the current path (for "not this path"), if there is one.
    pub point_ahead: Option<Vec2>,
    /// Looks a route up by name in the map.
    pub route: &'a dyn Fn(&str) -> Option<Vec<Vec2>>,
}

impl Intentions {
    /// The intentions in force, oldest first.
    pub fn active(&self) -> &[ActiveIntention] {
        &self.active
    }

    /// Drops the intentions that expired at `time_s`, and routes whose vias are all passed.
    pub fn expire(&mut self, time_s: f64) {
        self.active.retain(|a| a.until_s > time_s && !matches!(&a.effect, Effect::Route { vias, .. } if vias.is_empty()));
    }

    /// Applies one press; returns why not if it had no effect.
    pub fn press(&mut self, press: &ButtonPress, ctx: &PressContext<'_>, p: &IntentionParams) -> Result<(), RejectedPress> {
        let reject = |reason: &str| Err(RejectedPress { button: press.button, reason: reason.to_string() });
        let default = match press.button {
            Button::TakeControl => p.take_control_s,
            Button::NotThisPath => p.not_this_path_s,
            Button::ChangeConfiguration => p.change_configuration_s,
            Button::Left | Button::Middle | Button::Right => p.route_s,
        };
        let validity = match press.validity_s {
            Some(v) if v.is_finite() && v > 0.0 => v,
            Some(_) => return reject("validity must be positive and finite"),
            None => default,
        };
        let t = ctx.time_s;
        let effect = match press.button {
            Button::TakeControl => {
                self.active.retain(|a| a.effect != Effect::TakeControl);
                Effect::TakeControl
            }
            Button::NotThisPath => match ctx.point_ahead {
                Some(c) => Effect::VirtualObstacle { disk: Disk { center: c, radius: p.virtual_obstacle_radius_m } },
                None => return reject("no current path to block"),
            },
            Button::ChangeConfiguration => {
                let before = self.active.len();
                self.active.retain(|a| !matches!(a.effect, Effect::Configuration { .. }));
                if self.active.len() != before {
                    // A second press ends the change: back to side by side.
                    return Ok(());
                }
                Effect::Configuration { configuration: Configuration::HumanBehind }
            }
            Button::Left | Button::Middle | Button::Right => {
                let name = press.button.as_str();
                let Some(vias) = (ctx.route)(name) else {
                    return reject("the map defines no such route");
                };
                self.active.retain(|a| !matches!(a.effect, Effect::Route { .. }));
                Effect::Route { name: name.to_string(), vias }
            }
        };
        self.active.push(ActiveIntention { button: press.button, since_s: t, until_s: t + validity, effect });
        Ok(())
    }

    /// True while the human has taken control.
    pub fn take_control(&self) -> bool {
        self.active.iter().any(|a| a.effect == Effect::TakeControl)
    }

    /// The pair's configuration now.
    pub fn configuration(&self) -> Configuration {
        self.active
            .iter()
            .rev()
            .find_map(|a| match a.effect {
                Effect::Configuration { configuration } => Some(configuration),
                _ => None,
            })
            .unwrap_or_default()
    }

    /// The virtual obstacles in force.
    pub fn virtual_obstacles(&self, out: &mut Vec<Disk>) {
        out.clear();
        out.extend(self.active.iter().filter_map(|a| match a.effect {
            Effect::VirtualObstacle { disk } => Some(disk),
            _ => None,
        }));
    }

    /// The remaining via points of the route in force, after dropping those within
    /// `reached_m` of `position` (passed).
    pub fn route_vias(&mut self, position: &Vec2, reached_m: f64) -> &[Vec2] {
        for a in self.active.iter_mut() {
            if let Effect::Route { vias, .. } = &mut a.effect {
                while vias.first().is_some_and(|v| (v - position).norm() < reached_m) {
                    vias.remove(0);
                }
                return vias;
            }
        }
        &[]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctx(t: f64) -> PressContext<'static> {
        PressContext {
            time_s: t,
            point_ahead: Some(Vec2::new(2.0, 0.0)),
            route: &|n: &str| (n == "left").then(|| vec![Vec2::new(1.0, 3.0), Vec2::new(4.0, 3.0)]),
        }
    }

    fn press(b: Button) -> ButtonPress {
        ButtonPress { button: b, validity_s: None }
    }

    #[test]
    fn names_parse_and_print() {
        for b in Button::ALL {
            assert_eq!(b.as_str().parse::<Button>().unwrap(), b);
        }
        let e = "jump".parse::<Button>().unwrap_err();
        assert!(e.to_string().contains("jump") && e.to_string().contains("take_control"));
    }

    #[test]
    fn each_intention_has_its_validity() {
        let p = IntentionParams::default();
        let mut i = Intentions::default();
        i.press(&press(Button::TakeControl), &ctx(0.0), &p).unwrap();
        i.press(&press(Button::NotThisPath), &ctx(0.0), &p).unwrap();
        assert!(i.take_control());
        let mut d = Vec::new();
        i.virtual_obstacles(&mut d);
        assert_eq!(d, vec![Disk { center: Vec2::new(2.0, 0.0), radius: 0.5 }]);
        i.expire(4.9);
        assert!(i.take_control());
        i.expire(5.0); // take control lasts 5 s
        assert!(!i.take_control());
        i.virtual_obstacles(&mut d);
        assert_eq!(d.len(), 1);
        i.expire(30.0); // not-this-path lasts 30 s
        i.virtual_obstacles(&mut d);
        assert!(d.is_empty());
    }

    #[test]
    fn configuration_toggles_and_routes_consume_vias() {
        let p = IntentionParams::default();
        let mut i = Intentions::default();
        i.press(&press(Button::ChangeConfiguration), &ctx(0.0), &p).unwrap();
        assert_eq!(i.configuration(), Configuration::HumanBehind);
        i.press(&press(Button::ChangeConfiguration), &ctx(1.0), &p).unwrap();
        assert_eq!(i.configuration(), Configuration::SideBySide);

        i.press(&press(Button::Left), &ctx(0.0), &p).unwrap();
        assert_eq!(i.route_vias(&Vec2::new(0.0, 0.0), 0.6).len(), 2);
        assert_eq!(i.route_vias(&Vec2::new(1.1, 3.0), 0.6), &[Vec2::new(4.0, 3.0)]);
        assert_eq!(i.route_vias(&Vec2::new(4.0, 3.2), 0.6).len(), 0);
        i.expire(1.0);
        assert!(i.active().is_empty(), "a route whose vias are passed is done");
        let r = i.press(&press(Button::Right), &ctx(0.0), &p).unwrap_err();
        assert!(r.reason.contains("no such route"));
        let r = i.press(&ButtonPress { button: Button::TakeControl, validity_s: Some(f64::NAN) }, &ctx(0.0), &p).unwrap_err();
        assert!(r.reason.contains("validity"));
    }
}
