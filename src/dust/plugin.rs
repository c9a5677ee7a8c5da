//! Dust's part in a run, for either method: the arrays it adds, where in the step each of its
//! pieces runs, its timestep and its validity advice.
//!
//! One-fluid: s = √(ε ρ) per species is kicked and drifted with the particles, formed from the
//! set-up's fractions at the first density pass, read by the mixture's EOS (P from ρ_g), and
//! evolved by pair terms inside the force pass ([`OneFluidPass`]). Two-fluid: the density and
//! force pairs keep to one kind, and the drag is a pass of its own, half a step before and half
//! after the hydro's kick–drift–kick (Strang splitting).

use crate::dim::Vector;
use crate::dust::advice::{Advice, AdviceLog};
use crate::dust::one_fluid::{self, OneFluidPass, OneFluidWork};
use crate::dust::two_fluid::{self, TwoFluidWork};
use crate::dust::{DustMethod, DustOptions};
use crate::parallel::DisjointSlice;
use crate::particles::{ArrayId, ModuleArray, ParticleKind, Particles};
use crate::physics::{Physics, Stage};
use glam::DVec3;
use phasma_render::with_kernel;
use rayon::prelude::*;

/// The dust state of a run: options, the force pass's records, the half-step s, the advice.
pub struct DustRun<V: Vector> {
    pub options: DustOptions,
    /// The set-up's dust fractions, until the first density pass turns them into s.
    initial_fractions: Option<Vec<Vec<f64>>>,
    /// One-fluid: the force pass's records.
    work: OneFluidWork,
    /// Two-fluid: the drag's rates and buffers.
    drag: TwoFluidWork<V>,
    s_half: Vec<f64>,
    /// One-fluid: s = √(ε ρ) and ds/dt among the particles' module arrays.
    arrays: Option<OneFluidArrays>,
    log: AdviceLog,
    last: Advice,
}

/// Where one-fluid dust keeps s and ds/dt among the particles' module arrays.
#[derive(Clone, Copy, Debug)]
struct OneFluidArrays {
    s: ArrayId,
    ds: ArrayId,
}

/// Snapshot names of one-fluid dust's arrays (PHANTOM's dustfrac is ε; we evolve s = √(ε ρ)).
pub const DUST_VARIABLE: &str = "DustVariable";
pub const DUST_VARIABLE_RATE: &str = "DustVariableRate";

impl<V: Vector> DustRun<V> {
    /// Dust for a run. One-fluid dust takes the dust fraction ε_k of every species on every
    /// particle (`fractions[k][i]`, in the particles' set-up order); s = √(ε ρ) is formed at the
    /// first density pass, so that the run starts with exactly these fractions. Two-fluid dust
    /// takes no fractions: the scene made dust particles (`ParticleKind::Dust`).
    pub fn new(options: DustOptions, fractions: Option<Vec<Vec<f64>>>) -> Self {
        DustRun {
            last: Advice {
                method: options.method,
                ..Advice::default()
            },
            options,
            initial_fractions: fractions,
            work: OneFluidWork::default(),
            drag: TwoFluidWork::default(),
            s_half: Vec::new(),
            arrays: None,
            log: AdviceLog::default(),
        }
    }

    fn two_fluid(&self) -> bool {
        self.options.method == DustMethod::TwoFluid
    }

    /// The method's validity check at the last evaluation and the worst over the run.
    pub fn advice(&self) -> (Advice, Advice) {
        (self.last, self.log.worst)
    }

    /// One-fluid: the array the force pass writes ds/dt into.
    pub fn rate_array(&self) -> Option<ArrayId> {
        self.arrays.map(|a| a.ds)
    }

    /// One-fluid: the force pass's terms, writing ds/dt into `ds`.
    pub fn pair_terms<'a>(&'a self, ds: &'a mut [f64]) -> OneFluidPass<'a> {
        OneFluidPass {
            work: &self.work,
            ds: DisjointSlice::new(ds),
        }
    }

    /// Two-fluid: the drag rates and partners of the particles as they are.
    fn drag_rates(&mut self, run: &mut Stage<V>) {
        let gamma = run.eos.gamma();
        with_kernel!(run.hydro.kernel, K => two_fluid::rates::<V, K>(
            run.particles,
            run.tree,
            run.domain,
            &self.options,
            gamma,
            &mut self.drag,
        ));
    }

