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
//!
//! For vector lanes the same cubics are also kept cell by cell as powers of t (the place in
//! the cell), with a third cubic for the kernel's slope f'(q) of the grad-h term, through its
//! values at t = 0, 1/3, 2/3 and 1 (exact where f' is a polynomial of degree ≤ 3 in the cell,
//! as for the cubic and quartic splines; within 1e-9 of the largest |f'| for the others).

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
    /// Per cell, the coefficients of t⁰..t³ of m, ψ and f' (see [`Softening::cubics`]).
    cubics: Vec<[f64; CUBIC_ROW]>,
}

/// The coefficients one cell of [`Softening::cubics`] holds: four each for m, ψ and f'.
pub const CUBIC_ROW: usize = 12;

/// The coefficients of t⁰..t³ of the cubic through (0, a), (1, b) with slopes da, db there.
fn hermite_powers(a: f64, da: f64, b: f64, db: f64) -> [f64; 4] {
    [
        a,
        da,
        3.0 * (b - a) - 2.0 * da - db,
        2.0 * (a - b) + da + db,
    ]
}

/// The coefficients of t⁰..t³ of the cubic through v at t = 0, 1/3, 2/3, 1.
fn thirds_powers(v: [f64; 4]) -> [f64; 4] {
    [
        v[0],
        0.5 * (-11.0 * v[0] + 18.0 * v[1] - 9.0 * v[2] + 2.0 * v[3]),
        0.5 * (18.0 * v[0] - 45.0 * v[1] + 36.0 * v[2] - 9.0 * v[3]),
        0.5 * (-9.0 * v[0] + 27.0 * v[1] - 27.0 * v[2] + 9.0 * v[3]),
    ]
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
            .collect::<Vec<[f64; 4]>>();
        let cubics = (0..cells)
            .map(|k| {
                let (a, b) = (&table[k], &table[k + 1]);
                let m = hermite_powers(a[0], dq * a[1], b[0], dq * b[1]);
                let psi = hermite_powers(a[2], dq * a[3], b[2], dq * b[3]);
                let slope = thirds_powers(std::array::from_fn(|n| {
                    K::df((k as f64 + n as f64 / 3.0) * dq)
                }));
                let mut row = [0.0; CUBIC_ROW];
                row[..4].copy_from_slice(&m);
                row[4..8].copy_from_slice(&psi);
                row[8..].copy_from_slice(&slope);
                row
            })
            .collect();
        Softening {
            radius,
            table,
            cubics,
        }
    }

    /// Cell k (q from k to k + 1 over [`Softening::cells_per_unit`]) as the coefficients of
    /// t⁰..t³ of m, ψ and the kernel's slope f', t the place in the cell: the same m and ψ as
    /// [`Softening::mass_and_potential`] to rounding, for lanes that gather a cell each.
    pub fn cubics(&self) -> &[[f64; CUBIC_ROW]] {
        &self.cubics
    }

    /// Table cells per unit of q.
    pub fn cells_per_unit(&self) -> f64 {
        CELLS_PER_UNIT as f64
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

#[cfg(test)]
mod tests {
    use super::*;
    use phasma_render::{CubicM4, QuinticM6, WendlandC4};

    /// The cells' cubics give the Hermite table's m and ψ to rounding and the kernel's own
    /// slope f' (exact for the cubic spline, whose f' is quadratic in each cell).
    fn cubics_agree<K: KernelShape>(slope_tolerance: f64) {
        let t = Softening::of::<K>();
        let per = t.cells_per_unit();
        let largest = (0..1000)
            .map(|k| K::df(K::RADIUS * k as f64 / 1000.0).abs())
            .fold(0.0, f64::max);
        for n in 0..7919 {
            let q = K::RADIUS * (n as f64 + 0.37) / 7919.0;
            let x = q * per;
            let k = x as usize;
            let s = x - k as f64;
            let row = &t.cubics()[k];
            let poly = |c: &[f64]| c[0] + s * (c[1] + s * (c[2] + s * c[3]));
            let (m, psi) = t.mass_and_potential(q);
            assert!((poly(&row[..4]) - m).abs() < 1e-14, "q = {q}: m");
            assert!((poly(&row[4..8]) - psi).abs() < 1e-13 * psi, "q = {q}: ψ");
            let slope = poly(&row[8..]);
            assert!(
                (slope - K::df(q)).abs() <= slope_tolerance * largest,
                "q = {q}: f' {slope} against {}",
                K::df(q)
            );
        }
    }

    #[test]
    fn the_cells_cubics_match_the_table_and_the_kernels_slope() {
        cubics_agree::<CubicM4>(1e-14);
        cubics_agree::<QuinticM6>(1e-9);
        cubics_agree::<WendlandC4>(1e-9);
    }
}
