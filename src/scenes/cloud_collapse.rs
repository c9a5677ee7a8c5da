//! The collapse of a rotating cloud into sinks: the standard isothermal test of Boss &
//! Bodenheimer (1979), as Bate & Burkert (1997) ran it with SPH. A uniform sphere (mass M,
//! radius R, G = 1) in solid-body rotation, with thermal and rotational energies α = 0.26 and
//! β = 0.16 of its gravitational energy and a density perturbation 1 + A cos 2φ (A = 0.1, laid
//! on the particles' masses), collapses in about a free-fall time t_ff = √(3π/(32 G ρ₀)); the
//! perturbation grows into a bar whose ends become the densest gas and, with the barotropic
//! equation of state stiffening the gas above `eos.rho_crit`, sinks form there: the cloud
//! fragments into a binary. How soon, and how far apart, depends on the resolution (Bate &
//! Burkert 1997 needed 8 × 10⁴ particles for a converged binary); `summary.json` gives the time
//! the first sink formed over t_ff, the number of sinks and, with two or more, the separation
//! of the two most massive over R.

use crate::boundary::Domain;
use crate::gravity::{GravityOptions, GravityRun};
use crate::hydro::ShockCapturing;
use crate::integrate::Simulation;
use crate::lattice;
use crate::options::{Range, Section, Visitor};
use crate::output::render_spec::RenderSpec;
use crate::particles::Particles;
use crate::scenes::{AnySimulation, Barotropic};
use crate::sinks::{CreationOptions, SinkOptions, SinkRun};
use glam::DVec3;
use phasma_render::Kernel;
use std::f64::consts::PI;

#[derive(Clone, Debug, PartialEq)]
pub struct CloudCollapse {
    /// Lattice spacings across the diameter.
    pub n: usize,
    pub mass: f64,
    pub radius: f64,
    /// Thermal over gravitational energy (sets the isothermal sound speed).
    pub alpha: f64,
    /// Rotational over gravitational energy (sets Ω).
    pub beta: f64,
    /// The m = 2 perturbation's amplitude.
    pub perturbation: f64,
    pub kernel: Kernel,
    pub hfact: Option<f64>,
    /// Unused (the gas is barotropic); kept for the shared physics options.
    pub gamma: f64,
    pub shock: ShockCapturing,
    pub t_end: f64,
    pub eos: Barotropic,
    pub gravity: GravityOptions,
    pub sinks: SinkOptions,
}

impl Default for CloudCollapse {
    fn default() -> Self {
        let rho0 = 1.0 / (4.0 / 3.0 * PI);
        CloudCollapse {
            n: 24,
            mass: 1.0,
            radius: 1.0,
            alpha: 0.26,
            beta: 0.16,
            perturbation: 0.1,
            kernel: Kernel::CubicM4,
            hfact: None,
            gamma: 5.0 / 3.0,
            shock: ShockCapturing::default(),
            t_end: 1.3 * free_fall_time(rho0, 1.0),
            // Isothermal to 10³ ρ₀, then γ = 1.4 (the first core traps its heat).
            eos: Barotropic {
                rho_crit: 1e3 * rho0,
                gamma1: 1.4,
                rho_crit2: None,
                gamma2: 1.1,
            },
            gravity: GravityOptions::default(),
            sinks: SinkOptions {
                creation: CreationOptions {
                    create: true,
                    rho_crit: 1e4 * rho0,
                    accretion_radius: 0.02,
                    ..CreationOptions::default()
                },
                ..SinkOptions::default()
            },
        }
    }
}

/// t_ff = √(3π/(32 G ρ)).
pub fn free_fall_time(rho: f64, g: f64) -> f64 {
    (3.0 * PI / (32.0 * g * rho)).sqrt()
}

impl CloudCollapse {
    pub fn rho0(&self) -> f64 {
        self.mass / (4.0 / 3.0 * PI * self.radius.powi(3))
    }

    pub fn t_ff(&self) -> f64 {
        free_fall_time(self.rho0(), self.gravity.g)
    }

    /// The isothermal sound speed from α: (3/2) M c_s² = α (3/5) G M²/R.
    pub fn sound_speed(&self) -> f64 {
        (0.4 * self.alpha * self.gravity.g * self.mass / self.radius).sqrt()
    }

    /// Ω from β: (1/5) M R² Ω² = β (3/5) G M²/R.
    pub fn omega(&self) -> f64 {
        (3.0 * self.beta * self.gravity.g * self.mass / self.radius.powi(3)).sqrt()
    }

