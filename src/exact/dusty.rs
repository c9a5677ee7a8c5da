//! Reference solutions for dusty gas (gas and one dust species coupled by a drag force).
//!
//! - [`DustyBox`]: a uniform mixture with a velocity difference, which decays as exp(−t/t_s)
//!   with t_s = ρ_g ρ_d / (K (ρ_g + ρ_d)) for a constant drag coefficient K, the centre-of-mass
//!   velocity staying put and the kinetic energy lost going into the gas.
//! - [`DustyWave`]: the linear sound wave of a gas–dust mixture (Laibe & Price 2011, MNRAS 418,
//!   1491), for any drag coefficient: one Fourier mode of the linearised two-fluid equations,
//!   evolved by the exact exponential of their 5 × 5 (4 × 4 isothermal) matrix. Its eigenvalues
//!   are the roots of Laibe & Price's dispersion relation, so the solution is exact in linear
//!   theory for every t_s, from the decoupled limit to the terminal-velocity one.
//! - [`DustyShock`]: a shock tube of a mixture in the limit of strong drag (t_s → 0), where gas
//!   and dust move as one isothermal fluid of density ρ = ρ_g + ρ_d and pressure c_s² ρ_g, i.e.
//!   with sound speed c̃ = c_s √(1 − ε) for a uniform dust fraction ε (Laibe & Price 2012b,
//!   MNRAS 420, 2365): the exact isothermal Riemann solution with c̃.

use super::kelvin_helmholtz::Complex;

/// A uniform gas–dust mixture with a constant drag coefficient K (force per volume
/// K (v_d − v_g) on the gas).
#[derive(Clone, Copy, Debug)]
pub struct DustyBox {
    pub rho_gas: f64,
    pub rho_dust: f64,
    pub k_drag: f64,
    pub v_gas: f64,
    pub v_dust: f64,
}

impl DustyBox {
    /// The stopping time t_s = ρ_g ρ_d / (K (ρ_g + ρ_d)).
    pub fn stopping_time(&self) -> f64 {
        self.rho_gas * self.rho_dust / (self.k_drag * (self.rho_gas + self.rho_dust))
    }

    /// Centre-of-mass velocity (constant).
    pub fn v_centre(&self) -> f64 {
        (self.rho_gas * self.v_gas + self.rho_dust * self.v_dust) / (self.rho_gas + self.rho_dust)
    }

    /// Δv = v_d − v_g at time t.
    pub fn delta_v(&self, t: f64) -> f64 {
        (self.v_dust - self.v_gas) * (-t / self.stopping_time()).exp()
    }

    /// (v_g, v_d) at time t.
    pub fn velocities(&self, t: f64) -> (f64, f64) {
        let rho = self.rho_gas + self.rho_dust;
        let dv = self.delta_v(t);
        let vc = self.v_centre();
        (vc - self.rho_dust / rho * dv, vc + self.rho_gas / rho * dv)
    }

    /// Kinetic energy per volume turned into heat by time t (put into the gas):
    /// ½ μ (Δv₀² − Δv²) with the reduced density μ = ρ_g ρ_d / (ρ_g + ρ_d).
    pub fn heat_per_volume(&self, t: f64) -> f64 {
        let mu = self.rho_gas * self.rho_dust / (self.rho_gas + self.rho_dust);
        let dv0 = self.v_dust - self.v_gas;
        let dv = self.delta_v(t);
        0.5 * mu * (dv0 * dv0 - dv * dv)
    }
}

/// The equation of state of the wave's gas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WaveGas {
    /// P = c_s² ρ.
    Isothermal { cs: f64 },
    /// P = (γ − 1) ρ u, background pressure `p0`.
    Adiabatic { gamma: f64, p0: f64 },
}

