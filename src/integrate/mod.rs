//! Time integration: the kick–drift–kick leapfrog (Price et al. 2018 §2.3.1) with a global
//! timestep from the Courant and force criteria ([`global`]), or individual timesteps
//! ([`individual`]); the evaluation both share ([`evaluate`]: density, EOS, switch, forces).
//!
//! Per global step: v ← v + ½dt a; x ← x + dt v; rebuild the tree; predict v* = v + ½dt a (and
//! u*); density, switch, forces at (x, v*); v ← v + ½dt a_new (optionally re-evaluating the
//! forces while v_new differs from v* by more than a tolerance, as PHANTOM does; off by default
//! for hydrodynamics, see [`TimestepOptions::velocity_tolerance`]). The physics modules a scene
//! added (dust, external forces, sinks: see [`crate::physics`]) join through their hooks at fixed
//! points of the step; the integrators name none of them.

pub mod evaluate;
pub mod global;
pub mod individual;

use crate::boundary::Domain;
use crate::diagnostics::{Diagnostics, Law, Laws};
use crate::dim::Vector;
use crate::dust::DustOptions;
use crate::dust::advice::Advice;
use crate::dust::plugin::DustRun;
use crate::eos::Eos;
use crate::external::{Accreted, ExternalForces, ExternalRun};
use crate::hydro::density::{DensityScratch, DensityStats};
use crate::hydro::force::{ForceScratch, ForceStats, ForceWork};
use crate::hydro::{DivvRate, HydroOptions, switch};
use crate::parallel::PerThread;
use crate::particles::{Particles, PermuteScratch};
use crate::physics::{Modules, Others, Physics, Record, Stage};
use crate::sinks::SinkRun;
pub use crate::timestep::{TimestepOptions, Timestepping};
use crate::tree::Tree;
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// Particles per tree leaf: the walk is done once per leaf, so larger leaves mean fewer walks but
/// more candidates per particle. With the candidate distances in SIMD, 32 was fastest for both
/// the 3D Sod tube (M6, ~128 neighbours) and Sedov (M4, ~57): 10% faster than 12, within 3% of 24
/// and 48 (`phasma run`, single thread, this machine).
pub const DEFAULT_LEAF_SIZE: usize = 32;

/// Wall time spent in each part of the step, accumulated over the run.
#[derive(Clone, Copy, Debug, Default)]
pub struct Timings {
    pub tree: Duration,
    pub density: Duration,
    pub force: Duration,
    pub integrate: Duration,
    /// The part of `force` in the modules' own forces (`add_forces`: self-gravity).
    pub module_forces: Duration,
}

impl Timings {
    pub fn total(&self) -> Duration {
        self.tree + self.density + self.force + self.integrate
    }
}

/// What one step did.
#[derive(Clone, Copy, Debug, Default)]
pub struct StepReport {
    pub dt: f64,
    pub density: DensityStats,
    pub force: ForceStats,
    /// Force evaluations the step needed (more than one when the velocity prediction was off).
    pub velocity_iterations: u32,
    /// With individual timesteps (one step is then a block): particles per bin at the block's
    /// start, substeps, particle updates (active particles summed over the substeps) and
    /// particles the limiter woke.
    pub bins: [u64; individual::BINS],
    pub substeps: u32,
    pub updates: u64,
    pub woken: u64,
}

/// The integrator's state beyond the particles: what a snapshot must hold for a restart to
/// continue exactly as the uninterrupted run would.
#[derive(Clone, Debug, PartialEq)]
pub struct StepState {
    pub time: f64,
    pub steps: u64,
    /// The timestep the next step will take.
    pub dt_next: f64,
    /// The last step's length, for the switch's d(∇·v)/dt (none before the first step).
    pub dt_switch: Option<f64>,
    /// The modules' own state (the sinks, what the central mass accreted), one record each.
    pub records: Vec<Record>,
}

impl StepState {
    /// The record of the module named `module`, if the state has one.
    pub fn record(&self, module: &str) -> Option<&Record> {
        self.records.iter().find(|r| r.module == module)
    }
}