    fn validate(&self) -> Result<(), String> {
        self.gravity.validate()?;
        self.sinks.validate()?;
        self.eos.eos(self.sound_speed()).validate()?;
        if self.n < 8 {
            return Err(format!("setup.n must be at least 8, got {}", self.n));
        }
        if !(self.perturbation >= 0.0 && self.perturbation < 1.0) {
            return Err(format!(
                "setup.perturbation must be in [0, 1), got {}",
                self.perturbation
            ));
        }
        let c = &self.sinks.creation;
        if c.create && c.rho_crit <= self.rho0() {
            return Err(format!(
                "sinks.rho_crit = {} is below the cloud's own density {:.4}: every particle \\
                 would be a candidate from the start",
                c.rho_crit,
                self.rho0()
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
        let x = lattice::sphere(self.n, self.radius);
        let n = x.len();
        let hydro = crate::scenes::hydro_options(self.kernel, self.hfact, self.shock);
        let volume = 4.0 / 3.0 * PI * self.radius.powi(3);
        let h0 = hydro.hfact * (volume / n as f64).cbrt();
        // The m = 2 mode on the masses, normalised to the cloud's mass.
        let weight: Vec<f64> = x
            .iter()
            .map(|x| 1.0 + self.perturbation * (2.0 * x.y.atan2(x.x)).cos())
            .collect();
        let total: f64 = weight.iter().sum();
        let m = weight.iter().map(|w| self.mass * w / total).collect();
        let omega = self.omega();
        let v = x.iter().map(|x| DVec3::Z.cross(*x) * omega).collect();
        let mut p = Particles::new(x, m, vec![h0; n]);
        p.v = v;
        let eos = self.eos.eos(self.sound_speed());
        let mut sim = Simulation::new(p, Domain::open(), hydro, eos)?;
        sim.add_physics(Box::new(GravityRun::new(self.gravity)))?;
        sim.add_physics(Box::new(SinkRun::new(Vec::new(), self.sinks)))?;
        Ok(sim)
    }
}

impl crate::scenes::Scene for CloudCollapse {
    fn name(&self) -> &'static str {
        "cloud-collapse"
    }
    fn size(&self) -> (f64, String) {
        ((self.n as f64).powi(3), format!("setup.n = {}", self.n))
    }
    fn dimension(&self) -> usize {
        3
    }
    fn visit_setup(&mut self, v: &mut Visitor) {
        v.count(
            "n",
            &mut self.n,
            8,
            400,
            "lattice spacings across the diameter",
        );
        v.real("mass", &mut self.mass, Range::POSITIVE, "mass M");
        v.real("radius", &mut self.radius, Range::POSITIVE, "radius R");
        v.real(
            "alpha",
            &mut self.alpha,
            Range::POSITIVE,
            "thermal over gravitational energy (sets the isothermal c_s)",
        );
        v.real(
            "beta",
            &mut self.beta,
            Range::NON_NEGATIVE,
            "rotational over gravitational energy (sets the solid-body Ω about z)",
        );
        v.real(
            "perturbation",
            &mut self.perturbation,
            Range::closed(0.0, 0.99),
            "amplitude A of the density's 1 + A cos 2φ",
        );
    }
    fn sections(&mut self) -> Vec<&mut dyn Section> {
        vec![&mut self.gravity, &mut self.sinks]
    }
    fn physics(&mut self) -> crate::scenes::Physics<'_> {
        crate::scenes::Physics {
            kernel: &mut self.kernel,
            hfact: &mut self.hfact,
            gamma: &mut self.gamma,
            shock: &mut self.shock,
            t_end: &mut self.t_end,
            barotropic: Some(&mut self.eos),
        }
    }
    fn t_end(&self) -> f64 {
        self.t_end
    }
    fn build(&self) -> Result<AnySimulation, String> {
        Self::build(self)
    }

    fn default_timestepping(&self) -> crate::integrate::Timestepping {
        crate::integrate::Timestepping::Individual
    }

    fn default_renders(&self) -> Vec<RenderSpec> {
        // Face-on, the inner third of the cloud, where the bar and the binary form.
        let mut column = RenderSpec::column("column");
        column.log = true;
        column.extent = Some([-0.3, 0.3, -0.3, 0.3].map(|e| e * self.radius));
        vec![column]
    }

    fn errors(&self, sim: &AnySimulation) -> Vec<(String, f64)> {
        let AnySimulation::Three(s) = sim else {
            return Vec::new();
        };
        let Some(sinks) = s.module::<SinkRun>() else {
            return Vec::new();
        };
        // NaN (null in summary.json) where no sink, or only one, has formed.
        let first = sinks
            .list
            .iter()
            .filter_map(|k| k.formed_at)
            .reduce(f64::min)
            .map_or(f64::NAN, |t| t / self.t_ff());
        let mut by_mass: Vec<_> = sinks.list.iter().collect();
        by_mass.sort_by(|a, b| b.m.total_cmp(&a.m));
        let separation = match by_mass[..] {
            [a, b, ..] => (a.x - b.x).length() / self.radius,
            _ => f64::NAN,
        };
        vec![
            ("sinks_formed".to_string(), sinks.list.len() as f64),
            ("first_sink_time_over_t_ff".into(), first),
            ("binary_separation_over_radius".into(), separation),
        ]
    }
}
