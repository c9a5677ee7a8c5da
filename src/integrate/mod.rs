//! Time integration: the kick–drift–kick leapfrog (Price et al. 2018 §2.3.1) with a global
//! timestep from the Courant and force criteria.
//!
//! Per step: v ← v + ½dt a; x ← x + dt v; rebuild the tree; predict v* = v + ½dt a (and u*);
//! density, switch, forces at (x, v*); v ← v + ½dt a_new (optionally re-evaluating the forces
//! while v_new differs from v* by more than a tolerance, as PHANTOM does; off by default for
//! hydrodynamics, see [`TimestepOptions::velocity_tolerance`]). Every particle's step state sits in
//! [`Simulation`]: individual time bins will add a per-particle bin array here, allocated only
//! when the scene asks for individual timesteps.

pub mod individual;
pub mod timestep;

use crate::boundary::Domain;
use crate::diagnostics::Diagnostics;
use crate::dim::Vector;
use crate::dust::advice::{Advice, AdviceLog};
use crate::dust::one_fluid::{self, OneFluidWork};
use crate::dust::two_fluid::{self, TwoFluidWork};
use crate::dust::{DustMethod, DustOptions};
use crate::eos::Eos;
use crate::external::{self, ExternalForces};
use crate::hydro::density::{self, DensityScratch, DensityStats};
use crate::hydro::force::{self, ForceScratch, ForceStats, ForceWork};
use crate::hydro::{DivvRate, HydroOptions, switch};
use crate::parallel::{DisjointSlice, PerThread};
use crate::particles::{ParticleKind, Particles, PermuteScratch};
use crate::sinks::{Sink, SinkOptions, SinkRun};
use crate::tree::Tree;
use phasma_render::with_kernel;
use rayon::prelude::*;
use std::time::{Duration, Instant};
pub use timestep::{TimestepOptions, Timestepping};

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
    /// What the central mass has accreted so far.
    pub accreted: Accreted,
    /// The sinks and their integrator state.
    pub sinks: Option<SinkRun>,
}

/// Mass, momentum, angular momentum and energy (kinetic, thermal and potential) that particles
/// carried into the central mass's accretion radius: the diagnostics add them back, so that
/// the totals are still conserved.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Accreted {
    pub mass: f64,
    pub momentum: glam::DVec3,
    pub angular_momentum: glam::DVec3,
    pub energy: f64,
    /// The part of `mass` that was dust.
    pub dust_mass: f64,
    pub count: u64,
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
    /// The diagnostics after the initial evaluation and after every step: the run's time series
    /// (the pipeline writes it out).
    pub history: Vec<Diagnostics>,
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
    /// Dust, when the scene has it (see [`Simulation::enable_dust`]).
    dust: Option<Box<DustRun<V>>>,
    /// A central point mass (and its spin), when the scene has one (see
    /// [`Simulation::set_external`]).
    external: Option<ExternalForces>,
    /// What it has accreted.
    pub accreted: Accreted,
    /// Sink particles, when the scene has them (see [`Simulation::add_sinks`]).
    sinks: Option<Box<SinkRun>>,
    initialised: bool,
}

/// The dust state of a run: options, the force pass's records, the half-step s, the advice.
struct DustRun<V: Vector> {
    options: DustOptions,
    /// The set-up's dust fractions, until the first density pass turns them into s.
    initial_fractions: Option<Vec<Vec<f64>>>,
    /// One-fluid: the force pass's records.
    work: OneFluidWork,
    /// Two-fluid: the drag's rates and buffers.
    drag: TwoFluidWork<V>,
    s_half: Vec<f64>,
    log: AdviceLog,
    last: Advice,
}

impl<V: Vector> DustRun<V> {
    fn new(options: DustOptions, initial_fractions: Option<Vec<Vec<f64>>>) -> Self {
        DustRun {
            last: Advice {
                method: options.method,
                ..Advice::default()
            },
            options,
            initial_fractions,
            work: OneFluidWork::default(),
            drag: TwoFluidWork::default(),
            s_half: Vec::new(),
            log: AdviceLog::default(),
        }
    }

