//! The adiabatic collapse of a cold gas sphere (Evrard 1988): mass M and radius R with
//! ρ = M/(2πR² r), thermal energy u = 0.05 GM/R per unit mass, γ = 5/3, at rest. Its pressure is
//! far too weak to hold it: the sphere falls in, a core forms and bounces near
//! t ≈ 0.8 √(R³/GM), and the shock that runs out of it turns most of the kinetic energy into heat.
//! There is no analytic solution: the test suite compares ρ, v_r and P at t = 0.8 with a
//! converged one-dimensional Lagrangian solution (`tests/physics/evrard.rs`), and the run tracks
//! the kinetic, thermal, potential and total energy (`energy.png`), the total conserved by the
//! equations.
//!
//! Set-up as PHANTOM's: a close-packed lattice sphere stretched radially to the 1/r profile
//! (M(r) = M (r/R)²), equal-mass particles.

use crate::boundary::Domain;
use crate::eos::Eos;
use crate::gravity::{GravityOptions, GravityRun};
use crate::hydro::ShockCapturing;
use crate::integrate::Simulation;
use crate::lattice;
use crate::options::{Range, Section, Visitor};
use crate::output::render_spec::RenderSpec;
use crate::particles::Particles;
use crate::scenes::AnySimulation;
use glam::DVec3;
use phasma_render::Kernel;
use std::f64::consts::PI;

#[derive(Clone, Debug, PartialEq)]
pub struct Evrard {
    /// Lattice spacings across the diameter before the stretch.
    pub n: usize,
    pub mass: f64,
    pub radius: f64,
    /// The initial thermal energy per unit mass in units of GM/R.
    pub thermal_energy: f64,
    pub kernel: Kernel,
    pub hfact: Option<f64>,
    pub gamma: f64,
    pub shock: ShockCapturing,
    pub t_end: f64,
    pub gravity: GravityOptions,
}

impl Default for Evrard {
    fn default() -> Self {
        Evrard {
            n: 30,
            mass: 1.0,
            radius: 1.0,
            thermal_energy: 0.05,
            kernel: Kernel::CubicM4,
            hfact: None,
            gamma: 5.0 / 3.0,
            shock: ShockCapturing::default(),
            t_end: 3.0,
            gravity: GravityOptions::default(),
        }
    }
}

impl Evrard {
    /// The time unit √(R³/(GM)) that Evrard's figures use.
    pub fn t_dyn(&self) -> f64 {
        (self.radius.powi(3) / (self.gravity.g * self.mass)).sqrt()
    }

    /// ρ(r) = M/(2πR² r) inside R.
    pub fn density(&self, r: f64) -> f64 {
        if r < self.radius {
            self.mass / (2.0 * PI * self.radius * self.radius * r)
        } else {
            0.0
        }
    }

    /// The initial potential energy −(2/3) GM²/R of the 1/r sphere (W = −∫ G M(r) dM / r).
    pub fn initial_potential_energy(&self) -> f64 {
        -2.0 / 3.0 * self.gravity.g * self.mass * self.mass / self.radius
    }

    fn validate(&self) -> Result<(), String> {
        self.gravity.validate()?;
        crate::scenes::check_t_end(self.t_end)?;
        Ok(())
    }

    pub fn build(&self) -> Result<AnySimulation, String> {
        self.build_3d().map(AnySimulation::Three)
    }

    pub fn build_3d(&self) -> Result<Simulation<DVec3>, String> {
        self.validate()?;
        // M(r)/M = (r/R)²: the fraction f sits at R √f.
        let x = lattice::stretched_sphere(self.n, |f| self.radius * f.sqrt());
        let n = x.len();
        let m = self.mass / n as f64;
        let hydro = crate::scenes::hydro_options(self.kernel, self.hfact, self.shock);
        // h from the profile (the centre's particle, at r = 0, from its neighbours' radius).
        let r_min = self.radius * (0.5 / n as f64).sqrt();
        let h: Vec<f64> = x
            .iter()
            .map(|x| hydro.hfact * (m / self.density(x.length().max(r_min))).cbrt())
            .collect();
        let mut p = Particles::new(x, vec![m; n], h);
        let u = self.thermal_energy * self.gravity.g * self.mass / self.radius;
        p.u = Some(vec![u; n]);
        let mut sim = Simulation::new(
            p,
            Domain::open(),
            hydro,
            Eos::Adiabatic { gamma: self.gamma },
        )?;
        sim.add_physics(Box::new(GravityRun::new(self.gravity)))?;
        Ok(sim)
    }
}

impl crate::scenes::Scene for Evrard {
    fn name(&self) -> &'static str {
        "evrard"
    }
    fn size(&self) -> (f64, String) {
        // A close-packed sphere n spacings across: under n³.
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
            "lattice spacings across the diameter (before the radial stretch to ρ ∝ 1/r)",
        );
        v.real("mass", &mut self.mass, Range::POSITIVE, "mass M");
        v.real("radius", &mut self.radius, Range::POSITIVE, "radius R");
        v.real(
            "thermal_energy",
            &mut self.thermal_energy,
            Range::POSITIVE,
            "initial thermal energy per unit mass over GM/R (Evrard: 0.05)",
        );
    }
    fn sections(&mut self) -> Vec<&mut dyn Section> {
        vec![&mut self.gravity]
    }
    crate::scenes::scene_physics!();

    /// Snapshots every 0.2 (t = 0.8, where the profiles are compared, among them), 61 frames.
    fn default_cadence(&self) -> (f64, f64) {
        (0.2 * self.t_dyn(), self.t_end / 60.0)
    }

    fn default_renders(&self) -> Vec<RenderSpec> {
        crate::scenes::sphere_renders(true)
    }

    fn energy_plot(&self) -> bool {
        true
    }

    fn errors(&self, sim: &AnySimulation) -> Vec<(String, f64)> {
        let AnySimulation::Three(s) = sim else {
            return Vec::new();
        };
        let rho_max = s.particles.rho.iter().copied().fold(0.0, f64::max);
        vec![
            ("t_over_t_dyn".into(), s.time / self.t_dyn()),
            (
                "initial_potential_energy_exact".into(),
                self.initial_potential_energy(),
            ),
            ("largest_density".into(), rho_max),
        ]
    }
}
