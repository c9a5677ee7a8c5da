//! The evaluation both integrators share: density and h, the modules' additions, the equation
//! of state, the shock switch, the force pass with the modules' pair terms, and the forces the
//! modules add after it.

use super::{Simulation, StepReport, Timestepping};
use crate::dim::{Vector, from_dvec3};
use crate::dust::plugin::DustRun;
use crate::gravity::{GravityRun, SelfGravitySignal};
use crate::hydro::density::{self, DensityStats};
use crate::hydro::force::{self, ForceStats};
use crate::hydro::terms::NoTerms;
use crate::hydro::{Active, switch};
use crate::timestep;
use glam::DVec3;
use phasma_render::with_kernel;
use rayon::prelude::*;
use std::time::Instant;

impl<V: Vector> Simulation<V> {
    /// Density, EOS, switch, forces and the next timestep at the current positions and velocities.
    pub(super) fn evaluate(&mut self) -> StepReport {
        self.density_scratch.ensure();
        let t0 = Instant::now();
        let dens = self.density_pass(None);
        self.each_module(|m, s| m.after_density(s));
        // The EOS runs once here: the switch needs c_s and the forces P and c_s.
        self.apply_eos();
        self.update_switch(self.dt_switch, None);
        self.tree.refit_hmax(&self.particles.h);
        self.timings.density += t0.elapsed();
        self.density_totals = self.density_totals.merge(dens);
        let forces = self.force_pass();
        StepReport {
            dt: self.dt_next,
            density: dens,
            force: forces,
            ..StepReport::default()
        }
    }

    /// The density pass over every particle or the `active` ones (individual timesteps). The
    /// modules' density terms are chosen here, as the force pass's are in
    /// [`Simulation::forces`]: self-gravity's grad-h term ζ/Ω.
    pub(super) fn density_pass(&mut self, active: Option<&Active>) -> DensityStats {
        let from_acceleration = self.particles.divv_rate.is_some();
        let separate_kinds = self.physics.separate_kinds();
        let gravity = self
            .physics
            .get::<GravityRun>()
            .and_then(|g| g.grad_h_array().map(|id| (g, id)));
        let p = &mut self.particles;
        // Self-gravity writes ζ/Ω through the pass: it is lent out of the particles meanwhile.
        let mut zeta = gravity.map(|(_, id)| p.arrays.take(id));
        let (hfact, tol) = (self.hydro.hfact, self.hydro.h_tolerance);
        let (tree, dom, scratch) = (&self.tree, &self.domain, &self.density_scratch);
        // RATE adds the switch's d(∇·v)/dt from ∇·a.
        macro_rules! pass {
            ($terms:expr) => {
                with_kernel!(self.hydro.kernel, K => if from_acceleration {
                    density::compute::<V, K, true, _>(
                        p, tree, dom, hfact, tol, scratch, active, separate_kinds, $terms,
                    )
                } else {
                    density::compute::<V, K, false, _>(
                        p, tree, dom, hfact, tol, scratch, active, separate_kinds, $terms,
                    )
                })
            };
        }
        let stats = match (gravity, zeta.as_deref_mut()) {
            (Some((g, _)), Some(z)) => pass!(&g.density_terms(z)),
            _ => pass!(&NoTerms),
        };
        if let (Some((_, id)), Some(z)) = (gravity, zeta) {
            self.particles.arrays.put_back(id, z);
        }
        stats
    }

    /// The switch after a density pass: `dt` since the previous evaluation (global step), or
    /// each particle's time since its own and which were evaluated (individual timesteps).
    pub(super) fn update_switch(&mut self, dt: Option<f64>, individual: Option<(&[f64], &[bool])>) {
        if !self.hydro.shock.switch {
            return;
        }
        let p = &mut self.particles;
        switch::update(
            &self.hydro.shock,
            p.alpha.as_mut().expect("switch allocates alpha"),
            match (p.divv_prev.as_deref_mut(), p.divv_rate.as_deref()) {
                (Some(prev), _) => switch::Rate::Successive(prev),
                (None, Some(rate)) => switch::Rate::Given(rate),
                (None, None) => unreachable!("the switch allocates one of them"),
            },
            &p.divv,
            &p.curlv,
            &p.h,
            &p.cs,
            dt,
            individual,
        );
    }