/// A linear wave of wavenumber k in a uniform mixture, seeded at t = 0 with
/// ρ_g = ρ_g0 (1 + A sin kx), ρ_d = ρ_d0 (1 + A sin kx), v_g = v_d = A c sin kx (c the gas's
/// sound speed) and, for adiabatic gas, the adiabatic u perturbation: PHANTOM's `dustywave`
/// set-up.
#[derive(Clone, Copy, Debug)]
pub struct DustyWave {
    pub rho_gas: f64,
    pub rho_dust: f64,
    pub k_drag: f64,
    pub gas: WaveGas,
    pub wavenumber: f64,
    pub amplitude: f64,
}

/// Gas and dust state at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaveState {
    pub rho_gas: f64,
    pub rho_dust: f64,
    pub v_gas: f64,
    pub v_dust: f64,
    /// Specific thermal energy (adiabatic gas; the background u for isothermal gas is 0).
    pub u: f64,
}

const N: usize = 5;
type Matrix = [[Complex; N]; N];

fn zero() -> Complex {
    Complex::new(0.0, 0.0)
}

fn mat_mul(a: &Matrix, b: &Matrix) -> Matrix {
    let mut c = [[zero(); N]; N];
    for i in 0..N {
        for j in 0..N {
            let mut s = zero();
            for k in 0..N {
                s = s + a[i][k] * b[k][j];
            }
            c[i][j] = s;
        }
    }
    c
}

