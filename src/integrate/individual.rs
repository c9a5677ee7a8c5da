//! Individual timesteps: each particle on its own power-of-two fraction of a block, as PHANTOM
//! does (Price et al. 2018 §2.3.2), with the timestep limiter of Saitoh & Makino (2009).
//!
//! A block runs from one time where every particle is synchronised to the next. At its start the
//! tree is rebuilt and each particle i takes the bin b_i, the smallest b with Δ/2^b ≤ dt_next_i
//! (its stable step, at most twice its last, bounded by the limiter). Time inside the block is
//! counted in integer ticks of Δ/2^MAX_BIN, so step ends are exact. Every substep goes to the
//! next step end: all particles drift with their half-step velocities; the particles whose step
//! ends there ("active") get density, switch and forces — their neighbours enter with predicted
//! v and u, and ρ, h, Ω of their last evaluation — then their closing half kick, a new bin and
//! their opening half kick: one kick–drift–kick leapfrog per particle on its own step. A
//! particle's step may grow only by one bin, and only where the longer step starts on its own
//! grid. The limiter: each active particle bounds its neighbours' steps to twice its own; a
//! neighbour in the middle of a longer step is woken at once: its step ends now (its opening kick
//! and the drift since corrected to the step's true length), it is evaluated now and starts a
//! step of the shorter bin. The Courant signal speed takes the pair's faster sound speed (see
//! the force pass), so a cold particle beside hot gas chooses a step the hot gas can live with.
//! Tree and neighbour work follow the active set: only leaves with active particles are walked,
//! and the tree is refitted rather than rebuilt inside the block. Linear momentum is not
//! conserved exactly (pairs are not kicked together): the diagnostics report by how much.
//!
//! External forces and sinks: an active particle's evaluation adds the central mass's and the
//! sinks' pull (and its step is bounded by C √(r/|a|) of each); Lense–Thirring precession is
//! taken implicitly in its closing kick, as with the global step. The sinks take every substep:
//! a kick–drift–kick over the substep's length, their own orbits substepped inside the drift,
//! the gas's pull on them summed over all gas where it is at the substep (the inactive particles
//! at their drifted positions). Accretion happens at the block's end, when everyone is
//! synchronised.

