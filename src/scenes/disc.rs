//! An accretion disc around a star, set up as PHANTOM's `setdisc` does: surface density
//! Σ ∝ R^(−p) between R_in and R_out (with the inner taper 1 − √(R_in/R)), a locally isothermal
//! gas with c_s ∝ R^(−q) and aspect ratio H/R at R_0, a vertical Gaussian ρ ∝ exp(−z²/2H²) in
//! hydrostatic balance, and orbits that are Keplerian corrected for the pressure gradient
//! (v_φ² = R ∂Φ/∂R + (R/ρ) ∂P/∂R at each particle's R and z). The star is an external point
//! mass (G M = 1 by default), or a sink that moves and accretes (`star_sink`), with planets as
//! further sinks on circular orbits (`[[setup.planet]]`); the disc may be tilted for warps,
//! the star may spin (Lense–Thirring precession), and the gas may carry dust (the `[dust]`
//! section of `dusty-disc`).
//!
//! The four built-in discs are this scene with different defaults: `disc` (gas around a star),
//! `planet-disc` (a Jupiter-mass planet opening a gap), `dusty-disc` (the same planet in a disc
//! with one-fluid dust: dust rings and gaps) and `warp` (a tilted disc precessing around a
//! spinning black hole).
//!
//! Particles are placed quietly rather than at random: the i-th of N takes the radius that
//! holds a fraction (i + ½)/N of the disc's mass, and azimuth and height from the R2
//! low-discrepancy sequence (Roberts 2018), so annuli hold their share of mass to one particle.
//!
//! Viscosity: `alpha_ss` sets the disc viscosity (`shock.disc_viscosity`) to the α_AV that gives
//! that Shakura–Sunyaev α for the resolution, α_AV = 10 α_SS H/⟨h⟩ (Lodato & Price 2010), and it
//! is logged; `alpha_ss = 0` keeps `[shock]` as given.

use crate::boundary::Domain;
use crate::dust::plugin::DustRun;
use crate::dust::{DragLaw, DustMethod, DustOptions};
use crate::eos::Eos;
use crate::external::{ExternalForces, ExternalRun};
use crate::hydro::ShockCapturing;
use crate::integrate::Simulation;
use crate::options::{Options, Range, Visitor};
use crate::output::render_spec::{Plane, Quantity, RenderSpec};
use crate::particles::Particles;
use crate::scenes::AnySimulation;
use crate::sinks::{Sink, SinkOptions, SinkRun};
use glam::DVec3;
use phasma_render::Kernel;
use std::f64::consts::PI;

/// Which of the built-in discs this is (its name and defaults).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiscKind {
    Disc,
    PlanetDisc,
    DustyDisc,
    Warp,
}

/// A planet: a sink on a circular orbit in the disc's plane.
#[derive(Clone, Debug, PartialEq)]
pub struct Planet {
    /// Mass in units of the star's.
    pub mass: f64,
    /// Orbital radius.
    pub radius: f64,
    /// Azimuth at the start, degrees.
    pub phase: f64,
    /// Accretion radius in Hill radii R_H = a (M_p/3M_*)^(1/3) (its pull is softened inside it).
    pub accretion_radius: f64,
}

impl Default for Planet {
    fn default() -> Self {
        Planet {
            mass: 1e-3,
            radius: 1.0,
            phase: 0.0,
            accretion_radius: 0.25,
        }
    }
}

impl Planet {
    pub fn hill_radius(&self) -> f64 {
        self.radius * (self.mass / 3.0).cbrt()
    }
}

