//! A polytropic star in hydrostatic equilibrium under its own gravity: P = K ρ^γ with
//! γ = 1 + 1/n, the density the Lane–Emden solution ρ_c θⁿ(ξ) (n = 1: sin ξ/ξ exactly; n = 3/2
//! integrated numerically, `exact::lane_emden`).
//!
//! Set-up as PHANTOM's: a close-packed lattice sphere stretched radially so that each particle
//! keeps its share of the mass inside it (the stretch map), u = n K ρ^(1/n) from each particle's
//! SPH density, then a relaxation of `relax_time` dynamical times with the velocities damped and u
//! reset to the polytrope's entropy at every step, so that the particles settle into the
//! equilibrium the discretised equations have; the run starts from that state at rest at t = 0.
//! A good star keeps its profile and its centre of mass for many dynamical times
//! t_dyn = √(R³/(GM)).

use crate::boundary::Domain;
use crate::eos::Eos;
use crate::exact::lane_emden::Polytrope as Exact;
use crate::gravity::{GravityOptions, GravityRun};
use crate::hydro::ShockCapturing;
use crate::integrate::Simulation;
use crate::lattice;
use crate::options::{Range, Section, Visitor};
use crate::output::render_spec::{Quantity, RenderSpec};
use crate::particles::Particles;
use crate::scenes::{AnySimulation, ExactProfile};
use glam::DVec3;
use phasma_render::Kernel;

#[derive(Clone, Debug, PartialEq)]
pub struct PolytropeScene {
    /// Lattice spacings across the diameter before the stretch.
    pub n: usize,
    /// The polytropic index (γ = 1 + 1/n).
    pub index: f64,
    pub mass: f64,
    pub radius: f64,
    /// Dynamical times of damped relaxation before t = 0 (0: none).
    pub relax_time: f64,
    pub kernel: Kernel,
    pub hfact: Option<f64>,
    /// γ of the EOS (set from the index when the file leaves it at its default).
    pub gamma: f64,
    pub shock: ShockCapturing,
    pub t_end: f64,
    pub gravity: GravityOptions,
}

impl Default for PolytropeScene {
    fn default() -> Self {
        PolytropeScene {
            n: 24,
            index: 1.0,
            mass: 1.0,
            radius: 1.0,
            relax_time: 5.0,
            kernel: Kernel::CubicM4,
            hfact: None,
            gamma: 2.0,
            shock: ShockCapturing::default(),
            t_end: 10.0,
            gravity: GravityOptions::default(),
        }
    }
}

/// Radial bins of the profile error.
const BINS: usize = 20;

impl PolytropeScene {
    pub fn exact(&self) -> Result<Exact, String> {
        Exact::new(self.index, self.mass, self.radius, self.gravity.g)
    }

    /// t_dyn = √(R³/(GM)).
    pub fn t_dyn(&self) -> f64 {
        (self.radius.powi(3) / (self.gravity.g * self.mass)).sqrt()
    }

    fn validate(&self) -> Result<(), String> {
        self.gravity.validate()?;
        let gamma = 1.0 + 1.0 / self.index;
        if (self.gamma - gamma).abs() > 1e-12 {
            return Err(format!(
                "eos.gamma = {} but a polytrope of index {} needs γ = 1 + 1/n = {gamma}",
                self.gamma, self.index
            ));
        }
        Ok(())
    }

    pub fn build(&self) -> Result<AnySimulation, String> {
        self.build_3d().map(AnySimulation::Three)
    }

    fn simulation(&self, p: Particles<DVec3>) -> Result<Simulation<DVec3>, String> {
        let hydro = crate::scenes::hydro_options(self.kernel, self.hfact, self.shock);
        let eos = Eos::Adiabatic { gamma: self.gamma };
        let mut sim = Simulation::new(p, Domain::open(), hydro, eos)?;
        sim.add_physics(Box::new(GravityRun::new(self.gravity)))?;
        Ok(sim)
    }

