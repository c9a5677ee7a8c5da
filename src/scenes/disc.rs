//! An accretion disc around a star, set up as PHANTOM's `setdisc` does: surface density
//! Σ ∝ R^(−p) between R_in and R_out (with the inner taper 1 − √(R_in/R)), a locally isothermal
//! gas with c_s ∝ R^(−q) and aspect ratio H/R at R_0, a vertical Gaussian ρ ∝ exp(−z²/2H²) in
//! hydrostatic balance, and orbits that are Keplerian corrected for the pressure gradient
//! (v_φ² = R ∂Φ/∂R + (R/ρ) ∂P/∂R at each particle's R and z). The star is an external point
//! mass (G M = 1 by default); the disc may be tilted for warps.
//!
//! Particles are placed quietly rather than at random: the i-th of N takes the radius that
//! holds a fraction (i + ½)/N of the disc's mass, and azimuth and height from the R2
//! low-discrepancy sequence (Roberts 2018), so annuli hold their share of mass to one particle.
//!
//! Viscosity: `alpha_ss` sets the disc viscosity (`shock.disc_viscosity`) to the α_AV that gives
//! that Shakura–Sunyaev α for the resolution, α_AV = 10 α_SS H/⟨h⟩ (Lodato & Price 2010), and it
//! is logged; `alpha_ss = 0` keeps `[shock]` as given.

use crate::boundary::Domain;
use crate::eos::Eos;
use crate::external::ExternalForces;
use crate::hydro::ShockCapturing;
use crate::integrate::Simulation;
use crate::options::{Range, Visitor};
use crate::output::render_spec::{Plane, RenderSpec};
use crate::particles::Particles;
use crate::scenes::AnySimulation;
use glam::DVec3;
use phasma_render::Kernel;
use std::f64::consts::PI;

#[derive(Clone, Debug, PartialEq)]
pub struct DiscScene {
    /// Gas particles.
    pub n: usize,
    pub r_in: f64,
    pub r_out: f64,
    /// Reference radius of H/R and of the sound speed.
    pub r0: f64,
    /// Σ ∝ R^(−p).
    pub p: f64,
    /// c_s ∝ R^(−q).
    pub q: f64,
    /// H/R at R_0.
    pub h_over_r: f64,
    pub disc_mass: f64,
    /// G M of the star.
    pub gm: f64,
    /// Multiply Σ by 1 − √(R_in/R) (a zero-torque inner edge).
    pub inner_taper: bool,
    /// Inclination of the disc about the x axis, in degrees.
    pub tilt: f64,
    /// Target Shakura–Sunyaev α (0: the [shock] settings as given).
    pub alpha_ss: f64,
    /// Gas closer to the star than this is accreted.
    pub accretion_radius: f64,
    pub kernel: Kernel,
    pub hfact: Option<f64>,
    pub gamma: f64,
    pub shock: ShockCapturing,
    pub t_end: f64,
}

impl Default for DiscScene {
    fn default() -> Self {
        DiscScene {
            n: 100_000,
            r_in: 0.25,
            r_out: 2.5,
            r0: 1.0,
            p: 1.0,
            q: 0.25,
            h_over_r: 0.05,
            disc_mass: 0.01,
            gm: 1.0,
            inner_taper: true,
            tilt: 0.0,
            alpha_ss: 0.005,
            accretion_radius: 0.25,
            kernel: Kernel::CubicM4,
            hfact: None,
            gamma: 5.0 / 3.0,
            shock: ShockCapturing {
                beta: 2.0,
                ..ShockCapturing::default()
            },
            // Two orbits at R_0.
            t_end: 4.0 * PI,
        }
    }
}

