//! A Plummer sphere as sample data for the examples and benchmarks: scale radius 1, mass 1,
//! truncated at r < 5, N equal-mass particles from a fixed seed, h = 1.2 (m/ρ)^(1/3) from the
//! analytic density (no neighbour search needed).

/// (x, y, z, h, mass per particle) of `n` particles.
pub fn plummer(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, f64) {
    let mut seed = 12345u64;
    let mut uni = || {
        seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut x, mut y, mut z, mut h) = (vec![], vec![], vec![], vec![]);
    let m = 1.0 / n as f64;
    while x.len() < n {
        let r = 1.0 / (uni().max(1e-300).powf(-2.0 / 3.0) - 1.0).sqrt();
        if r >= 5.0 {
            continue;
        }
        let c = 2.0 * uni() - 1.0;
        let ph = 2.0 * std::f64::consts::PI * uni();
        let s = (1.0 - c * c).sqrt();
        x.push(r * s * ph.cos());
        y.push(r * s * ph.sin());
        z.push(r * c);
        let rho = 3.0 / (4.0 * std::f64::consts::PI) * (1.0 + r * r).powf(-2.5);
        h.push(1.2 * (m / rho).cbrt());
    }
    (x, y, z, h, m)
}
