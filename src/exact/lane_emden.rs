//! The Lane–Emden equation of a polytrope P = K ρ^(1 + 1/n) in hydrostatic equilibrium:
//!
//! (1/ξ²) d/dξ (ξ² dθ/dξ) = −θⁿ,  θ(0) = 1, θ'(0) = 0,  ρ = ρ_c θⁿ, r = α ξ,
//!
//! integrated by fourth-order Runge–Kutta from the series θ ≈ 1 − ξ²/6 + n ξ⁴/120 out to the
//! surface θ(ξ₁) = 0 (ξ₁ = π for n = 1, where θ = sin ξ/ξ exactly; 3.65375 for n = 3/2), and
//! tabulated for the density profile and the mass inside each radius, −ξ² θ'.

/// A tabulated Lane–Emden solution.
#[derive(Clone, Debug)]
pub struct LaneEmden {
    pub n: f64,
    /// The surface ξ₁.
    pub xi1: f64,
    /// −ξ₁² θ'(ξ₁): M = 4π α³ ρ_c times this.
    pub mass1: f64,
    /// (ξ, θ, −ξ² θ') at each step.
    table: Vec<[f64; 3]>,
}

impl LaneEmden {
    /// The solution of index `n` (0 < n < 5, where the surface is finite).
    pub fn new(n: f64) -> Result<LaneEmden, String> {
        if !(n > 0.0 && n < 5.0) {
            return Err(format!("a polytrope's index must be in (0, 5), got {n}"));
        }
        let dxi = 1e-4;
        // y = (θ, θ'); the right-hand side of the first-order system.
        let f = |xi: f64, y: [f64; 2]| [y[1], -y[0].max(0.0).powf(n) - 2.0 * y[1] / xi];
        let mut xi: f64 = 1e-3;
        let mut y = [
            1.0 - xi * xi / 6.0 + n * xi.powi(4) / 120.0,
            -xi / 3.0 + n * xi.powi(3) / 30.0,
        ];
        let mut table = vec![[0.0, 1.0, 0.0], [xi, y[0], -xi * xi * y[1]]];
        while y[0] > 0.0 {
            let k1 = f(xi, y);
            let k2 = f(
                xi + 0.5 * dxi,
                [y[0] + 0.5 * dxi * k1[0], y[1] + 0.5 * dxi * k1[1]],
            );
            let k3 = f(
                xi + 0.5 * dxi,
                [y[0] + 0.5 * dxi * k2[0], y[1] + 0.5 * dxi * k2[1]],
            );
            let k4 = f(xi + dxi, [y[0] + dxi * k3[0], y[1] + dxi * k3[1]]);
            let next = [
                y[0] + dxi / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
                y[1] + dxi / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            ];
            if next[0] <= 0.0 {
                // The surface, by linear interpolation within the last step.
                let s = y[0] / (y[0] - next[0]);
                let xi1 = xi + s * dxi;
                let slope = y[1] + s * (next[1] - y[1]);
                table.push([xi1, 0.0, -xi1 * xi1 * slope]);
                break;
            }
            xi += dxi;
            y = next;
            table.push([xi, y[0], -xi * xi * y[1]]);
            if xi > 20.0 {
                return Err(format!(
                    "the Lane–Emden solution of index {n} has no surface"
                ));
            }
        }
        let last = *table.last().expect("steps");
        Ok(LaneEmden {
            n,
            xi1: last[0],
            mass1: last[2],
            table,
        })
    }

    /// Linear interpolation of column `c` at ξ (clamped to [0, ξ₁]).
    fn at(&self, xi: f64, c: usize) -> f64 {
        let xi = xi.clamp(0.0, self.xi1);
        let k = self
            .table
            .partition_point(|r| r[0] <= xi)
            .clamp(1, self.table.len() - 1);
        let (a, b) = (&self.table[k - 1], &self.table[k]);
        let t = if b[0] > a[0] {
            (xi - a[0]) / (b[0] - a[0])
        } else {
            0.0
        };
        a[c] + t * (b[c] - a[c])
    }

    /// θ(ξ) (0 beyond the surface).
    pub fn theta(&self, xi: f64) -> f64 {
        if xi >= self.xi1 { 0.0 } else { self.at(xi, 1) }
    }

    /// The fraction of the mass inside ξ.
    pub fn mass_fraction(&self, xi: f64) -> f64 {
        self.at(xi, 2) / self.mass1
    }

    /// The ξ inside which a fraction `f` of the mass lies (bisection on the monotonic table).
    pub fn xi_of_mass_fraction(&self, f: f64) -> f64 {
        let (mut lo, mut hi) = (0.0, self.xi1);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.mass_fraction(mid) < f {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

/// A star of mass `m` and radius `r` with index n, in code units with gravitational constant g:
/// the central density, K and the profile.
#[derive(Clone, Debug)]
pub struct Polytrope {
    pub solution: LaneEmden,
    pub mass: f64,
    pub radius: f64,
    pub rho_c: f64,
    pub k: f64,
}

impl Polytrope {
    pub fn new(n: f64, mass: f64, radius: f64, g: f64) -> Result<Polytrope, String> {
        let solution = LaneEmden::new(n)?;
        let alpha = radius / solution.xi1;
        let rho_c = mass / (4.0 * std::f64::consts::PI * alpha.powi(3) * solution.mass1);
        // α² = (n + 1) K ρ_c^(1/n − 1) / (4π G).
        let k =
            4.0 * std::f64::consts::PI * g * alpha * alpha * rho_c.powf(1.0 - 1.0 / n) / (n + 1.0);
        Ok(Polytrope {
            solution,
            mass,
            radius,
            rho_c,
            k,
        })
    }

    /// ρ(r).
    pub fn density(&self, r: f64) -> f64 {
        let xi = r / self.radius * self.solution.xi1;
        self.rho_c * self.solution.theta(xi).powf(self.solution.n)
    }

    /// The radius inside which a fraction `f` of the mass lies.
    pub fn radius_of_mass_fraction(&self, f: f64) -> f64 {
        self.solution.xi_of_mass_fraction(f) / self.solution.xi1 * self.radius
    }

    /// The specific thermal energy u = P/((γ − 1) ρ) = n K ρ^(1/n) at density ρ.
    pub fn u_at(&self, rho: f64) -> f64 {
        self.solution.n * self.k * rho.max(0.0).powf(1.0 / self.solution.n)
    }
}
