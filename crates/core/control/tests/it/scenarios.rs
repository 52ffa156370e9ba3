//! The scenario files and the conditions a run is given: the six built-ins parse and
//! validate, a bad file is named, each condition resolves to a robot role and what the
//! controller merges; and a scenario's map as map_server publishes it.

use pia_control::{ButtonSet, Condition, RunCondition, Scenario, occupancy_grid};
use pia_forcemodel::{Map, RobotRole, Vec2};

#[test]
fn builtins_parse_and_validate() {
    let all = Scenario::builtins().unwrap();
    assert_eq!(all.len(), 6);
    assert_eq!(Scenario::load("6").unwrap().name, "exp6");
    assert_eq!(Scenario::load("exp3").unwrap().signs.len(), 2);
    let e = Scenario::load("9").unwrap_err();
    assert!(e.to_string().contains("no scenario"));
}

#[test]
fn exp6_has_at_least_eight_routes() {
    let s = Scenario::load("exp6").unwrap();
    let routes: usize = s.map.decisions.iter().map(|d| d.options.len()).product();
    assert!(routes >= 8, "{routes}");
    assert!(s.map.decisions.len() >= 2);
}

#[test]
fn bad_scenarios_are_named() {
    let mut text = include_str!("../../../../../scenarios/exp3.toml")
        .replace("decision = 0\noption = \"left\"", "decision = 4\noption = \"left\"");
    let e = Scenario::from_toml_str(&text).unwrap_err();
    assert!(e.to_string().contains("signs[0].decision"), "{e}");
    text = include_str!("../../../../../scenarios/exp1.toml").replace("start = [0.8, 2.85, 0.0]", "start = [3.0, 2.85, 0.0]");
    let e = Scenario::from_toml_str(&text).unwrap_err();
    assert!(e.to_string().contains("task.start"), "{e}");
}

#[test]
fn conditions_resolve() {
    let s6 = Scenario::load("6").unwrap();
    let b = RunCondition::resolve(Condition::Buttons, &s6);
    assert_eq!(b.buttons, ButtonSet::Round2);
    assert_eq!(b.node_condition(), Condition::Buttons);
    assert_eq!(RunCondition::resolve(Condition::Both, &s6).node_condition(), Condition::Both);
    let s4 = Scenario::load("4").unwrap();
    let p = RunCondition::resolve(Condition::Paper, &s4);
    assert_eq!((p.buttons, p.label(&s4)), (ButtonSet::Round1, "exp4".to_string()));
    assert_eq!(RunCondition::resolve(Condition::Leader, &s4).robot_role, RobotRole::Leader);
}

/// The published grid, read back as a ROS map, has the walls where the map has them.
#[test]
fn the_occupancy_grid_round_trips_to_the_same_walls() {
    let m = Map::from_toml_str("[map]\nwidth_m = 6.0\nheight_m = 4.0\nwalls = [[3.0, 0.0, 3.0, 3.0]]\n").unwrap();
    let g = occupancy_grid(&m, 0.05, 1.0);
    assert_eq!((g.info.width, g.info.height, g.data.len()), (120, 80, 9600));
    assert_eq!(g.header.frame_id, "map");
    let view = pia_forcemodel::OccupancyView {
        width: 120,
        height: 80,
        resolution: f64::from(g.info.resolution),
        origin: [0.0; 3],
        cells: &g.data,
        occupied_threshold: 65,
    };
    let back = Map::new(pia_forcemodel::MapSpec::from_occupancy(&view).unwrap()).unwrap();
    for p in [Vec2::new(3.0, 1.0), Vec2::new(3.0, 2.9), Vec2::new(0.01, 2.0)] {
        assert_eq!(back.distance_to_solid(&p), 0.0, "{p}");
    }
    for p in [Vec2::new(1.5, 1.0), Vec2::new(3.0, 3.5), Vec2::new(4.5, 2.0)] {
        assert!((back.distance_to_solid(&p) - m.distance_to_solid(&p)).abs() < 0.1, "{p}");
    }
}
