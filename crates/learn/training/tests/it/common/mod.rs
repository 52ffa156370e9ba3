//! Helpers shared by the training tests.

/// A standard normal draw for window `w`, value `j`: deterministic (splitmix64
/// hashed, Box–Muller), the same in every test that asks.
pub fn normal(w: usize, j: usize) -> f64 {
    let h = |x: u64| {
        let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let (u1, u2) = (h((w * 64 + j) as u64 * 2).max(1e-12), h((w * 64 + j) as u64 * 2 + 1));
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
