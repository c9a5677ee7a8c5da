//! A Plummer sphere in virial equilibrium: the collisionless (N-body) part of self-gravity, with
//! no pressure and no viscosity acting (an isothermal gas whose sound speed is 10⁻⁴ of the
//! velocity dispersion, without artificial viscosity or conductivity), each particle softened
//! with the kernel over its own h as PHANTOM softens its collisionless particles.
//!
//! Density ρ = (3M/4πa³)(1 + r²/a²)^(−5/2), cut at 10 a; velocities drawn from the isotropic
//! distribution function (Aarseth, Hénon & Wielen 1974: speed q v_esc with q² (1 − q²)^(7/2)).
//! It is a stationary solution: its Lagrangian radii r_f = a ((f c)^(−2/3) − 1)^(−1/2) (c the
//! untruncated sphere's mass fraction inside 10 a) stay where they are until two-body
//! relaxation, after ~N/(8 ln N) crossing times, moves them.

use crate::boundary::Domain;
use crate::eos::Eos;
use crate::gravity::{GravityOptions, GravityRun};
use crate::hydro::ShockCapturing;
use crate::integrate::Simulation;
use crate::options::{Range, Section, Visitor};
use crate::output::render_spec::RenderSpec;
use crate::particles::Particles;
use crate::scenes::AnySimulation;
use glam::DVec3;
use phasma_render::Kernel;
use std::f64::consts::PI;

/// A reproducible stream of uniform numbers in [0, 1) (splitmix64).
pub struct Uniform(pub u64);

impl Uniform {
    pub fn sample(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A direction uniform on the unit sphere.
    pub fn direction(&mut self) -> DVec3 {
        let z = 2.0 * self.sample() - 1.0;
        let phi = 2.0 * PI * self.sample();
        let s = (1.0 - z * z).sqrt();
        DVec3::new(s * phi.cos(), s * phi.sin(), z)
    }
}

/// The truncation radius in scale radii.
pub const CUT: f64 = 10.0;

/// Positions (in scale radii) of a unit Plummer sphere cut at `CUT`, by inverting M(r).
pub fn plummer_positions(n: usize, u: &mut Uniform) -> Vec<DVec3> {
    (0..n)
        .map(|_| {
            loop {
                let r = 1.0 / (u.sample().max(1e-12).powf(-2.0 / 3.0) - 1.0).sqrt();
                if r < CUT {
                    break u.direction() * r;
                }
            }
        })
        .collect()
}

#[derive(Clone, Debug, PartialEq)]
pub struct Plummer {
    pub particles: usize,
    pub mass: f64,
    /// The scale radius a.
    pub scale_radius: f64,
    pub seed: usize,
    pub kernel: Kernel,
    pub hfact: Option<f64>,
    pub gamma: f64,
    pub shock: ShockCapturing,
    pub t_end: f64,
    pub gravity: GravityOptions,
}

impl Default for Plummer {
    fn default() -> Self {
        Plummer {
            particles: 10_000,
            mass: 1.0,
            scale_radius: 1.0,
            seed: 1,
            kernel: Kernel::CubicM4,
            hfact: None,
            gamma: 5.0 / 3.0,
            shock: ShockCapturing {
                switch: false,
                alpha_max: 0.0,
                beta: 0.0,
                alpha_u: 0.0,
                ..ShockCapturing::default()
            },
            t_end: 20.0,
            gravity: GravityOptions::default(),
        }
    }
}

/// Mass fractions whose radii the summary follows.
pub const FRACTIONS: [f64; 3] = [0.1, 0.5, 0.9];

impl Plummer {
    /// The time unit √(a³/(GM)).
    pub fn t_unit(&self) -> f64 {
        (self.scale_radius.powi(3) / (self.gravity.g * self.mass)).sqrt()
    }

    /// The radius holding a fraction f of the (truncated) sphere's mass.
    pub fn lagrangian_radius_exact(&self, f: f64) -> f64 {
        let c = (CUT * CUT / (CUT * CUT + 1.0)).powf(1.5);
        self.scale_radius / ((f * c).powf(-2.0 / 3.0) - 1.0).sqrt()
    }

    /// The radii holding the fractions `FRACTIONS` of the mass about the centre of mass.
    pub fn lagrangian_radii(p: &Particles<DVec3>) -> [f64; 3] {
        let total: f64 = p.m.iter().sum();
        let com = p.x.iter().zip(&p.m).map(|(x, m)| *x * *m).sum::<DVec3>() / total;
        let mut r: Vec<(f64, f64)> =
            p.x.iter()
                .zip(&p.m)
                .map(|(x, &m)| ((*x - com).length(), m))
                .collect();
        r.sort_by(|a, b| a.0.total_cmp(&b.0));
        FRACTIONS.map(|f| {
            let mut inside = 0.0;
            for &(r, m) in &r {
                inside += m;
                if inside >= f * total {
                    return r;
                }
            }
            r.last().map_or(0.0, |l| l.0)
        })
    }

    fn validate(&self) -> Result<(), String> {
        self.gravity.validate()?;
        if self.particles < 100 {
            return Err(format!(
                "setup.particles must be at least 100, got {}",
                self.particles
            ));
        }
        crate::scenes::check_t_end(self.t_end)?;
        Ok(())
    }

    pub fn build(&self) -> Result<AnySimulation, String> {
        self.build_3d().map(AnySimulation::Three)
    }