    /// Two-fluid: the drag rates and partners of the particles as they are.
    fn drag_rates(
        &mut self,
        kernel: phasma_render::Kernel,
        p: &mut Particles<V>,
        tree: &Tree<V>,
        domain: &Domain<V>,
        gamma: f64,
    ) {
        with_kernel!(kernel, K => two_fluid::rates::<V, K>(
            p,
            tree,
            domain,
            &self.options,
            gamma,
            &mut self.drag,
        ));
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
            tree: Tree::new(DEFAULT_LEAF_SIZE),
            permute_scratch: PermuteScratch::default(),
            density_scratch: PerThread::new(),
            force_scratch: PerThread::new(),
            force_work: ForceWork::default(),
            v_half: Vec::new(),
            u_half: Vec::new(),
            kick_chunks: Vec::new(),
            block_state: individual::BlockState::default(),
            dust: None,
            external: None,
            accreted: Accreted::default(),
            sinks: None,
            initialised: false,
        })
    }

    /// Turns dust on, before the first step. One-fluid dust takes the dust fraction ε_k of
    /// every species on every particle (`fractions[k][i]`, in the particles' set-up order);
    /// s = √(ε ρ) is formed at the first density pass, so that the run starts with exactly
    /// these fractions. Two-fluid dust takes no fractions: the scene made dust particles
    /// (`ParticleKind::Dust`).
    pub fn enable_dust(
        &mut self,
        options: DustOptions,
        fractions: Option<Vec<Vec<f64>>>,
    ) -> Result<(), String> {
        options.validate()?;
        if self.initialised {
            return Err("dust must be enabled before the first step".into());
        }
        if self.timestep.timestepping == Timestepping::Individual {
            return Err(Self::individual_refused(
                "dust (a scene with a [dust] section)",
            ));
        }
        if options.method == DustMethod::TwoFluid {
            return self.enable_two_fluid(options);
        }
        let fractions =
            fractions.ok_or("one-fluid dust needs the dust fraction of each species")?;
        let n = self.particles.len();
        let ns = options.species();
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
        let p = &mut self.particles;
        p.dust_species = ns;
        p.dust_s = Some(vec![0.0; n * ns]);
        p.dust_ds = Some(vec![0.0; n * ns]);
        self.dust = Some(Box::new(DustRun::new(options, Some(fractions))));
        Ok(())
    }

    fn enable_two_fluid(&mut self, options: DustOptions) -> Result<(), String> {
        let p = &mut self.particles;
        let kinds = p.kind.as_deref().unwrap_or(&[]);
        let dust = kinds.iter().filter(|k| **k == ParticleKind::Dust).count();
        let gas = kinds.iter().filter(|k| **k == ParticleKind::Gas).count();
        if dust == 0 || gas == 0 {
            return Err(format!(
                "two-fluid dust needs gas and dust particles; the scene made {gas} gas and {dust} \
                 dust particles"
            ));
        }
        // Dust holds no thermal energy.
        if let Some(u) = p.u.as_mut() {
            for (u, k) in u.iter_mut().zip(kinds) {
                if k.is_dust() {
                    *u = 0.0;
                }
            }
        }
        self.dust = Some(Box::new(DustRun::new(options, None)));
        Ok(())
    }

    /// True for a run with two-fluid dust.
    fn two_fluid(&self) -> bool {
        self.dust
            .as_ref()
            .is_some_and(|d| d.options.method == DustMethod::TwoFluid)
    }

    /// Two-fluid dust: the drag for `dt`, with the rates of the last evaluation.
    fn drag_kick(&mut self, dt: f64) {
        let Some(d) = self
            .dust
            .as_mut()
            .filter(|d| d.options.method == DustMethod::TwoFluid)
        else {
            return;
        };
        let t0 = Instant::now();
        let gamma = self.eos.gamma();
        // The rates from the state as it is now (a restart can rebuild exactly that), then
        // the kick and the heat.
        d.drag_rates(
            self.hydro.kernel,
            &mut self.particles,
            &self.tree,
            &self.domain,
            gamma,
        );
        two_fluid::kick(&mut self.particles, &self.tree, dt, &mut d.drag);
        d.record_advice(d.drag.outside, d.drag.counted, self.time);
        if d.options.drag_courant > 0.0 {
            self.dt_next = self.dt_next.min(d.options.drag_courant * d.drag.t_s_min);
        }
        self.timings.force += t0.elapsed();
    }

    /// The dust options, when the run has dust.
    pub fn dust_options(&self) -> Option<&DustOptions> {
        self.dust.as_ref().map(|d| &d.options)
    }

    /// The dust method's validity check at the last evaluation and the worst over the run.
    pub fn dust_advice(&self) -> Option<(Advice, Advice)> {
        self.dust.as_ref().map(|d| (d.last, d.log.worst))
    }

    /// Adds external forces (a central point mass, optionally spinning), before the first step.
    pub fn set_external(&mut self, external: ExternalForces) -> Result<(), String> {
        external.validate(V::DIM)?;
        if self.initialised {
            return Err("external forces must be set before the first step".into());
        }
        self.external = Some(external);
        Ok(())
    }

    /// The external forces, if any.
    pub fn external(&self) -> Option<&ExternalForces> {
        self.external.as_ref()
    }

    /// Adds sink particles, before the first step. A locally isothermal EOS centred on a sink
    /// must name one of them.
    pub fn add_sinks(&mut self, list: Vec<Sink>, options: SinkOptions) -> Result<(), String> {
        options.validate()?;
        if self.initialised {
            return Err("sinks must be added before the first step".into());
        }
        if self.domain.any_periodic() {
            return Err("sink particles need an open domain (no periodic axis)".into());
        }
        if list.is_empty() {
            return Err("a [sinks] list needs at least one sink".into());
        }
        for (k, s) in list.iter().enumerate() {
            s.validate(k + 1)?;
            let outside_1d = V::DIM == 1 && (s.x.y != 0.0 || s.v.y != 0.0);
            if V::DIM < 3 && (s.x.z != 0.0 || s.v.z != 0.0 || outside_1d) {
                return Err(format!(
                    "sink {}: position and velocity must lie in the scene's {}D space",
                    k + 1,
                    V::DIM
                ));
            }
        }
        if options.softening == 0.0 {
            for (a, s) in list.iter().enumerate() {
                if let Some(b) = list[..a].iter().position(|t| t.x == s.x) {
                    return Err(format!(
                        "sinks {} and {} are at the same place {}: with [sinks] softening = 0 \
                         their pull is infinite",
                        b + 1,
                        a + 1,
                        s.x
                    ));
                }
            }
        }
        if let Eos::LocallyIsothermal { sink: Some(k), .. } = self.eos
            && k >= list.len()
        {
            return Err(format!(
                "the locally isothermal EOS is centred on sink {}, but there are {} sinks",
                k + 1,
                list.len()
            ));
        }
        self.sinks = Some(Box::new(SinkRun::new(list, options)));
        Ok(())
    }

    /// The sinks, if any.
    pub fn sinks(&self) -> Option<&SinkRun> {
        self.sinks.as_deref()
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
        if options.timestepping == Timestepping::Individual && self.dust.is_some() {
            return Err(Self::individual_refused(
                "dust (a scene with a [dust] section)",
            ));
        }
        self.timestep = options;
        Ok(())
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

    /// v ← v_half + ½dt a (and u likewise) for the free particles. Returns the largest change of
    /// velocity from the prediction the forces used, relative to the rms velocity (PHANTOM's
    /// measure). The rms is summed in fixed chunks, in order, so it does not depend on the
    /// thread count.
    fn final_kick(&mut self, half: f64) -> f64 {
        const CHUNK: usize = 4096;
        let p = &mut self.particles;
        let kinds = p.kind.as_deref();
        let (a, vh, x) = (&p.a, &self.v_half, &p.x);
        // Lense–Thirring: the spin term taken implicitly (see `external`).
        let spin = self.external.filter(|e| e.spin.is_some());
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
                    if let Some(ext) = &spin {
                        let w = ext.precession(x[i].to_dvec3()) * half;
                        new =
                            external::from_dvec3(ExternalForces::implicit_kick(new.to_dvec3(), w));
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
        if let (Some(d), Some(s), Some(ds)) = (&self.dust, p.dust_s.as_mut(), p.dust_ds.as_ref()) {
            kick_dust(s, &d.s_half, ds, half);
        }
        self.add_precession();
        let v_mean2 = sum_v2 / count.max(1) as f64;
        if v_mean2 > 0.0 {
            (max_dv2 / v_mean2).sqrt()
        } else {
            0.0
        }
    }

    /// Density, EOS, switch, forces and the next timestep at the current positions and velocities.
    fn evaluate(&mut self) -> StepReport {
        self.density_scratch.ensure();
        let t0 = Instant::now();
        let kernel = self.hydro.kernel;
        let from_acceleration = self.particles.divv_rate.is_some();
        let dens = with_kernel!(kernel, K => if from_acceleration {
            self.density_pass::<K, true>()
        } else {
            self.density_pass::<K, false>()
        });
        self.start_dust();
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

    /// The switch after a density pass: `dt` since the previous evaluation (global step), or
    /// each particle's time since its own and which were evaluated (individual timesteps).
    fn update_switch(&mut self, dt: Option<f64>, individual: Option<(&[f64], &[bool])>) {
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

    /// The density pass with the kernel `K`; `RATE` adds the switch's d(∇·v)/dt from ∇·a.
    fn density_pass<K: phasma_render::KernelShape, const RATE: bool>(&mut self) -> DensityStats {
        let two_fluid = self.two_fluid();
        density::compute::<V, K, RATE>(
            &mut self.particles,
            &self.tree,
            &self.domain,
            self.hydro.hfact,
            self.hydro.h_tolerance,
            &self.density_scratch,
            None,
            two_fluid,
        )
    }

    /// Forces and the next timestep with the current density and pressures: also the
    /// re-evaluation with a corrected velocity, which needs no new density.
    fn force_pass(&mut self) -> ForceStats {
        let t0 = Instant::now();
        let forces = self.forces(None, None);
        self.dt_next = timestep::global_dt(&self.particles, &self.timestep);
        if let Some(ext) = self.external {
            self.dt_next = self.dt_next.min(self.add_external_gravity(&ext));
        }
        if let Some(s) = self.sinks.as_mut() {
            let dt = s.gravity(&mut self.particles, self.external.as_ref());
            self.dt_next = self.dt_next.min(dt);
        }
        if let Some(d) = &self.dust {
            self.dt_next = match d.options.method {
                DustMethod::OneFluid => self.dt_next.min(d.work.dt),
                DustMethod::TwoFluid if d.options.drag_courant > 0.0 => {
                    self.dt_next.min(d.options.drag_courant * d.drag.t_s_min)
                }
                DustMethod::TwoFluid => self.dt_next,
            };
        }
        self.timings.force += t0.elapsed();
        forces
    }

    /// Adds the point mass's pull to every free particle's acceleration; returns the shortest
    /// external-force timestep.
    fn add_external_gravity(&mut self, ext: &ExternalForces) -> f64 {
        let p = &mut self.particles;
        let kinds = p.kind.as_deref();
        let x = &p.x;
        p.a.par_iter_mut()
            .enumerate()
            .map(|(i, a)| {
                if kinds.is_some_and(|k| k[i].is_fixed()) {
                    return f64::INFINITY;
                }
                let xi = x[i].to_dvec3();
                let (g, _) = ext.gravity(xi);
                *a += external::from_dvec3::<V>(g);
                ext.timestep(xi, g)
            })
            .reduce(|| f64::INFINITY, f64::min)
    }

    /// Removes the free particles inside the central mass's accretion radius, adding what they
    /// carried to [`Simulation::accreted`].
    fn accrete(&mut self) {
        let Some(ext) = self.external.filter(|e| e.accretion_radius > 0.0) else {
            return;
        };
        let r2 = ext.accretion_radius * ext.accretion_radius;
        let p = &self.particles;
        let outside =
            |i: usize| p.is_fixed(i) || (p.x[i].to_dvec3() - ext.centre).length_squared() >= r2;
        // Most steps accrete nothing: look before allocating.
        if (0..p.len()).into_par_iter().all(outside) {
            return;
        }
        let keep: Vec<bool> = (0..p.len()).into_par_iter().map(outside).collect();
        let a = &mut self.accreted;
        for i in (0..p.len()).filter(|&i| !keep[i]) {
            let (m, x, v) = (p.m[i], p.x[i].to_dvec3(), p.v[i].to_dvec3());
            let eps = one_fluid::total_fraction(p, i);
            let u = p.u.as_ref().map_or(0.0, |u| u[i]) * (1.0 - eps);
            a.mass += m;
            a.momentum += v * m;
            a.angular_momentum += x.cross(v) * m;
            let phi_sinks = self.sinks.as_ref().map_or(0.0, |s| s.potential_at(x));
            a.energy += m * (0.5 * v.length_squared() + u + ext.gravity(x).1 + phi_sinks);
            a.dust_mass += if p.is_dust(i) { m } else { m * eps };
            a.count += 1;
        }
        self.particles.retain(&keep);
        // The sinks' pull from the gas that is left (their next opening kick).
        if let Some(s) = self.sinks.as_mut() {
            s.a_gas = s.gas_pull(&self.particles);
        }
        // The tree of the particles as they now are (the next step of two-fluid dust opens
        // with a drag update on it).
        self.rebuild_tree();
        self.tree.refit_hmax(&self.particles.h);
    }

    /// The step a free particle at `x` may take in the central mass's and the sinks' field
    /// (C √(r/|a|) for each): what individual timesteps add to each particle's criteria.
    fn gravity_timestep(&self, x: glam::DVec3) -> f64 {
        let from_centre = self
            .external
            .map_or(f64::INFINITY, |e| e.timestep(x, e.gravity(x).0));
        let from_sinks = self
            .sinks
            .as_ref()
            .map_or(f64::INFINITY, |s| s.pull_at(x).1);
        from_centre.min(from_sinks)
    }

    /// Adds the central mass's and the sinks' pull to the accelerations of the free particles
    /// flagged in `active` (individual timesteps).
    fn add_gravity_of_active(&mut self, active: &[bool]) {
        if self.external.is_none() && self.sinks.is_none() {
            return;
        }
        let (ext, sinks) = (self.external, self.sinks.as_deref());
        let p = &mut self.particles;
        let kinds = p.kind.as_deref();
        let x = &p.x;
        p.a.par_iter_mut().enumerate().for_each(|(i, a)| {
            if !active[i] || kinds.is_some_and(|k| k[i].is_fixed()) {
                return;
            }
            let xi = x[i].to_dvec3();
            let mut g = ext.map_or(glam::DVec3::ZERO, |e| e.gravity(xi).0);
            if let Some(s) = sinks {
                g += s.pull_at(xi).0;
            }
            *a += external::from_dvec3::<V>(g);
        });
    }

    /// Merges the particles that fell into a sink (between the drift and the force evaluation:
    /// see [`crate::sinks`]), keeping the energy the mergers dissipate.
    fn accrete_into_sinks(&mut self, half: f64) {
        let Some(sinks) = self.sinks.as_mut() else {
            return;
        };
        let found = sinks.candidates(&self.particles);
        if found.is_empty() {
            return;
        }
        let external = self.external.as_ref();
        let before = sinks.energy(&self.particles, external, half);
        let mut keep = vec![true; self.particles.len()];
        for &(i, k) in &found {
            sinks.merge(&self.particles, i, k);
            keep[i] = false;
        }
        self.particles.retain(&keep);
        sinks.dissipated += before - sinks.energy(&self.particles, external, half);
    }

    /// With a spinning mass, adds v × Ω_p at the current velocities to the accelerations (for
    /// the next opening kick).
    fn add_precession(&mut self) {
        let Some(ext) = self.external.filter(|e| e.spin.is_some()) else {
            return;
        };
        let p = &mut self.particles;
        let kinds = p.kind.as_deref();
        let (x, v) = (&p.x, &p.v);
        p.a.par_iter_mut().enumerate().for_each(|(i, a)| {
            if !kinds.is_some_and(|k| k[i].is_fixed()) {
                let om = ext.precession(x[i].to_dvec3());
                *a += external::from_dvec3::<V>(v[i].to_dvec3().cross(om));
            }
        });
    }

    /// At the first density pass: s = √(ε ρ) from the set-up's dust fractions.
    fn start_dust(&mut self) {
        let Some(eps) = self.dust.as_mut().and_then(|d| d.initial_fractions.take()) else {
            return;
        };
        let p = &mut self.particles;
        let ns = p.dust_species;
        let (rho, id) = (&p.rho, &p.id);
        if let Some(s) = p.dust_s.as_mut() {
            s.par_chunks_mut(ns).enumerate().for_each(|(i, s)| {
                for (k, s) in s.iter_mut().enumerate() {
                    *s = (eps[k][id[i] as usize] * rho[i]).sqrt();
                }
            });
        }
    }

    /// The dust records the force pass reads, and the method's validity check (logged as a
    /// warning when particles fall outside it).
    fn prepare_dust(&mut self) {
        let Some(d) = self.dust.as_mut() else {
            return;
        };
        let gamma = self.eos.gamma();
        let (outside, counted) = match d.options.method {
            DustMethod::OneFluid => {
                one_fluid::prepare(&self.particles, &d.options, gamma, &mut d.work);
                (d.work.outside, d.work.counted)
            }
            // Each drag update computes its own rates and checks the criterion; the first
            // evaluation does it here, for the first step and the first advice.
            DustMethod::TwoFluid if self.initialised => return,
            DustMethod::TwoFluid => {
                d.drag_rates(
                    self.hydro.kernel,
                    &mut self.particles,
                    &self.tree,
                    &self.domain,
                    gamma,
                );
                (d.drag.outside, d.drag.counted)
            }
        };
        d.record_advice(outside, counted, self.time);
    }

    /// The force pass over every particle or the `active` ones, with the limiter's bounds when
    /// given (individual timesteps).
    fn forces(
        &mut self,
        active: Option<&crate::hydro::Active>,
        limiter: Option<&force::Limiter>,
    ) -> ForceStats {
        self.force_scratch.ensure();
        // Also for the evaluations before the first block, whose signal speeds set its bins.
        let pair_courant = self.timestep.timestepping == Timestepping::Individual;
        self.prepare_dust();
        let two_fluid = self.two_fluid();
        let p = &mut self.particles;
        // ds/dt is written through the pass, so it is lent out of the particles meanwhile.
        let mut ds = p.dust_ds.take();
        let dust = match (&self.dust, ds.as_mut()) {
            (Some(d), Some(ds)) => Some(one_fluid::OneFluidPass {
                work: &d.work,
                ds: DisjointSlice::new(ds),
            }),
            _ => None,
        };
        macro_rules! pass {
            ($dust:literal) => {
                with_kernel!(self.hydro.kernel, K => force::compute::<V, K, $dust>(
                    p,
                    &self.tree,
                    &self.domain,
                    &self.hydro.shock,
                    &mut self.force_work,
                    &self.force_scratch,
                    active,
                    limiter,
                    pair_courant,
                    dust.as_ref(),
                    two_fluid,
                ))
            };
        }
        let stats = if dust.is_some() {
            pass!(true)
        } else {
            pass!(false)
        };
        self.particles.dust_ds = ds;
        stats
    }

    fn apply_eos(&mut self) {
        let eos = self.eos;
        // The centre a locally isothermal EOS measures from (a sink that moves, or the origin).
        let centre = match (eos, self.sinks.as_deref()) {
            (Eos::LocallyIsothermal { sink: Some(k), .. }, Some(s)) => {
                s.list.get(k).map_or(glam::DVec3::ZERO, |s| s.x)
            }
            _ => glam::DVec3::ZERO,
        };
        let p = &mut self.particles;
        let u = p.u.as_deref();
        let (rho, x) = (&p.rho, &p.x);
        // With one-fluid dust the pressure is the gas's, at ρ_g = (1 − ε) ρ.
        let (dust_s, ns) = (p.dust_s.as_deref(), p.dust_species);
        let kinds = p.kind.as_deref();
        p.p.par_iter_mut()
            .zip(p.cs.par_iter_mut())
            .enumerate()
            .for_each(|(i, (pi, ci))| {
                // Two-fluid dust is pressureless.
                if kinds.is_some_and(|k| k[i].is_dust()) {
                    (*pi, *ci) = (0.0, 0.0);
                    return;
                }
                let rho_gas = match dust_s {
                    Some(s) => {
                        let eps = one_fluid::fraction_of(&s[i * ns..(i + 1) * ns], rho[i]);
                        (1.0 - eps) * rho[i]
                    }
                    None => rho[i],
                };
                let (pr, c) = eos.pressure_sound_speed(
                    rho_gas,
                    u.map_or(0.0, |u| u[i]),
                    x[i].to_dvec3() - centre,
                );
                *pi = pr;
                *ci = c;
            });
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
        self.history.push(self.diagnostics());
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

    /// One kick–drift–kick step of length `dt` (at most the stable dt; see [`Simulation::step`]).
    pub fn step_with(&mut self, dt: f64) -> StepReport {
        self.initialise();
        let half = 0.5 * dt;
        // Two-fluid drag: half a step on each side of the hydro (Strang splitting).
        self.drag_kick(half);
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
            if let (Some(s), Some(ds)) = (p.dust_s.as_mut(), p.dust_ds.as_ref()) {
                s.par_iter_mut()
                    .zip(ds.par_iter())
                    .for_each(|(s, &d)| *s = non_negative(*s + d * half));
            }
            // Predict h from ∇·v: d ln h/dt = (∇·v)/d.
            let d = V::DIM as f64;
            let divv = &p.divv;
            p.h.par_iter_mut().enumerate().for_each(|(i, h)| {
                *h *= (dt * divv[i] / d).clamp(-0.5, 0.5).exp();
            });
        }
        if let Some(s) = self.sinks.as_mut() {
            s.open_and_drift(half, dt, self.external.as_ref());
            self.accrete_into_sinks(half);
        }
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
            if let (Some(d), Some(s), Some(ds)) =
                (self.dust.as_mut(), p.dust_s.as_mut(), p.dust_ds.as_ref())
            {
                d.s_half.clear();
                d.s_half.extend_from_slice(s);
                kick_dust(s, &d.s_half, ds, half);
            }
        }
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
        if let Some(s) = self.sinks.as_mut() {
            s.close(half);
        }
        self.drag_kick(half);
        self.accrete();
        self.time += dt;
        self.steps += 1;
        report.substeps = 1;
        report.updates = self.particles.len() as u64;
        self.last = StepReport { dt, ..report };
        self.history.push(self.diagnostics());
        self.last
    }

    /// One step with the stable timestep, shortened so as not to pass `t_stop`. With individual
    /// timesteps, one block: every particle takes its own steps until all are synchronised again.
    pub fn step(&mut self, t_stop: f64) -> StepReport {
        if self.timestep.timestepping == Timestepping::Individual {
            if self.dust.is_none() {
                return self.block(t_stop);
            }
            // `set_timestep` refuses this; the field was set directly. Say so, and go on with
            // the global step, which does evolve the physics.
            tracing::warn!("individual timesteps do not evolve dust yet: the global step is used");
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
            accreted: self.accreted,
            sinks: self.sinks.as_deref().cloned(),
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
        need(
            "one-fluid dust",
            particles.dust_s.is_some() && particles.dust_ds.is_some(),
            p.dust_s.is_some(),
        )?;
        if self.two_fluid() {
            let kinds = particles.kind.as_deref().unwrap_or(&[]);
            let dust = kinds.iter().filter(|k| **k == ParticleKind::Dust).count();
            let gas = kinds.iter().filter(|k| **k == ParticleKind::Gas).count();
            if dust == 0 || gas == 0 {
                return Err(format!(
                    "the scene has two-fluid dust but the stored state has {gas} gas and {dust} \
                     dust particles"
                ));
            }
        }
        if particles.dust_species != p.dust_species {
            return Err(format!(
                "the stored state has {} dust species but the scene's options {}",
                particles.dust_species, p.dust_species
            ));
        }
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
        let lengths_ok = [particles.v.len(), particles.a.len(), particles.h.len()]
            .iter()
            .all(|&l| l == n);
        if !lengths_ok || n == 0 {
            return Err(format!(
                "the stored state's arrays do not all hold {n} particles"
            ));
        }
        match (&state.sinks, &self.sinks) {
            (Some(_), None) => {
                return Err("the stored state has sinks but the scene has none".into());
            }
            (None, Some(_)) => {
                return Err("the scene has sinks, which the stored state lacks".into());
            }
            (Some(stored), Some(scene)) if stored.list.len() != scene.list.len() => {
                return Err(format!(
                    "the stored state has {} sinks but the scene {}",
                    stored.list.len(),
                    scene.list.len()
                ));
            }
            _ => {}
        }
        if !(state.dt_next > 0.0 && state.time.is_finite()) {
            return Err(format!(
                "the stored state has time {} and next timestep {}",
                state.time, state.dt_next
            ));
        }
        self.particles = particles;
        if let Some(d) = self.dust.as_mut() {
            d.initial_fractions = None;
        }
        if self.two_fluid() {
            // The step begins with a drag update on the tree of the stored positions: the same
            // tree as the interrupted run's (the build depends only on positions and ids).
            self.rebuild_tree();
            self.tree.refit_hmax(&self.particles.h);
        }
        self.time = state.time;
        self.steps = state.steps;
        self.dt_next = state.dt_next;
        self.dt_switch = state.dt_switch;
        self.accreted = state.accreted;
        self.sinks = state.sinks.map(|stored| {
            let options = self.sinks.as_ref().expect("checked above").options;
            Box::new(SinkRun { options, ..stored })
        });
        self.initialised = true;
        self.history.clear();
        self.history.push(self.diagnostics());
        Ok(())
    }

    /// Conserved quantities and other global figures of the current state.
    pub fn diagnostics(&self) -> Diagnostics {
        Diagnostics::measure(self)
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
