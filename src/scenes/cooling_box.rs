//! A uniform periodic box of gas at rest that only cools: the test of each cooling law against
//! its own solution. With β-cooling at a fixed Ω (a local box, as Gammie's 2001 shearing sheet)
//! the box's thermal energy decays as u(t) = u₀ exp(−Ω t/β); the gas stays uniform and at rest
//! (its pressure falls alike everywhere), so the hydro adds nothing.

use crate::boundary::Domain;
use crate::cooling::{CoolingLaw, CoolingOptions, CoolingRun};
use crate::eos::Eos;
use crate::hydro::ShockCapturing;
use crate::integrate::Simulation;
use crate::lattice::{self, CLOSE_PACKED_DY, CLOSE_PACKED_DZ};
use crate::options::{Range, Section, Visitor};
use crate::output::render_spec::{Quantity, RenderSpec};
use crate::particles::Particles;
use crate::scenes::{AnySimulation, ExactProfile};
use glam::DVec3;
use phasma_render::Kernel;

#[derive(Clone, Debug, PartialEq)]
pub struct CoolingBox {
    /// Particles along x across the unit box.
    pub nx: usize,
    pub density: f64,
    /// The thermal energy at t = 0.
    pub u0: f64,
    pub kernel: Kernel,
    pub hfact: Option<f64>,
    pub gamma: f64,
    pub shock: ShockCapturing,
    pub t_end: f64,
    pub cooling: CoolingOptions,
}

impl Default for CoolingBox {
    fn default() -> Self {
        let cooling = CoolingOptions {
            law: CoolingLaw::Beta,
            omega: Some(1.0),
            ..CoolingOptions::default()
        };
        CoolingBox {
            nx: 12,
            density: 1.0,
            u0: 1.0,
            kernel: Kernel::CubicM4,
            hfact: None,
            gamma: 5.0 / 3.0,
            shock: ShockCapturing::default(),
            // Three cooling times.
            t_end: 3.0 * cooling.beta / cooling.omega.unwrap_or(1.0),
            cooling,
        }
    }
}

impl CoolingBox {
    /// The box's thermal energy at time t by the cooling law.
    pub fn exact_u(&self, t: f64) -> Option<f64> {
        match (self.cooling.law, self.cooling.omega) {
            (CoolingLaw::Beta, Some(omega)) => {
                Some(self.u0 * (-omega * t / self.cooling.beta).exp())
            }
            _ => None,
        }
    }

    fn validate(&self) -> Result<(), String> {
        self.cooling.validate()?;
        if !self.cooling.is_on() {
            return Err("cooling.law: the cooling box needs a cooling law, got none".into());
        }
        if self.cooling.omega.is_none() {
            return Err(
                "cooling.omega: the cooling box has no star to take Ω from; give the box's Ω"
                    .into(),
            );
        }
        crate::scenes::check_t_end(self.t_end)?;
        Ok(())
    }

    pub fn build(&self) -> Result<AnySimulation, String> {
        self.build_3d().map(AnySimulation::Three)
    }

    pub fn build_3d(&self) -> Result<Simulation<DVec3>, String> {
        self.validate()?;
        let mut sim = self.build_3d_without_cooling()?;
        sim.add_physics(Box::new(CoolingRun::new(self.cooling)))?;
        Ok(sim)
    }

    /// The same box of gas, not cooling (the hydro's own step, for comparison).
    pub fn build_3d_without_cooling(&self) -> Result<Simulation<DVec3>, String> {
        let dx = 1.0 / self.nx as f64;
        let even = |n: f64| 2 * ((n / 2.0).round() as usize).max(1);
        let (ny, nz) = (
            even(1.0 / (dx * CLOSE_PACKED_DY)),
            even(1.0 / (dx * CLOSE_PACKED_DZ)),
        );
        let size = DVec3::new(
            1.0,
            ny as f64 * dx * CLOSE_PACKED_DY,
            nz as f64 * dx * CLOSE_PACKED_DZ,
        );
        let x = lattice::close_packed(-size * 0.5, [self.nx, ny, nz], dx);
        let n = x.len();
        let volume = size.x * size.y * size.z / n as f64;
        let hydro = crate::scenes::hydro_options(self.kernel, self.hfact, self.shock);
        let h0 = hydro.hfact * volume.cbrt();
        let mut p = Particles::new(x, vec![self.density * volume; n], vec![h0; n]);
        p.u = Some(vec![self.u0; n]);
        let domain = Domain::periodic(-size * 0.5, size * 0.5);
        let eos = Eos::Adiabatic { gamma: self.gamma };
        Simulation::new(p, domain, hydro, eos)
    }
}

impl crate::scenes::Scene for CoolingBox {
    fn name(&self) -> &'static str {
        "cooling-box"
    }
    fn size(&self) -> (f64, String) {
        (
            1.5 * (self.nx as f64).powi(3),
            format!("setup.nx = {}", self.nx),
        )
    }
    fn dimension(&self) -> usize {
        3
    }
    fn visit_setup(&mut self, v: &mut Visitor) {
        v.count(
            "nx",
            &mut self.nx,
            12,
            1000,
            "particles along x across the unit box",
        );
        v.real("density", &mut self.density, Range::POSITIVE, "density");
        v.real(
            "u0",
            &mut self.u0,
            Range::POSITIVE,
            "thermal energy per unit mass at t = 0",
        );
    }
    fn sections(&mut self) -> Vec<&mut dyn Section> {
        vec![&mut self.cooling]
    }
    crate::scenes::scene_physics!();

    fn energy_plot(&self) -> bool {
        true
    }

    fn default_renders(&self) -> Vec<RenderSpec> {
        vec![RenderSpec::profile("u", Quantity::ThermalEnergy)]
    }

    fn exact_profile(&self, quantity: Quantity) -> Option<ExactProfile> {
        if quantity != Quantity::ThermalEnergy {
            return None;
        }
        let me = self.clone();
        Some(std::sync::Arc::new(move |_, t| {
            me.exact_u(t).unwrap_or(f64::NAN)
        }))
    }

    fn errors(&self, sim: &AnySimulation) -> Vec<(String, f64)> {
        let AnySimulation::Three(s) = sim else {
            return Vec::new();
        };
        let (Some(u), Some(exact)) = (s.particles.u.as_deref(), self.exact_u(s.time)) else {
            return Vec::new();
        };
        let mean = u.iter().sum::<f64>() / u.len() as f64;
        vec![
            ("u_mean".into(), mean),
            ("u_exact".into(), exact),
            ("u_relative_error".into(), mean / exact - 1.0),
        ]
    }
}