/// A running simulation: particles, domain, physics options and the integrator's state.
pub struct Simulation<V: Vector> {
    pub particles: Particles<V>,
    pub domain: Domain<V>,
    pub hydro: HydroOptions,
    pub eos: Eos,
    pub timestep: TimestepOptions,
    pub time: f64,
    pub steps: u64,
    /// The timestep the next step will take (from the last force evaluation).
    pub dt_next: f64,
    /// Time since ∇·v was last stored, for the switch's d(∇·v)/dt.
    dt_switch: Option<f64>,
    pub timings: Timings,
    /// Counters of the last density and force passes.
    pub last: StepReport,
    /// Sum of the density-pass counters over the run.
    pub density_totals: DensityStats,
    /// The diagnostics after the initial evaluation and after every step (with `keep_history`),
    /// or after the initial evaluation and the last step only (without: a long run's memory
    /// stays flat; the pipeline writes each step's row to the .ev file instead).
    pub history: Vec<Diagnostics>,
    pub keep_history: bool,
    tree: Tree<V>,
    permute_scratch: PermuteScratch<V>,
    density_scratch: PerThread<DensityScratch<V>>,
    force_scratch: PerThread<ForceScratch<V>>,
    force_work: ForceWork<V>,
    /// Half-step velocity and energy kept while the forces use the predicted values.
    v_half: Vec<V>,
    u_half: Vec<f64>,
    /// Per-chunk (max |Δv|², Σ v², count) of the final kick, reused.
    kick_chunks: Vec<(f64, f64, usize)>,
    /// The per-particle step state of individual timesteps (empty with a global step).
    block_state: individual::BlockState,
    /// The physics modules the scene added, in order (see [`Simulation::add_physics`]).
    physics: Modules<V>,
    initialised: bool,
}

impl<V: Vector> Simulation<V> {
    /// A simulation of `particles`; allocates the arrays the options need (u, du for an
    /// adiabatic gas; α and the previous ∇·v for the switch) if the scene has not.
    pub fn new(
        mut particles: Particles<V>,
        domain: Domain<V>,
        hydro: HydroOptions,
        eos: Eos,
    ) -> Result<Self, String> {
        hydro.validate()?;
        eos.validate()?;
        let n = particles.len();
        if n == 0 {
            return Err("the scene has no particles".into());
        }
        if eos.evolves_energy() {
            if particles.u.is_none() {
                return Err("an adiabatic equation of state needs the thermal energy u set".into());
            }
            particles.du.get_or_insert_with(|| vec![0.0; n]);
        } else {
            particles.u = None;
            particles.du = None;
        }
        particles.divv_prev = None;
        particles.divv_rate = None;
        if hydro.shock.switch {
            particles.alpha.get_or_insert_with(|| vec![0.0; n]);
            match hydro.shock.divv_rate {
                DivvRate::SuccessiveSteps => particles.divv_prev = Some(vec![0.0; n]),
                DivvRate::FromAcceleration => particles.divv_rate = Some(vec![0.0; n]),
            }
        } else {
            particles.alpha = None;
        }
        for (i, (x, &m)) in particles.x.iter().zip(&particles.m).enumerate() {
            if !(0..V::DIM).all(|k| x[k].is_finite()) {
                return Err(format!("particle {i} has a non-finite position {x:?}"));
            }
            if !(m > 0.0 && m.is_finite()) {
                return Err(format!("particle {i} has mass {m}: must be > 0"));
            }
        }
        for (i, &h) in particles.h.iter().enumerate() {
            if !(h > 0.0 && h.is_finite()) {
                return Err(format!(
                    "particle {i} has smoothing length {h}: must be > 0"
                ));
            }
        }
        // The tree hands out one periodic image per neighbour, the one nearest the centre of the
        // neighbour's leaf: the search radius plus a leaf's half-width must stay below half the
        // shortest periodic length. A leaf spans about (leaf size × volume per particle)^(1/d).
        if domain.any_periodic() {
            let hmax = particles.h.iter().copied().fold(0.0, f64::max);
            let hfact = hydro.hfact;
            let spacing = hmax / hfact;
            let leaf_half = 0.5 * spacing * (DEFAULT_LEAF_SIZE as f64).powf(1.0 / V::DIM as f64);
            let reach = hydro.kernel.radius() * hmax * 1.25 + leaf_half;
            if 2.0 * reach >= domain.min_period() {
                return Err(format!(
                    "the periodic box is {:.4} across at its narrowest, too thin for the kernel: \
                     it must exceed 2 × (support {:.4} + leaf half-width {:.4}) = {:.4}; make the \
                     box wider or the particles finer",
                    domain.min_period(),
                    hydro.kernel.radius() * hmax * 1.25,
                    leaf_half,
                    2.0 * reach
                ));
            }
        }
        Ok(Simulation {
            particles,
            domain,
            hydro,
            eos,
            timestep: TimestepOptions::default(),
            time: 0.0,
            steps: 0,
            dt_next: 0.0,
            dt_switch: None,
            timings: Timings::default(),
            last: StepReport::default(),
            density_totals: DensityStats::default(),
            history: Vec::new(),
            keep_history: true,
            tree: Tree::new(DEFAULT_LEAF_SIZE),
            permute_scratch: PermuteScratch::default(),
            density_scratch: PerThread::new(),
            force_scratch: PerThread::new(),
            force_work: ForceWork::default(),
            v_half: Vec::new(),
            u_half: Vec::new(),
            kick_chunks: Vec::new(),
            block_state: individual::BlockState::default(),
            physics: Modules::default(),
            initialised: false,
        })
    }

