//! The global step: every particle on the same kick–drift–kick, the modules' hooks at their
//! places in it (see [`crate::physics`]).

use super::{Simulation, StepReport, Timestepping};
use crate::dim::{Vector, from_dvec3};
use crate::physics::implicit_rotation;
use rayon::prelude::*;
use std::time::Instant;

impl<V: Vector> Simulation<V> {
    /// One kick–drift–kick step of length `dt` (at most the stable dt; see [`Simulation::step`]).
    pub fn step_with(&mut self, dt: f64) -> StepReport {
        self.initialise();
        let half = 0.5 * dt;
        // Two-fluid drag: half a step on each side of the hydro (Strang splitting).
        let t_open = Instant::now();
        self.each_module(|m, s| m.open(s, half));
        self.timings.force += t_open.elapsed();
        let t0 = Instant::now();
        let domain = self.domain;
        {
            let p = &mut self.particles;
            let kinds = p.kind.as_deref();
            let fixed = |i: usize| kinds.is_some_and(|k| k[i].is_fixed());
            // Kick and drift the free particles.
            let a = &p.a;
            p.v.par_iter_mut()
                .zip(p.x.par_iter_mut())
                .enumerate()
                .for_each(|(i, (v, x))| {
                    if !fixed(i) {
                        *v += a[i] * half;
                        *x = domain.wrap(*x + *v * dt);
                    }
                });
            if let (Some(u), Some(du)) = (p.u.as_mut(), p.du.as_ref()) {
                u.par_iter_mut()
                    .zip(du.par_iter())
                    .for_each(|(u, du)| *u += du * half);
            }
            // Predict h from ∇·v: d ln h/dt = (∇·v)/d.
            let d = V::DIM as f64;
            let divv = &p.divv;
            p.h.par_iter_mut().enumerate().for_each(|(i, h)| {
                *h *= (dt * divv[i] / d).clamp(-0.5, 0.5).exp();
            });
        }
        self.each_module(|m, s| m.kick_drift(s, half, dt));
        // The modules' own bodies over the drift, then accretion (between the drift and the
        // forces, so that pair forces act on both sides of a pair or on neither).
        self.each_module(|m, s| m.drift(s, half, dt));
        self.each_module(|m, s| {
            m.accrete(s, half);
        });
        self.timings.integrate += t0.elapsed();
        self.rebuild_tree();
        let t1 = Instant::now();
        {
            // Keep the half-step state, then predict the end-of-step values the forces need.
            let p = &mut self.particles;
            self.v_half.clear();
            self.v_half.extend_from_slice(&p.v);
            let a = &p.a;
            p.v.par_iter_mut()
                .enumerate()
                .for_each(|(i, v)| *v += a[i] * half);
            if let (Some(u), Some(du)) = (p.u.as_mut(), p.du.as_ref()) {
                self.u_half.clear();
                self.u_half.extend_from_slice(u);
                u.par_iter_mut()
                    .zip(du.par_iter())
                    .for_each(|(u, du)| *u += du * half);
            }
        }
        self.each_module(|m, s| m.predict(s, half));
        self.timings.integrate += t1.elapsed();
        self.dt_switch = Some(dt);
        let mut report = self.evaluate();
        // The viscosity depends on the velocity, so the forces were computed with a predicted one.
        // Where the kick shows the prediction was off by more than the tolerance, evaluate again
        // with the corrected velocity (PHANTOM's leapfrog does the same).
        let mut iterations = 0;
        loop {
            let t2 = Instant::now();
            let error = self.final_kick(half);
            self.timings.integrate += t2.elapsed();
            iterations += 1;
            if error <= self.timestep.velocity_tolerance
                || iterations >= self.timestep.max_velocity_iterations
            {
                break;
            }
            // u changed with the velocity: pressures first, then the forces again.
            self.apply_eos();
            report.force = self.force_pass();
            report.dt = self.dt_next;
        }
        report.velocity_iterations = iterations;
        let t_close = Instant::now();
        self.each_module(|m, s| m.close(s, half));
        self.timings.force += t_close.elapsed();
        self.end_step();
        self.time += dt;
        self.steps += 1;
        report.substeps = 1;
        report.updates = self.particles.len() as u64;
        self.last = StepReport { dt, ..report };
        self.record_diagnostics();
        self.last
    }

    /// One step with the stable timestep, shortened so as not to pass `t_stop`. With individual
    /// timesteps, one block: every particle takes its own steps until all are synchronised again.
    pub fn step(&mut self, t_stop: f64) -> StepReport {
        if self.timestep.timestepping == Timestepping::Individual {
            let Some(what) = self.refuses_individual() else {
                return self.block(t_stop);
            };
            // `set_timestep` refuses this; the field was set directly. Say so, and go on with
            // the global step, which does evolve the physics.
            tracing::warn!(
                "individual timesteps do not evolve {what} yet: the global step is used"
            );
            self.timestep.timestepping = Timestepping::Global;
        }
        self.particles.dt_next = None;
        self.initialise();
        let mut dt = self.dt_next.min(self.timestep.dt_max);
        let remaining = t_stop - self.time;
        if remaining < dt * (1.0 + 1e-12) {
            dt = remaining;
        } else if remaining < 2.0 * dt {
            // Two equal steps instead of one full and one sliver.
            dt = 0.5 * remaining;
        }
        self.step_with(dt)
    }

    /// v ← v_half + ½dt a (and u likewise) for the free particles, a modules' rotation taken
    /// implicitly. Returns the largest change of velocity from the prediction the forces used,
    /// relative to the rms velocity (PHANTOM's measure). The rms is summed in fixed chunks, in
    /// order, so it does not depend on the thread count.
    fn final_kick(&mut self, half: f64) -> f64 {
        const CHUNK: usize = 4096;
        let rotating = self.physics.any_precession();
        let physics = &self.physics;
        let p = &mut self.particles;
        let kinds = p.kind.as_deref();
        let (a, vh, x) = (&p.a, &self.v_half, &p.x);
        p.v.par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, chunk)| {
                let (mut max_dv2, mut sum_v2, mut count) = (0.0f64, 0.0, 0usize);
                for (k, v) in chunk.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    if kinds.is_some_and(|k| k[i].is_fixed()) {
                        continue;
                    }
                    let mut new = vh[i] + a[i] * half;
                    if rotating {
                        // Lense–Thirring: the rotation taken implicitly (see `physics`).
                        let om = physics.precession_at(x[i].to_dvec3()).expect("rotating");
                        new = from_dvec3(implicit_rotation(new.to_dvec3(), om * half));
                    }
                    max_dv2 = max_dv2.max((new - *v).length_squared());
                    sum_v2 += new.length_squared();
                    count += 1;
                    *v = new;
                }
                (max_dv2, sum_v2, count)
            })
            .collect_into_vec(&mut self.kick_chunks);
        let (max_dv2, sum_v2, count) = self
            .kick_chunks
            .iter()
            .fold((0.0f64, 0.0, 0usize), |acc, c| {
                (acc.0.max(c.0), acc.1 + c.1, acc.2 + c.2)
            });
        if let (Some(u), Some(du)) = (p.u.as_mut(), p.du.as_ref()) {
            let uh = &self.u_half;
            u.par_iter_mut()
                .enumerate()
                .for_each(|(i, u)| *u = uh[i] + du[i] * half);
        }
        self.each_module(|m, s| m.closing_kick(s, half));
        self.add_precession();
        let v_mean2 = sum_v2 / count.max(1) as f64;
        if v_mean2 > 0.0 {
            (max_dv2 / v_mean2).sqrt()
        } else {
            0.0
        }
    }
}
