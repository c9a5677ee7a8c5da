//! Cooling's part in a run: the rate added to du/dt after the force pass, the step limit, and
//! the energy it takes from the gas (so that the total is not reported as conserved).

use super::{CoolingLaw, CoolingOptions, beta_rate};
use crate::diagnostics::{Law, Laws};
use crate::dim::Vector;
use crate::external::ExternalRun;
use crate::hydro::Active;
use crate::particles::Particles;
use crate::physics::{Others, Physics, Stage};
use crate::sinks::SinkRun;
use glam::DVec3;
use rayon::prelude::*;

/// What Ω is measured from.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Rotation {
    /// A local box's Ω.
    Fixed(f64),
    /// Keplerian about a star of GM `gm` at `centre`.
    Star { gm: f64, centre: DVec3 },
}

impl Rotation {
    #[inline]
    fn omega(&self, x: DVec3) -> f64 {
        match *self {
            Rotation::Fixed(omega) => omega,
            Rotation::Star { gm, centre } => {
                let r2 = (x - centre).length_squared();
                (gm / (r2 * r2.sqrt())).sqrt()
            }
        }
    }
}

/// Cooling in a run.
pub struct CoolingRun {
    pub options: CoolingOptions,
    /// Ω's source, found again at each pass (a sink that is the star moves).
    rotation: Option<Rotation>,
}

impl CoolingRun {
    pub fn new(options: CoolingOptions) -> Self {
        CoolingRun {
            options,
            rotation: options.omega.map(Rotation::Fixed),
        }
    }

    /// Ω's source among the run's modules: the fixed Ω, the central mass, or sink 0.
    fn find_rotation<V: Vector>(&self, others: &Others<V>) -> Option<Rotation> {
        if let Some(omega) = self.options.omega {
            return Some(Rotation::Fixed(omega));
        }
        if let Some(e) = others.get::<ExternalRun>()
            && e.forces.gm > 0.0
        {
            return Some(Rotation::Star {
                gm: e.forces.gm,
                centre: e.forces.centre,
            });
        }
        let star = others.get::<SinkRun>()?.list.first()?;
        Some(Rotation::Star {
            gm: star.m,
            centre: star.x,
        })
    }

    /// The longest step particle `i` may take: C_cool t_cool.
    #[inline]
    fn limit<V: Vector>(&self, p: &Particles<V>, i: usize) -> f64 {
        let (Some(rotation), CoolingLaw::Beta) = (self.rotation, self.options.law) else {
            return f64::INFINITY;
        };
        if p.kind
            .as_deref()
            .is_some_and(|k| k[i].is_dust() || k[i].is_fixed())
        {
            return f64::INFINITY;
        }
        self.options.timestep_factor * self.options.beta / rotation.omega(p.x[i].to_dvec3())
    }
}

impl<V: Vector> Physics<V> for CoolingRun {
    fn name(&self) -> &'static str {
        "cooling"
    }

    fn attach(&mut self, run: &mut Stage<V>) -> Result<(), String> {
        self.options.validate()?;
        if !run.eos.evolves_energy() || run.particles.u.is_none() {
            return Err(
                "[cooling] needs the thermal energy evolved: an adiabatic equation of state \
                 (this scene's gas is isothermal)"
                    .into(),
            );
        }
        self.rotation = self.find_rotation(&run.others);
        if self.rotation.is_none() {
            return Err(
                "cooling.omega: β-cooling needs Ω; this run has no star (a central mass or a \
                 sink) to take Ω = √(GM/r³) from, so give a local box's Ω"
                    .into(),
            );
        }
        Ok(())
    }

    fn individual_timesteps(&self) -> Result<(), &'static str> {
        Ok(())
    }

    /// du/dt of the particles just evaluated (every one, or the active ones) gets the cooling
    /// rate at their predicted u.
    fn add_forces(&mut self, run: &mut Stage<V>, active: Option<&Active>) {
        let Some(rotation) = self.find_rotation(&run.others) else {
            return;
        };
        self.rotation = Some(rotation);
        let beta = self.options.beta;
        let p = &mut *run.particles;
        let (Some(u), Some(du)) = (p.u.as_deref(), p.du.as_deref_mut()) else {
            return;
        };
        let (x, kind) = (&p.x, p.kind.as_deref());
        // Boundary particles keep their state; two-fluid dust has no thermal energy.
        let mine = |i: usize| {
            Active::has(active, i) && kind.is_none_or(|k| !(k[i].is_dust() || k[i].is_fixed()))
        };
        du.par_iter_mut().enumerate().for_each(|(i, du)| {
            if mine(i) {
                *du += beta_rate(u[i], rotation.omega(x[i].to_dvec3()), beta);
            }
        });
    }

    /// The next global step is at most C_cool t_cool of every particle.
    fn after_forces(&mut self, run: &mut Stage<V>) -> f64 {
        let p = &*run.particles;
        (0..p.len())
            .into_par_iter()
            .map(|i| self.limit(p, i))
            .reduce(|| f64::INFINITY, f64::min)
    }

    fn limits_steps(&self) -> bool {
        true
    }

    fn step_limit(&self, p: &Particles<V>, i: usize) -> f64 {
        self.limit(p, i)
    }

    fn laws(&self, laws: &mut Laws) {
        laws.breaks(
            Law::Energy,
            "cooling radiates the gas's thermal energy away (du/dt = -u Ω/β)",
        );
    }
}
