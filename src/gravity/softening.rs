//! Gravity softened with the SPH kernel itself (Price & Monaghan 2007): each particle's mass is
//! spread as its kernel W(r, h), so particle b pulls a with G m_b m(q)/r², m(q) the share of the
//! kernel's mass inside q = r/h, and contributes −G m_b ψ(q)/h to its potential; beyond the
//! support both are Newtonian (m = 1, ψ = 1/q). The grad-h term needs ∂φ/∂h, which is
//! (ψ − m/q)/h² per unit G m_b.
//!
//! m and ψ are tabulated once per run from the kernel's own shape: the integrals
//! m(q) = 4π σ ∫₀^q f s² ds and ψ(q) = m(q)/q + 4π σ ∫_q^R f s ds are summed cell by cell with
//! eight-point Gauss–Legendre quadrature, exact for the kernels' polynomial pieces (the grid
//! puts a node on every break), and read back by cubic Hermite interpolation with the exact
//! slopes m' = 4π σ f q² and ψ' = −m/q² (errors below 1e-10).

use phasma_render::KernelShape;
use std::f64::consts::PI;

/// Table cells per unit of q (a power of two, so that every integer q is a node).
const CELLS_PER_UNIT: usize = 256;

/// m(q) and ψ(q) of one kernel in 3D, with their slopes, at q_k = k/CELLS_PER_UNIT.
#[derive(Clone, Debug)]
pub struct Softening {
    radius: f64,
    /// [m, m', ψ, ψ'] at each node, k = 0..=cells.
    table: Vec<[f64; 4]>,
}

/// Eight-point Gauss–Legendre nodes and weights on [−1, 1].
const GAUSS_X: [f64; 4] = [
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
const GAUSS_W: [f64; 4] = [
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

/// ∫_a^b g, exact for polynomials of degree ≤ 15.
fn gauss(g: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
    let mut sum = 0.0;
    for (x, w) in GAUSS_X.iter().zip(GAUSS_W) {
        sum += w * (g(mid - half * x) + g(mid + half * x));
    }
    sum * half
}

impl Softening {
    /// The table of kernel `K`.
    pub fn of<K: KernelShape>() -> Softening {
        let radius = K::RADIUS;
        let cells = (radius * CELLS_PER_UNIT as f64).round() as usize;
        let dq = 1.0 / CELLS_PER_UNIT as f64;
        let c = 4.0 * PI * K::NORM[2];
        // Cumulative ∫₀^q f s² and ∫₀^q f s at each node.
        let (mut inner2, mut inner1) = (vec![0.0; cells + 1], vec![0.0; cells + 1]);
        for k in 0..cells {
            let (a, b) = (k as f64 * dq, (k + 1) as f64 * dq);
            inner2[k + 1] = inner2[k] + gauss(|s| K::f(s) * s * s, a, b);
            inner1[k + 1] = inner1[k] + gauss(|s| K::f(s) * s, a, b);
        }
        let total1 = inner1[cells];
        let table = (0..=cells)
            .map(|k| {
                let q = k as f64 * dq;
                let m = c * inner2[k];
                let outer = c * (total1 - inner1[k]);
                let (psi, dpsi) = if k == 0 {
                    (outer, 0.0)
                } else {
                    (m / q + outer, -m / (q * q))
                };
                [m, c * K::f(q) * q * q, psi, dpsi]
            })
            .collect();
        Softening { radius, table }
    }

    /// The kernel's support R (in units of h).
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// (m(q), ψ(q)): the share of the mass inside q and the potential's shape, Newtonian
    /// (1, 1/q) beyond the support.
    #[inline(always)]
    pub fn mass_and_potential(&self, q: f64) -> (f64, f64) {
        if q >= self.radius {
            return (1.0, 1.0 / q);
        }
        let x = q * CELLS_PER_UNIT as f64;
        let k = (x as usize).min(self.table.len() - 2);
        let t = x - k as f64;
        let (a, b) = (&self.table[k], &self.table[k + 1]);
        let dq = 1.0 / CELLS_PER_UNIT as f64;
        let (t2, t3) = (t * t, t * t * t);
        let (h00, h10, h01, h11) = (
            2.0 * t3 - 3.0 * t2 + 1.0,
            t3 - 2.0 * t2 + t,
            3.0 * t2 - 2.0 * t3,
            t3 - t2,
        );
        (
            h00 * a[0] + h10 * dq * a[1] + h01 * b[0] + h11 * dq * b[1],
            h00 * a[2] + h10 * dq * a[3] + h01 * b[2] + h11 * dq * b[3],
        )
    }

    /// ψ(q) − m(q)/q: h² ∂φ/∂h per unit G m_b (zero beyond the support, ψ(0) at q = 0).
    #[inline(always)]
    pub fn dphi_dh(&self, q: f64) -> f64 {
        if q >= self.radius {
            return 0.0;
        }
        let (m, psi) = self.mass_and_potential(q);
        if q > 0.0 { psi - m / q } else { psi }
    }
}