    /// Forces and the next timestep with the current density and pressures: also the
    /// re-evaluation with a corrected velocity, which needs no new density.
    pub(super) fn force_pass(&mut self) -> ForceStats {
        let t0 = Instant::now();
        let forces = self.forces(None, None);
        self.dt_next = timestep::global_dt(&self.particles, &self.timestep);
        let mut bound = f64::INFINITY;
        self.each_module(|m, s| bound = bound.min(m.after_forces(s)));
        self.dt_next = self.dt_next.min(bound);
        self.timings.force += t0.elapsed();
        forces
    }

    /// The force pass over every particle or the `active` ones, with the limiter's bounds when
    /// given (individual timesteps). The modules' pair terms are chosen here, once per pass, so
    /// that the pair loop is compiled with them (see [`crate::hydro::terms`]); a module with
    /// pair terms is listed in this one place.
    pub(super) fn forces(
        &mut self,
        active: Option<&Active>,
        limiter: Option<&force::Limiter>,
    ) -> ForceStats {
        self.force_scratch.ensure();
        // Also for the evaluations before the first block, whose signal speeds set its bins.
        let pair_courant = self.timestep.timestepping == Timestepping::Individual;
        self.each_module(|m, s| m.before_forces(s));
        let separate_kinds = self.physics.separate_kinds();
        let one_fluid = self
            .physics
            .get::<DustRun<V>>()
            .and_then(|d| d.rate_array().map(|id| (d, id)));
        let p = &mut self.particles;
        // One-fluid dust writes ds/dt through the pass: it is lent out of the particles meanwhile.
        let mut ds = one_fluid.map(|(_, id)| p.arrays.take(id));
        macro_rules! pass {
            ($terms:expr) => {
                with_kernel!(self.hydro.kernel, K => force::compute::<V, K, _>(
                    p,
                    &self.tree,
                    &self.domain,
                    &self.hydro.shock,
                    &mut self.force_work,
                    &self.force_scratch,
                    active,
                    limiter,
                    pair_courant,
                    $terms,
                    separate_kinds,
                ))
            };
        }
        let gravity = self.physics.get::<GravityRun>().is_some();
        let stats = match (one_fluid, ds.as_deref_mut(), gravity) {
            (Some((dust, _)), Some(ds), false) => pass!(&dust.pair_terms(ds)),
            (Some((dust, _)), Some(ds), true) => pass!(&(dust.pair_terms(ds), SelfGravitySignal)),
            (_, _, true) => pass!(&SelfGravitySignal),
            _ => pass!(&NoTerms),
        };
        if let (Some((_, id)), Some(ds)) = (one_fluid, ds) {
            self.particles.arrays.put_back(id, ds);
        }
        let t0 = Instant::now();
        self.each_module(|m, s| m.add_forces(s, active));
        self.timings.module_forces += t0.elapsed();
        stats
    }

    /// Pressures and sound speeds: a module's own EOS (a dusty mixture's), else the gas's at ρ,
    /// measured from the centre a module gives (the sink that is the star) or the origin.
    pub(super) fn apply_eos(&mut self) {
        let centre = self
            .physics
            .iter()
            .find_map(|m| m.eos_centre(&self.eos))
            .unwrap_or(DVec3::ZERO);
        if self.physics.iter().any(|m| m.has_own_eos()) {
            self.each_module(|m, s| {
                if m.has_own_eos() {
                    m.equation_of_state(s, centre);
                }
            });
        } else {
            crate::eos::apply(&self.eos, &mut self.particles, centre, |p, i| p.rho[i]);
        }
    }

    /// With a module that rotates velocities (a spinning mass), adds v × Ω at the current
    /// velocities to the accelerations (for the next opening kick).
    pub(super) fn add_precession(&mut self) {
        if !self.physics.any_precession() {
            return;
        }
        let physics = &self.physics;
        let p = &mut self.particles;
        let kinds = p.kind.as_deref();
        let (x, v) = (&p.x, &p.v);
        p.a.par_iter_mut().enumerate().for_each(|(i, a)| {
            if !kinds.is_some_and(|k| k[i].is_fixed()) {
                let om = physics
                    .precession_at(x[i].to_dvec3())
                    .expect("checked above");
                *a += from_dvec3::<V>(v[i].to_dvec3().cross(om));
            }
        });
    }
}