    /// Adds a physics module (dust, external forces, sinks, …), before the first step. It
    /// checks itself against the run and allocates its arrays; its hooks then run in every step,
    /// in the order of the modules' ranks (see [`crate::physics`]).
    pub fn add_physics(&mut self, mut module: Box<dyn Physics<V>>) -> Result<(), String> {
        if self.initialised {
            return Err(format!(
                "{} must be added before the first step",
                module.name()
            ));
        }
        if self.timestep.timestepping == Timestepping::Individual
            && let Err(what) = module.individual_timesteps()
        {
            return Err(Self::individual_refused(what));
        }
        self.physics.admits(module.as_ref())?;
        if let Some(leaf_size) = module.leaf_size()
            && self.tree.leaf_size == DEFAULT_LEAF_SIZE
        {
            self.set_leaf_size(leaf_size);
        }
        let modules = std::mem::take(&mut self.physics);
        let attached = module.attach(&mut self.stage(modules.all()));
        self.physics = modules;
        attached?;
        self.physics.insert(module);
        Ok(())
    }

    /// The run as a module's hook sees it, beside the `others` (which the caller has taken out
    /// of the run).
    fn stage<'a>(&'a mut self, others: Others<'a, V>) -> Stage<'a, V> {
        Stage {
            particles: &mut self.particles,
            tree: &self.tree,
            domain: &self.domain,
            hydro: &self.hydro,
            eos: &self.eos,
            time: self.time,
            dt_next: &mut self.dt_next,
            initialised: self.initialised,
            others,
        }
    }

    /// The run's module of type `T`, if the scene added one.
    pub fn module<T: Physics<V>>(&self) -> Option<&T> {
        self.physics.get::<T>()
    }

    /// Calls `f` on every module with the run as a [`Stage`], in the modules' order.
    fn each_module(&mut self, mut f: impl FnMut(&mut dyn Physics<V>, &mut Stage<'_, V>)) {
        if self.physics.is_empty() {
            return;
        }
        let mut modules = std::mem::take(&mut self.physics);
        modules.each_mut(|m, others| f(m, &mut self.stage(others)));
        self.physics = modules;
    }

    /// At a synchronised time (a global step's end, a block's end): the modules' removals
    /// (accretion onto the central mass), then the others told and the tree rebuilt.
    fn end_step(&mut self) {
        let mut removed = false;
        self.each_module(|m, s| removed |= m.end_step(s));
        if removed {
            self.each_module(|m, s| m.gas_moved(s));
            // The tree of the particles as they now are (the next step of two-fluid dust opens
            // with a drag update on it).
            self.rebuild_tree();
            self.tree.refit_hmax(&self.particles.h);
        }
    }

    fn individual_refused(what: &str) -> String {
        format!(
            "time.timestepping = \"individual\" does not evolve {what} yet: use \"global\" for \
             this scene"
        )
    }

    /// Sets the timestep options, refusing combinations this run's physics cannot take.
    pub fn set_timestep(&mut self, options: TimestepOptions) -> Result<(), String> {
        options.validate()?;
        if options.timestepping == Timestepping::Individual
            && let Some(what) = self.refuses_individual()
        {
            return Err(Self::individual_refused(what));
        }
        self.timestep = options;
        Ok(())
    }

    /// What of this run individual timesteps cannot evolve, if anything.
    fn refuses_individual(&self) -> Option<&'static str> {
        self.physics
            .iter()
            .find_map(|m| m.individual_timesteps().err())
    }