    /// Two-fluid: the drag for `dt`, with rates from the state as it is now (a restart can
    /// rebuild exactly that), then the kick and the heat.
    fn drag_kick(&mut self, run: &mut Stage<V>, dt: f64) {
        if !self.two_fluid() {
            return;
        }
        self.drag_rates(run);
        two_fluid::kick(run.particles, run.tree, dt, &mut self.drag);
        self.record_advice(self.drag.outside, self.drag.counted, run.time);
        if self.options.drag_courant > 0.0 {
            *run.dt_next = run
                .dt_next
                .min(self.options.drag_courant * self.drag.t_s_min);
        }
    }

    /// Keeps the method's validity check and logs the warning when one is due.
    fn record_advice(&mut self, outside: usize, counted: usize, time: f64) {
        self.last = Advice {
            method: self.options.method,
            outside,
            counted,
        };
        if let Some(warning) = self.log.record(self.last) {
            tracing::warn!("t = {time:.6}: {warning}");
        }
    }

    fn attach_one_fluid(&mut self, p: &mut Particles<V>) -> Result<(), String> {
        let fractions = self
            .initial_fractions
            .as_ref()
            .ok_or("one-fluid dust needs the dust fraction of each species")?;
        let n = p.len();
        let ns = self.options.species();
        if fractions.len() != ns || fractions.iter().any(|f| f.len() != n) {
            return Err(format!(
                "one-fluid dust with {ns} species (the length of the drag law's list) needs the \
                 dust fraction of each species on every particle; the scene gave {} species",
                fractions.len()
            ));
        }
        for i in 0..n {
            let total: f64 = fractions.iter().map(|f| f[i]).sum();
            let bad = |x: f64| x.is_nan() || x < 0.0;
            if fractions.iter().any(|f| bad(f[i])) || total.is_nan() || total >= 1.0 {
                return Err(format!(
                    "particle {i} has dust fractions {:?}: each must be ≥ 0 and their sum < 1",
                    fractions.iter().map(|f| f[i]).collect::<Vec<_>>()
                ));
            }
        }
        let s = p.arrays.add(DUST_VARIABLE, ns, n)?;
        let ds = p.arrays.add(DUST_VARIABLE_RATE, ns, n)?;
        p.dust = Some(s);
        self.arrays = Some(OneFluidArrays { s, ds });
        Ok(())
    }
}

/// Gas and dust particles among `p`.
fn count_kinds<V: Vector>(p: &Particles<V>) -> (usize, usize) {
    let kinds = p.kind.as_deref().unwrap_or(&[]);
    let dust = kinds.iter().filter(|k| **k == ParticleKind::Dust).count();
    let gas = kinds.iter().filter(|k| **k == ParticleKind::Gas).count();
    (gas, dust)
}