/// Acklam's rational approximation to the inverse of the standard normal CDF (relative error
/// below 1.2e-9), for the vertical placement.
fn inverse_normal(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

impl DiscScene {
    /// Σ(R) up to its normalisation.
    fn sigma_shape(&self, r: f64) -> f64 {
        if r < self.r_in || r > self.r_out {
            return 0.0;
        }
        let taper = if self.inner_taper {
            (1.0 - (self.r_in / r).sqrt()).max(0.0)
        } else {
            1.0
        };
        (r / self.r0).powf(-self.p) * taper
    }

    /// The sound speed at R_0: H/R × v_K.
    pub fn cs0(&self) -> f64 {
        self.h_over_r * (self.gm / self.r0).sqrt()
    }

    pub fn eos(&self) -> Eos {
        Eos::LocallyIsothermal {
            cs0: self.cs0(),
            r0: self.r0,
            q: self.q,
            sink: None,
        }
    }

    pub fn sound_speed(&self, r: f64) -> f64 {
        self.cs0() * (r / self.r0).powf(-self.q)
    }

    /// The scale height H = c_s/Ω.
    pub fn scale_height(&self, r: f64) -> f64 {
        self.sound_speed(r) / (self.gm / (r * r * r)).sqrt()
    }

    /// The orbital period at R_0.
    pub fn period(&self) -> f64 {
        2.0 * PI * (self.r0.powi(3) / self.gm).sqrt()
    }

    /// The cumulative mass fraction on a table of radii (trapezoids in R), for the placement and
    /// the normalisation: (radii, cumulative ∫ 2πRΣ_shape dR).
    fn mass_table(&self) -> (Vec<f64>, Vec<f64>) {
        let n = 8192;
        let radii: Vec<f64> = (0..=n)
            .map(|i| self.r_in + (self.r_out - self.r_in) * i as f64 / n as f64)
            .collect();
        let mut cum = vec![0.0; n + 1];
        for i in 1..=n {
            let (a, b) = (radii[i - 1], radii[i]);
            let f = |r: f64| 2.0 * PI * r * self.sigma_shape(r);
            cum[i] = cum[i - 1] + 0.5 * (f(a) + f(b)) * (b - a);
        }
        (radii, cum)
    }

    /// The surface density Σ(R) of the set-up.
    pub fn sigma(&self, r: f64) -> f64 {
        let (_, cum) = self.mass_table();
        self.disc_mass * self.sigma_shape(r) / cum[cum.len() - 1]
    }

    /// ρ(R, z) of the set-up: Σ/(√(2π) H) exp(−z²/2H²).
    pub fn density(&self, r: f64, z: f64, sigma_norm: f64) -> f64 {
        let h = self.scale_height(r);
        sigma_norm * self.sigma_shape(r) / ((2.0 * PI).sqrt() * h) * (-0.5 * z * z / (h * h)).exp()
    }

    /// v_φ² at (R, z): gravity's R·g_R and the pressure term (R/ρ) ∂P/∂R = c_s² ∂ln P/∂ln R,
    /// with ln P = −2q ln R + ln Σ − ln H − z²/2H² and H ∝ R^(3/2 − q):
    /// ∂ln P/∂ln R = −2q − p + ½√(R_in/R)/(1 − √(R_in/R)) (the taper) − (3/2 − q)(1 − z²/H²).
    pub fn v_phi_squared(&self, r: f64, z: f64) -> f64 {
        let h = self.scale_height(r);
        let taper = if self.inner_taper {
            let s = (self.r_in / r).sqrt();
            0.5 * s / (1.0 - s).max(f64::MIN_POSITIVE)
        } else {
            0.0
        };
        let dlnp = -2.0 * self.q - self.p + taper - (1.5 - self.q) * (1.0 - z * z / (h * h));
        let gravity = self.gm * r * r / (r * r + z * z).powf(1.5);
        (gravity + self.sound_speed(r).powi(2) * dlnp).max(0.0)
    }

    fn validate(&self) -> Result<(), String> {
        if !(self.r_in > 0.0 && self.r_out > self.r_in) {
            return Err(format!(
                "setup.r_in and setup.r_out need 0 < r_in < r_out, got {} and {}",
                self.r_in, self.r_out
            ));
        }
        if self.n < 100 {
            return Err(format!("setup.n must be at least 100, got {}", self.n));
        }
        if self.accretion_radius > self.r_in {
            return Err(format!(
                "setup.accretion_radius = {} is beyond setup.r_in = {}: the star would swallow \
                 the inner disc at the first step",
                self.accretion_radius, self.r_in
            ));
        }
        if self.t_end.is_nan() || self.t_end <= 0.0 {
            return Err(format!("time.t_end must be > 0, got {}", self.t_end));
        }
        Ok(())
    }

    pub fn build(&self) -> Result<AnySimulation, String> {
        self.build_3d().map(AnySimulation::Three)
    }

    pub fn build_3d(&self) -> Result<Simulation<DVec3>, String> {
        self.validate()?;
        let (radii, cum) = self.mass_table();
        let total = cum[cum.len() - 1];
        let sigma_norm = self.disc_mass / total;
        let n = self.n;
        let m = self.disc_mass / n as f64;
        let mut shock = self.shock;
        let hfact = self.hfact.unwrap_or(self.kernel.default_hfact());
        // The R2 sequence's two coefficients (1/g, 1/g², g the plastic number).
        let g = 1.324_717_957_244_746_f64;
        let (a1, a2) = (1.0 / g, 1.0 / (g * g));
        let tilt = self.tilt.to_radians();
        let (ct, st) = (tilt.cos(), tilt.sin());
        let rotate = |v: DVec3| DVec3::new(v.x, ct * v.y - st * v.z, st * v.y + ct * v.z);
        let mut x = Vec::with_capacity(n);
        let mut v = Vec::with_capacity(n);
        let mut h = Vec::with_capacity(n);
        let mut h_over_scale = 0.0;
        for i in 0..n {
            // The radius holding a fraction (i + ½)/N of the mass.
            let target = (i as f64 + 0.5) / n as f64 * total;
            let k = cum.partition_point(|&c| c < target).clamp(1, cum.len() - 1);
            let f = (target - cum[k - 1]) / (cum[k] - cum[k - 1]).max(f64::MIN_POSITIVE);
            let r = radii[k - 1] + f * (radii[k] - radii[k - 1]);
            let u2 = (0.5 + a1 * i as f64).fract();
            let u3 = (0.5 + a2 * i as f64).fract();
            let phi = 2.0 * PI * u2;
            let hz = self.scale_height(r);
            let z = hz * inverse_normal(u3.clamp(1e-12, 1.0 - 1e-12));
            let pos = DVec3::new(r * phi.cos(), r * phi.sin(), z);
            let vphi = self.v_phi_squared(r, z).sqrt();
            let vel = DVec3::new(-vphi * phi.sin(), vphi * phi.cos(), 0.0);
            let rho = self.density(r, z, sigma_norm).max(1e-300);
            let hi = hfact * (m / rho).cbrt();
            h_over_scale += hi / hz;
            x.push(rotate(pos));
            v.push(rotate(vel));
            h.push(hi);
        }
        let mean_h_over_scale = h_over_scale / n as f64;
        if self.alpha_ss > 0.0 {
            // Lodato & Price (2010): α_SS = α_AV ⟨h⟩/(10 H) for the disc viscosity.
            shock.disc_viscosity = true;
            shock.switch = false;
            shock.alpha_max = 10.0 * self.alpha_ss / mean_h_over_scale;
            if shock.alpha_max > 10.0 {
                return Err(format!(
                    "setup.alpha_ss = {} needs α_AV = 10 α_SS H/⟨h⟩ = {:.1} at this resolution \
                     (⟨h⟩/H = {mean_h_over_scale:.3}), above the viscosity's limit of 10: use a \
                     smaller alpha_ss or fewer particles",
                    self.alpha_ss, shock.alpha_max
                ));
            }
            tracing::info!(
                "disc: α_SS = {} with ⟨h⟩/H = {:.3} at set-up: disc viscosity α_AV = {:.4}",
                self.alpha_ss,
                mean_h_over_scale,
                shock.alpha_max
            );
        }
        let mut p = Particles::new(x, vec![m; n], h);
        p.v = v;
        let hydro = crate::scenes::hydro_options(self.kernel, self.hfact, shock);
        let mut sim = Simulation::new(p, Domain::open(), hydro, self.eos())?;
        sim.set_external(ExternalForces {
            gm: self.gm,
            accretion_radius: self.accretion_radius,
            ..ExternalForces::default()
        })?;
        Ok(sim)
    }

    /// The surface density in `bins` annuli between R_in and R_out (in the disc's plane):
    /// (centre radius, Σ) from the particles.
    pub fn surface_density(&self, sim: &Simulation<DVec3>, bins: usize) -> Vec<(f64, f64)> {
        let tilt = self.tilt.to_radians();
        let (ct, st) = (tilt.cos(), tilt.sin());
        let dr = (self.r_out - self.r_in) / bins as f64;
        let mut mass = vec![0.0; bins];
        let p = &sim.particles;
        for i in 0..p.len() {
            // Undo the tilt.
            let x = p.x[i];
            let (y, _) = (ct * x.y + st * x.z, -st * x.y + ct * x.z);
            let r = (x.x * x.x + y * y).sqrt();
            let k = ((r - self.r_in) / dr).floor();
            if k >= 0.0 && (k as usize) < bins {
                mass[k as usize] += p.m[i];
            }
        }
        (0..bins)
            .map(|k| {
                let (a, b) = (self.r_in + k as f64 * dr, self.r_in + (k + 1) as f64 * dr);
                (0.5 * (a + b), mass[k] / (PI * (b * b - a * a)))
            })
            .collect()
    }

    /// The mean |Σ/Σ_0 − 1| over annuli between 2.5 R_in and 0.8 R_out (away from the edges:
    /// the tapered inner edge drains into the accretion radius and the outer edge spreads).
    pub fn sigma_deviation(&self, sim: &Simulation<DVec3>) -> f64 {
        let bins = 40;
        let (mut sum, mut count) = (0.0, 0usize);
        let (_, cum) = self.mass_table();
        let norm = self.disc_mass / cum[cum.len() - 1];
        let dr = (self.r_out - self.r_in) / bins as f64;
        for (r, s) in self.surface_density(sim, bins) {
            if r > 2.5 * self.r_in && r < 0.8 * self.r_out {
                // The set-up's mean over the same annulus.
                let (a, b) = (r - 0.5 * dr, r + 0.5 * dr);
                let steps = 64;
                let mut m = 0.0;
                for j in 0..steps {
                    let rr = a + (j as f64 + 0.5) * (b - a) / steps as f64;
                    m += 2.0 * PI * rr * norm * self.sigma_shape(rr) * (b - a) / steps as f64;
                }
                let want = m / (PI * (b * b - a * a));
                sum += (s / want - 1.0).abs();
                count += 1;
            }
        }
        sum / count.max(1) as f64
    }
}

impl crate::scenes::Scene for DiscScene {
    fn name(&self) -> &'static str {
        "disc"
    }
    fn dimension(&self) -> usize {
        3
    }
    fn visit_setup(&mut self, v: &mut Visitor) {
        v.count("n", &mut self.n, 100, 100_000_000, "gas particles");
        v.real("r_in", &mut self.r_in, Range::POSITIVE, "inner radius");
        v.real("r_out", &mut self.r_out, Range::POSITIVE, "outer radius");
        v.real(
            "r0",
            &mut self.r0,
            Range::POSITIVE,
            "reference radius of H/R",
        );
        v.real("p", &mut self.p, Range::ANY, "Σ ∝ R^(−p)");
        v.real("q", &mut self.q, Range::ANY, "c_s ∝ R^(−q)");
        v.real(
            "h_over_r",
            &mut self.h_over_r,
            Range::open(0.0, 1.0),
            "aspect ratio H/R at r0",
        );
        v.real(
            "disc_mass",
            &mut self.disc_mass,
            Range::POSITIVE,
            "mass of the disc",
        );
        v.real("gm", &mut self.gm, Range::POSITIVE, "G M of the star");
        v.flag(
            "inner_taper",
            &mut self.inner_taper,
            "Σ × (1 − √(r_in/R)): a zero-torque inner edge",
        );
        v.real(
            "tilt",
            &mut self.tilt,
            Range::closed(-180.0, 180.0),
            "inclination about the x axis, degrees",
        );
        v.real(
            "accretion_radius",
            &mut self.accretion_radius,
            Range::NON_NEGATIVE,
            "gas closer to the star than this is accreted (0: none)",
        );
        v.real(
            "alpha_ss",
            &mut self.alpha_ss,
            Range::NON_NEGATIVE,
            "Shakura–Sunyaev α: sets the disc viscosity's α_AV = 10 α_SS H/⟨h⟩ (0: [shock] as given)",
        );
    }
    crate::scenes::scene_physics!();

    fn default_renders(&self) -> Vec<RenderSpec> {
        let extent = 1.1 * self.r_out;
        let mut face = RenderSpec::column("face_on");
        face.plane = Plane::Xy;
        face.log = true;
        face.extent = Some([-extent, extent, -extent, extent]);
        let mut edge = RenderSpec::column("edge_on");
        edge.plane = Plane::Xz;
        edge.log = true;
        edge.extent = Some([-extent, extent, -0.4 * extent, 0.4 * extent]);
        edge.pixels = [800, 300];
        vec![face, edge]
    }

    fn default_cadence(&self) -> (f64, f64) {
        (self.period(), self.period() / 10.0)
    }

    fn errors(&self, sim: &AnySimulation) -> Vec<(String, f64)> {
        let AnySimulation::Three(s) = sim else {
            return Vec::new();
        };
        vec![
            (
                "sigma_mean_relative_deviation".into(),
                self.sigma_deviation(s),
            ),
            ("alpha_av".into(), s.hydro.shock.alpha_max),
            ("orbits_at_r0".into(), s.time / self.period()),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_inverse_normal_inverts_the_normal_cdf() {
        // Φ(x) by the complementary error function's series is not in std: check symmetry,
        // known quantiles and monotonicity.
        assert!(inverse_normal(0.5).abs() < 1e-12);
        assert!((inverse_normal(0.975) - 1.959_963_984_540_054).abs() < 1e-8);
        assert!((inverse_normal(0.841_344_746_068_542_9) - 1.0).abs() < 1e-8);
        assert!((inverse_normal(1e-5) + 4.264_890_793_922_824).abs() < 1e-7);
        for k in 1..1000 {
            let p = k as f64 / 1000.0;
            assert!((inverse_normal(p) + inverse_normal(1.0 - p)).abs() < 1e-9);
            assert!(inverse_normal(p) < inverse_normal(p + 1e-4));
        }
    }
}