    pub fn set_leaf_size(&mut self, leaf_size: usize) {
        self.tree = Tree::new(leaf_size.max(1));
    }

    /// The tree of the last force evaluation.
    pub fn tree(&self) -> &Tree<V> {
        &self.tree
    }

    /// Rebuilds the tree and puts the particles in tree order (the integrators fill their
    /// half-step arrays afterwards).
    fn rebuild_tree(&mut self) {
        let t0 = Instant::now();
        let order = self
            .tree
            .build_canonical(&self.particles.x, Some(&self.particles.id));
        self.particles.permute(order, &mut self.permute_scratch);
        self.timings.tree += t0.elapsed();
    }

    /// The density pass alone, over every particle: h and ρ from the neighbours (for data that
    /// has no smoothing lengths and is to be drawn, not stepped). The particles end in tree order.
    pub fn densities_only(&mut self) -> DensityStats {
        self.wrap_positions();
        self.rebuild_tree();
        self.density_scratch.ensure();
        self.density_pass(None)
    }

    /// The same for particles whose h is not known at all: each first guessed from its tree
    /// leaf, hfact (2V/n)^(1/d) with V the leaf's bounding box (which the n points underfill)
    /// — within a small factor of the answer wherever the data's density varies over more than
    /// a leaf, where one guess for all would be orders of magnitude off in a centrally
    /// condensed system and make the first iterations gather thousands of neighbours.
    pub fn densities_from_leaves(&mut self) -> DensityStats {
        self.wrap_positions();
        self.rebuild_tree();
        let d = V::DIM as i32;
        let hfact = self.hydro.hfact;
        for &leaf in &self.tree.leaves {
            let node = &self.tree.nodes[leaf as usize];
            let half = node.half.to_dvec3();
            let widest = half.x.max(half.y).max(half.z);
            if node.is_empty() || widest <= 0.0 {
                continue;
            }
            // Degenerate boxes (points on a plane or a line): the widest side in every axis.
            let side = |w: f64| {
                if w > 1e-6 * widest {
                    2.0 * w
                } else {
                    2.0 * widest
                }
            };
            let volume = (0..d as usize)
                .map(|k| side([half.x, half.y, half.z][k]))
                .product::<f64>();
            let h = hfact * (2.0 * volume / node.len() as f64).powf(1.0 / f64::from(d));
            for i in node.start..node.end {
                self.particles.h[i as usize] = h;
            }
        }
        self.tree.refit_hmax(&self.particles.h);
        self.density_scratch.ensure();
        self.density_pass(None)
    }

    /// Computes densities and forces of the initial state (called by the first step if needed).
    pub fn initialise(&mut self) {
        if self.initialised {
            return;
        }
        self.wrap_positions();
        self.rebuild_tree();
        self.last = self.evaluate();
        self.add_precession();
        self.initialised = true;
        self.record_diagnostics();
    }

    /// Appends the current diagnostics to `history` (replacing the last step's without
    /// `keep_history`).
    pub(crate) fn record_diagnostics(&mut self) {
        if !self.keep_history && self.history.len() >= 2 {
            self.history.truncate(1);
        }
        let d = self.diagnostics();
        self.history.push(d);
    }

    fn wrap_positions(&mut self) {
        if self.domain.any_periodic() {
            let domain = self.domain;
            self.particles
                .x
                .par_iter_mut()
                .for_each(|x| *x = domain.wrap(*x));
        }
    }

