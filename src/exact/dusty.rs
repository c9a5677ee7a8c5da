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

type Matrix = Vec<Vec<Complex>>;

fn zero() -> Complex {
    Complex::new(0.0, 0.0)
}

fn mat_mul(a: &Matrix, b: &Matrix) -> Matrix {
    let n = a.len();
    let mut c = vec![vec![zero(); n]; n];
    for i in 0..n {
        for j in 0..n {
            let mut s = zero();
            for k in 0..n {
                s = s + a[i][k] * b[k][j];
            }
            c[i][j] = s;
        }
    }
    c
}

fn scaled(m: &Matrix, x: f64) -> Matrix {
    m.iter()
        .map(|row| {
            row.iter()
                .map(|c| Complex::new(c.re * x, c.im * x))
                .collect()
        })
        .collect()
}

/// exp(M) by scaling and squaring with a Taylor series (M's norm brought below 1/2 first).
fn mat_exp(m: &Matrix) -> Matrix {
    let n = m.len();
    let norm = m
        .iter()
        .map(|row| row.iter().map(|c| c.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let squarings = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as u32
    } else {
        0
    };
    let a = scaled(m, 0.5f64.powi(squarings as i32));
    let identity: Matrix = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| Complex::new(if i == j { 1.0 } else { 0.0 }, 0.0))
                .collect()
        })
        .collect();
    let mut result = identity.clone();
    let mut term = identity;
    for k in 1..30 {
        term = scaled(&mat_mul(&term, &a), 1.0 / k as f64);
        for i in 0..n {
            for j in 0..n {
                result[i][j] = result[i][j] + term[i][j];
            }
        }
    }
    for _ in 0..squarings {
        result = mat_mul(&result, &result);
    }
    result
}

/// A linear wave in gas with several grain species, each coupled to the gas by its own
/// constant drag coefficient K_k (Laibe & Price 2014c): ∂v_k/∂t = −(K_k/ρ_k)(v_k − v_g) and
/// ρ_g ∂v_g/∂t = −∂P/∂x + Σ_k K_k (v_k − v_g). Seeded as [`DustyWave`]: every density
/// ρ₀(1 + A sin kx), every velocity A c sin kx.
#[derive(Clone, Debug)]
pub struct MultigrainWave {
    pub rho_gas: f64,
    /// (ρ_k, K_k) of each species.
    pub dust: Vec<(f64, f64)>,
    pub gas: WaveGas,
    pub wavenumber: f64,
    pub amplitude: f64,
}

/// The amplitudes of a [`MultigrainWave`] at the last time asked for.
pub type WaveCache = std::sync::Mutex<Option<(f64, Vec<Complex>)>>;

/// The gas and every species at one point.
#[derive(Clone, Debug, PartialEq)]
pub struct MultigrainState {
    pub rho_gas: f64,
    pub v_gas: f64,
    pub u: f64,
    /// ρ_k of each species.
    pub rho_dust: Vec<f64>,
    /// v_k of each species.
    pub v_dust: Vec<f64>,
}

impl MultigrainWave {
    fn one(&self) -> DustyWave {
        DustyWave {
            rho_gas: self.rho_gas,
            rho_dust: self.dust.first().map_or(0.0, |d| d.0),
            k_drag: self.dust.first().map_or(0.0, |d| d.1),
            gas: self.gas,
            wavenumber: self.wavenumber,
            amplitude: self.amplitude,
        }
    }

    /// The linear operator for the complex amplitudes of e^{ikx}, in the order
    /// (ρ̂_g, ρ̂_1 … ρ̂_N, v̂_g, v̂_1 … v̂_N, û).
    fn operator(&self) -> Matrix {
        let nd = self.dust.len();
        let size = 2 * nd + 3;
        let (rg_i, vg_i, u_i) = (0, nd + 1, 2 * nd + 2);
        let k = self.wavenumber;
        let ik = |s: f64| Complex::new(0.0, -k * s); // −ik s
        let re = |s: f64| Complex::new(s, 0.0);
        let rg = self.rho_gas;
        let mut a = vec![vec![zero(); size]; size];
        a[rg_i][vg_i] = ik(rg);
        match self.gas {
            WaveGas::Isothermal { cs } => a[vg_i][rg_i] = ik(cs * cs / rg),
            WaveGas::Adiabatic { gamma, p0 } => {
                // δP = (γ − 1)(u₀ δρ + ρ₀ δu); du/dt = −(P₀/ρ₀) ∂v/∂x.
                let u0 = self.one().u0();
                a[vg_i][rg_i] = ik((gamma - 1.0) * u0 / rg);
                a[vg_i][u_i] = ik(gamma - 1.0);
                a[u_i][vg_i] = ik(p0 / rg);
            }
        }
        for (s, &(rd, kd)) in self.dust.iter().enumerate() {
            let (r_i, v_i) = (1 + s, vg_i + 1 + s);
            a[r_i][v_i] = ik(rd);
            a[vg_i][vg_i] = a[vg_i][vg_i] + re(-kd / rg);
            a[vg_i][v_i] = re(kd / rg);
            a[v_i][vg_i] = re(kd / rd);
            a[v_i][v_i] = re(-kd / rd);
        }
        a
    }

