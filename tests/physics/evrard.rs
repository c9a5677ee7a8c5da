//! The Evrard collapse against an independent truth: a one-dimensional spherical Lagrangian
//! hydro solver with gravity (written here, sharing nothing with the SPH code), run at a
//! resolution where its own profiles have converged, as the shock tubes have the exact Riemann
//! solver.

use glam::DVec3;
use phasma::integrate::{Simulation, TimestepOptions};
use phasma::scenes::evrard::Evrard;
use std::f64::consts::PI;

/// A spherical Lagrangian hydro solution: equal-mass shells, velocities on the shells'
/// boundaries, density and energy in the shells (a staggered mesh, von Neumann–Richtmyer
/// viscosity with a linear term), gravity from the mass inside each boundary, a kick–drift–kick
/// leapfrog with the energy equation integrated with the time-centred pressure.
struct Lagrangian {
    gamma: f64,
    g: f64,
    /// Boundary radii r_0 = 0 < r_1 < … < r_N and velocities.
    r: Vec<f64>,
    v: Vec<f64>,
    /// Shell masses, specific energies and densities.
    dm: Vec<f64>,
    u: Vec<f64>,
    rho: Vec<f64>,
    time: f64,
}

impl Lagrangian {
    /// Evrard's sphere (mass, radius, u₀ in units of GM/R, γ) in `shells` equal-mass shells:
    /// M(r) = M (r/R)², so the k-th boundary sits at R √(k/N).
    fn evrard(shells: usize, mass: f64, radius: f64, u0: f64, gamma: f64, g: f64) -> Self {
        let r: Vec<f64> = (0..=shells)
            .map(|k| radius * (k as f64 / shells as f64).sqrt())
            .collect();
        let mut s = Lagrangian {
            gamma,
            g,
            v: vec![0.0; shells + 1],
            dm: vec![mass / shells as f64; shells],
            u: vec![u0 * g * mass / radius; shells],
            rho: vec![0.0; shells],
            r,
            time: 0.0,
        };
        s.densities();
        s
    }

    fn densities(&mut self) {
        for k in 0..self.dm.len() {
            let vol = 4.0 / 3.0 * PI * (self.r[k + 1].powi(3) - self.r[k].powi(3));
            self.rho[k] = self.dm[k] / vol;
        }
    }

    fn pressure(&self, k: usize) -> f64 {
        (self.gamma - 1.0) * self.rho[k] * self.u[k]
    }

    /// Artificial viscosity of shell k (compression only).
    fn viscosity(&self, k: usize) -> f64 {
        let dv = self.v[k + 1] - self.v[k];
        if dv >= 0.0 {
            return 0.0;
        }
        let c = (self.gamma * (self.gamma - 1.0) * self.u[k]).sqrt();
        self.rho[k] * (2.0 * dv * dv + 0.5 * c * dv.abs())
    }

    /// The boundaries' accelerations from the pressure (and viscosity) jumps and gravity.
    fn accelerations(&self) -> Vec<f64> {
        let n = self.dm.len();
        let total: Vec<f64> = (0..n)
            .map(|k| self.pressure(k) + self.viscosity(k))
            .collect();
        let mut a = vec![0.0; n + 1];
        let mut inside = 0.0;
        for k in 1..=n {
            inside += self.dm[k - 1];
            let outer = if k < n { total[k] } else { 0.0 };
            let node_mass = 0.5 * (self.dm[k - 1] + if k < n { self.dm[k] } else { 0.0 });
            let r = self.r[k];
            a[k] =
                -4.0 * PI * r * r * (outer - total[k - 1]) / node_mass - self.g * inside / (r * r);
        }
        a
    }

    /// A Courant limit of every shell (sound and compression, C = 0.05: the energy error of the
    /// viscous heating falls as dt) and a free-fall limit of every
    /// boundary (a hundredth of √(r/g)).
    fn timestep(&self) -> f64 {
        let mut inside = 0.0;
        let mut fall = f64::INFINITY;
        for k in 1..self.r.len() {
            inside += self.dm[k - 1];
            let r = self.r[k];
            fall = fall.min(0.01 * (r * r * r / (self.g * inside)).sqrt());
        }
        (0..self.dm.len())
            .map(|k| {
                let dr = self.r[k + 1] - self.r[k];
                let c = (self.gamma * (self.gamma - 1.0) * self.u[k]).sqrt();
                let dv = (self.v[k + 1] - self.v[k]).abs();
                0.05 * dr / (c + 2.0 * dv)
            })
            .fold(fall, f64::min)
    }