impl<V: Vector> Physics<V> for DustRun<V> {
    fn name(&self) -> &'static str {
        "dust"
    }

    fn attach(&mut self, run: &mut Stage<V>) -> Result<(), String> {
        self.options.validate()?;
        if !self.two_fluid() {
            return self.attach_one_fluid(run.particles);
        }
        let p = &mut *run.particles;
        let (gas, dust) = count_kinds(p);
        if dust == 0 || gas == 0 {
            return Err(format!(
                "two-fluid dust needs gas and dust particles; the scene made {gas} gas and {dust} \
                 dust particles"
            ));
        }
        // Dust holds no thermal energy.
        let kinds = p.kind.as_deref().unwrap_or(&[]);
        if let Some(u) = p.u.as_mut() {
            for (u, k) in u.iter_mut().zip(kinds) {
                if k.is_dust() {
                    *u = 0.0;
                }
            }
        }
        Ok(())
    }

    fn individual_timesteps(&self) -> Result<(), &'static str> {
        Err("dust (a scene with a [dust] section)")
    }

    fn separates_kinds(&self) -> bool {
        self.two_fluid()
    }

    fn check_stored(&self, stored: &Particles<V>) -> Result<(), String> {
        if self.two_fluid() {
            let (gas, dust) = count_kinds(stored);
            if dust == 0 || gas == 0 {
                return Err(format!(
                    "the scene has two-fluid dust but the stored state has {gas} gas and {dust} \
                     dust particles"
                ));
            }
        }
        Ok(())
    }

    /// The stored s replaces the set-up's fractions.
    fn restored(&mut self) {
        self.initial_fractions = None;
    }

    /// The step begins with a drag update on the tree of the stored positions: the same tree as
    /// the interrupted run's (the build depends only on positions and ids).
    fn opens_with_tree(&self) -> bool {
        self.two_fluid()
    }

    /// Two-fluid drag: half a step on each side of the hydro (Strang splitting).
    fn open(&mut self, run: &mut Stage<V>, half: f64) {
        self.drag_kick(run, half);
    }

    fn kick_drift(&mut self, run: &mut Stage<V>, half: f64, _dt: f64) {
        if let Some(a) = self.arrays {
            let (s, ds) = run.particles.arrays.get_mut_and(a.s, a.ds);
            s.par_iter_mut()
                .zip(ds.par_iter())
                .for_each(|(s, &d)| *s = non_negative(*s + d * half));
        }
    }

    fn predict(&mut self, run: &mut Stage<V>, half: f64) {
        if let Some(a) = self.arrays {
            let (s, ds) = run.particles.arrays.get_mut_and(a.s, a.ds);
            self.s_half.clear();
            self.s_half.extend_from_slice(s);
            kick_dust(s, &self.s_half, ds, half);
        }
    }

    /// At the first density pass: s = √(ε ρ) from the set-up's dust fractions.
    fn after_density(&mut self, run: &mut Stage<V>) {
        let Some(eps) = self.initial_fractions.take() else {
            return;
        };
        let p = &mut *run.particles;
        let ns = p.dust_species();
        let (rho, id) = (&p.rho, &p.id);
        if let Some(a) = self.arrays {
            let s = p.arrays.get_mut(a.s);
            s.par_chunks_mut(ns).enumerate().for_each(|(i, s)| {
                for (k, s) in s.iter_mut().enumerate() {
                    *s = (eps[k][id[i] as usize] * rho[i]).sqrt();
                }
            });
        }
    }

    /// One-fluid: the pressure is the gas's, at ρ_g = (1 − ε) ρ (two-fluid dust particles are
    /// pressureless in the ordinary EOS).
    fn has_own_eos(&self) -> bool {
        !self.two_fluid()
    }

    fn equation_of_state(&self, run: &mut Stage<V>, centre: DVec3) {
        crate::eos::apply(run.eos, run.particles, centre, |p, i| {
            (1.0 - p.dust_fraction(i)) * p.rho[i]
        });
    }

    /// The records the force pass reads, and the method's validity check (logged as a warning
    /// when particles fall outside it).
    fn before_forces(&mut self, run: &mut Stage<V>) {
        let gamma = run.eos.gamma();
        let (outside, counted) = match self.options.method {
            DustMethod::OneFluid => {
                one_fluid::prepare(run.particles, &self.options, gamma, &mut self.work);
                (self.work.outside, self.work.counted)
            }
            // Each drag update computes its own rates and checks the criterion; the first
            // evaluation does it here, for the first step and the first advice.
            DustMethod::TwoFluid if run.initialised => return,
            DustMethod::TwoFluid => {
                self.drag_rates(run);
                (self.drag.outside, self.drag.counted)
            }
        };
        self.record_advice(outside, counted, run.time);
    }

    /// One-fluid: the diffusion timestep; two-fluid: the optional drag timestep.
    fn after_forces(&mut self, _run: &mut Stage<V>) -> f64 {
        match self.options.method {
            DustMethod::OneFluid => self.work.dt,
            DustMethod::TwoFluid if self.options.drag_courant > 0.0 => {
                self.options.drag_courant * self.drag.t_s_min
            }
            DustMethod::TwoFluid => f64::INFINITY,
        }
    }

    /// One-fluid: ε_k of every species (readers want the fraction, not s = √(ε ρ)).
    fn snapshot_fields(&self, p: &Particles<V>) -> Vec<ModuleArray> {
        let Some(s) = p.dust_s() else {
            return Vec::new();
        };
        let ns = p.dust_species();
        let eps = (0..s.len()).map(|k| s[k] * s[k] / p.rho[k / ns]).collect();
        vec![ModuleArray {
            name: "DustFraction".into(),
            width: ns,
            values: eps,
        }]
    }

    fn closing_kick(&mut self, run: &mut Stage<V>, half: f64) {
        if let Some(a) = self.arrays {
            let (s, ds) = run.particles.arrays.get_mut_and(a.s, a.ds);
            kick_dust(s, &self.s_half, ds, half);
        }
    }

    fn close(&mut self, run: &mut Stage<V>, half: f64) {
        self.drag_kick(run, half);
    }
}

/// s ← s_from + dt ds/dt, kept ≥ 0 (s = √(ε ρ) has no meaning below zero; a step that would take
/// it there has emptied the particle of that species).
fn kick_dust(s: &mut [f64], from: &[f64], ds: &[f64], dt: f64) {
    s.par_iter_mut()
        .zip(from.par_iter().zip(ds.par_iter()))
        .for_each(|(s, (&s0, &d))| *s = non_negative(s0 + d * dt));
}

/// x, or 0 where x < 0; NaN stays NaN (so that the run's check of non-finite values sees it,
/// which `f64::max` would hide).
#[inline(always)]
fn non_negative(x: f64) -> f64 {
    if x < 0.0 { 0.0 } else { x }
}