    /// The complex amplitudes at time t of the sin kx seed (A sin kx = Re(−i A e^{ikx})).
    fn amplitudes(&self, t: f64) -> Vec<Complex> {
        let nd = self.dust.len();
        let a = self.amplitude;
        let one = self.one();
        let c = one.sound_speed();
        let du = match self.gas {
            // Adiabatic: δu/u₀ = (γ − 1) δρ/ρ₀.
            WaveGas::Adiabatic { gamma, .. } => (gamma - 1.0) * a * one.u0(),
            WaveGas::Isothermal { .. } => 0.0,
        };
        let s = |x: f64| Complex::new(0.0, -x);
        let mut x0 = vec![s(a * self.rho_gas)];
        x0.extend(self.dust.iter().map(|d| s(a * d.0)));
        x0.extend((0..=nd).map(|_| s(a * c)));
        x0.push(s(du));
        let e = mat_exp(&scaled(&self.operator(), t));
        (0..x0.len())
            .map(|i| (0..x0.len()).fold(zero(), |acc, j| acc + e[i][j] * x0[j]))
            .collect()
    }

    /// The gas's sound speed.
    pub fn sound_speed(&self) -> f64 {
        self.one().sound_speed()
    }

    /// The state at many points at one time (the exponential computed once).
    pub fn states(&self, xs: &[f64], t: f64) -> Vec<MultigrainState> {
        let amp = self.amplitudes(t);
        xs.iter().map(|&x| self.state_from(&amp, x)).collect()
    }

    /// The state at (x, t), keeping the last time's amplitudes in `cache` (for curves drawn
    /// point by point).
    pub fn state_cached(&self, cache: &WaveCache, x: f64, t: f64) -> MultigrainState {
        let mut c = cache.lock().unwrap_or_else(|e| e.into_inner());
        if c.as_ref().is_none_or(|(tc, _)| *tc != t) {
            *c = Some((t, self.amplitudes(t)));
        }
        let (_, amp) = c.as_ref().expect("filled above");
        self.state_from(amp, x)
    }

    fn state_from(&self, amp: &[Complex], x: f64) -> MultigrainState {
        let nd = self.dust.len();
        let (s, c) = (self.wavenumber * x).sin_cos();
        let e = Complex::new(c, s);
        let f = |i: usize| (amp[i] * e).re;
        MultigrainState {
            rho_gas: self.rho_gas + f(0),
            v_gas: f(nd + 1),
            u: self.one().u0() + f(2 * nd + 2),
            rho_dust: (0..nd).map(|s| self.dust[s].0 + f(1 + s)).collect(),
            v_dust: (0..nd).map(|s| f(nd + 2 + s)).collect(),
        }
    }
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

    /// The same wave as a one-species [`MultigrainWave`].
    pub fn multigrain(&self) -> MultigrainWave {
        MultigrainWave {
            rho_gas: self.rho_gas,
            dust: vec![(self.rho_dust, self.k_drag)],
            gas: self.gas,
            wavenumber: self.wavenumber,
            amplitude: self.amplitude,
        }
    }

    /// Gas and dust state at (x, t).
    pub fn state(&self, x: f64, t: f64) -> WaveState {
        self.states(&[x], t)[0]
    }

    /// The state at many points at one time (the exponential computed once).
    pub fn states(&self, xs: &[f64], t: f64) -> Vec<WaveState> {
        self.multigrain()
            .states(xs, t)
            .into_iter()
            .map(|s| WaveState {
                rho_gas: s.rho_gas,
                rho_dust: s.rho_dust[0],
                v_gas: s.v_gas,
                v_dust: s.v_dust[0],
                u: s.u,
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

    #[test]
    fn a_species_split_in_two_halves_is_the_same_wave() {
        // Two species of ρ/2 and K/2 each move exactly as one of ρ and K.
        let one = MultigrainWave {
            rho_gas: 1.0,
            dust: vec![(0.8, 30.0)],
            gas: WaveGas::Isothermal { cs: 1.0 },
            wavenumber: 2.0 * std::f64::consts::PI,
            amplitude: 1e-3,
        };
        let two = MultigrainWave {
            dust: vec![(0.4, 15.0), (0.4, 15.0)],
            ..one.clone()
        };
        let xs = [0.1, 0.37, 0.8];
        for t in [0.3, 1.7] {
            for (a, b) in one.states(&xs, t).iter().zip(two.states(&xs, t)) {
                assert!((a.v_gas - b.v_gas).abs() < 1e-15);
                assert!((a.v_dust[0] - b.v_dust[1]).abs() < 1e-15);
                assert!((a.rho_dust[0] - 2.0 * b.rho_dust[1]).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn strongly_coupled_species_move_with_the_gas_at_the_mixture_sound_speed() {
        // Two species, both with t_s ≪ the period: the mixture is one gas of sound speed
        // c̃ = c √(ρ_g/ρ). The seed splits into a right- and a left-going wave at ±c̃, so after
        // λ/c̃ every field is back to the seed and after half of that reversed.
        let w = MultigrainWave {
            rho_gas: 1.0,
            dust: vec![(0.5, 1e6), (1.5, 1e6)],
            gas: WaveGas::Isothermal { cs: 1.0 },
            wavenumber: 2.0 * std::f64::consts::PI,
            amplitude: 1e-3,
        };
        let c_mix = (1.0f64 / 3.0).sqrt();
        let period = 1.0 / c_mix;
        let s = &w.states(&[0.25], period)[0];
        // At t = period every field is back where it started (to the drag's damping, tiny).
        assert!((s.rho_gas - 1.001).abs() < 1e-6, "{s:?}");
        for k in 0..2 {
            assert!((s.v_dust[k] - s.v_gas).abs() < 1e-6);
        }
        // Half a period later it is reversed.
        let s = &w.states(&[0.25], 0.5 * period)[0];
        assert!((s.rho_gas - 0.999).abs() < 1e-6, "{s:?}");
    }
}