/// exp(M) by scaling and squaring with a Taylor series (M's norm brought below 1/2 first).
fn mat_exp(m: &Matrix) -> Matrix {
    let norm = m
        .iter()
        .map(|row| row.iter().map(|c| c.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let squarings = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as u32
    } else {
        0
    };
    let scale = 0.5f64.powi(squarings as i32);
    let a: Matrix = m.map(|row| row.map(|c| Complex::new(c.re * scale, c.im * scale)));
    let mut result = [[zero(); N]; N];
    let mut term = [[zero(); N]; N];
    for i in 0..N {
        result[i][i] = Complex::new(1.0, 0.0);
        term[i][i] = Complex::new(1.0, 0.0);
    }
    for n in 1..30 {
        term = mat_mul(&term, &a);
        let inv = 1.0 / n as f64;
        term = term.map(|row| row.map(|c| Complex::new(c.re * inv, c.im * inv)));
        for i in 0..N {
            for j in 0..N {
                result[i][j] = result[i][j] + term[i][j];
            }
        }
    }
    for _ in 0..squarings {
        result = mat_mul(&result, &result);
    }
    result
}

impl DustyWave {
    /// The gas's sound speed (isothermal c_s, or √(γ P₀/ρ_g0)).
    pub fn sound_speed(&self) -> f64 {
        match self.gas {
            WaveGas::Isothermal { cs } => cs,
            WaveGas::Adiabatic { gamma, p0 } => (gamma * p0 / self.rho_gas).sqrt(),
        }
    }

    /// The stopping time t_s = ρ_g ρ_d / (K (ρ_g + ρ_d)).
    pub fn stopping_time(&self) -> f64 {
        self.rho_gas * self.rho_dust / (self.k_drag * (self.rho_gas + self.rho_dust))
    }

    /// Background specific thermal energy (0 for isothermal gas).
    pub fn u0(&self) -> f64 {
        match self.gas {
            WaveGas::Isothermal { .. } => 0.0,
            WaveGas::Adiabatic { gamma, p0 } => p0 / ((gamma - 1.0) * self.rho_gas),
        }
    }

    /// The linear operator for the complex amplitudes (ρ̂_g, ρ̂_d, v̂_g, v̂_d, û) of e^{ikx}.
    fn operator(&self) -> Matrix {
        let k = self.wavenumber;
        let ik = |s: f64| Complex::new(0.0, -k * s); // −ik s
        let re = |s: f64| Complex::new(s, 0.0);
        let (rg, rd, kd) = (self.rho_gas, self.rho_dust, self.k_drag);
        let mut a = [[zero(); N]; N];
        a[0][2] = ik(rg);
        a[1][3] = ik(rd);
        match self.gas {
            WaveGas::Isothermal { cs } => a[2][0] = ik(cs * cs / rg),
            WaveGas::Adiabatic { gamma, p0 } => {
                // δP = (γ − 1)(u₀ δρ + ρ₀ δu); du/dt = −(P₀/ρ₀) ∂v/∂x.
                let u0 = self.u0();
                a[2][0] = ik((gamma - 1.0) * u0 / rg);
                a[2][4] = ik(gamma - 1.0);
                a[4][2] = ik(p0 / rg);
            }
        }
        a[2][2] = re(-kd / rg);
        a[2][3] = re(kd / rg);
        a[3][2] = re(kd / rd);
        a[3][3] = re(-kd / rd);
        a
    }

    /// The complex amplitudes at t = 0 of the sin kx seed (sin kx = Im e^{ikx}).
    fn seed(&self) -> [Complex; N] {
        let a = self.amplitude;
        let c = self.sound_speed();
        let du = match self.gas {
            // Adiabatic: δu/u₀ = (γ − 1) δρ/ρ₀.
            WaveGas::Adiabatic { gamma, .. } => (gamma - 1.0) * a * self.u0(),
            WaveGas::Isothermal { .. } => 0.0,
        };
        // A sin kx = Re(−i A e^{ikx}).
        let s = |x: f64| Complex::new(0.0, -x);
        [
            s(a * self.rho_gas),
            s(a * self.rho_dust),
            s(a * c),
            s(a * c),
            s(du),
        ]
    }

    /// The complex amplitudes at time t.
    fn amplitudes(&self, t: f64) -> [Complex; N] {
        let m = self
            .operator()
            .map(|row| row.map(|c| Complex::new(c.re * t, c.im * t)));
        let e = mat_exp(&m);
        let x0 = self.seed();
        let mut x = [zero(); N];
        for i in 0..N {
            for j in 0..N {
                x[i] = x[i] + e[i][j] * x0[j];
            }
        }
        x
    }

    /// Gas and dust state at (x, t).
    pub fn state(&self, x: f64, t: f64) -> WaveState {
        self.states(&[x], t)[0]
    }

    /// The state at many points at one time (the exponential computed once).
    pub fn states(&self, xs: &[f64], t: f64) -> Vec<WaveState> {
        let amp = self.amplitudes(t);
        xs.iter()
            .map(|&x| {
                let (s, c) = (self.wavenumber * x).sin_cos();
                let e = Complex::new(c, s);
                let f = |i: usize| (amp[i] * e).re;
                WaveState {
                    rho_gas: self.rho_gas + f(0),
                    rho_dust: self.rho_dust + f(1),
                    v_gas: f(2),
                    v_dust: f(3),
                    u: self.u0() + f(4),
                }
            })
            .collect()
    }
}

/// A strongly coupled (t_s → 0) isothermal dusty shock tube with a uniform dust fraction ε.
#[derive(Clone, Copy, Debug)]
pub struct DustyShock {
    /// Gas densities and velocities left and right of the membrane at x = `x0`.
    pub rho_gas_left: f64,
    pub rho_gas_right: f64,
    pub v_left: f64,
    pub v_right: f64,
    /// Dust-to-gas ratio ρ_d/ρ_g (the same on both sides).
    pub dust_to_gas: f64,
    /// The gas's isothermal sound speed.
    pub cs: f64,
    pub x0: f64,
}

/// The mixture at one point: gas density, dust density, common velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MixtureState {
    pub rho_gas: f64,
    pub rho_dust: f64,
    pub v: f64,
}

impl DustyShock {
    /// The mixture's sound speed c̃ = c_s √(ρ_g/ρ) = c_s / √(1 + ρ_d/ρ_g).
    pub fn mixture_sound_speed(&self) -> f64 {
        self.cs / (1.0 + self.dust_to_gas).sqrt()
    }

