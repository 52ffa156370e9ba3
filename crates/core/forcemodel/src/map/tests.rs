use super::*;

fn stage() -> Map {
    Map::from_toml_str(
            "[map]\nwidth_m = 4.0\nheight_m = 3.0\nwall_thickness_m = 0.2\nwalls = [[2.0, 0.0, 2.0, 2.0]]\n[map.routes]\nleft = [[2.0, 2.5]]\n",
        )
        .unwrap()
}

#[test]
fn raycast_hits_wall_surface() {
    let m = stage();
    // from (1, 1) towards +x: the wall at x = 2 has its surface at 2 − 0.1 = 1.9
    let r = m.raycast(&Vec2::new(1.0, 1.0), 0.0, 10.0).unwrap();
    assert!((r - 0.9).abs() < 1e-9, "{r}");
    // towards −x: the boundary wall at x = 0, surface at 0.1 → 0.9
    let r = m.raycast(&Vec2::new(1.0, 1.0), std::f64::consts::PI, 10.0).unwrap();
    assert!((r - 0.9).abs() < 1e-9, "{r}");
    // out of range
    assert!(m.raycast(&Vec2::new(1.0, 1.0), 0.0, 0.5).is_none());
}

#[test]
fn distance_and_routes() {
    let m = stage();
    assert!((m.distance_to_solid(&Vec2::new(1.0, 1.0)) - 0.9).abs() < 1e-9);
    assert_eq!(m.distance_to_solid(&Vec2::new(2.0, 1.0)), 0.0);
    assert_eq!(m.route("left").unwrap(), vec![Vec2::new(2.0, 2.5)]);
    assert!(m.route("right").is_none());
}

#[test]
fn route_at_picks_the_nearest_decision() {
    let m = Map::from_toml_str(
        "[map]\nwidth_m = 8.0\nheight_m = 4.0\n\
             [[map.decisions]]\nat = [2.0, 2.0]\noptions = { left = [[2.0, 3.0]], right = [[2.0, 1.0]] }\n\
             [[map.decisions]]\nat = [6.0, 2.0]\noptions = { left = [[6.0, 3.5]], middle = [[6.0, 2.0]] }\n",
    )
    .unwrap();
    assert_eq!(m.route_at("left", &Vec2::new(1.0, 2.0)).unwrap(), vec![Vec2::new(2.0, 3.0)]);
    assert_eq!(m.route_at("left", &Vec2::new(5.0, 2.0)).unwrap(), vec![Vec2::new(6.0, 3.5)]);
    // only the second offers `middle`
    assert_eq!(m.route_at("middle", &Vec2::new(1.0, 2.0)).unwrap(), vec![Vec2::new(6.0, 2.0)]);
    assert!(m.route_at("north", &Vec2::new(1.0, 2.0)).is_none());
}

#[test]
fn invalid_maps_are_named() {
    let e = Map::from_toml_str("[map]\nwidth_m = -1.0\nheight_m = 3.0\n").unwrap_err();
    assert!(e.to_string().contains("width_m"), "{e}");
    let e = Map::from_toml_str("[map]\nwidth_m = 1.0\nheight_m = 3.0\nboxes = [[1.0, 1.0, 0.5, 2.0]]\n").unwrap_err();
    assert!(e.to_string().contains("boxes[0]"), "{e}");
    let e = Map::from_toml_str("[map]\nwidth_m = 1.0\n").unwrap_err();
    assert!(e.to_string().contains("height_m"), "{e}");
}
