//! Kernel profiles tabulated in q², so that the render loops need no square root per pixel.
//!
//! A [`Profile`] is a dimensionless radial function g(q²) in the image plane with support
//! q² < R²: the line-of-sight integral of the 3D kernel, F(q) = σ₃ ∫ f(√(q² + z²)) dz (for column
//! densities), or the 3D or 2D kernel itself, σ_d f(q) (for slices and 2D data). Values come from
//! linear interpolation in a table of [`TABLE_SIZE`] + 1 equally spaced q² nodes, accurate to
//! better than 1e-6 of g(0) (checked in the tests against direct quadrature).

use crate::kernel::Kernel;
use std::sync::OnceLock;

/// Number of intervals in each table.
pub const TABLE_SIZE: usize = 1 << 14;
/// Number of intervals in the f32 copy used by fast mode.
pub const FAST_TABLE_SIZE: usize = 1 << 12;

/// What a profile represents.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ProfileKind {
    /// F(q): the 3D kernel integrated along the line of sight (∫ F d²q = 1).
    Projected,
    /// σ₃ f(q): the 3D kernel, for cross sections of 3D data.
    Kernel3D,
    /// σ₂ f(q): the 2D kernel, for 2D data.
    Kernel2D,
}

/// A radial profile tabulated in q².
#[derive(Debug)]
pub struct Profile {
    /// Support radius R (in units of h).
    pub radius: f64,
    /// R².
    pub radius2: f64,
    /// Table index per unit q².
    pub(crate) scale: f64,
    /// g at q² = k R²/TABLE_SIZE, k = 0..=TABLE_SIZE, plus one zero so that k + 1 is always valid.
    pub(crate) values: Vec<f64>,
    /// A coarser copy in f32 ([`FAST_TABLE_SIZE`] intervals, 16 KiB, so that it stays in L1) for
    /// the vectorised fast-mode rows: linear interpolation there is good to ~3e-6 of the peak.
    pub(crate) values32: Vec<f32>,
    /// `scale` in f32.
    pub(crate) scale32: f32,
    /// The f32 table as (value, slope to the next node) pairs: one 64-bit gather per pixel.
    pub(crate) pairs32: Vec<[f32; 2]>,
    /// Cumulative plane integral ∫_{q² > s} g d²q as a function of s (same nodes): the integral of
    /// a slice at depth offset q₀ is `plane_integral(q₀²)` for 3D kernels.
    pub(crate) tail: Vec<f64>,
    /// ∫_{q² > s} q² g d²q on the same nodes (for the footprint's second moment).
    tail1: Vec<f64>,
    /// What the profile is (slices of 3D data have no fixed 2D shape, so no [`Cumulative`]).
    pub kind: ProfileKind,
    cumulative: OnceLock<Cumulative>,
}

/// C(X, Y) = ∫_{−R}^{X} ∫_{−R}^{Y} g(x² + y²) dy dx on a grid over [−R, R]², for the integral of
/// the profile over any rectangle from four bilinear look-ups: the exact mode's pixel integral for
/// particles smaller than a pixel.
#[derive(Debug)]
pub struct Cumulative {
    n: usize,
    radius: f64,
    inv_step: f64,
    c: Vec<f64>,
}

/// Cells per side of the cumulative table (bilinear error ~ 1e-5 of the total).
const CUM_SIZE: usize = 512;

impl Cumulative {
    fn build(p: &Profile) -> Cumulative {
        let n = CUM_SIZE;
        let r = p.radius;
        let step = 2.0 * r / n as f64;
        let (gx, gw) = gauss_legendre(4);
        // Cell integrals by 4 × 4 Gauss–Legendre on the exact profile, then running sums.
        let mut cell = vec![0.0; n * n];
        for j in 0..n {
            for i in 0..n {
                let (x0, y0) = (-r + i as f64 * step, -r + j as f64 * step);
                let mut acc = 0.0;
                for (a, wa) in gx.iter().zip(&gw) {
                    let y = y0 + 0.5 * step * (1.0 + a);
                    for (b, wb) in gx.iter().zip(&gw) {
                        let x = x0 + 0.5 * step * (1.0 + b);
                        acc += wa * wb * p.eval(x * x + y * y);
                    }
                }
                cell[j * n + i] = acc * 0.25 * step * step;
            }
        }
        let m = n + 1;
        let mut c = vec![0.0; m * m];
        for j in 1..m {
            let mut row = 0.0;
            for i in 1..m {
                row += cell[(j - 1) * n + (i - 1)];
                c[j * m + i] = c[(j - 1) * m + i] + row;
            }
        }
        Cumulative {
            n,
            radius: r,
            inv_step: 1.0 / step,
            c,
        }
    }