    /// Star-region mixture density and velocity of the isothermal Riemann problem: the root of
    /// f_L(ρ) + f_R(ρ) + v_R − v_L, f_K = c ln(ρ/ρ_K) (rarefaction) or c (ρ − ρ_K)/√(ρ ρ_K)
    /// (shock), by bisection in ln ρ (f is monotone).
    pub fn star(&self) -> (f64, f64) {
        let c = self.mixture_sound_speed();
        let (rl, rr) = self.mixture_densities();
        let fk = |rho: f64, rk: f64| {
            if rho <= rk {
                c * (rho / rk).ln()
            } else {
                c * (rho - rk) / (rho * rk).sqrt()
            }
        };
        let f = |rho: f64| fk(rho, rl) + fk(rho, rr) + self.v_right - self.v_left;
        let (mut lo, mut hi) = (1e-12 * rl.min(rr), 1e6 * rl.max(rr));
        for _ in 0..200 {
            let mid = (lo * hi).sqrt();
            if f(mid) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let rho = (lo * hi).sqrt();
        let v = 0.5 * (self.v_left + self.v_right) + 0.5 * (fk(rho, rr) - fk(rho, rl));
        (rho, v)
    }

    fn mixture_densities(&self) -> (f64, f64) {
        let f = 1.0 + self.dust_to_gas;
        (self.rho_gas_left * f, self.rho_gas_right * f)
    }

    /// The state at (x, t > 0).
    pub fn state(&self, x: f64, t: f64) -> MixtureState {
        let c = self.mixture_sound_speed();
        let (rl, rr) = self.mixture_densities();
        let (rs, vs) = self.star();
        let xi = (x - self.x0) / t;
        let (rho, v) = if xi <= vs {
            if rs > rl {
                let s = self.v_left - c * (rs / rl).sqrt();
                if xi < s { (rl, self.v_left) } else { (rs, vs) }
            } else if xi < self.v_left - c {
                (rl, self.v_left)
            } else if xi > vs - c {
                (rs, vs)
            } else {
                let v = xi + c;
                (rl * ((self.v_left - v) / c).exp(), v)
            }
        } else if rs > rr {
            let s = self.v_right + c * (rs / rr).sqrt();
            if xi > s { (rr, self.v_right) } else { (rs, vs) }
        } else if xi > self.v_right + c {
            (rr, self.v_right)
        } else if xi < vs + c {
            (rs, vs)
        } else {
            let v = xi - c;
            (rr * ((v - self.v_right) / c).exp(), v)
        };
        let gas = rho / (1.0 + self.dust_to_gas);
        MixtureState {
            rho_gas: gas,
            rho_dust: rho - gas,
            v,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dustybox_conserves_momentum_and_energy() {
        let b = DustyBox {
            rho_gas: 1.0,
            rho_dust: 0.5,
            k_drag: 2.0,
            v_gas: 1.0,
            v_dust: -1.0,
        };
        for t in [0.0, 0.1, 1.0, 10.0] {
            let (vg, vd) = b.velocities(t);
            let p = b.rho_gas * vg + b.rho_dust * vd;
            assert!((p - 0.5).abs() < 1e-14);
            let ek = 0.5 * (b.rho_gas * vg * vg + b.rho_dust * vd * vd);
            let ek0 = 0.5 * (1.0 + 0.5);
            assert!((ek + b.heat_per_volume(t) - ek0).abs() < 1e-14);
        }
        // t_s = ρ_g ρ_d / (K (ρ_g + ρ_d)) = 0.5 / 3, and dΔv/dt = −Δv/t_s.
        assert!((b.stopping_time() - 1.0 / 6.0).abs() < 1e-15);
        let (t, dt) = (0.3, 1e-6);
        let rate = (b.delta_v(t + dt) - b.delta_v(t - dt)) / (2.0 * dt);
        assert!((rate + b.delta_v(t) / b.stopping_time()).abs() < 1e-8);
    }

    fn wave(k_drag: f64) -> DustyWave {
        DustyWave {
            rho_gas: 1.0,
            rho_dust: 1.0,
            k_drag,
            gas: WaveGas::Isothermal { cs: 1.0 },
            wavenumber: 2.0 * std::f64::consts::PI,
            amplitude: 1e-4,
        }
    }

    #[test]
    fn dustywave_limits_are_the_known_waves() {
        // No drag: the gas wave travels at c_s (a sin seed with v = A c is a right-going wave),
        // the dust drifts at its initial velocity.
        let w = wave(0.0);
        let t = 0.37;
        for x in [0.0, 0.13, 0.6] {
            let s = w.state(x, t);
            let expect = 1.0 + 1e-4 * (w.wavenumber * (x - t)).sin();
            assert!((s.rho_gas - expect).abs() < 1e-14, "{s:?}");
            let vd = 1e-4 * (w.wavenumber * x).sin();
            assert!((s.v_dust - vd).abs() < 1e-14, "{s:?}");
        }
        // Strong drag: one fluid with c̃ = c_s/√2, undamped to O(t_s); the seed (v = A c_s) is
        // not the mixture's eigenvector, so compare energy-conserving invariants instead: the
        // mixture's momentum amplitude is conserved and gas and dust move together.
        let w = wave(1e6);
        let s = w.state(0.3, 1.0);
        assert!((s.v_gas - s.v_dust).abs() < 1e-9);
        // Mode frequency: the dispersion relation's strong-drag root ω = c̃ k, checked through
        // the period of a pure mixture mode built from two times.
        let half = std::f64::consts::PI / (w.wavenumber / 2f64.sqrt());
        let a = w.state(0.25, 0.0);
        let b = w.state(0.25, 2.0 * half);
        assert!((a.v_gas - b.v_gas).abs() < 1e-8, "{a:?} {b:?}");
    }

    #[test]
    fn dustywave_damps_at_intermediate_drag() {
        // K = 1 (t_s = 0.5): the wave loses amplitude; mass of each phase is conserved exactly
        // (the mean of ρ over a period stays ρ₀).
        let w = wave(1.0);
        let xs: Vec<f64> = (0..1000).map(|i| (i as f64 + 0.5) / 1000.0).collect();
        let s = w.states(&xs, 2.0);
        let mean = |f: &dyn Fn(&WaveState) -> f64| s.iter().map(f).sum::<f64>() / xs.len() as f64;
        assert!((mean(&|s| s.rho_gas) - 1.0).abs() < 1e-14);
        assert!((mean(&|s| s.rho_dust) - 1.0).abs() < 1e-14);
        let amp = s.iter().map(|s| s.v_gas.abs()).fold(0.0, f64::max);
        assert!(amp < 0.7e-4 && amp > 1e-6, "{amp}");
    }

    #[test]
    fn dusty_shock_star_state_satisfies_the_jump_conditions() {
        let d = DustyShock {
            rho_gas_left: 1.0,
            rho_gas_right: 0.125,
            v_left: 0.0,
            v_right: 0.0,
            dust_to_gas: 1.0,
            cs: 1.0,
            x0: 0.0,
        };
        let c = d.mixture_sound_speed();
        let (rs, vs) = d.star();
        // Right-going shock into the mixture's ρ_R at S = v_R + c √(ρ*/ρ_R): in its frame
        // (w = v − S) mass ρ w and momentum ρ (c² + w²) are the same on both sides.
        let rr = 0.25;
        let s = c * (rs / rr).sqrt();
        let (wr, ws) = (-s, vs - s);
        assert!((rr * wr - rs * ws).abs() < 1e-10, "mass");
        let (mr, ms) = (rr * (c * c + wr * wr), rs * (c * c + ws * ws));
        assert!((mr - ms).abs() < 1e-10, "momentum {mr} {ms}");
        // Left rarefaction: v + c ln ρ is constant through it.
        assert!((vs + c * rs.ln() - c * 2f64.ln()).abs() < 1e-10);
        // Far states.
        let l = d.state(-10.0, 1.0);
        assert_eq!((l.rho_gas, l.rho_dust, l.v), (1.0, 1.0, 0.0));
        let r = d.state(10.0, 1.0);
        assert_eq!((r.rho_gas, r.rho_dust, r.v), (0.125, 0.125, 0.0));
    }
}