    /// Steps until `t_end`, calling `each_step` after every step.
    pub fn run_until(
        &mut self,
        t_end: f64,
        mut each_step: impl FnMut(&Simulation<V>, &StepReport),
    ) {
        self.initialise();
        while self.time < t_end * (1.0 - 1e-14) - 1e-300 {
            let report = self.step(t_end);
            each_step(self, &report);
        }
    }

    pub fn step_state(&self) -> StepState {
        StepState {
            time: self.time,
            steps: self.steps,
            dt_next: self.dt_next,
            dt_switch: self.dt_switch,
            records: self.physics.iter().filter_map(|m| m.save()).collect(),
        }
    }

    /// Continues from a stored state (a restart): `particles` must carry every array this
    /// simulation's options use, evaluated at that state, as [`Simulation::step_state`] and the
    /// particles were when it was saved. The next step then does exactly what it would have done.
    pub fn restore(&mut self, particles: Particles<V>, state: StepState) -> Result<(), String> {
        let n = particles.len();
        let need = |name: &str, have: bool, want: bool| -> Result<(), String> {
            match (have, want) {
                (true, false) => Err(format!(
                    "the stored state has {name} but the scene's options do not use it"
                )),
                (false, true) => Err(format!(
                    "the scene's options need {name}, which the stored state lacks"
                )),
                _ => Ok(()),
            }
        };
        let p = &self.particles;
        need("thermal energy u", particles.u.is_some(), p.u.is_some())?;
        need("du/dt", particles.du.is_some(), p.du.is_some())?;
        need(
            "α (the switch)",
            particles.alpha.is_some(),
            p.alpha.is_some(),
        )?;
        need(
            "the previous ∇·v",
            particles.divv_prev.is_some(),
            p.divv_prev.is_some(),
        )?;
        need(
            "d(∇·v)/dt",
            particles.divv_rate.is_some(),
            p.divv_rate.is_some(),
        )?;
        need(
            "the particles' kinds (PartType0/ParticleKind: which are boundary or dust particles; \
             without them all would be gas)",
            particles.kind.is_some(),
            p.kind.is_some(),
        )?;
        let lengths_ok = [particles.v.len(), particles.a.len(), particles.h.len()]
            .iter()
            .all(|&l| l == n);
        if !lengths_ok || n == 0 {
            return Err(format!(
                "the stored state's arrays do not all hold {n} particles"
            ));
        }
        if let Some(r) = state
            .records
            .iter()
            .find(|r| !self.physics.iter().any(|m| m.name() == r.module))
        {
            return Err(format!(
                "the stored state has {} but the scene has none",
                r.module
            ));
        }
        if !(state.dt_next > 0.0 && state.time.is_finite()) {
            return Err(format!(
                "the stored state has time {} and next timestep {}",
                state.time, state.dt_next
            ));
        }
        // The modules' arrays in the order they registered them here, so that their ids hold.
        let mut particles = particles;
        let stored = std::mem::take(&mut particles.arrays);
        particles.arrays = self.particles.arrays.matched(stored, n)?;
        particles.dust = self.particles.dust;
        for m in self.physics.iter() {
            m.check_stored(&particles)?;
        }
        let mut loaded = Ok(());
        self.physics.each_mut(|m, _| {
            if loaded.is_ok() {
                let record = state.records.iter().find(|r| r.module == m.name());
                loaded = m.load(record);
            }
        });
        loaded?;
        self.physics.each_mut(|m, _| m.restored());
        self.particles = particles;
        if self.physics.iter().any(|m| m.opens_with_tree()) {
            self.rebuild_tree();
            self.tree.refit_hmax(&self.particles.h);
        }
        self.time = state.time;
        self.steps = state.steps;
        self.dt_next = state.dt_next;
        self.dt_switch = state.dt_switch;
        self.initialised = true;
        self.history.clear();
        self.record_diagnostics();
        Ok(())
    }