use super::{Simulation, StepReport};
use crate::dim::{Vector, from_dvec3};
use crate::hydro::Active;
use crate::hydro::force::Limiter;
use crate::parallel::DisjointSlice;
use crate::physics::implicit_rotation;
use crate::timestep::particle_dt;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The finest bin: steps are Δ/2^b for b = 0 … MAX_BIN (a block never spans more than 2^30 of
/// its shortest step).
pub const MAX_BIN: u8 = 30;
/// Bins counted in [`StepReport::bins`].
pub const BINS: usize = MAX_BIN as usize + 1;
const TICKS: u64 = 1 << MAX_BIN;

/// Ticks in one step of bin `b`.
#[inline]
fn ticks(b: u8) -> u64 {
    1 << (MAX_BIN - b)
}

/// The smallest bin whose step (block / 2^b) is at most `dt`.
fn bin_for(block: f64, dt: f64) -> u8 {
    let mut b = 0;
    let mut step = block;
    while step > dt && b < MAX_BIN {
        step *= 0.5;
        b += 1;
    }
    b
}

/// The integrator's per-particle state inside a block (tree order; rebuilt at each block start).
#[derive(Default)]
pub(super) struct BlockState {
    bin: Vec<u8>,
    /// Start and end of each particle's current step, in ticks from the block start.
    start: Vec<u64>,
    end: Vec<u64>,
    /// The current step's length in time (its kicks are half of it each).
    step: Vec<f64>,
    /// Tick of each particle's last evaluation (a woken particle starts a new step without one),
    /// and the time since then for the particles evaluated now.
    evaluated: Vec<u64>,
    since: Vec<f64>,
    /// h and ρ at each particle's last evaluation: between evaluations both are predicted from
    /// ∇·v (d ln ρ/dt = −∇·v, d ln h/dt = ∇·v/d), as GADGET drifts its inactive particles, so
    /// that the active ones see neighbours whose density has followed the flow.
    h_eval: Vec<f64>,
    rho_eval: Vec<f64>,
    active: Vec<bool>,
    active_leaves: Vec<u32>,
    /// The limiter's bound on each particle's next step (f64 bits; +∞ when none).
    bound: Vec<AtomicU64>,
    /// Particles woken in the current block.
    woken_total: u64,
}

impl<V: Vector> Simulation<V> {
    /// One block of individual timesteps, from now to the next time every particle is
    /// synchronised (at most `t_stop`).
    pub(super) fn block(&mut self, t_stop: f64) -> StepReport {
        self.initialise();
        let n = self.particles.len();
        if self.particles.dt_next.is_none() {
            // First block (or a restart from a global-step snapshot): the criteria as they are.
            let p = &self.particles;
            let dt: Vec<f64> = (0..n)
                .into_par_iter()
                .map(|i| {
                    particle_dt(p.h[i], p.vsig[i], p.a[i], &self.timestep)
                        .min(self.physics.particle_step_limit(p, i))
                })
                .collect();
            self.particles.dt_next = Some(dt);
        }
        self.rebuild_tree();
        let t0 = Instant::now();
        let opts = self.timestep;
        let dt_next = self.particles.dt_next.as_deref().expect("allocated above");
        // Over the free particles (boundary particles never move, so their steps do not matter).
        let p = &self.particles;
        let (dt_lo, dt_hi, v_max) = (0..n)
            .into_par_iter()
            .filter(|&i| !p.is_fixed(i))
            .fold(
                || (f64::INFINITY, 0.0f64, 0.0f64),
                |(lo, hi, v), i| {
                    let d = dt_next[i];
                    (lo.min(d), hi.max(d), v.max(p.v[i].length()))
                },
            )
            .reduce(
                || (f64::INFINITY, 0.0f64, 0.0f64),
                |a, b| (a.0.min(b.0), a.1.max(b.1), a.2.max(b.2)),
            );
        // Inside a block the tree is refitted, not rebuilt: in a periodic box a block lasts
        // at most the time the fastest particle takes to cross a twentieth of the box, so that
        // the leaves stay well inside what the periodic search allows.
        let crossing = if self.domain.any_periodic() && v_max > 0.0 {
            0.05 * self.domain.min_period() / v_max
        } else {
            f64::INFINITY
        };
        let dt_hi = if dt_hi > 0.0 { dt_hi } else { dt_lo };
        // The modules' bounds (the sinks' orbits within their most substeps, from their own step
        // as it is now).
        let mut modules_limit = f64::INFINITY;
        self.each_module(|m, s| modules_limit = modules_limit.min(m.begin_block(s)));
        let p = &self.particles;
        let dt_next = p.dt_next.as_deref().expect("allocated above");
        let longest = dt_hi
            .min(opts.dt_max)
            .min(crossing)
            .min(modules_limit)
            .min(dt_lo * TICKS as f64)
            .min(f64::MAX);
        // Each particle's step is rounded down to Δ/2^b: with Δ the longest step, a bulk of
        // particles just short of it would all sit a bin lower, at half their step. Of eight
        // block lengths between the longest step and half of it, take the one that needs the
        // fewest updates per unit time, Σ 2^b_i / Δ.
        let free = |i: &usize| !p.is_fixed(*i);
        let mut delta = longest;
        if longest.is_finite() && longest < f64::MAX {
            let cost = |d: f64| -> f64 {
                (0..n)
                    .into_par_iter()
                    .filter(free)
                    .map(|i| (1u64 << bin_for(d, dt_next[i])) as f64)
                    .sum::<f64>()
                    / d
            };
            let mut best = cost(longest);
            for k in 1..8 {
                let d = longest * 2f64.powf(-(k as f64) / 8.0);
                let c = cost(d);
                if c < best {
                    best = c;
                    delta = d;
                }
            }
        }
        let remaining = t_stop - self.time;
        if remaining < delta * (1.0 + 1e-12) {
            delta = remaining;
        } else if remaining < 2.0 * delta {
            delta = 0.5 * remaining;
        }
        let unit = delta / TICKS as f64;

        // Bins, and the opening half kicks.
        let b = &mut self.block_state;
        b.bin.clear();
        b.bin
            .par_extend(dt_next.par_iter().map(|&d| bin_for(delta, d)));
        b.start.clear();
        b.start.resize(n, 0);
        b.evaluated.clear();
        b.evaluated.resize(n, 0);
        b.since.clear();
        b.since.resize(n, 0.0);
        b.h_eval.clear();
        b.h_eval.extend_from_slice(&self.particles.h);
        b.rho_eval.clear();
        b.rho_eval.extend_from_slice(&self.particles.rho);
        b.end.clear();
        b.end.par_extend(b.bin.par_iter().map(|&bin| ticks(bin)));
        b.step.clear();
        b.step
            .par_extend(b.end.par_iter().map(|&e| e as f64 * unit));
        b.active.clear();
        b.active.resize(n, false);
        if b.bound.len() != n {
            b.bound = (0..n)
                .map(|_| AtomicU64::new(f64::INFINITY.to_bits()))
                .collect();
        }
        b.woken_total = 0;
        let mut report = StepReport::default();
        for &bin in &b.bin {
            report.bins[bin as usize] += 1;
        }
        let p = &mut self.particles;
        self.v_half.clear();
        self.v_half.par_extend(
            (0..n)
                .into_par_iter()
                .map(|i| p.v[i] + p.a[i] * (0.5 * b.step[i])),
        );
        if let (Some(u), Some(du)) = (&p.u, &p.du) {
            self.u_half.clear();
            self.u_half.par_extend(
                (0..n)
                    .into_par_iter()
                    .map(|i| u[i] + du[i] * (0.5 * b.step[i])),
            );
        }
        self.timings.integrate += t0.elapsed();

        let mut now = 0u64;
        while now < TICKS {
            let next = self
                .block_state
                .end
                .par_iter()
                .copied()
                .min()
                .unwrap_or(TICKS);
            let dt = (next - now) as f64 * unit;
            now = next;
            self.substep(now, dt, unit, &mut report);
        }
        // Synchronised again: the modules' removals — accretion onto the central mass, then
        // onto the sinks (velocities are the step's end values: nothing to predict) — and what
        // the modules keep of the gas refreshed for the next block (a merger left the sinks'
        // mass-weighted estimate there); then back into the periodic box (forces use nearest
        // images, so this changes nothing but the stored positions).
        self.end_step();
        self.each_module(|m, s| {
            m.accrete(s, 0.0);
        });
        self.each_module(|m, s| m.gas_moved(s));
        self.wrap_positions();
        self.time += delta;
        self.steps += 1;
        let n = self.particles.len();
        let p = &self.particles;
        let dt_next = p.dt_next.as_deref().expect("allocated");
        self.dt_next = (0..n)
            .filter(|&i| !p.is_fixed(i))
            .map(|i| dt_next[i])
            .fold(f64::INFINITY, f64::min);
        report.dt = delta;
        report.woken = self.block_state.woken_total;
        self.last = report;
        self.record_diagnostics();
        report
    }

    /// Drifts everyone by `dt` to tick `now`, then evaluates and kicks the particles whose step
    /// ends there; then wakes, evaluates and kicks the particles the limiter cuts short.
    fn substep(&mut self, now: u64, dt: f64, unit: f64, report: &mut StepReport) {
        let t0 = Instant::now();
        // Taken out for the substep, so that the passes can borrow the simulation.
        let mut bs = std::mem::take(&mut self.block_state);
        {
            let b = &mut bs;
            let p = &mut self.particles;
            let fixed = p.kind.as_deref();
            let is_fixed = |i: usize| fixed.is_some_and(|k| k[i].is_fixed());
            let vh = &self.v_half;
            p.x.par_iter_mut().enumerate().for_each(|(i, x)| {
                if !is_fixed(i) {
                    // Not wrapped inside a block: the tree is refitted, not rebuilt, and a leaf
                    // whose particle jumped to the far side of a periodic box would span the
                    // whole box, beyond what the search's periodic images allow.
                    *x += vh[i] * dt;
                }
            });
            b.active
                .par_iter_mut()
                .zip(&b.end)
                .for_each(|(a, &e)| *a = e == now);
            // Predicted v and u of everyone at this time: the neighbours' state the active
            // particles see.
            let (a, step, start) = (&p.a, &b.step, &b.start);
            p.v.par_iter_mut().enumerate().for_each(|(i, v)| {
                if !is_fixed(i) {
                    let since_mid = (now - start[i]) as f64 * unit - 0.5 * step[i];
                    *v = vh[i] + a[i] * since_mid;
                }
            });
            if let (Some(u), Some(du)) = (p.u.as_mut(), p.du.as_ref()) {
                let uh = &self.u_half;
                u.par_iter_mut().enumerate().for_each(|(i, u)| {
                    let since_mid = (now - start[i]) as f64 * unit - 0.5 * step[i];
                    *u = uh[i] + du[i] * since_mid;
                });
            }
        }
        // The modules' bodies (the sinks): a kick–drift–kick over this substep (closed below,
        // with the gas's pull where it is after the woken particles are moved back).
        self.each_module(|m, s| m.drift(s, 0.5 * dt, dt));
        self.timings.integrate += t0.elapsed();
        self.evaluate_active(&mut bs, now, unit, report);
        let final_tick = now == TICKS;
        self.close_and_open(&mut bs, now, unit, final_tick);
        if !final_tick && self.timestep.limiter && self.wake(&mut bs, now, unit) {
            // The woken particles' steps end now: evaluated here, closed with the trapezoid of
            // their old and new accelerations, and started again on the shorter step. (Opening
            // the new step with the old acceleration instead, with no evaluation, was tried: the
            // Sedov energy error at 16 across, C_cour = 0.3, with a block every 0.0025 was
            // 2.1e-3 against 1.5e-3 this way; keeping the step's start and closing with the new
            // acceleration left an error floor of 2e-3.)
            self.evaluate_active(&mut bs, now, unit, report);
            self.close_and_open(&mut bs, now, unit, false);
        }
        self.each_module(|m, s| {
            m.gas_moved(s);
            m.close(s, 0.5 * dt);
        });
        self.block_state = bs;
    }

    /// Density, EOS, switch and forces of the active particles (h predicted from ∇·v first).
    fn evaluate_active(
        &mut self,
        b: &mut BlockState,
        now: u64,
        unit: f64,
        report: &mut StepReport,
    ) {
        let t1 = Instant::now();
        {
            let d = V::DIM as f64;
            let p = &mut self.particles;
            let (active, evaluated) = (&b.active, &b.evaluated);
            b.since.par_iter_mut().enumerate().for_each(|(i, since)| {
                if active[i] {
                    *since = (now - evaluated[i]) as f64 * unit;
                }
            });
            // Everyone's h and ρ predicted from their last evaluation: the active particles'
            // h is the starting guess of their density iterations, the others' are what the
            // active ones see.
            let (divv, h_eval, rho_eval) = (&p.divv, &b.h_eval, &b.rho_eval);
            p.h.par_iter_mut()
                .zip(p.rho.par_iter_mut())
                .enumerate()
                .for_each(|(i, (h, rho))| {
                    let tau = (now - evaluated[i]) as f64 * unit;
                    let x = (tau * divv[i]).clamp(-0.5 * d, 0.5 * d);
                    *h = h_eval[i] * (x / d).exp();
                    *rho = rho_eval[i] * (-x).exp();
                });
            b.active_leaves.clear();
            let tree = &self.tree;
            b.active_leaves
                .par_extend(tree.leaves.par_iter().copied().filter(|&l| {
                    let node = &tree.nodes[l as usize];
                    active[node.start as usize..node.end as usize]
                        .iter()
                        .any(|&a| a)
                }));
        }
        self.tree.refit(&self.particles.x, &self.particles.h);
        self.density_scratch.ensure();
        let active = Active {
            leaves: &b.active_leaves,
            flag: &b.active,
        };
        let dens = self.density_pass(Some(&active));
        {
            let p = &self.particles;
            let active = &b.active;
            b.h_eval
                .par_iter_mut()
                .zip(b.rho_eval.par_iter_mut())
                .enumerate()
                .for_each(|(i, (h, rho))| {
                    if active[i] {
                        *h = p.h[i];
                        *rho = p.rho[i];
                    }
                });
        }
        self.apply_eos();
        self.update_switch(None, Some((&b.since, &b.active)));
        self.tree.refit_hmax(&self.particles.h);
        self.timings.density += t1.elapsed();
        self.density_totals = self.density_totals.merge(dens);
        report.density = report.density.merge(dens);

        let t2 = Instant::now();
        let timestep = self.timestep;
        let limiter = timestep.limiter.then(|| Limiter {
            timestep: &timestep,
            step: &b.step,
            bound: &b.bound,
        });
        let forces = self.forces(Some(&active), limiter.as_ref());
        self.add_field_of_active(&b.active);
        self.timings.force += t2.elapsed();
        report.force.pairs += forces.pairs;
        report.force.candidates += forces.candidates;
        report.updates += b.active.par_iter().filter(|&&a| a).count() as u64;
        report.substeps += 1;
    }

    /// The closing half kick of the active particles, their next step (unless the block ends
    /// here) and its opening half kick.
    fn close_and_open(&mut self, b: &mut BlockState, now: u64, unit: f64, final_tick: bool) {
        let t3 = Instant::now();
        let opts = self.timestep;
        // Each active particle's step in the modules' fields (the central mass's, the sinks'),
        // where it is now, and by their own criteria (cooling's).
        let module_dt: Vec<f64> = if self.physics.any_field() || self.physics.any_step_limit() {
            let p = &self.particles;
            (0..p.len())
                .into_par_iter()
                .map(|i| {
                    if b.active[i] {
                        self.physics.particle_step_limit(p, i)
                    } else {
                        f64::INFINITY
                    }
                })
                .collect()
        } else {
            Vec::new()
        };
        let rotating = self.physics.any_precession();
        let physics = &self.physics;
        let p = &mut self.particles;
        let dt_next = DisjointSlice::new(p.dt_next.as_mut().expect("allocated"));
        let (h, vsig, x) = (&p.h, &p.vsig, &p.x);
        let a_out = DisjointSlice::new(&mut p.a);
        let fixed = p.kind.as_deref();
        let is_fixed = |i: usize| fixed.is_some_and(|k| k[i].is_fixed());
        let bin_out = DisjointSlice::new(&mut b.bin);
        let start_out = DisjointSlice::new(&mut b.start);
        let end_out = DisjointSlice::new(&mut b.end);
        let step_out = DisjointSlice::new(&mut b.step);
        let evaluated_out = DisjointSlice::new(&mut b.evaluated);
        let vh_out = DisjointSlice::new(&mut self.v_half);
        let uh_out = (!self.u_half.is_empty()).then(|| DisjointSlice::new(&mut self.u_half));
        let v_out = DisjointSlice::new(&mut p.v);
        let u_out = p.u.as_deref_mut().map(DisjointSlice::new);
        let du = p.du.as_deref();
        let (active, bound) = (&b.active, &b.bound);
        (0..h.len()).into_par_iter().for_each(|i| {
            if !active[i] {
                return;
            }
            // SAFETY (all DisjointSlice accesses): each i is visited once.
            unsafe {
                let bound_i =
                    f64::from_bits(bound[i].swap(f64::INFINITY.to_bits(), Ordering::Relaxed));
                let step_i = step_out.get(i);
                let moves = !is_fixed(i);
                let mut a_i = a_out.get(i);
                if moves {
                    let mut v = vh_out.get(i) + a_i * (0.5 * step_i);
                    if rotating {
                        // Lense–Thirring, implicit in the closing kick; v × Ω_p then joins the
                        // acceleration of the next opening kick and of the predictions.
                        let om = physics.precession_at(x[i].to_dvec3()).expect("rotating");
                        let w = om * (0.5 * step_i);
                        let vd = implicit_rotation(v.to_dvec3(), w);
                        v = from_dvec3(vd);
                        a_i += from_dvec3::<V>(vd.cross(om));
                        a_out.write(i, a_i);
                    }
                    v_out.write(i, v);
                }
                if let (Some(u), Some(uh), Some(du)) = (&u_out, &uh_out, du) {
                    u.write(i, uh.get(i) + du[i] * (0.5 * step_i));
                }
                // The force criterion sees gravity too (a includes it): C_force √(h/|a|), shorter
                // than gravity's own C √(r/|a|) where h < r.
                let want = particle_dt(h[i], vsig[i], a_i, &opts)
                    .min(2.0 * step_i)
                    .min(bound_i)
                    .min(module_dt.get(i).copied().unwrap_or(f64::INFINITY));
                dt_next.write(i, want);
                evaluated_out.write(i, now);
                if final_tick {
                    return;
                }
                let old = bin_out.get(i);
                let mut bin = bin_for(delta_of(unit), want).max(old.saturating_sub(1));
                if bin < old && !now.is_multiple_of(ticks(bin)) {
                    bin = old;
                }
                // To the next tick of the bin (a woken particle may sit between two).
                let len = ticks(bin);
                let end = (now / len + 1) * len;
                let step = (end - now) as f64 * unit;
                bin_out.write(i, bin);
                start_out.write(i, now);
                end_out.write(i, end);
                step_out.write(i, step);
                if moves {
                    vh_out.write(i, v_out.get(i) + a_i * (0.5 * step));
                }
                if let (Some(u), Some(uh), Some(du)) = (&u_out, &uh_out, du) {
                    uh.write(i, u.get(i) + du[i] * (0.5 * step));
                }
            }
        });
        self.timings.integrate += t3.elapsed();
    }

    /// Adds the modules' fields (the central mass's and the sinks' pull) to the accelerations of
    /// the free particles flagged in `active`.
    fn add_field_of_active(&mut self, active: &[bool]) {
        if !self.physics.any_field() {
            return;
        }
        let physics = &self.physics;
        let p = &mut self.particles;
        let kinds = p.kind.as_deref();
        let x = &p.x;
        p.a.par_iter_mut().enumerate().for_each(|(i, a)| {
            if !active[i] || kinds.is_some_and(|k| k[i].is_fixed()) {
                return;
            }
            if let Some(g) = physics.acceleration_at(x[i].to_dvec3()) {
                *a += from_dvec3::<V>(g);
            }
        });
    }

    /// The limiter's wake-up (Saitoh & Makino 2009): a particle whose bound from its neighbours is
    /// below its current step ends that step now. Its opening kick and the drift since are
    /// corrected to the step's true length, and it becomes active for an evaluation now.
    /// Returns whether any particle was woken.
    fn wake(&mut self, b: &mut BlockState, now: u64, unit: f64) -> bool {
        let t0 = Instant::now();
        let p = &mut self.particles;
        let a = &p.a;
        let fixed = p.kind.as_deref();
        let is_fixed = |i: usize| fixed.is_some_and(|k| k[i].is_fixed());
        let x_out = DisjointSlice::new(&mut p.x);
        let v_out = DisjointSlice::new(&mut p.v);
        let u_out = p.u.as_deref_mut().map(DisjointSlice::new);
        let du = p.du.as_deref();
        let vh_out = DisjointSlice::new(&mut self.v_half);
        let uh_out = (!self.u_half.is_empty()).then(|| DisjointSlice::new(&mut self.u_half));
        let step_out = DisjointSlice::new(&mut b.step);
        let (start, bound, end, bin) = (&b.start, &b.bound, &b.end, &b.bin);
        let woken = b
            .active
            .par_iter_mut()
            .enumerate()
            .map(|(i, act)| {
                let bound_i = f64::from_bits(bound[i].load(Ordering::Relaxed));
                // SAFETY (all DisjointSlice accesses): each i is visited once.
                unsafe {
                    let step_i = step_out.get(i);
                    // Woken only if the bin the bound asks ends before the current step does.
                    let len = ticks(bin_for(delta_of(unit), bound_i).max(bin[i]));
                    *act = end[i] > now && bound_i < step_i && (now / len + 1) * len < end[i];
                    if !*act {
                        bound[i].store(f64::INFINITY.to_bits(), Ordering::Relaxed);
                        return 0u64;
                    }
                    let since_start = (now - start[i]) as f64 * unit;
                    let closing = 0.5 * (since_start - step_i);
                    if !is_fixed(i) {
                        let correction = a[i] * closing;
                        let vh = vh_out.get(i) + correction;
                        vh_out.write(i, vh);
                        x_out.write(i, x_out.get(i) + correction * since_start);
                        v_out.write(i, vh + a[i] * (0.5 * since_start));
                    }
                    if let (Some(u), Some(uh), Some(du)) = (&u_out, &uh_out, du) {
                        let uhalf = uh.get(i) + du[i] * closing;
                        uh.write(i, uhalf);
                        u.write(i, uhalf + du[i] * (0.5 * since_start));
                    }
                    step_out.write(i, since_start);
                }
                1
            })
            .sum::<u64>();
        self.timings.integrate += t0.elapsed();
        b.woken_total += woken;
        woken > 0
    }
}

/// The block length from the tick length.
#[inline]
fn delta_of(unit: f64) -> f64 {
    unit * TICKS as f64
}