    /// One kick–drift–kick step of length dt.
    fn step(&mut self, dt: f64) {
        let a = self.accelerations();
        for (v, a) in self.v.iter_mut().zip(&a) {
            *v += 0.5 * dt * a;
        }
        // The viscosity and the old pressure over the drift's volume change, then once more with
        // the pressure at the middle of the step.
        let n = self.dm.len();
        let q: Vec<f64> = (0..n).map(|k| self.viscosity(k)).collect();
        let p0: Vec<f64> = (0..n).map(|k| self.pressure(k)).collect();
        let vol = |r: &[f64], k: usize| 4.0 / 3.0 * PI * (r[k + 1].powi(3) - r[k].powi(3));
        let old: Vec<f64> = (0..n).map(|k| vol(&self.r, k)).collect();
        for k in 1..self.r.len() {
            self.r[k] += dt * self.v[k];
        }
        self.densities();
        let u0 = self.u.clone();
        for _ in 0..2 {
            for k in 0..n {
                let dv = vol(&self.r, k) - old[k];
                let p_mid = 0.5 * (p0[k] + self.pressure(k));
                self.u[k] = u0[k] - (p_mid + q[k]) * dv / self.dm[k];
            }
        }
        let a = self.accelerations();
        for (v, a) in self.v.iter_mut().zip(&a) {
            *v += 0.5 * dt * a;
        }
        self.time += dt;
    }

    fn run_to(&mut self, t_end: f64) {
        while self.time < t_end {
            let dt = self.timestep().min(t_end - self.time);
            self.step(dt);
        }
    }

    /// Kinetic, thermal and potential energy.
    fn energies(&self) -> (f64, f64, f64) {
        let n = self.dm.len();
        let mut kinetic = 0.0;
        for k in 1..=n {
            let node_mass = 0.5 * (self.dm[k - 1] + if k < n { self.dm[k] } else { 0.0 });
            kinetic += 0.5 * node_mass * self.v[k] * self.v[k];
        }
        let thermal: f64 = self.dm.iter().zip(&self.u).map(|(m, u)| m * u).sum();
        // The potential energy the scheme's forces derive from: each boundary's share of the
        // mass as a thin shell feeling the mass inside it, −Σ G M(<r_k) m_k / r_k.
        let mut inside = 0.0;
        let mut potential = 0.0;
        for k in 1..=n {
            inside += self.dm[k - 1];
            let node_mass = 0.5 * (self.dm[k - 1] + if k < n { self.dm[k] } else { 0.0 });
            potential -= self.g * inside * node_mass / self.r[k];
        }
        (kinetic, thermal, potential)
    }

    /// ρ, v_r and P at radius r: linear between shell middles (ρ, P) and between boundaries (v).
    fn profile(&self, r: f64) -> (f64, f64, f64) {
        let n = self.dm.len();
        let mids: Vec<f64> = (0..n)
            .map(|k| (0.5 * (self.r[k].powi(3) + self.r[k + 1].powi(3))).cbrt())
            .collect();
        let lerp = |xs: &[f64], f: &dyn Fn(usize) -> f64| {
            let j = xs.partition_point(|&x| x < r);
            if j == 0 {
                f(0)
            } else if j >= xs.len() {
                f(xs.len() - 1)
            } else {
                let t = (r - xs[j - 1]) / (xs[j] - xs[j - 1]);
                f(j - 1) * (1.0 - t) + f(j) * t
            }
        };
        (
            lerp(&mids, &|k| self.rho[k]),
            lerp(&self.r, &|k| self.v[k]),
            lerp(&mids, &|k| self.pressure(k)),
        )
    }
}