impl Options for Planet {
    fn visit(&mut self, v: &mut Visitor) {
        v.real(
            "mass",
            &mut self.mass,
            Range::open(0.0, 1.0),
            "mass in units of the star's (Jupiter around the Sun: 9.5e-4)",
        );
        v.real(
            "radius",
            &mut self.radius,
            Range::POSITIVE,
            "orbital radius",
        );
        v.real(
            "phase",
            &mut self.phase,
            Range::closed(-360.0, 360.0),
            "azimuth at the start, degrees",
        );
        v.real(
            "accretion_radius",
            &mut self.accretion_radius,
            Range::open(0.0, 10.0),
            "accretion radius in Hill radii (gravity softened inside it)",
        );
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct DiscScene {
    pub kind: DiscKind,
    /// Gas particles.
    pub n: usize,
    pub r_in: f64,
    pub r_out: f64,
    /// Reference radius of H/R and of the sound speed.
    pub r0: f64,
    /// Σ ∝ R^(−p).
    pub p: f64,
    /// Instead of the power law, the spreading ring of Lynden-Bell & Pringle (1974) at
    /// τ = 12 ν t/R_0² = `ring`, centred on R_0 (0: the power law).
    pub ring: f64,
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
    /// The star is a sink (it moves, feels the disc, accretes; the EOS follows it) rather than a
    /// fixed external mass.
    pub star_sink: bool,
    pub planets: Vec<Planet>,
    /// Spin S of the (fixed) central mass along the disc's original z axis, G = c = 1: Lense–
    /// Thirring precession (0: none).
    pub spin: f64,
    /// Dust, when the scene has a `[dust]` section; the dust-to-gas mass ratio of the set-up.
    pub dust: Option<DustOptions>,
    pub dust_to_gas: f64,
    /// The `[sinks]` options (when there are sinks).
    pub sink_options: SinkOptions,
    pub kernel: Kernel,
    pub hfact: Option<f64>,
    pub gamma: f64,
    pub shock: ShockCapturing,
    pub t_end: f64,
}

impl Default for DiscScene {
    fn default() -> Self {
        DiscScene {
            kind: DiscKind::Disc,
            n: 100_000,
            r_in: 0.25,
            r_out: 2.5,
            r0: 1.0,
            p: 1.0,
            ring: 0.0,
            q: 0.25,
            h_over_r: 0.05,
            disc_mass: 0.01,
            gm: 1.0,
            inner_taper: true,
            tilt: 0.0,
            alpha_ss: 0.005,
            accretion_radius: 0.25,
            star_sink: false,
            planets: Vec::new(),
            spin: 0.0,
            dust: None,
            dust_to_gas: 0.01,
            sink_options: SinkOptions::default(),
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
    /// A planet of three Jupiter masses (M_p/M_* = 3e-3, 24 thermal masses (H/R)³ M_* at
    /// H/R = 0.05) at R = 1 in a disc of 50 000 particles from 0.4 to 2.5 around a star that is a
    /// sink, for five orbits: its wake winds into spirals and it starts to clear its gap (Σ at its
    /// orbit 0.6 of the initial). The README's first run (~90 s on two cores).
    pub fn planet_disc() -> DiscScene {
        DiscScene {
            kind: DiscKind::PlanetDisc,
            n: 50_000,
            r_in: 0.4,
            accretion_radius: 0.3,
            star_sink: true,
            planets: vec![Planet {
                mass: 3e-3,
                ..Planet::default()
            }],
            // Five orbits of the planet.
            t_end: 10.0 * PI,
            ..DiscScene::default()
        }
    }

    /// The planet in a dusty disc: one-fluid dust, Epstein drag on grains whose Stokes number
    /// t_s Ω is ~0.05 at the planet (code units: grain density 1, size 2e-5 against Σ(1) ≈ 6.5e-4,
    /// a midplane density ≈ 5e-3): the dust drifts into rings at the gap's edges.
    pub fn dusty_disc() -> DiscScene {
        DiscScene {
            kind: DiscKind::DustyDisc,
            dust: Some(DustOptions {
                method: DustMethod::OneFluid,
                drag: DragLaw::Epstein,
                grain_size: vec![2e-5],
                grain_density: 1.0,
                // Where the gap empties, t_s grows past h/c_s: keep the dust flux bounded there
                // (Ballabio et al. 2018).
                flux_limiter: true,
                ..DustOptions::default()
            }),
            ..DiscScene::planet_disc()
        }
    }

    /// A disc tilted by 10° around a maximally spinning black hole (G = c = M = 1, S = 1), from
    /// 4 to 20 gravitational radii: the inner disc precesses about the spin faster than the
    /// outer (2S/R³), which twists the disc into a warp within a few orbits at R_0 = 10.
    pub fn warp() -> DiscScene {
        DiscScene {
            kind: DiscKind::Warp,
            n: 100_000,
            r_in: 4.0,
            r_out: 20.0,
            r0: 10.0,
            p: 1.0,
            q: 0.25,
            tilt: 10.0,
            spin: 1.0,
            accretion_radius: 3.0,
            alpha_ss: 0.01,
            // Three orbits at R_0.
            t_end: 6.0 * PI * 10f64.powf(1.5),
            ..DiscScene::default()
        }
    }

    /// Σ(R) up to its normalisation.
    fn sigma_shape(&self, r: f64) -> f64 {
        if r < self.r_in || r > self.r_out {
            return 0.0;
        }
        if self.ring > 0.0 {
            return crate::exact::ring::ring_sigma(r / self.r0, self.ring);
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
            // The star, when it is a sink, is sink 0.
            sink: self.star_sink.then_some(0),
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

    /// d ln Σ/d ln R: −p plus the taper's ½√(R_in/R)/(1 − √(R_in/R)), or the ring's (by a
    /// centred difference).
    fn dln_sigma(&self, r: f64) -> f64 {
        if self.ring > 0.0 {
            let d = 1e-5;
            let ring = |x: f64| crate::exact::ring::ring_sigma(x, self.ring).ln();
            let x = r / self.r0;
            return (ring(x * (1.0 + d)) - ring(x * (1.0 - d))) / (2.0 * d);
        }
        let taper = if self.inner_taper {
            let s = (self.r_in / r).sqrt();
            0.5 * s / (1.0 - s).max(f64::MIN_POSITIVE)
        } else {
            0.0
        };
        -self.p + taper
    }

    /// The kinematic viscosity α_SS c_s H = α_SS c_s²/Ω at R (constant in R for q = 3/4).
    pub fn viscosity(&self, r: f64) -> f64 {
        self.alpha_ss * self.sound_speed(r).powi(2) / (self.gm / r.powi(3)).sqrt()
    }

    /// v_φ² at (R, z): gravity's R·g_R and the pressure term (R/ρ) ∂P/∂R = c_s² ∂ln P/∂ln R,
    /// with ln P = −2q ln R + ln Σ − ln H − z²/2H² and H ∝ R^(3/2 − q):
    /// ∂ln P/∂ln R = −2q + d ln Σ/d ln R − (3/2 − q)(1 − z²/H²). With one-fluid dust (fraction
    /// `eps`) the mixture feels (1 − ε) of the pressure term.
    pub fn v_phi_squared(&self, r: f64, z: f64, eps: f64) -> f64 {
        let h = self.scale_height(r);
        let dlnp = -2.0 * self.q + self.dln_sigma(r) - (1.5 - self.q) * (1.0 - z * z / (h * h));
        let gravity = self.gm * r * r / (r * r + z * z).powf(1.5);
        (gravity + (1.0 - eps) * self.sound_speed(r).powi(2) * dlnp).max(0.0)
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
        crate::scenes::check_t_end(self.t_end)?;
        let (_, cum) = self.mass_table();
        if !(cum[cum.len() - 1] > 0.0 && cum[cum.len() - 1].is_finite()) {
            return Err(format!(
                "the surface density holds no mass between setup.r_in = {} and setup.r_out = {} \
                 (setup.ring = {} centred on setup.r0 = {})",
                self.r_in, self.r_out, self.ring, self.r0
            ));
        }
        if self.spin != 0.0 && self.star_sink {
            return Err(
                "setup.spin needs the star fixed (setup.star_sink = false): Lense–Thirring \
                 precession is about a fixed central mass"
                    .into(),
            );
        }
        for (k, planet) in self.planets.iter().enumerate() {
            if planet.radius <= self.accretion_radius {
                return Err(format!(
                    "setup.planet[{k}].radius = {} is inside the star's accretion radius {}",
                    planet.radius, self.accretion_radius
                ));
            }
        }
        Ok(())
    }

    /// The one-fluid dust fraction of the set-up (0 without one-fluid dust).
    fn dust_fraction(&self) -> f64 {
        match &self.dust {
            Some(d) if d.method == DustMethod::OneFluid => {
                self.dust_to_gas / (1.0 + self.dust_to_gas)
            }
            _ => 0.0,
        }
    }

    /// The sinks: the star (when it is one) and the planets on circular orbits in the disc's
    /// plane (`rotate` tilts it), with the star's reflex motion so that the centre of mass of
    /// star and planets is at rest at the origin.
    fn sinks(&self, rotate: impl Fn(DVec3) -> DVec3) -> Vec<Sink> {
        let mut list = Vec::new();
        if self.star_sink {
            list.push(Sink::new(
                self.gm,
                DVec3::ZERO,
                DVec3::ZERO,
                self.accretion_radius,
                0.0,
            ));
        }
        for planet in &self.planets {
            let m = planet.mass * self.gm;
            let a = planet.radius;
            let phase = planet.phase.to_radians();
            // A sink star moves about the pair's centre of mass: G(M + m); a fixed one pulls
            // with G M alone.
            let v = if self.star_sink {
                ((self.gm + m) / a).sqrt()
            } else {
                (self.gm / a).sqrt()
            };
            let x = DVec3::new(a * phase.cos(), a * phase.sin(), 0.0);
            let vel = DVec3::new(-v * phase.sin(), v * phase.cos(), 0.0);
            let r_acc = planet.accretion_radius * planet.hill_radius();
            list.push(Sink::new(m, rotate(x), rotate(vel), r_acc, r_acc));
        }
        if self.star_sink {
            let mass: f64 = list.iter().map(|s| s.m).sum();
            let centre = list.iter().map(|s| s.x * s.m).sum::<DVec3>() / mass;
            let drift = list.iter().map(|s| s.v * s.m).sum::<DVec3>() / mass;
            for s in &mut list {
                s.x -= centre;
                s.v -= drift;
            }
        }
        list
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
        // One-fluid dust: the particles are the mixture (gas mass m, dust ε/(1 − ε) m more), and
        // only the gas's share feels the pressure.
        let eps = self.dust_fraction();
        let m = m / (1.0 - eps);
        let mut x = Vec::with_capacity(n);
        let mut v = Vec::with_capacity(n);
        let mut h = Vec::with_capacity(n);
        let mut h_over_scale = 0.0;
        // Particle i: the radius holding a fraction (i + ½)/N of the mass, azimuth and height
        // from term `seq` of the R2 sequence.
        let place = |i: usize, seq: usize| {
            let target = (i as f64 + 0.5) / n as f64 * total;
            let k = cum.partition_point(|&c| c < target).clamp(1, cum.len() - 1);
            let f = (target - cum[k - 1]) / (cum[k] - cum[k - 1]).max(f64::MIN_POSITIVE);
            let r = radii[k - 1] + f * (radii[k] - radii[k - 1]);
            let u2 = (0.5 + a1 * seq as f64).fract();
            let u3 = (0.5 + a2 * seq as f64).fract();
            let phi = 2.0 * PI * u2;
            let z = self.scale_height(r) * inverse_normal(u3.clamp(1e-12, 1.0 - 1e-12));
            (r, phi, z)
        };
        for i in 0..n {
            let (r, phi, z) = place(i, i);
            let hz = self.scale_height(r);
            let pos = DVec3::new(r * phi.cos(), r * phi.sin(), z);
            let vphi = self.v_phi_squared(r, z, eps).sqrt();
            let vel = DVec3::new(-vphi * phi.sin(), vphi * phi.cos(), 0.0);
            // The gas density; the particles' (the mixture's) is ρ_g/(1 − ε).
            let rho = self.density(r, z, sigma_norm).max(1e-300) / (1.0 - eps);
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
        let mut p = Particles::new(x.clone(), vec![m; n], h.clone());
        p.v = v;
        let two_fluid = self
            .dust
            .as_ref()
            .is_some_and(|d| d.method == DustMethod::TwoFluid);
        if two_fluid {
            // Dust particles with the gas's radial and vertical distribution (the same radii,
            // azimuths and heights from the R2 sequence's next N terms, so that no dust particle
            // sits on a gas particle), on Keplerian orbits without pressure support (they will
            // drift inwards). ρ_d = (dust-to-gas) ρ_g with masses in the same ratio: the same h.
            let md = self.dust_to_gas * m;
            let (mut xd, mut vd) = (Vec::with_capacity(n), Vec::with_capacity(n));
            for i in 0..n {
                let (r, phi, z) = place(i, n + i);
                let vk = (self.gm * r * r / (r * r + z * z).powf(1.5)).sqrt();
                xd.push(rotate(DVec3::new(r * phi.cos(), r * phi.sin(), z)));
                vd.push(rotate(DVec3::new(-vk * phi.sin(), vk * phi.cos(), 0.0)));
            }
            let mut dust = Particles::new(xd, vec![md; n], h.clone());
            dust.v = vd;
            p = crate::scenes::dusty::combine(p, dust);
        }
        let sinks = self.sinks(rotate);
        // With the star a sink, the disc moves with it about the centre of mass.
        if let Some(star) = sinks.first().filter(|_| self.star_sink) {
            for (x, v) in p.x.iter_mut().zip(p.v.iter_mut()) {
                *x += star.x;
                *v += star.v;
            }
        }
        let hydro = crate::scenes::hydro_options(self.kernel, self.hfact, shock);
        let mut sim = Simulation::new(p, Domain::open(), hydro, self.eos())?;
        if !self.star_sink {
            sim.add_physics(Box::new(ExternalRun::new(ExternalForces {
                gm: self.gm,
                accretion_radius: self.accretion_radius,
                spin: (self.spin != 0.0).then_some(DVec3::new(0.0, 0.0, self.spin)),
                ..ExternalForces::default()
            })))?;
        }
        if !sinks.is_empty() {
            sim.add_physics(Box::new(SinkRun::new(sinks, self.sink_options)))?;
        }
        if let Some(d) = &self.dust {
            let fractions = (!two_fluid).then(|| {
                let ns = d.species();
                (0..ns).map(|_| vec![eps / ns as f64; n]).collect()
            });
            sim.add_physics(Box::new(DustRun::new(d.clone(), fractions)))?;
        }
        Ok(sim)
    }

    /// The gas's surface density in `bins` annuli between R_in and R_out (in the disc's plane,
    /// about the star): (centre radius, Σ) from the particles.
    pub fn surface_density(&self, sim: &Simulation<DVec3>, bins: usize) -> Vec<(f64, f64)> {
        let tilt = self.tilt.to_radians();
        let (ct, st) = (tilt.cos(), tilt.sin());
        let dr = (self.r_out - self.r_in) / bins as f64;
        let mut mass = vec![0.0; bins];
        let p = &sim.particles;
        let centre = match sim.sinks() {
            Some(s) if self.star_sink => s.list[0].x,
            _ => DVec3::ZERO,
        };
        for i in 0..p.len() {
            if p.is_dust(i) {
                continue;
            }
            // About the star, the tilt undone.
            let x = p.x[i] - centre;
            let (y, _) = (ct * x.y + st * x.z, -st * x.y + ct * x.z);
            let r = (x.x * x.x + y * y).sqrt();
            let k = ((r - self.r_in) / dr).floor();
            if k >= 0.0 && (k as usize) < bins {
                mass[k as usize] += p.m[i] * (1.0 - p.dust_fraction(i));
            }
        }
        (0..bins)
            .map(|k| {
                let (a, b) = (self.r_in + k as f64 * dr, self.r_in + (k + 1) as f64 * dr);
                (0.5 * (a + b), mass[k] / (PI * (b * b - a * a)))
            })
            .collect()
    }

    /// Σ at the first planet's orbit over its initial value: the mass in the annulus
    /// |R − R_p| < H(R_p)/2 around the star, leaving out the azimuths within two Hill radii of
    /// the planet (its own circumplanetary gas), over the set-up's mass there. None without
    /// planets.
    pub fn gap_depth(&self, sim: &Simulation<DVec3>) -> Option<f64> {
        let planet = self.planets.first()?;
        let sinks = &sim.sinks()?.list;
        let k = usize::from(self.star_sink);
        let centre = if self.star_sink {
            sinks[0].x
        } else {
            DVec3::ZERO
        };
        let (axis, along) = self.disc_axes();
        let in_plane = |d: DVec3| {
            let z = d.dot(axis);
            let r = d - axis * z;
            (r.dot(along), r.dot(axis.cross(along)))
        };
        let (px, py) = in_plane(sinks.get(k)?.x - centre);
        let (rp, phi_p) = ((px * px + py * py).sqrt(), py.atan2(px));
        let half_width = 0.5 * self.scale_height(planet.radius);
        let wedge = (2.0 * planet.hill_radius() / rp).min(PI);
        let (a, b) = (rp - half_width, rp + half_width);
        let p = &sim.particles;
        let mut mass = 0.0;
        for i in 0..p.len() {
            if p.is_dust(i) {
                continue;
            }
            let (x, y) = in_plane(p.x[i] - centre);
            let r = (x * x + y * y).sqrt();
            let mut dphi = y.atan2(x) - phi_p;
            dphi -= (dphi / (2.0 * PI)).round() * 2.0 * PI;
            if r >= a && r < b && dphi.abs() > wedge {
                mass += p.m[i] * (1.0 - p.dust_fraction(i));
            }
        }
        let (_, cum) = self.mass_table();
        let norm = self.disc_mass / cum[cum.len() - 1];
        let steps = 64;
        let initial: f64 = (0..steps)
            .map(|j| {
                let r = a + (j as f64 + 0.5) * (b - a) / steps as f64;
                2.0 * PI * r * norm * self.sigma_shape(r) * (b - a) / steps as f64
            })
            .sum::<f64>()
            * (1.0 - wedge / PI);
        Some(mass / initial)
    }

    /// The warp: per annulus of `bins` between R_in and R_out (spherical radius from the star),
    /// (R, tilt, twist) — the angle of the annulus's angular momentum from z and the longitude
    /// of its node about z, in degrees.
    pub fn warp_profile(&self, sim: &Simulation<DVec3>, bins: usize) -> Vec<(f64, f64, f64)> {
        let dr = (self.r_out - self.r_in) / bins as f64;
        let mut l = vec![DVec3::ZERO; bins];
        let p = &sim.particles;
        for i in 0..p.len() {
            let k = ((p.x[i].length() - self.r_in) / dr).floor();
            if k >= 0.0 && (k as usize) < bins {
                l[k as usize] += p.x[i].cross(p.v[i]) * p.m[i];
            }
        }
        (0..bins)
            .filter(|&k| l[k] != DVec3::ZERO)
            .map(|k| {
                let r = self.r_in + (k as f64 + 0.5) * dr;
                let tilt = l[k].angle_between(DVec3::Z).to_degrees();
                // The node's longitude: the direction of ẑ × L.
                let twist = l[k].x.atan2(-l[k].y).to_degrees();
                (r, tilt, twist)
            })
            .collect()
    }

    /// With spin: the tilt and twist of the innermost and outermost annuli, and the twist a free
    /// ring at the inner one would have turned by, 2 S t/R³ (a disc that communicates its warp
    /// precesses more slowly, near the mean rate of its whole angular momentum).
    fn warp_errors(&self, sim: &Simulation<DVec3>) -> Vec<(String, f64)> {
        if self.spin == 0.0 {
            return Vec::new();
        }
        let profile = self.warp_profile(sim, 8);
        let (Some(inner), Some(outer)) = (profile.first(), profile.last()) else {
            return Vec::new();
        };
        // Wrapped as the measured twists are, to (−180°, 180°].
        let turn = 2.0 * self.spin * sim.time / inner.0.powi(3);
        let free = (turn.sin().atan2(turn.cos())).to_degrees();
        vec![
            ("inner_tilt_deg".into(), inner.1),
            ("outer_tilt_deg".into(), outer.1),
            ("inner_twist_deg".into(), inner.2),
            ("outer_twist_deg".into(), outer.2),
            ("free_ring_twist_at_inner_deg".into(), free),
        ]
    }

    /// The disc's axis and a unit vector in its plane (the tilt is about x).
    fn disc_axes(&self) -> (DVec3, DVec3) {
        let t = self.tilt.to_radians();
        (DVec3::new(0.0, -t.sin(), t.cos()), DVec3::X)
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
        match self.kind {
            DiscKind::Disc => "disc",
            DiscKind::PlanetDisc => "planet-disc",
            DiscKind::DustyDisc => "dusty-disc",
            DiscKind::Warp => "warp",
        }
    }
    fn size(&self) -> (f64, String) {
        // Two-fluid dust adds as many dust particles as gas.
        (2.0 * self.n as f64, format!("setup.n = {}", self.n))
    }
    fn dimension(&self) -> usize {
        3
    }
    fn sections(&mut self) -> Vec<&mut dyn crate::options::Section> {
        let sinks = self.star_sink || !self.planets.is_empty();
        let mut list: Vec<&mut dyn crate::options::Section> = Vec::new();
        if let Some(d) = self.dust.as_mut() {
            list.push(d);
        }
        if sinks {
            list.push(&mut self.sink_options);
        }
        list
    }
    /// Individual timesteps: the inner disc's short orbits do not hold the outer disc back (four
    /// to five times fewer particle updates for the same result: BENCHMARKS.md). Dust takes the
    /// global step.
    fn default_timestepping(&self) -> crate::integrate::Timestepping {
        if self.dust.is_some() {
            crate::integrate::Timestepping::Global
        } else {
            crate::integrate::Timestepping::Individual
        }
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
        v.real(
            "ring",
            &mut self.ring,
            Range::NON_NEGATIVE,
            "instead of the power law: the Lynden-Bell & Pringle spreading ring at τ = 12νt/R_0² = \
             ring, centred on r0 (0: the power law; q = 0.75 makes ν constant)",
        );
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
        v.flag(
            "star_sink",
            &mut self.star_sink,
            "the star is a sink (moves, feels the disc, accretes; the EOS follows it) rather \
             than a fixed point mass",
        );
        v.real(
            "spin",
            &mut self.spin,
            Range::ANY,
            "spin S of the fixed central mass along z (G = c = 1): Lense–Thirring precession \
             (0: none)",
        );
        if self.dust.is_some() {
            v.real(
                "dust_to_gas",
                &mut self.dust_to_gas,
                Range::open(0.0, 100.0),
                "dust-to-gas mass ratio of the set-up",
            );
        }
        v.list(
            "planet",
            "Planets: sinks on circular orbits in the disc's plane, one [[setup.planet]] each",
            &mut self.planets,
        );
    }
    crate::scenes::scene_physics!();

    fn default_renders(&self) -> Vec<RenderSpec> {
        let extent = 1.1 * self.r_out;
        let dust = self.dust.is_some().then(|| {
            let mut d = RenderSpec::column("dust_face_on");
            d.kind = crate::output::render_spec::RenderKind::Projection;
            // ∫ ρ_d dz: the dust's surface density.
            d.quantity = Quantity::DustDensity;
            d.weighting = phasma_render::Weighting::ColumnIntegral;
            d.plane = Plane::Xy;
            d.log = true;
            d.colour_map = "magma".into();
            d.extent = Some([-extent, extent, -extent, extent]);
            d
        });
        let mut face = RenderSpec::column("face_on");
        face.plane = Plane::Xy;
        face.log = true;
        face.extent = Some([-extent, extent, -extent, extent]);
        let mut edge = RenderSpec::column("edge_on");
        edge.plane = Plane::Xz;
        edge.log = true;
        edge.extent = Some([-extent, extent, -0.4 * extent, 0.4 * extent]);
        edge.pixels = [800, 300];
        [face, edge].into_iter().chain(dust).collect()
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
        .into_iter()
        .chain(
            self.gap_depth(s)
                .map(|g| ("gap_sigma_over_initial".to_string(), g)),
        )
        .chain(self.warp_errors(s))
        .collect()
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
