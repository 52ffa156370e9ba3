use super::*;

/// A tiny deterministic generator (the crate has no `rand`).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Every ray of a fan reads what a ray cast on its own reads, bit for bit: the
/// segments a fan skips for a ray cannot meet it. Random walls and boxes (thick,
/// thin, tiny), random poses (inside solids and on their lines too), fans of every
/// width up to more than a full turn, from several starting angles.
#[test]
fn a_fan_reads_what_each_ray_reads_alone() {
    let mut g = Lcg(7);
    let mut checked = 0usize;
    for case in 0..60 {
        let mut walls = Vec::new();
        let mut boxes = Vec::new();
        for _ in 0..(3 + case % 9) {
            let (x, y) = (g.next() * 10.0, g.next() * 8.0);
            let (dx, dy) = ((g.next() - 0.5) * 6.0, (g.next() - 0.5) * 6.0);
            // some walls axis-aligned, as a map's are
            let (dx, dy) = if case % 3 == 0 { (dx, 0.0) } else { (dx, dy) };
            walls.push(format!("[{x}, {y}, {}, {}]", x + dx, y + dy));
            let (w, h) = (g.next() * 0.6 + 1e-3, g.next() * 0.6 + 1e-3);
            boxes.push(format!("[{x}, {y}, {}, {}]", x + w, y + h));
        }
        let toml = format!(
            "[map]\nwidth_m = 10.0\nheight_m = 8.0\nwall_thickness_m = {}\nwalls = [{}]\nboxes = [{}]\n",
            if case % 4 == 0 { 0.0 } else { 0.15 },
            walls.join(", "),
            boxes.join(", ")
        );
        let map = Map::from_toml_str(&toml).unwrap();
        for k in 0..6 {
            // On a wall's line now and then: the edge-on case.
            let (x, y) = if k == 0 { (5.0, 0.0) } else { (g.next() * 10.0, g.next() * 8.0) };
            let pose = Pose2::new(x, y, (g.next() - 0.5) * 20.0);
            let beams = [1, 2, 37, 666, 400][k % 5];
            let width = [0.3, 190f64.to_radians(), std::f64::consts::PI, 6.0, 7.0][(case + k) % 5];
            let inc = if beams > 1 { width / (beams - 1) as f64 } else { 0.01 };
            let amin = (g.next() - 0.5) * 8.0;
            let range = [25.0, 2.0, 0.5][k % 3];
            let mut fan = Vec::new();
            map.cast_fan(&pose, amin, inc, beams, range, &mut fan);
            assert_eq!(fan.len(), beams);
            for (i, (dir, r)) in fan.iter().enumerate() {
                let a = pose.yaw + amin + inc * i as f64;
                assert_eq!(*dir, Vec2::new(a.cos(), a.sin()));
                let alone = map.raycast(&pose.position(), a, range).unwrap_or(f64::INFINITY);
                assert_eq!(r.to_bits(), alone.to_bits(), "case {case} pose {k} ray {i}: {r} vs {alone}");
                checked += usize::from(r.is_finite());
            }
        }
    }
    // Most rays hit something: the comparison is not of misses only.
    assert!(checked > 20_000, "{checked}");
}