/// The relative L1 errors of ρ, v_r and P of the SPH particles against the reference, in
/// logarithmic radial bins between r_min and r_max: Σ_b |⟨f⟩_b − ⟨f_ref⟩_b| / Σ_b |⟨f_ref⟩_b|,
/// both averaged over the same particles (the reference at each particle's radius).
fn profile_errors(
    sim: &Simulation<DVec3>,
    reference: &Lagrangian,
    r_min: f64,
    r_max: f64,
) -> [f64; 3] {
    const BINS: usize = 30;
    let p = &sim.particles;
    let gamma = 5.0 / 3.0;
    let mut sums = [[0.0f64; 6]; BINS];
    let mut count = [0.0f64; BINS];
    let u = p.u.as_ref().expect("adiabatic gas has u");
    for (i, &u) in u.iter().enumerate() {
        let r = p.x[i].length();
        if r <= r_min || r >= r_max {
            continue;
        }
        let b = ((r / r_min).ln() / (r_max / r_min).ln() * BINS as f64) as usize;
        let vr = p.v[i].dot(p.x[i]) / r;
        let pressure = (gamma - 1.0) * p.rho[i] * u;
        let (rho_ref, v_ref, p_ref) = reference.profile(r);
        let row = [p.rho[i], vr, pressure, rho_ref, v_ref, p_ref];
        for (s, v) in sums[b].iter_mut().zip(row) {
            *s += v;
        }
        count[b] += 1.0;
    }
    let mut out = [0.0; 3];
    for (q, o) in out.iter_mut().enumerate() {
        let (mut num, mut den) = (0.0, 0.0);
        for b in 0..BINS {
            if count[b] > 0.0 {
                num += (sums[b][q] - sums[b][q + 3]).abs() / count[b];
                den += sums[b][q + 3].abs() / count[b];
            }
        }
        *o = num / den;
    }
    out
}

/// What an SPH collapse of `n` lattice spacings across did: its profiles' errors against the
/// reference at t = 0.8, its energies then, and the largest change of the total energy over
/// |E_pot(0)| up to `t_end`.
struct Collapse {
    particles: usize,
    errors: [f64; 3],
    kinetic: f64,
    energy_change: f64,
}

fn collapse(n: usize, t_end: f64, reference: &Lagrangian) -> Collapse {
    let scene = Evrard {
        n,
        ..Evrard::default()
    };
    let mut sim = scene.build_3d().expect("evrard builds");
    sim.set_timestep(TimestepOptions::default())
        .expect("global steps");
    sim.initialise();
    let first = sim.diagnostics();
    let mut largest = 0.0f64;
    let mut at = None;
    for t in [0.8, t_end] {
        while sim.time < t {
            sim.step(t);
            let d = sim.diagnostics();
            largest = largest.max((d.total_energy - first.total_energy).abs());
        }
        if at.is_none() {
            at = Some((
                profile_errors(&sim, reference, 0.03, 0.9),
                sim.diagnostics().kinetic,
            ));
        }
    }
    let (errors, kinetic) = at.expect("t = 0.8 reached");
    Collapse {
        particles: sim.particles.len(),
        errors,
        kinetic,
        energy_change: largest / first.potential.abs(),
    }
}

/// A cold shell's radius at t after falling from r₀ around a mass M (the exact solution the
/// freefall scene has: r₀ cos²β, its free-fall time (π/2) √(r₀³/(2GM))).
fn free_fall_radius(r0: f64, mass: f64, t: f64) -> f64 {
    use phasma::scenes::freefall::{free_fall_time, shell_factor};
    r0 * shell_factor(t, free_fall_time(r0, mass, 1.0))
}