    pub fn build_3d(&self) -> Result<Simulation<DVec3>, String> {
        self.validate()?;
        let exact = self.exact()?;
        let x = lattice::stretched_sphere(self.n, |f| exact.radius_of_mass_fraction(f));
        let n = x.len();
        let m = self.mass / n as f64;
        let hfact = crate::scenes::hydro_options(self.kernel, self.hfact, self.shock).hfact;
        let h: Vec<f64> = x
            .iter()
            .map(|x| hfact * (m / exact.density(x.length()).max(1e-3 * exact.rho_c)).cbrt())
            .collect();
        let mut p = Particles::new(x, vec![m; n], h);
        p.u = Some(vec![0.0; n]);
        let mut sim = self.simulation(p)?;
        sim.keep_history = false;
        sim.initialise();
        let isentropic = |sim: &mut Simulation<DVec3>| {
            let p = &mut sim.particles;
            let rho = p.rho.clone();
            if let Some(u) = p.u.as_mut() {
                for (u, rho) in u.iter_mut().zip(rho) {
                    *u = exact.u_at(rho);
                }
            }
        };
        isentropic(&mut sim);
        // Relaxation: damped (v decays on a tenth of a dynamical time) at the polytrope's entropy.
        let t_relax = self.relax_time * self.t_dyn();
        let tau = 0.1 * self.t_dyn();
        while sim.time < t_relax {
            sim.step(t_relax);
            isentropic(&mut sim);
            let damp = (-sim.history.last().map_or(0.0, |d| d.dt) / tau).exp();
            sim.particles.v.iter_mut().for_each(|v| *v *= damp);
        }
        // The relaxed star at rest, as a fresh run at t = 0.
        let relaxed = &sim.particles;
        let mut p = Particles::new(relaxed.x.clone(), relaxed.m.clone(), relaxed.h.clone());
        p.u = Some(relaxed.rho.iter().map(|&rho| exact.u_at(rho)).collect());
        self.simulation(p)
    }

    /// The mean |ρ − ρ_exact| over ρ_c in mass-weighted radial bins out to 0.9 R (the
    /// surface's last particles see a kernel's worth of vacuum).
    pub fn profile_error(&self, p: &Particles<DVec3>, exact: &Exact) -> f64 {
        let com = p.x.iter().zip(&p.m).map(|(x, m)| *x * *m).sum::<DVec3>() / self.mass;
        let r_max = 0.9 * self.radius;
        let (mut sum, mut count) = ([0.0; BINS], [0.0; BINS]);
        for i in 0..p.len() {
            let r = (p.x[i] - com).length();
            let b = (r / r_max * BINS as f64) as usize;
            if b < BINS {
                sum[b] += (p.rho[i] - exact.density(r)).abs();
                count[b] += 1.0;
            }
        }
        let filled: Vec<f64> = (0..BINS)
            .filter(|&b| count[b] > 0.0)
            .map(|b| sum[b] / count[b])
            .collect();
        filled.iter().sum::<f64>() / filled.len().max(1) as f64 / exact.rho_c
    }
}

impl crate::scenes::Scene for PolytropeScene {
    fn name(&self) -> &'static str {
        "polytrope"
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
            "lattice spacings across the diameter (before the radial stretch)",
        );
        v.real(
            "index",
            &mut self.index,
            Range::open(0.0, 5.0),
            "polytropic index n (1: ρ ∝ sin ξ/ξ; 1.5: numerical Lane–Emden); eos.gamma must be 1 + 1/n",
        );
        v.real("mass", &mut self.mass, Range::POSITIVE, "mass M");
        v.real("radius", &mut self.radius, Range::POSITIVE, "radius R");
        v.real(
            "relax_time",
            &mut self.relax_time,
            Range::NON_NEGATIVE,
            "dynamical times √(R³/GM) of damped relaxation before t = 0",
        );
    }
    fn sections(&mut self) -> Vec<&mut dyn Section> {
        vec![&mut self.gravity]
    }
    crate::scenes::scene_physics!();

    fn energy_plot(&self) -> bool {
        true
    }

    fn default_renders(&self) -> Vec<RenderSpec> {
        crate::scenes::sphere_renders(false)
    }

    fn exact_profile(&self, quantity: Quantity) -> Option<ExactProfile> {
        let exact = self.exact().ok()?;
        match quantity {
            Quantity::Density => Some(std::sync::Arc::new(move |r, _| exact.density(r))),
            _ => None,
        }
    }

    /// The profile's error and the centre of mass's drift, in units of ρ_c and R.
    fn errors(&self, sim: &AnySimulation) -> Vec<(String, f64)> {
        let (AnySimulation::Three(s), Ok(exact)) = (sim, self.exact()) else {
            return Vec::new();
        };
        let p = &s.particles;
        let com = p.x.iter().zip(&p.m).map(|(x, m)| *x * *m).sum::<DVec3>() / self.mass;
        vec![
            ("t_over_t_dyn".into(), s.time / self.t_dyn()),
            (
                "density_profile_error_over_rho_c".into(),
                self.profile_error(p, &exact),
            ),
            (
                "centre_of_mass_offset_over_r".into(),
                com.length() / self.radius,
            ),
        ]
    }
}