    /// C(X, Y) for X, Y in units of h (clamped to [−R, R]).
    #[inline]
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let m = self.n + 1;
        let fx = ((x + self.radius) * self.inv_step).clamp(0.0, self.n as f64);
        let fy = ((y + self.radius) * self.inv_step).clamp(0.0, self.n as f64);
        let (i, j) = ((fx as usize).min(self.n - 1), (fy as usize).min(self.n - 1));
        let (tx, ty) = (fx - i as f64, fy - j as f64);
        let c = |a: usize, b: usize| self.c[b * m + a];
        let lo = c(i, j) + tx * (c(i + 1, j) - c(i, j));
        let hi = c(i, j + 1) + tx * (c(i + 1, j + 1) - c(i, j + 1));
        lo + ty * (hi - lo)
    }
}

impl Profile {
    /// The cumulative table, built on first use (None for 3D kernels, whose slice profile depends
    /// on the depth offset).
    pub fn cumulative(&self) -> Option<&Cumulative> {
        if self.kind == ProfileKind::Kernel3D {
            return None;
        }
        Some(self.cumulative.get_or_init(|| Cumulative::build(self)))
    }

    fn build(kernel: Kernel, kind: ProfileKind) -> Profile {
        let radius = kernel.radius();
        let radius2 = radius * radius;
        let scale = TABLE_SIZE as f64 / radius2;
        let mut values: Vec<f64> = (0..=TABLE_SIZE)
            .map(|k| {
                let q2 = k as f64 / scale;
                match kind {
                    ProfileKind::Projected => projected_by_quadrature(kernel, q2.sqrt()),
                    ProfileKind::Kernel3D => kernel.norm(3) * kernel.f(q2.sqrt()),
                    ProfileKind::Kernel2D => kernel.norm(2) * kernel.f(q2.sqrt()),
                }
            })
            .collect();
        values[TABLE_SIZE] = 0.0;
        values.push(0.0);
        // ∫ g d²q over q² > s = π ∫_s^{R²} g(u) du; integrate each table interval with
        // Gauss–Legendre on the exact function (not the interpolant) so the tail is exact.
        let mut tail = vec![0.0; TABLE_SIZE + 2];
        let mut tail1 = vec![0.0; TABLE_SIZE + 2];
        let (gx, gw) = gauss_legendre(4);
        for k in (0..TABLE_SIZE).rev() {
            let (a, b) = (k as f64 / scale, (k + 1) as f64 / scale);
            let (mut s, mut s1) = (0.0, 0.0);
            for (x, w) in gx.iter().zip(&gw) {
                let u = 0.5 * (a + b) + 0.5 * (b - a) * x;
                let g = match kind {
                    ProfileKind::Projected => projected_by_quadrature(kernel, u.sqrt()),
                    ProfileKind::Kernel3D => kernel.norm(3) * kernel.f(u.sqrt()),
                    ProfileKind::Kernel2D => kernel.norm(2) * kernel.f(u.sqrt()),
                };
                s += w * g;
                s1 += w * u * g;
            }
            tail[k] = tail[k + 1] + std::f64::consts::PI * 0.5 * (b - a) * s;
            tail1[k] = tail1[k + 1] + std::f64::consts::PI * 0.5 * (b - a) * s1;
        }
        Profile {
            radius,
            radius2,
            scale,
            values32: (0..=FAST_TABLE_SIZE + 1)
                .map(|k| {
                    // Every 4th node of the fine table, the last one and its pad being zero.
                    let f = (k * (TABLE_SIZE / FAST_TABLE_SIZE)).min(TABLE_SIZE + 1);
                    values[f] as f32
                })
                .collect(),
            scale32: (FAST_TABLE_SIZE as f64 / radius2) as f32,
            pairs32: Vec::new(),
            values,
            tail,
            tail1,
            kind,
            cumulative: OnceLock::new(),
        }
    }

