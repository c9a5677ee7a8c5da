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
//! For vector lanes, which would have to gather a table's cells lane by lane, m, ψ and the
//! kernel's slope f' of the grad-h term are also kept as one polynomial per unit interval of q
//! ([`Pieces`]): the kernels' pieces break at integers, so on each interval f is a polynomial
//! and so are m, qψ and f' (fitted there at Chebyshev points from the exact integrals, to
//! rounding). A lane picks its interval's coefficients by permuting a register.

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
    /// The same as polynomials per unit interval of q, for vector lanes.
    pieces: Pieces,
}

/// The most unit intervals [`Pieces`] holds: the kernel's support (R ≤ 7) and one beyond it.
pub const PIECES: usize = 8;

/// Chebyshev points each interval's polynomials are fitted at (up to degree 15).
const FIT_POINTS: usize = 16;

/// m, ψ and f' of one kernel as polynomials on each unit interval k ≤ q < k + 1, in the
/// variable u = 2(q − k) − 1 ∈ [−1, 1), the coefficients of each power of u side by side for
/// the intervals (so that a lane's interval picks its coefficient from one register):
/// - m = A(u) · (q³ on the first interval, else 1),
/// - ψ = B(u) · (1 on the first interval, else 1/q),
/// - f' = C(u) · (q on the first interval, else 1).
///
/// The first interval's factors keep m and f' to full relative precision as q → 0 (both vanish
/// there), and qψ is what is a polynomial beyond it. The interval past the support (k = R, and
/// every q beyond) holds the Newtonian A = B = 1, C = 0.
#[derive(Clone, Debug)]
pub struct Pieces {
    /// Coefficients of u⁰, u¹, … (as many as the highest degree needs), per interval.
    pub mass: Vec<[f64; PIECES]>,
    pub potential: Vec<[f64; PIECES]>,
    pub slope: Vec<[f64; PIECES]>,
    /// R, the index of the interval past the support.
    pub last: usize,
}

impl Pieces {
    /// The polynomials of a kernel with support `radius` (an integer), from m, ψ and f' exact.
    fn fit(
        radius: f64,
        mass: impl Fn(f64) -> f64,
        potential: impl Fn(f64) -> f64,
        slope: impl Fn(f64) -> f64,
    ) -> Pieces {
        let last = radius.round() as usize;
        assert!(
            (radius - last as f64).abs() < 1e-12 && last < PIECES,
            "the kernel's support {radius} is not a whole number below {PIECES}"
        );
        let per_piece = |g: &dyn Fn(usize, f64) -> f64, beyond: f64| {
            let mut rows: Vec<[f64; PIECES]> = vec![[0.0; PIECES]; FIT_POINTS];
            for k in 0..last {
                let powers = chebyshev_powers(|u| g(k, k as f64 + 0.5 * (u + 1.0)));
                for (row, c) in rows.iter_mut().zip(powers) {
                    row[k] = c;
                }
            }
            rows[0][last] = beyond;
            // Down to the highest power any interval needs.
            while rows.len() > 1 && rows.last().is_some_and(|r| r.iter().all(|&c| c == 0.0)) {
                rows.pop();
            }
            rows
        };
        Pieces {
            mass: per_piece(
                &|k, q| {
                    if k == 0 {
                        mass(q) / (q * q * q)
                    } else {
                        mass(q)
                    }
                },
                1.0,
            ),
            potential: per_piece(
                &|k, q| {
                    if k == 0 {
                        potential(q)
                    } else {
                        potential(q) * q
                    }
                },
                1.0,
            ),
            slope: per_piece(&|k, q| if k == 0 { slope(q) / q } else { slope(q) }, 0.0),
            last,
        }
    }

    /// (m, ψ, f') at q ≥ 0, as the lanes evaluate them (for the tests).
    pub fn at(&self, q: f64) -> (f64, f64, f64) {
        let k = (q.floor() as usize).min(self.last);
        let u = 2.0 * (q - k as f64) - 1.0;
        let poly = |c: &[[f64; PIECES]]| c.iter().rev().fold(0.0, |acc, row| acc * u + row[k]);
        let (a, b, c) = (poly(&self.mass), poly(&self.potential), poly(&self.slope));
        if k == 0 {
            (a * q * q * q, b, c * q)
        } else {
            (a, b / q, c)
        }
    }
}

