use super::*;

fn view(cells: &[i8], width: usize, origin: [f64; 3]) -> OccupancyView<'_> {
    OccupancyView { width, height: cells.len() / width, resolution: 0.5, origin, cells, occupied_threshold: 65 }
}

#[test]
fn occupied_and_unknown_cells_become_merged_boxes_in_the_grids_frame() {
    // 4 × 3, row 0 at the bottom: a 2-cell wall in rows 0 and 1 (one box), an unknown cell, free cells at 0 and 64.
    #[rustfmt::skip]
        let cells = [
            0, 100, 100, 0,
            0, 100, 100, 64,
            -1, 0,   0,  0,
        ];
    let spec = MapSpec::from_occupancy(&view(&cells, 4, [-1.0, 2.0, 0.0])).unwrap();
    assert_eq!((spec.width_m, spec.height_m, spec.origin), (2.0, 1.5, [-1.0, 2.0]));
    assert_eq!(spec.boxes, vec![[-0.5, 2.0, 0.5, 3.0], [-1.0, 3.0, -0.5, 3.5]]);
    let map = Map::new(spec).unwrap();
    // Inside the wall, at the unknown cell, and in free space, in world coordinates.
    assert_eq!(map.distance_to_solid(&Vec2::new(0.0, 2.5)), 0.0);
    assert_eq!(map.distance_to_solid(&Vec2::new(-0.75, 3.25)), 0.0);
    assert!((map.distance_to_solid(&Vec2::new(0.75, 2.25)) - 0.25).abs() < 1e-9);
}

#[test]
fn a_grid_that_does_not_add_up_is_refused() {
    let cells = [0i8; 6];
    for (v, what) in [
        (OccupancyView { width: 4, ..view(&cells, 3, [0.0; 3]) }, "size"),
        (OccupancyView { resolution: 0.0, ..view(&cells, 3, [0.0; 3]) }, "resolution"),
        (OccupancyView { resolution: f64::NAN, ..view(&cells, 3, [0.0; 3]) }, "NaN resolution"),
        (view(&cells, 3, [f64::INFINITY, 0.0, 0.0]), "origin"),
        (view(&cells, 3, [0.0, 0.0, 0.3]), "rotated"),
        (OccupancyView { width: 0, height: 0, cells: &[], ..view(&cells, 3, [0.0; 3]) }, "empty"),
    ] {
        assert!(matches!(MapSpec::from_occupancy(&v), Err(MapError::Invalid(_))), "{what}");
    }
    // A checkerboard is as many boxes as cells: past the limit it is refused, not built.
    let n = 200;
    let board: Vec<i8> = (0..n * n).map(|k| if (k / n + k % n) % 2 == 0 { 100 } else { 0 }).collect();
    let e = MapSpec::from_occupancy(&view(&board, n, [0.0; 3])).unwrap_err();
    assert!(e.to_string().contains("coarsen"), "{e}");
}
#[test]
fn outline_points_near_a_point_lie_on_the_walls_within_reach() {
    let m = Map::from_toml_str(
        "[map]\nwidth_m = 4.0\nheight_m = 4.0\nboundary_walls = false\nwall_thickness_m = 0.0\nwalls = [[1.0, 0.0, 1.0, 4.0]]\n",
    )
    .unwrap();
    let c = Vec2::new(1.5, 2.0);
    let mut pts = Vec::new();
    m.outline_points_near(&c, 1.0, 0.05, &mut pts);
    // The wall's part within 1 m of the centre: x = 1, y in 2 ± √0.75, every 5 cm or closer.
    assert!(!pts.is_empty());
    assert!(pts.iter().all(|p| (p - c).norm() <= 1.0 + 1e-9), "{pts:?}");
    assert!(pts.iter().all(|p| m.distance_to_solid(p) < 1e-9), "{pts:?}");
    let mut ys: Vec<f64> = pts.iter().map(|p| p.y).collect();
    ys.sort_by(f64::total_cmp);
    let half = 0.75f64.sqrt();
    assert!((ys[0] - (2.0 - half)).abs() < 1e-6 && (ys[ys.len() - 1] - (2.0 + half)).abs() < 1e-6, "{ys:?}");
    assert!(ys.windows(2).all(|w| w[1] - w[0] <= 0.05 + 1e-9));
    // Out of reach, or a bad radius or spacing: nothing.
    let mut none = Vec::new();
    m.outline_points_near(&Vec2::new(3.5, 2.0), 1.0, 0.05, &mut none);
    m.outline_points_near(&c, f64::NAN, 0.05, &mut none);
    m.outline_points_near(&c, 1.0, 0.0, &mut none);
    assert!(none.is_empty(), "{none:?}");
}