    pub fn build_3d(&self) -> Result<Simulation<DVec3>, String> {
        self.validate()?;
        let n = self.particles;
        let mut u = Uniform(self.seed as u64);
        let unit_x = plummer_positions(n, &mut u);
        // Speeds q v_esc, q from q² (1 − q²)^(7/2) by rejection (its maximum is below 0.1).
        let unit_v: Vec<DVec3> = unit_x
            .iter()
            .map(|x| {
                let v_esc = 2f64.sqrt() * (1.0 + x.length_squared()).powf(-0.25);
                let q = loop {
                    let (q, y) = (u.sample(), 0.1 * u.sample());
                    if y < q * q * (1.0 - q * q).powf(3.5) {
                        break q;
                    }
                };
                u.direction() * (q * v_esc)
            })
            .collect();
        // At rest at the origin: the sample's centre of mass and its momentum removed.
        let mean = |v: &[DVec3]| v.iter().copied().sum::<DVec3>() / n as f64;
        let (cx, cv) = (mean(&unit_x), mean(&unit_v));
        let a = self.scale_radius;
        let v_unit = (self.gravity.g * self.mass / a).sqrt();
        let x: Vec<DVec3> = unit_x.iter().map(|x| (*x - cx) * a).collect();
        let v: Vec<DVec3> = unit_v.iter().map(|v| (*v - cv) * v_unit).collect();
        let hydro = crate::scenes::hydro_options(self.kernel, self.hfact, self.shock);
        let m = self.mass / n as f64;
        let h: Vec<f64> = x
            .iter()
            .map(|x| {
                let r2 = x.length_squared() / (a * a);
                let rho = 3.0 * self.mass / (4.0 * PI * a.powi(3)) * (1.0 + r2).powf(-2.5);
                hydro.hfact * (m / rho).cbrt()
            })
            .collect();
        // σ² = GM/(6a) at the centre: a sound speed 10⁻⁴ of that makes the pressure's pull a
        // part in 10⁸ of gravity's.
        let cs = 1e-4 * (self.gravity.g * self.mass / (6.0 * a)).sqrt();
        let simulation = |p: Particles<DVec3>| -> Result<Simulation<DVec3>, String> {
            let mut sim = Simulation::new(p, Domain::open(), hydro, Eos::Isothermal { cs })?;
            sim.add_physics(Box::new(GravityRun::new(self.gravity)))?;
            Ok(sim)
        };
        // The cut sphere is a little more bound than the distribution function's: its speeds
        // scaled so that 2K = |W| with the softened potential the run has (a virial start).
        let mut trial = simulation(Particles::new(x.clone(), vec![m; n], h.clone()))?;
        trial.initialise();
        let w = trial.diagnostics().potential;
        let k: f64 = 0.5 * m * v.iter().map(|v| v.length_squared()).sum::<f64>();
        let scale = (w.abs() / (2.0 * k)).sqrt();
        let mut p = Particles::new(x, vec![m; n], h);
        p.v = v.iter().map(|v| *v * scale).collect();
        simulation(p)
    }
}

impl crate::scenes::Scene for Plummer {
    fn name(&self) -> &'static str {
        "plummer"
    }
    fn size(&self) -> (f64, String) {
        (
            self.particles as f64,
            format!("setup.particles = {}", self.particles),
        )
    }
    fn dimension(&self) -> usize {
        3
    }
    fn visit_setup(&mut self, v: &mut Visitor) {
        v.count(
            "particles",
            &mut self.particles,
            100,
            100_000_000,
            "number of particles",
        );
        v.real("mass", &mut self.mass, Range::POSITIVE, "mass M");
        v.real(
            "scale_radius",
            &mut self.scale_radius,
            Range::POSITIVE,
            "Plummer scale radius a (the sphere is cut at 10 a)",
        );
        v.count(
            "seed",
            &mut self.seed,
            0,
            1_000_000_000,
            "seed of the random positions and velocities",
        );
    }
    fn sections(&mut self) -> Vec<&mut dyn Section> {
        vec![&mut self.gravity]
    }
    crate::scenes::scene_physics!();

    fn energy_plot(&self) -> bool {
        true
    }

    fn default_timestepping(&self) -> crate::integrate::Timestepping {
        crate::integrate::Timestepping::Individual
    }

    fn default_renders(&self) -> Vec<RenderSpec> {
        crate::scenes::sphere_renders(true)
    }

    /// The Lagrangian radii against the stationary solution's, and the virial ratio 2K/|W|.
    fn errors(&self, sim: &AnySimulation) -> Vec<(String, f64)> {
        let AnySimulation::Three(s) = sim else {
            return Vec::new();
        };
        let d = s.diagnostics();
        let mut out = vec![
            ("t_over_t_unit".to_string(), s.time / self.t_unit()),
            (
                "virial_ratio_2k_over_abs_w".to_string(),
                2.0 * d.kinetic / d.potential.abs(),
            ),
        ];
        for (f, r) in FRACTIONS.iter().zip(Self::lagrangian_radii(&s.particles)) {
            let pct = (100.0 * f).round();
            let exact = self.lagrangian_radius_exact(*f);
            out.push((format!("lagrangian_radius_{pct}pct"), r));
            out.push((format!("lagrangian_radius_{pct}pct_exact"), exact));
            out.push((
                format!("lagrangian_radius_{pct}pct_relative_error"),
                r / exact - 1.0,
            ));
        }
        out
    }
}