    /// The profile for `kernel` and `kind`, built once per process.
    pub fn get(kernel: Kernel, kind: ProfileKind) -> &'static Profile {
        static TABLES: [[OnceLock<Profile>; 3]; 3] = [
            [OnceLock::new(), OnceLock::new(), OnceLock::new()],
            [OnceLock::new(), OnceLock::new(), OnceLock::new()],
            [OnceLock::new(), OnceLock::new(), OnceLock::new()],
        ];
        let ki = Kernel::ALL.iter().position(|k| *k == kernel).unwrap_or(0);
        let pi = match kind {
            ProfileKind::Projected => 0,
            ProfileKind::Kernel3D => 1,
            ProfileKind::Kernel2D => 2,
        };
        TABLES[ki][pi].get_or_init(|| {
            let mut p = Profile::build(kernel, kind);
            p.pairs32 = p
                .values32
                .windows(2)
                .map(|w| [w[0], w[1] - w[0]])
                .chain(std::iter::once([0.0, 0.0]))
                .collect();
            p
        })
    }

    /// g(q²) by linear interpolation; zero for q² ≥ R². No branches: q² is clamped into the table.
    #[inline(always)]
    pub fn eval(&self, q2: f64) -> f64 {
        let x = (q2 * self.scale).clamp(0.0, TABLE_SIZE as f64);
        let k = x as usize;
        let t = x - k as f64;
        // SAFETY-free: k ≤ TABLE_SIZE and the table has TABLE_SIZE + 2 entries.
        let a = self.values[k];
        let b = self.values[k + 1];
        a + t * (b - a)
    }

    /// ∫ g d²q over the plane for the part with q² ≥ s (s = q₀² for a slice at depth offset q₀;
    /// s = 0 gives the whole integral, 1 for every normalised kernel).
    pub fn plane_integral(&self, s: f64) -> f64 {
        let x = (s * self.scale).clamp(0.0, TABLE_SIZE as f64);
        let k = x as usize;
        let t = x - k as f64;
        // The tail is smooth in s; linear interpolation is accurate to ~1e-9 with these nodes.
        self.tail[k] + t * (self.tail[k + 1] - self.tail[k])
    }

    /// The second moment per axis, in units of h², of the footprint g(q² + s) over the plane
    /// (s = q₀² for a slice at depth offset q₀, 0 otherwise): ½ ∫ q² g(q² + s) d²q / ∫ g(q² + s) d²q.
    /// Where the footprint is vanishingly small (s within ~1e-3 of R²) it is taken as (R² − s)/10,
    /// that of the shape (1 − q²/(R² − s))³ of a cut through the edge of the cubic kernel.
    pub fn plane_variance(&self, s: f64) -> f64 {
        let x = (s * self.scale).clamp(0.0, TABLE_SIZE as f64);
        let k = x as usize;
        let t = x - k as f64;
        let m0 = self.tail[k] + t * (self.tail[k + 1] - self.tail[k]);
        let m1 = self.tail1[k] + t * (self.tail1[k + 1] - self.tail1[k]);
        // ∫ q² g(q² + s) d²q = ∫_{u > s} (u − s) g(u) d²u.
        let edge = (self.radius2 - s).max(0.0) / 10.0;
        if m0 > 1e-9 * self.tail[0] {
            (0.5 * (m1 - s * m0) / m0).max(0.0)
        } else {
            edge
        }
    }
}

/// F(q) = σ₃ ∫ f(√(q² + z²)) dz by Gauss–Legendre quadrature split at the kernel's break points.
pub fn projected_by_quadrature(kernel: Kernel, q: f64) -> f64 {
    let r = kernel.radius();
    if q >= r {
        return 0.0;
    }
    static GL: OnceLock<(Vec<f64>, Vec<f64>)> = OnceLock::new();
    let (gx, gw) = GL.get_or_init(|| gauss_legendre(12));
    let zmax = (r * r - q * q).sqrt();
    // Break points: z where √(q² + z²) crosses an integer (the spline joins), then zmax.
    let mut edges = vec![0.0];
    let mut k = 1.0;
    while k < r {
        if q < k {
            edges.push((k * k - q * q).sqrt());
        }
        k += 1.0;
    }
    edges.push(zmax);
    let mut sum = 0.0;
    for w in edges.windows(2) {
        let (a, b) = (w[0], w[1]);
        // Four sub-intervals per piece keep the 12-point rule well below 1e-12.
        let n = 4;
        for s in 0..n {
            let lo = a + (b - a) * s as f64 / n as f64;
            let hi = a + (b - a) * (s + 1) as f64 / n as f64;
            let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
            for (x, wt) in gx.iter().zip(gw) {
                let z = mid + half * x;
                sum += wt * half * kernel.f((q * q + z * z).sqrt());
            }
        }
    }
    2.0 * kernel.norm(3) * sum
}