/// The reference itself: energy conserved, the exact free fall where it is cold, and converged
/// in resolution at t = 0.8 where the SPH run is compared with it.
#[test]
fn the_lagrangian_reference_falls_freely_when_cold_conserves_energy_and_has_converged() {
    // Cold (u₀ = 10⁻⁹): every boundary falls as a shell around the mass inside it.
    let mut cold = Lagrangian::evrard(400, 1.0, 1.0, 1e-9, 5.0 / 3.0, 1.0);
    cold.run_to(0.4);
    for k in [40, 100, 250, 400] {
        let r0 = (k as f64 / 400.0).sqrt();
        let exact = free_fall_radius(r0, r0 * r0, 0.4);
        assert!(
            (cold.r[k] / exact - 1.0).abs() < 1e-5,
            "cold boundary {k}: r = {} against {exact}",
            cold.r[k]
        );
    }
    let mut coarse = Lagrangian::evrard(800, 1.0, 1.0, 0.05, 5.0 / 3.0, 1.0);
    let mut fine = Lagrangian::evrard(1600, 1.0, 1.0, 0.05, 5.0 / 3.0, 1.0);
    let e0 = fine.energies();
    // The 1/r sphere's potential energy is −(2/3) GM²/R (the shells' sum to first order in 1/N).
    assert!((e0.2 + 2.0 / 3.0).abs() < 2e-3, "W(0) = {}", e0.2);
    coarse.run_to(0.8);
    fine.run_to(0.8);
    let (k, th, w) = fine.energies();
    let de = ((k + th + w) - (e0.0 + e0.1 + e0.2)).abs() / e0.2.abs();
    println!(
        "reference at t = 0.8: E_kin {k:.4}, E_th {th:.4}, E_pot {w:.4}; energy change {de:.2e} of |W(0)|"
    );
    assert!(
        de < 1e-3,
        "the reference's energy changed by {de:.2e} of |W(0)|"
    );
    let (mut num, mut den) = ([0.0; 3], [0.0; 3]);
    for k in 0..300 {
        let r = 0.03 * (0.9f64 / 0.03).powf((k as f64 + 0.5) / 300.0);
        let (a, b) = (coarse.profile(r), fine.profile(r));
        for (q, (x, y)) in [(a.0, b.0), (a.1, b.1), (a.2, b.2)].into_iter().enumerate() {
            num[q] += (x - y).abs();
            den[q] += y.abs();
        }
    }
    for (q, name) in ["ρ", "v_r", "P"].iter().enumerate() {
        let d = num[q] / den[q];
        println!("reference, 800 against 1600 shells: {name} differs by {d:.2e}");
        assert!(
            d < 0.02,
            "the reference has not converged in {name}: {d:.2e}"
        );
    }
}

/// SPH against the reference at t = 0.8 at two resolutions: closer at the finer one in ρ, v_r
/// and P, and energy conserved through the bounce (t = 1.2).
#[test]
fn the_evrard_collapse_conserves_energy_through_the_bounce_and_converges_to_the_reference() {
    let mut reference = Lagrangian::evrard(1600, 1.0, 1.0, 0.05, 5.0 / 3.0, 1.0);
    reference.run_to(0.8);
    let k_ref = reference.energies().0;
    let coarse = collapse(16, 1.2, &reference);
    let fine = collapse(24, 0.8, &reference);
    for c in [&coarse, &fine] {
        println!(
            "{} particles: L1 errors at t = 0.8 ρ {:.3}, v_r {:.3}, P {:.3}; E_kin {:.4} (reference {k_ref:.4}); \
             largest energy change {:.2e} of |W(0)|",
            c.particles, c.errors[0], c.errors[1], c.errors[2], c.kinetic, c.energy_change
        );
        assert!(
            c.energy_change < 1e-3,
            "energy changed by {:.2e} of |W(0)|",
            c.energy_change
        );
    }
    for (q, name) in ["ρ", "v_r", "P"].iter().enumerate() {
        assert!(
            fine.errors[q] < 0.85 * coarse.errors[q],
            "{name}: no convergence ({:.3} at {} particles, {:.3} at {})",
            coarse.errors[q],
            coarse.particles,
            fine.errors[q],
            fine.particles
        );
    }
    // Measured 0.42, 0.26, 0.57 at 10 228 particles (0.33, 0.20, 0.44 at 24 242): SPH smooths
    // the core over h and lags the reference's collapse, less so as N grows.
    assert!(fine.errors[0] < 0.5 && fine.errors[1] < 0.32 && fine.errors[2] < 0.65);
    assert!((fine.kinetic - k_ref).abs() < 0.8 * (coarse.kinetic - k_ref).abs());
}
