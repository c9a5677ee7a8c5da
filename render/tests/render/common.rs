//! Shared helpers: an independent projected kernel, a seeded RNG, lattices.

use phasma_render::Kernel;

/// F(q) = ∫ W(√(q² + z²), 1) dz by composite Simpson on `Kernel::w` (independent of the tables).
pub fn projected_simpson(k: Kernel, q: f64) -> f64 {
    let r = k.radius();
    if q >= r {
        return 0.0;
    }
    let zmax = (r * r - q * q).sqrt();
    let n = 2000;
    let dz = zmax / n as f64;
    let mut s = 0.0;
    for i in 0..=n {
        let z = i as f64 * dz;
        let c = if i == 0 || i == n {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        s += c * k.w((q * q + z * z).sqrt(), 1.0, 3);
    }
    2.0 * s * dz / 3.0
}

/// F tabulated on a fine grid in q (linear interpolation), for brute-force pixel integrals.
pub struct FTable {
    dq: f64,
    v: Vec<f64>,
}

impl FTable {
    pub fn new(k: Kernel) -> FTable {
        let n = 8000;
        let dq = k.radius() / n as f64;
        let v = (0..=n + 1)
            .map(|i| projected_simpson(k, i as f64 * dq))
            .collect();
        FTable { dq, v }
    }
    pub fn f(&self, q: f64) -> f64 {
        let x = q / self.dq;
        let i = x as usize;
        if i + 1 >= self.v.len() {
            return 0.0;
        }
        let t = x - i as f64;
        self.v[i] * (1.0 - t) + self.v[i + 1] * t
    }
}

/// SplitMix64: a tiny seeded generator for test data.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Random particles in [-1, 1]³ with h in [hmin, hmax].
pub struct Cloud {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
    pub m: Vec<f64>,
    pub h: Vec<f64>,
    pub rho: Vec<f64>,
    pub a: Vec<f64>,
}

pub fn cloud(n: usize, hmin: f64, hmax: f64, seed: u64) -> Cloud {
    let mut r = Rng(seed);
    let mut c = Cloud {
        x: vec![],
        y: vec![],
        z: vec![],
        m: vec![],
        h: vec![],
        rho: vec![],
        a: vec![],
    };
    for _ in 0..n {
        c.x.push(2.0 * r.uniform() - 1.0);
        c.y.push(2.0 * r.uniform() - 1.0);
        c.z.push(2.0 * r.uniform() - 1.0);
        c.m.push(0.5 + r.uniform());
        c.h.push(hmin * (hmax / hmin).powf(r.uniform()));
        c.rho.push(0.5 + r.uniform());
        c.a.push(r.uniform() - 0.3);
    }
    c
}

/// Largest |a − b| over the largest |b|.
pub fn max_rel(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

/// A cubic lattice of n³ particles filling [0, 1]³ at density rho0, with periodic copies in x and
/// y (3 × 3 images) so that the x and y edges are far from the view.
pub fn periodic_cube(n: usize, rho0: f64) -> [Vec<f64>; 5] {
    let d = 1.0 / n as f64;
    let (mut x, mut y, mut z) = (vec![], vec![], vec![]);
    for sx in -1..=1 {
        for sy in -1..=1 {
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        x.push((i as f64 + 0.5) * d + sx as f64);
                        y.push((j as f64 + 0.5) * d + sy as f64);
                        z.push((k as f64 + 0.5) * d);
                    }
                }
            }
        }
    }
    let np = x.len();
    [x, y, z, vec![rho0 * d * d * d; np], vec![1.2 * d; np]]
}