/// The coefficients of u⁰..u¹⁵ of g on [−1, 1], interpolated at [`FIT_POINTS`] Chebyshev
/// points; the Chebyshev coefficients below 10⁻¹³ of the largest (rounding, where g is a
/// polynomial of lower degree) are dropped.
fn chebyshev_powers(g: impl Fn(f64) -> f64) -> [f64; FIT_POINTS] {
    let n = FIT_POINTS;
    let theta = |j: usize| PI * (j as f64 + 0.5) / n as f64;
    let values: Vec<f64> = (0..n).map(|j| g(theta(j).cos())).collect();
    let mut cheb: Vec<f64> = (0..n)
        .map(|k| {
            let sum: f64 = (0..n)
                .map(|j| values[j] * (k as f64 * theta(j)).cos())
                .sum();
            sum * if k == 0 { 1.0 } else { 2.0 } / n as f64
        })
        .collect();
    let largest = cheb.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    for c in &mut cheb {
        if c.abs() < 1e-13 * largest {
            *c = 0.0;
        }
    }
    // Σ c_k T_k(u) in powers of u: T_{k+1} = 2u T_k − T_{k−1}.
    let mut powers = [0.0; FIT_POINTS];
    let (mut before, mut now) = ([0.0; FIT_POINTS], [0.0; FIT_POINTS]);
    now[0] = 1.0;
    for (k, &c) in cheb.iter().enumerate() {
        for (p, t) in powers.iter_mut().zip(&now) {
            *p += c * t;
        }
        let mut next = [0.0; FIT_POINTS];
        for d in 0..FIT_POINTS - 1 {
            next[d + 1] += if k == 0 { now[d] } else { 2.0 * now[d] };
        }
        for (x, b) in next.iter_mut().zip(&before) {
            *x -= if k == 0 { 0.0 } else { *b };
        }
        (before, now) = (now, next);
    }
    powers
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
        // m and ψ exact at any q, for the pieces' fit.
        let exact_inner = |q: f64, g: &dyn Fn(f64) -> f64| {
            let whole = q.floor();
            (0..whole as usize)
                .map(|k| gauss(g, k as f64, k as f64 + 1.0))
                .sum::<f64>()
                + gauss(g, whole, q)
        };
        let mass = |q: f64| c * exact_inner(q.min(radius), &|s| K::f(s) * s * s);
        let potential = |q: f64| {
            let outer =
                c * (exact_inner(radius, &|s| K::f(s) * s) - exact_inner(q, &|s| K::f(s) * s));
            if q > 0.0 { mass(q) / q + outer } else { outer }
        };
        let pieces = Pieces::fit(radius, mass, potential, K::df);
        Softening {
            radius,
            table,
            pieces,
        }
    }

    /// m, ψ and f' as polynomials per unit interval of q, for vector lanes.
    pub fn pieces(&self) -> &Pieces {
        &self.pieces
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

    /// The pieces' polynomials against the Hermite table (m, ψ to 1e-10) and the kernel's own
    /// slope (to rounding), across the support and beyond it, and to full relative precision
    /// as q → 0, where m ∝ q³ and f' ∝ q.
    fn pieces_agree<K: KernelShape>() {
        let t = Softening::of::<K>();
        let p = t.pieces();
        let largest = (0..1000)
            .map(|k| K::df(K::RADIUS * k as f64 / 1000.0).abs())
            .fold(0.0, f64::max);
        for n in 0..7919 {
            let q = 1.2 * K::RADIUS * (n as f64 + 0.37) / 7919.0;
            let (m, psi, slope) = p.at(q);
            let (tm, tpsi) = t.mass_and_potential(q);
            assert!((m - tm).abs() < 1e-10, "q = {q}: m {m} {tm}");
            assert!((psi - tpsi).abs() < 1e-10 * tpsi, "q = {q}: ψ {psi} {tpsi}");
            let want = K::df(q);
            assert!(
                (slope - want).abs() <= 1e-13 * largest,
                "q = {q}: f' {slope} {want}"
            );
        }
        // Near the centre: m/q³ → 4πσ f(0)/3, f'/q → f''(0).
        let m0 = 4.0 * PI * K::NORM[2] * K::f(0.0) / 3.0;
        let d = 1e-4;
        let curvature = (K::df(2.0 * d) - K::df(d)) / d;
        for q in [1e-9, 1e-7, 1e-5] {
            let (m, _, slope) = p.at(q);
            assert!((m / (q * q * q) / m0 - 1.0).abs() < 1e-6, "q = {q}: m");
            assert!((slope / q / curvature - 1.0).abs() < 1e-3, "q = {q}: f'");
        }
        // Past the support: Newtonian.
        let (m, psi, slope) = p.at(K::RADIUS + 0.5);
        assert!(m == 1.0 && (psi * (K::RADIUS + 0.5) - 1.0).abs() < 1e-15 && slope == 0.0);
    }

    #[test]
    fn the_pieces_polynomials_match_the_table_and_the_kernels_slope() {
        pieces_agree::<CubicM4>();
        // The cubic spline's pieces are polynomials of degree 3: m and qψ of degree 6, f' of 2
        // (the fit finds no higher power).
        let p = Softening::of::<CubicM4>().pieces().clone();
        assert_eq!((p.mass.len(), p.potential.len(), p.slope.len()), (7, 7, 3));
        pieces_agree::<QuinticM6>();
        pieces_agree::<WendlandC4>();
    }
}