/// Nodes and weights of the n-point Gauss–Legendre rule on [−1, 1] (Newton on P_n).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            if n == 1 {
                p1 = z;
                p0 = 1.0;
            }
            dp = n as f64 * (z * p1 - p0) / (z * z - 1.0);
            let dz = p1 / dp;
            z -= dz;
            if dz.abs() < 1e-15 {
                break;
            }
        }
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Composite Simpson on a fine grid: an independent check of F.
    fn simpson_projected(kernel: Kernel, q: f64) -> f64 {
        let r = kernel.radius();
        if q >= r {
            return 0.0;
        }
        let zmax = (r * r - q * q).sqrt();
        let n = 20000;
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
            s += c * kernel.f((q * q + z * z).sqrt());
        }
        2.0 * kernel.norm(3) * s * dz / 3.0
    }

    #[test]
    fn gauss_legendre_integrates_polynomials() {
        let (x, w) = gauss_legendre(5);
        let i: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(8)).sum();
        assert!((i - 2.0 / 9.0).abs() < 1e-14);
    }

    #[test]
    fn projected_table_matches_simpson_to_1e6() {
        for k in Kernel::ALL {
            let p = Profile::get(k, ProfileKind::Projected);
            let f0 = simpson_projected(k, 0.0);
            for i in 0..400 {
                let q = p.radius * (i as f64 + 0.37) / 400.0;
                let truth = simpson_projected(k, q);
                let got = p.eval(q * q);
                assert!(
                    (got - truth).abs() < 1e-6 * f0,
                    "{k} q={q}: {got} vs {truth}"
                );
            }
            // F integrates to one over the plane.
            assert!((p.plane_integral(0.0) - 1.0).abs() < 1e-9, "{k}");
        }
    }

    #[test]
    fn plane_variance_matches_quadrature() {
        // ½ ∫ q² g(q² + s) d²q / ∫ g(q² + s) d²q by the midpoint rule in q on the kernel itself;
        // the projected profile's is the 3D kernel's variance per axis, (1/3) ∫ r² W d³r.
        let moment = |g: &dyn Fn(f64) -> f64, r: f64| {
            let n = 20000;
            let dq = r / n as f64;
            let (mut m0, mut m2) = (0.0, 0.0);
            for i in 0..n {
                let q = (i as f64 + 0.5) * dq;
                m0 += g(q) * q;
                m2 += g(q) * q * q * q;
            }
            0.5 * m2 / m0
        };
        for k in Kernel::ALL {
            let r = k.radius();
            let p = Profile::get(k, ProfileKind::Projected);
            let want = 2.0 * moment(&|q| k.f(q) * q, r) / 3.0; // ⟨r²⟩/3 = (1/3)∫r⁴f / ∫r²f
            let got = p.plane_variance(0.0);
            assert!(
                (got / want - 1.0).abs() < 1e-6,
                "{k} projected: {got} vs {want}"
            );
            let p = Profile::get(k, ProfileKind::Kernel3D);
            for q0 in [0.0, 0.4, 1.1, 0.8 * r] {
                let a = (r * r - q0 * q0).sqrt();
                let want = moment(&|q| k.f((q * q + q0 * q0).sqrt()), a);
                let got = p.plane_variance(q0 * q0);
                assert!(
                    (got / want - 1.0).abs() < 1e-5,
                    "{k} q0={q0}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn kernel_tables_match_kernel_and_slice_integral() {
        for k in Kernel::ALL {
            let p = Profile::get(k, ProfileKind::Kernel3D);
            let w0 = k.norm(3) * k.f(0.0);
            for i in 0..1000 {
                let q = p.radius * (i as f64 + 0.5) / 1000.0;
                let truth = k.norm(3) * k.f(q);
                assert!((p.eval(q * q) - truth).abs() < 1e-6 * w0, "{k} q={q}");
            }
            // ∫ over a plane at offset q0 of W3 = 2π σ3 ∫_{q0}^R f(q) q dq; at q0 = 0 integrating
            // over all offsets must give 1: ∫ I(q0) dq0 = 1 (checked by the trapezoid rule).
            let n = 4000;
            let dq = p.radius / n as f64;
            let total: f64 = (0..n)
                .map(|i| {
                    let q0 = (i as f64 + 0.5) * dq;
                    2.0 * p.plane_integral(q0 * q0) * dq
                })
                .sum();
            assert!((total - 1.0).abs() < 1e-6, "{k}: {total}");
            let p2 = Profile::get(k, ProfileKind::Kernel2D);
            assert!((p2.plane_integral(0.0) - 1.0).abs() < 1e-9, "{k}");
        }
    }
}