    /// The conservation laws this run's equations keep, and why each other one does not: the
    /// equation of state, the boundaries, then each module.
    pub fn laws(&self) -> Laws {
        let mut laws = Laws::default();
        match self.eos {
            Eos::Adiabatic { .. } => {}
            Eos::Isothermal { .. } | Eos::LocallyIsothermal { .. } => laws.breaks(
                Law::Energy,
                "the isothermal equation of state holds u fixed: the work of pressure and the \
                 viscous heating leave the gas",
            ),
            Eos::Barotropic { .. } => laws.breaks(
                Law::Energy,
                "the barotropic equation of state sets P from ρ alone: the work of pressure and \
                 the viscous heating leave the gas",
            ),
        }
        if V::DIM == 1 {
            laws.breaks(Law::AngularMomentum, "in one dimension there is none");
        }
        if (0..self.particles.len()).any(|i| self.particles.is_fixed(i)) {
            let why = "fixed boundary particles (walls) push the gas";
            laws.breaks(Law::Momentum, why);
            laws.breaks(Law::AngularMomentum, why);
        }
        if self.domain.periodic[..V::DIM].iter().any(|&p| p) {
            laws.breaks(
                Law::AngularMomentum,
                "periodic axes: a periodic box is not symmetric under rotation",
            );
        }
        for m in self.physics.iter() {
            m.laws(&mut laws);
        }
        laws
    }

    /// Conserved quantities and other global figures of the current state: the particles', then
    /// what each module holds beyond them.
    pub fn diagnostics(&self) -> Diagnostics {
        let p = &self.particles;
        let mut d = Diagnostics {
            time: self.time,
            step: self.steps,
            dt: self.dt_next,
            max_alpha: switch::max_alpha(&self.hydro.shock, p.alpha.as_deref()),
            mean_h_iterations: self.last.density.mean_iterations(),
            mean_neighbours: self.last.density.mean_neighbours(),
            ..Default::default()
        };
        let fields: Vec<&dyn Physics<V>> = self.physics.iter().filter(|m| m.has_field()).collect();
        d.add_particles(p, |x, k| fields.get(k).map(|m| m.potential_at(x)));
        self.physics
            .each(|m, others| m.diagnostics(&mut d, p, &others));
        d.total_energy = d.kinetic + d.thermal + d.potential;
        for m in self.physics.iter() {
            d.total_energy += m.kept_energy();
        }
        d
    }
}

impl<V: Vector> Simulation<V> {
    /// Runs the modules' `add_forces` again over every particle of the current state (for
    /// benchmarks of a module's pass alone: the accelerations gain its forces once more).
    pub fn add_module_forces(&mut self) {
        self.each_module(|m, s| m.add_forces(s, None));
    }

    /// The modules' own time series rows at the current state.
    pub fn series(&self) -> Vec<crate::physics::SeriesRow> {
        self.physics
            .iter()
            .flat_map(|m| m.series(self.time))
            .collect()
    }

    /// The modules' derived per-particle fields, for a snapshot.
    pub fn snapshot_fields(&self) -> Vec<crate::particles::ModuleArray> {
        self.physics
            .iter()
            .flat_map(|m| m.snapshot_fields(&self.particles))
            .collect()
    }
}

/// Queries of the built-in modules, for the outputs (snapshots, frames, the summary).
impl<V: Vector> Simulation<V> {
    /// The external forces, if any.
    pub fn external(&self) -> Option<&ExternalForces> {
        self.module::<ExternalRun>().map(|e| &e.forces)
    }

    /// What the central mass has accreted (nothing without one).
    pub fn accreted(&self) -> Accreted {
        self.module::<ExternalRun>()
            .map_or(Accreted::default(), |e| e.accreted)
    }

    /// The sinks, if any.
    pub fn sinks(&self) -> Option<&SinkRun> {
        self.module::<SinkRun>()
    }

    /// The dust options, when the run has dust.
    pub fn dust_options(&self) -> Option<&DustOptions> {
        self.module::<DustRun<V>>().map(|d| &d.options)
    }

    /// The dust method's validity check at the last evaluation and the worst over the run.
    pub fn dust_advice(&self) -> Option<(Advice, Advice)> {
        self.module::<DustRun<V>>().map(|d| d.advice())
    }
}
