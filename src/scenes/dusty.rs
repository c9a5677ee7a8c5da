//! The dusty-gas test problems of PHANTOM's dust papers, each with its analytic solution
//! ([`crate::exact::dusty`]), for either dust method:
//!
//! - `dustybox`: a uniform mixture whose gas and dust start with different velocities; the
//!   difference decays as exp(−t/t_s) (Laibe & Price 2011);
//! - `dustywave`: the linear sound wave of a gas–dust mixture, damped and dispersed by the drag
//!   (Laibe & Price 2011), exact for any drag from the linearised equations;
//! - `dustyshock`: a shock tube of a dusty isothermal gas with strong drag, which behaves as one
//!   gas with the sound speed c_s/√(1 + ρ_d/ρ_g) (Laibe & Price 2012b).
//!
//! All three live in a periodic slab [0, 1) × [0, w)^(d−1) (the tube [−½, ½] with fixed walls for
//! the shock), on a cubic lattice of equal-mass particles; the wave displaces the lattice along x
//! so that the density carries the wave's perturbation.

use crate::boundary::Domain;
use crate::dim::{V1, Vector};
use crate::dust::plugin::DustRun;
use crate::dust::{DragLaw, DustMethod, DustOptions, drag::DragState, one_fluid};
use crate::eos::Eos;
use crate::exact::dusty::{DustyBox, DustyShock, MultigrainState, MultigrainWave, WaveGas};
use crate::hydro::ShockCapturing;
use crate::integrate::Simulation;
use crate::options::{Range, Visitor};
use crate::output::render_spec::{Quantity, RenderSpec};
use crate::particles::{ParticleKind, Particles};
use crate::scenes::{AnySimulation, ExactProfile, Physics};
use glam::{DVec2, DVec3};
use phasma_render::Kernel;
use std::f64::consts::PI;
use std::sync::Arc;

/// The gas's equation of state in a dusty scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GasLaw {
    Isothermal,
    Adiabatic,
}

/// What every dusty scene has: the physics choices, the gas, the dust.
#[derive(Clone, Debug, PartialEq)]
pub struct DustyGas {
    pub kernel: Kernel,
    pub hfact: Option<f64>,
    pub gamma: f64,
    pub shock: ShockCapturing,
    pub t_end: f64,
    pub dust: DustOptions,
    pub gas: GasLaw,
    /// The gas's sound speed in the background state.
    pub sound_speed: f64,
    /// Background gas density.
    pub rho_gas: f64,
    /// ρ_d/ρ_g of each species (as many as the drag law's list).
    pub dust_to_gas: Vec<f64>,
}

impl DustyGas {
    fn new(t_end: f64, gas: GasLaw) -> Self {
        DustyGas {
            kernel: Kernel::QuinticM6,
            hfact: None,
            gamma: 5.0 / 3.0,
            shock: ShockCapturing::default(),
            t_end,
            dust: DustOptions::default(),
            gas,
            sound_speed: 1.0,
            rho_gas: 1.0,
            dust_to_gas: vec![1.0],
        }
    }

    fn physics(&mut self) -> Physics<'_> {
        Physics {
            kernel: &mut self.kernel,
            hfact: &mut self.hfact,
            gamma: &mut self.gamma,
            shock: &mut self.shock,
            t_end: &mut self.t_end,
            barotropic: None,
        }
    }

    fn visit(&mut self, v: &mut Visitor) {
        v.choice(
            "gas",
            &mut self.gas,
            &[
                ("isothermal", GasLaw::Isothermal),
                ("adiabatic", GasLaw::Adiabatic),
            ],
            "the gas's equation of state (adiabatic uses eos.gamma)",
        );
        v.real(
            "sound_speed",
            &mut self.sound_speed,
            Range::POSITIVE,
            "the gas's sound speed in the background state",
        );
        v.real(
            "rho_gas",
            &mut self.rho_gas,
            Range::POSITIVE,
            "background gas density",
        );
        v.real_list(
            "dust_to_gas",
            &mut self.dust_to_gas,
            Range::POSITIVE,
            crate::dust::MAX_SPECIES,
            "dust-to-gas ratio ρ_d/ρ_g of each grain species (one per entry of the drag law's list)",
        );
    }

    fn eos(&self) -> Eos {
        match self.gas {
            GasLaw::Isothermal => Eos::Isothermal {
                cs: self.sound_speed,
            },
            GasLaw::Adiabatic => Eos::Adiabatic { gamma: self.gamma },
        }
    }

    /// Background specific thermal energy (adiabatic): c_s² = γ (γ − 1) u.
    fn u0(&self) -> f64 {
        self.sound_speed * self.sound_speed / (self.gamma * (self.gamma - 1.0))
    }

    fn validate(&self) -> Result<(), String> {
        self.dust.validate()?;
        let ns = self.dust.species();
        if self.dust_to_gas.len() != ns {
            return Err(format!(
                "setup.dust_to_gas has {} entries but the drag law's list (dust.{}) has {ns}: one \
                 dust-to-gas ratio per grain species",
                self.dust_to_gas.len(),
                match self.dust.drag {
                    DragLaw::ConstantK => "k_drag",
                    DragLaw::ConstantTs => "stopping_time",
                    DragLaw::Epstein => "grain_size",
                }
            ));
        }
        crate::scenes::check_t_end(self.t_end)?;
        Ok(())
    }

    /// ε of each species in the mixture.
    pub fn fractions(&self) -> Vec<f64> {
        let total: f64 = 1.0 + self.dust_to_gas.iter().sum::<f64>();
        self.dust_to_gas.iter().map(|d| d / total).collect()
    }

    /// The drag coefficient K_k that gives species k its stopping time in the background state
    /// (the exact solutions are written for constant K): t_k = ρ_g ρ_k / (K_k ρ), ρ the whole
    /// mixture's density.
    pub fn k_drag(&self, k: usize) -> f64 {
        let rho_dust = self.rho_gas * self.dust_to_gas[k];
        let rho = self.rho_gas * (1.0 + self.dust_to_gas.iter().sum::<f64>());
        self.rho_gas * rho_dust / (self.stopping_time(k) * rho)
    }

    /// The background stopping time of species k.
    pub fn stopping_time(&self, k: usize) -> f64 {
        let rho_dust = self.rho_gas * self.dust_to_gas[k];
        self.dust.stopping_time(
            k,
            &DragState {
                rho_gas: self.rho_gas,
                rho_dust,
                rho_total: self.rho_gas * (1.0 + self.dust_to_gas.iter().sum::<f64>()),
                cs: self.sound_speed,
                gamma: self.eos().gamma(),
                dv2: 0.0,
            },
        )
    }

    fn hydro(&self) -> crate::hydro::HydroOptions {
        crate::scenes::hydro_options(self.kernel, self.hfact, self.shock)
    }

    fn two_fluid(&self) -> bool {
        self.dust.method == DustMethod::TwoFluid
    }

    /// Makes the simulation with dust on. One-fluid: `particles` are the mixture, with the
    /// scene's dust fractions. Two-fluid: they are gas and dust particles (see [`combine`]).
    fn simulate<V: Vector>(
        &self,
        particles: Particles<V>,
        domain: Domain<V>,
    ) -> Result<Simulation<V>, String> {
        let n = particles.len();
        let mut sim = Simulation::new(particles, domain, self.hydro(), self.eos())?;
        let fractions =
            (!self.two_fluid()).then(|| self.fractions().iter().map(|&e| vec![e; n]).collect());
        sim.add_physics(Box::new(DustRun::new(self.dust.clone(), fractions)))?;
        Ok(sim)
    }
}

/// Gas and dust particles in one set, for two-fluid dust: the dust's kinds become `Dust` (or
/// `DustBoundary` where the dust set had boundaries), its thermal energy zero.
pub(crate) fn combine<V: Vector>(gas: Particles<V>, dust: Particles<V>) -> Particles<V> {
    let (ng, nd) = (gas.len(), dust.len());
    let cat = |a: &[f64], b: &[f64]| -> Vec<f64> { a.iter().chain(b).copied().collect() };
    let x: Vec<V> = gas.x.iter().chain(&dust.x).copied().collect();
    let mut p = Particles::new(x, cat(&gas.m, &dust.m), cat(&gas.h, &dust.h));
    p.v = gas.v.iter().chain(&dust.v).copied().collect();
    p.u = gas.u.as_ref().map(|u| cat(u, &vec![0.0; nd]));
    let kind_of = |k: &Option<Vec<ParticleKind>>, i: usize| k.as_ref().map(|k| k[i]);
    p.kind = Some(
        (0..ng)
            .map(|i| kind_of(&gas.kind, i).unwrap_or(ParticleKind::Gas))
            .chain((0..nd).map(|i| match kind_of(&dust.kind, i) {
                Some(ParticleKind::Boundary) => ParticleKind::DustBoundary,
                _ => ParticleKind::Dust,
            }))
            .collect(),
    );
    p
}

/// Implements the physics part of [`crate::scenes::Scene`] for a scene with a `gas: DustyGas`.
macro_rules! dusty_physics {
    () => {
        fn physics(&mut self) -> Physics<'_> {
            self.gas.physics()
        }
        fn t_end(&self) -> f64 {
            self.gas.t_end
        }
        fn build(&self) -> Result<AnySimulation, String> {
            Self::build(self)
        }
        fn sections(&mut self) -> Vec<&mut dyn crate::options::Section> {
            vec![&mut self.gas.dust]
        }
    };
}

/// The particles of a slab scene `nx` along x and `cross` across (gas and, with two-fluid dust,
/// as many dust particles), and the options that set them: [`crate::scenes::Scene::size`].
fn slab_size(dim: usize, nx: usize, cross: usize) -> (f64, String) {
    let across = (cross as f64).powi(dim as i32 - 1);
    (
        2.0 * nx as f64 * across,
        format!("setup.nx = {nx} and setup.cross_section = {cross}"),
    )
}

/// A periodic slab [0, 1) × [0, w)^(d−1) on a cubic lattice of spacing 1/nx, w = cross · dx,
/// shifted by `shift` spacings along every axis (two-fluid dust sits at the centres of the gas's
/// cells, so that the two lattices together keep the cubic symmetry and the drag is isotropic).
fn slab<V: Vector>(nx: usize, cross: usize, shift: f64) -> (Vec<V>, Domain<V>) {
    let dx = 1.0 / nx as f64;
    let counts: Vec<usize> = (0..V::DIM)
        .map(|k| if k == 0 { nx } else { cross })
        .collect();
    let total: usize = counts.iter().product();
    let mut x = Vec::with_capacity(total);
    for flat in 0..total {
        let mut p = V::ZERO;
        let mut rest = flat;
        for (k, &c) in counts.iter().enumerate() {
            p[k] = ((rest % c) as f64 + 0.5 + shift) * dx;
            rest /= c;
        }
        x.push(p);
    }
    let mut max = V::splat(cross as f64 * dx);
    max[0] = 1.0;
    (x, Domain::periodic(V::ZERO, max))
}

fn check_common(v: &mut Visitor, scene: &str, dim: &mut usize, allowed: &[usize]) {
    v.count("dimension", dim, 1, 3, "1, 2 or 3");
    crate::scenes::check_dimension(v, scene, *dim, allowed);
}

fn cross_section_doc() -> &'static str {
    "2D/3D: particles across the slab's thin directions (the box is periodic there too)"
}

// ---------------------------------------------------------------------------------------------

/// The dusty box: a uniform mixture with the gas at rest and the dust moving at `v_dust`.
#[derive(Clone, Debug, PartialEq)]
pub struct DustyBoxScene {
    pub dim: usize,
    pub nx: usize,
    pub cross_section: usize,
    pub v_gas: f64,
    pub v_dust: f64,
    pub gas: DustyGas,
}

impl Default for DustyBoxScene {
    fn default() -> Self {
        let mut gas = DustyGas::new(0.1, GasLaw::Adiabatic);
        gas.dust.k_drag = vec![1.0];
        DustyBoxScene {
            dim: 1,
            nx: 64,
            cross_section: 12,
            v_gas: 0.0,
            v_dust: 1.0,
            gas,
        }
    }
}

impl DustyBoxScene {
    pub fn exact(&self) -> DustyBox {
        DustyBox {
            rho_gas: self.gas.rho_gas,
            rho_dust: self.gas.rho_gas * self.gas.dust_to_gas[0],
            k_drag: self.gas.k_drag(0),
            v_gas: self.v_gas,
            v_dust: self.v_dust,
        }
    }

    pub fn build(&self) -> Result<AnySimulation, String> {
        self.gas.validate()?;
        if self.gas.dust_to_gas.len() != 1 {
            return Err(format!(
                "dustybox: the exact solution is for one grain species, got {} (setup.dust_to_gas)",
                self.gas.dust_to_gas.len()
            ));
        }
        match self.dim {
            1 => self.build_dim::<V1>().map(AnySimulation::One),
            2 => self.build_dim::<DVec2>().map(AnySimulation::Two),
            _ => self.build_dim::<DVec3>().map(AnySimulation::Three),
        }
    }

    pub fn build_dim<V: Vector>(&self) -> Result<Simulation<V>, String> {
        let g = &self.gas;
        let hfact = g.hydro().hfact;
        // A uniform lattice of density ρ moving at v along x.
        let phase = |rho: f64, v: f64, shift: f64| {
            let (x, domain) = slab::<V>(self.nx, self.cross_section, shift);
            let n = x.len();
            let volume: f64 = (0..V::DIM).map(|k| domain.max[k] - domain.min[k]).product();
            let m = rho * volume / n as f64;
            let h = hfact * (m / rho).powf(1.0 / V::DIM as f64);
            let mut p = Particles::new(x, vec![m; n], vec![h; n]);
            let mut vel = V::ZERO;
            vel[0] = v;
            p.v = vec![vel; n];
            if g.gas == GasLaw::Adiabatic {
                p.u = Some(vec![g.u0(); n]);
            }
            (p, domain)
        };
        let rho_dust = g.rho_gas * g.dust_to_gas.iter().sum::<f64>();
        if g.two_fluid() {
            let (gas, domain) = phase(g.rho_gas, self.v_gas, 0.0);
            let (dust, _) = phase(rho_dust, self.v_dust, 0.5);
            return g.simulate(combine(gas, dust), domain);
        }
        // One fluid: the barycentric velocity (the relative one is the terminal velocity, zero
        // in a uniform box).
        let rho = g.rho_gas + rho_dust;
        let (p, domain) = phase(
            rho,
            (g.rho_gas * self.v_gas + rho_dust * self.v_dust) / rho,
            0.0,
        );
        g.simulate(p, domain)
    }

    /// Gas and dust velocities along x (mass-weighted means), and how far their difference is
    /// from the exact exp(−t/t_s) decay, relative to the initial difference.
    pub fn measure<V: Vector>(&self, sim: &Simulation<V>) -> BoxMeasure {
        let (v_gas, v_dust) = mean_phase_velocities(sim);
        let exact = self.exact();
        let dv0 = (self.v_dust - self.v_gas).abs().max(f64::MIN_POSITIVE);
        BoxMeasure {
            v_gas,
            v_dust,
            delta_v_error: ((v_dust - v_gas) - exact.delta_v(sim.time)).abs() / dv0,
        }
    }
}

/// What the dusty box measures.
#[derive(Clone, Copy, Debug)]
pub struct BoxMeasure {
    pub v_gas: f64,
    pub v_dust: f64,
    /// |Δv − Δv_exact(t)| / |Δv(0)|.
    pub delta_v_error: f64,
}

/// Mass-weighted mean x-velocities of the gas and of all dust.
fn mean_phase_velocities<V: Vector>(sim: &Simulation<V>) -> (f64, f64) {
    let p = &sim.particles;
    let opts = sim.dust_options().expect("a dusty scene has dust");
    if opts.method == DustMethod::TwoFluid {
        let (mut m, mut mv) = ([0.0; 2], [0.0; 2]);
        for i in (0..p.len()).filter(|&i| !p.is_fixed(i)) {
            let phase = usize::from(p.is_dust(i));
            m[phase] += p.m[i];
            mv[phase] += p.m[i] * p.v[i][0];
        }
        return (mv[0] / m[0], mv[1] / m[1]);
    }
    let gamma = sim.eos.gamma();
    let ns = p.dust_species();
    let (mut mg, mut md, mut pg, mut pd) = (0.0, 0.0, 0.0, 0.0);
    let mut vd = vec![V::ZERO; ns];
    let mut eps = vec![0.0; ns];
    for i in (0..p.len()).filter(|&i| !p.is_fixed(i)) {
        let vg = one_fluid::phase_velocities(p, opts, gamma, i, &mut vd);
        one_fluid::fractions(p, i, &mut eps);
        let e: f64 = eps.iter().sum();
        mg += p.m[i] * (1.0 - e);
        pg += p.m[i] * (1.0 - e) * vg[0];
        for k in 0..ns {
            md += p.m[i] * eps[k];
            pd += p.m[i] * eps[k] * vd[k][0];
        }
    }
    (
        pg / mg.max(f64::MIN_POSITIVE),
        pd / md.max(f64::MIN_POSITIVE),
    )
}

impl crate::scenes::Scene for DustyBoxScene {
    fn name(&self) -> &'static str {
        "dustybox"
    }
    fn size(&self) -> (f64, String) {
        slab_size(self.dim, self.nx, self.cross_section)
    }
    fn dimension(&self) -> usize {
        self.dim
    }
    fn visit_setup(&mut self, v: &mut Visitor) {
        check_common(v, "dustybox", &mut self.dim, &[1, 2, 3]);
        v.count("nx", &mut self.nx, 8, 1_000_000, "particles along x");
        v.count(
            "cross_section",
            &mut self.cross_section,
            8,
            4096,
            cross_section_doc(),
        );
        v.real(
            "v_gas",
            &mut self.v_gas,
            Range::ANY,
            "initial gas velocity (x)",
        );
        v.real(
            "v_dust",
            &mut self.v_dust,
            Range::ANY,
            "initial dust velocity (x)",
        );
        self.gas.visit(v);
    }
    dusty_physics!();

    fn default_renders(&self) -> Vec<RenderSpec> {
        vec![
            RenderSpec::profile("velocity", Quantity::Vx),
            RenderSpec::profile("dust_fraction", Quantity::DustFraction),
        ]
    }

    fn errors(&self, sim: &AnySimulation) -> Vec<(String, f64)> {
        let m = crate::with_simulation!(sim, s => self.measure(s));
        vec![
            ("delta_v_relative_error".into(), m.delta_v_error),
            ("v_gas".into(), m.v_gas),
            ("v_dust".into(), m.v_dust),
        ]
    }
}

// ---------------------------------------------------------------------------------------------

/// Which particles a set-up makes.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Phase {
    Gas,
    Dust,
    /// One-fluid: the mixture.
    Mixture,
}

/// The dusty wave: a linear sound wave of wavelength 1 in a periodic slab.
#[derive(Clone, Debug, PartialEq)]
pub struct DustyWaveScene {
    pub dim: usize,
    pub nx: usize,
    pub cross_section: usize,
    pub amplitude: f64,
    pub gas: DustyGas,
}

impl Default for DustyWaveScene {
    fn default() -> Self {
        let mut gas = DustyGas::new(1.0, GasLaw::Adiabatic);
        gas.dust.k_drag = vec![1000.0];
        DustyWaveScene {
            dim: 1,
            nx: 128,
            cross_section: 12,
            amplitude: 1e-4,
            gas,
        }
    }
}

/// Errors of a dusty wave against the exact solution: L1 of each field over the particles,
/// divided by the perturbation's amplitude (A ρ for densities, A c_s for velocities).
#[derive(Clone, Copy, Debug, Default)]
pub struct WaveErrors {
    pub rho_gas: f64,
    pub rho_dust: f64,
    pub v_gas: f64,
    pub v_dust: f64,
}

impl WaveErrors {
    /// The largest of the four.
    pub fn max(&self) -> f64 {
        self.rho_gas
            .max(self.rho_dust)
            .max(self.v_gas)
            .max(self.v_dust)
    }
}

impl DustyWaveScene {
    /// The exact wave: with one grain species, or several (each with its own K).
    pub fn exact(&self) -> MultigrainWave {
        let g = &self.gas;
        MultigrainWave {
            rho_gas: g.rho_gas,
            dust: (0..g.dust_to_gas.len())
                .map(|k| (g.rho_gas * g.dust_to_gas[k], g.k_drag(k)))
                .collect(),
            gas: match g.gas {
                GasLaw::Isothermal => WaveGas::Isothermal { cs: g.sound_speed },
                GasLaw::Adiabatic => WaveGas::Adiabatic {
                    gamma: g.gamma,
                    p0: g.rho_gas * g.sound_speed * g.sound_speed / g.gamma,
                },
            },
            wavenumber: 2.0 * PI,
            amplitude: self.amplitude,
        }
    }

    pub fn build(&self) -> Result<AnySimulation, String> {
        self.gas.validate()?;
        match self.dim {
            1 => self.build_dim::<V1>().map(AnySimulation::One),
            2 => self.build_dim::<DVec2>().map(AnySimulation::Two),
            _ => self.build_dim::<DVec3>().map(AnySimulation::Three),
        }
    }

    pub fn build_dim<V: Vector>(&self) -> Result<Simulation<V>, String> {
        let g = &self.gas;
        if g.two_fluid() {
            let (gas, domain) = self.phase::<V>(Phase::Gas, 0.0);
            let (dust, _) = self.phase::<V>(Phase::Dust, 0.5);
            return g.simulate(combine(gas, dust), domain);
        }
        let (p, domain) = self.phase::<V>(Phase::Mixture, 0.0);
        g.simulate(p, domain)
    }

    /// The particles of one phase (or of the mixture, for one-fluid dust) carrying the wave.
    fn phase<V: Vector>(&self, phase: Phase, shift: f64) -> (Particles<V>, Domain<V>) {
        let g = &self.gas;
        let exact = self.exact();
        let (mut x, domain) = slab::<V>(self.nx, self.cross_section, shift);
        let n = x.len();
        let k = exact.wavenumber;
        let a = self.amplitude;
        // Equal masses at density ρ₀(1 + A sin kx): move each lattice point x₀ to the x whose
        // share of the mass, x + (A/k)(1 − cos kx), is x₀'s.
        for p in x.iter_mut() {
            let x0 = p[0];
            let mut xi = x0;
            for _ in 0..50 {
                let f = xi + a / k * (1.0 - (k * xi).cos()) - x0;
                let step = f / (1.0 + a * (k * xi).sin());
                xi -= step;
                if step.abs() < 1e-15 {
                    break;
                }
            }
            p[0] = xi;
        }
        let xs: Vec<f64> = x.iter().map(|p| p[0]).collect();
        let states = exact.states(&xs, 0.0);
        // Density and velocity of the phase at each particle (two-fluid: one species).
        let of = |s: &MultigrainState| match phase {
            Phase::Gas => (s.rho_gas, s.v_gas),
            Phase::Dust => (s.rho_dust[0], s.v_dust[0]),
            Phase::Mixture => {
                let rho = s.rho_gas + s.rho_dust.iter().sum::<f64>();
                let mv = s.rho_gas * s.v_gas
                    + (0..s.rho_dust.len())
                        .map(|k| s.rho_dust[k] * s.v_dust[k])
                        .sum::<f64>();
                (rho, mv / rho)
            }
        };
        let rho0 = match phase {
            Phase::Gas => exact.rho_gas,
            Phase::Dust => exact.dust[0].0,
            Phase::Mixture => exact.rho_gas + exact.dust.iter().map(|d| d.0).sum::<f64>(),
        };
        let volume: f64 = (0..V::DIM).map(|k| domain.max[k] - domain.min[k]).product();
        let m = rho0 * volume / n as f64;
        let hfact = g.hydro().hfact;
        let h: Vec<f64> = states
            .iter()
            .map(|s| hfact * (m / of(s).0).powf(1.0 / V::DIM as f64))
            .collect();
        let mut p = Particles::new(x, vec![m; n], h);
        for (v, s) in p.v.iter_mut().zip(&states) {
            v[0] = of(s).1;
        }
        if g.gas == GasLaw::Adiabatic {
            p.u = Some(states.iter().map(|s| s.u).collect());
        }
        (p, domain)
    }

    /// L1 errors against the exact solution at the simulation's time. Densities are compared
    /// as perturbations about each phase's mean over its particles: a lattice's own SPH density
    /// is off by ~1e-5 of ρ in 2D and 3D (~1e-9 in 1D), which is not the wave's and would swamp
    /// a perturbation of amplitude 1e-4.
    pub fn errors_of<V: Vector>(&self, sim: &Simulation<V>) -> WaveErrors {
        let p = &sim.particles;
        let exact = self.exact();
        let opts = sim.dust_options().expect("a dusty scene has dust");
        let gamma = sim.eos.gamma();
        let ns = exact.dust.len();
        let two_fluid = opts.method == DustMethod::TwoFluid;
        // Per sample: (phase: 0 gas, 1 + k dust species k; particle; density; velocity).
        let mut samples: Vec<(usize, usize, f64, f64)> = Vec::new();
        let mut vd = vec![V::ZERO; ns];
        let mut eps = vec![0.0; ns];
        for i in (0..p.len()).filter(|&i| !p.is_fixed(i)) {
            if two_fluid {
                let phase = usize::from(p.is_dust(i));
                samples.push((phase, i, p.rho[i], p.v[i][0]));
                continue;
            }
            one_fluid::fractions(p, i, &mut eps);
            let eps_total = p.dust_fraction(i);
            let vg = one_fluid::phase_velocities(p, opts, gamma, i, &mut vd);
            samples.push((0, i, (1.0 - eps_total) * p.rho[i], vg[0]));
            for k in 0..ns {
                samples.push((1 + k, i, eps[k] * p.rho[i], vd[k][0]));
            }
        }
        let phases = ns + 1;
        let rho0: Vec<f64> = std::iter::once(exact.rho_gas)
            .chain(exact.dust.iter().map(|d| d.0))
            .collect();
        let (mut count, mut mean) = (vec![0usize; phases], vec![0.0; phases]);
        for &(ph, _, rho, _) in &samples {
            count[ph] += 1;
            mean[ph] += rho;
        }
        let offset: Vec<f64> = (0..phases)
            .map(|ph| mean[ph] / count[ph].max(1) as f64 - rho0[ph])
            .collect();
        let xs: Vec<f64> = samples.iter().map(|s| p.x[s.1][0]).collect();
        let want = exact.states(&xs, sim.time);
        let (mut e_rho, mut e_v) = (vec![0.0; phases], vec![0.0; phases]);
        for (&(ph, _, rho, v), s) in samples.iter().zip(&want) {
            let (rho_x, v_x) = if ph == 0 {
                (s.rho_gas, s.v_gas)
            } else {
                (s.rho_dust[ph - 1], s.v_dust[ph - 1])
            };
            e_rho[ph] += (rho - offset[ph] - rho_x).abs();
            e_v[ph] += (v - v_x).abs();
        }
        let a = self.amplitude;
        let c = exact.sound_speed();
        let l1 =
            |sums: &[f64], ph: usize, scale: f64| sums[ph] / (count[ph].max(1) as f64 * a * scale);
        // The worst species.
        let worst = |sums: &[f64], density: bool| {
            (1..phases)
                .map(|ph| {
                    l1(
                        sums,
                        ph,
                        if density {
                            rho0[ph].max(f64::MIN_POSITIVE)
                        } else {
                            c
                        },
                    )
                })
                .fold(0.0, f64::max)
        };
        WaveErrors {
            rho_gas: l1(&e_rho, 0, rho0[0]),
            rho_dust: worst(&e_rho, true),
            v_gas: l1(&e_v, 0, c),
            v_dust: worst(&e_v, false),
        }
    }
}

impl crate::scenes::Scene for DustyWaveScene {
    fn name(&self) -> &'static str {
        "dustywave"
    }
    fn size(&self) -> (f64, String) {
        slab_size(self.dim, self.nx, self.cross_section)
    }
    fn dimension(&self) -> usize {
        self.dim
    }
    fn visit_setup(&mut self, v: &mut Visitor) {
        check_common(v, "dustywave", &mut self.dim, &[1, 2, 3]);
        v.count(
            "nx",
            &mut self.nx,
            8,
            1_000_000,
            "particles along x (one wavelength)",
        );
        v.count(
            "cross_section",
            &mut self.cross_section,
            8,
            4096,
            cross_section_doc(),
        );
        v.real(
            "amplitude",
            &mut self.amplitude,
            Range::open(0.0, 0.1),
            "relative amplitude A of the seed (linear: keep it small)",
        );
        self.gas.visit(v);
    }
    dusty_physics!();

    fn default_renders(&self) -> Vec<RenderSpec> {
        vec![
            RenderSpec::profile("velocity", Quantity::Vx),
            RenderSpec::profile("gas_density", Quantity::GasDensity),
            RenderSpec::profile("dust_density", Quantity::DustDensity),
        ]
    }

    fn exact_profile(&self, quantity: Quantity) -> Option<ExactProfile> {
        let exact = self.exact();
        // The operator's exponential once per time, not once per point of the curve.
        let cache = std::sync::Mutex::new(None);
        let at = move |x: f64, t: f64| exact.state_cached(&cache, x, t);
        // Two-fluid frames hold the gas particles: their density and velocity are the gas's.
        let two_fluid = self.gas.two_fluid();
        let f: ExactProfile = match quantity {
            Quantity::GasDensity => Arc::new(move |x, t| at(x, t).rho_gas),
            Quantity::DustDensity => Arc::new(move |x, t| at(x, t).rho_dust.iter().sum()),
            Quantity::Density if two_fluid => Arc::new(move |x, t| at(x, t).rho_gas),
            Quantity::Density => Arc::new(move |x, t| {
                let s = at(x, t);
                s.rho_gas + s.rho_dust.iter().sum::<f64>()
            }),
            Quantity::Vx if two_fluid => Arc::new(move |x, t| at(x, t).v_gas),
            Quantity::Vx => Arc::new(move |x, t| {
                let s = at(x, t);
                let rho = s.rho_gas + s.rho_dust.iter().sum::<f64>();
                let mv = s.rho_gas * s.v_gas
                    + (0..s.rho_dust.len())
                        .map(|k| s.rho_dust[k] * s.v_dust[k])
                        .sum::<f64>();
                mv / rho
            }),
            _ => return None,
        };
        Some(f)
    }

    fn errors(&self, sim: &AnySimulation) -> Vec<(String, f64)> {
        let e = crate::with_simulation!(sim, s => self.errors_of(s));
        vec![
            ("L1_rho_gas_over_amplitude".into(), e.rho_gas),
            ("L1_rho_dust_over_amplitude".into(), e.rho_dust),
            ("L1_v_gas_over_amplitude".into(), e.v_gas),
            ("L1_v_dust_over_amplitude".into(), e.v_dust),
        ]
    }
}

// ---------------------------------------------------------------------------------------------

/// The dusty shock tube: isothermal gas with ρ_d = ρ_g on both sides and strong drag.
#[derive(Clone, Debug, PartialEq)]
pub struct DustyShockScene {
    /// Particles across the left half.
    pub nx_left: usize,
    pub rho_gas_right: f64,
    pub boundary_layers: usize,
    pub gas: DustyGas,
}

impl Default for DustyShockScene {
    fn default() -> Self {
        let mut gas = DustyGas::new(0.2, GasLaw::Isothermal);
        gas.dust.k_drag = vec![1000.0];
        DustyShockScene {
            nx_left: 256,
            rho_gas_right: 0.125,
            boundary_layers: 6,
            gas,
        }
    }
}

/// L1 errors of the dusty shock over the free particles, each divided by the field's largest
/// exact value.
#[derive(Clone, Copy, Debug, Default)]
pub struct ShockErrors {
    pub rho_gas: f64,
    pub rho_dust: f64,
    pub v: f64,
}

impl DustyShockScene {
    pub fn exact(&self) -> DustyShock {
        let g = &self.gas;
        DustyShock {
            rho_gas_left: g.rho_gas,
            rho_gas_right: self.rho_gas_right,
            v_left: 0.0,
            v_right: 0.0,
            dust_to_gas: g.dust_to_gas.iter().sum(),
            cs: g.sound_speed,
            x0: 0.0,
        }
    }

    pub fn build(&self) -> Result<AnySimulation, String> {
        self.gas.validate()?;
        if self.gas.gas != GasLaw::Isothermal {
            return Err(
                "dustyshock: the exact solution is for isothermal gas (setup.gas = \
                 \"isothermal\")"
                    .into(),
            );
        }
        self.build_1d().map(AnySimulation::One)
    }

    pub fn build_1d(&self) -> Result<Simulation<V1>, String> {
        let g = &self.gas;
        let d2g: f64 = g.dust_to_gas.iter().sum();
        if g.two_fluid() {
            let gas = self.tube(g.rho_gas, self.rho_gas_right, 0.0);
            let dust = self.tube(g.rho_gas * d2g, self.rho_gas_right * d2g, 0.5);
            return g.simulate(combine(gas, dust), Domain::open());
        }
        let p = self.tube(
            g.rho_gas * (1.0 + d2g),
            self.rho_gas_right * (1.0 + d2g),
            0.0,
        );
        g.simulate(p, Domain::open())
    }

    /// Where the gas ends at each side: the fixed walls' inner faces.
    pub fn gas_ends(&self) -> (f64, f64) {
        let dx_l = 0.5 / self.nx_left as f64;
        let dx_r = dx_l * self.gas.rho_gas / self.rho_gas_right;
        let layers = self.boundary_layers as f64;
        (-0.5 + layers * dx_l, 0.5 - layers * dx_r)
    }

    /// When the exact solution's outermost waves reach the ends of the gas: the rarefaction's
    /// head at the mixture's sound speed, the shock at ρ* v*/(ρ* − ρ_R) (mass conservation
    /// across it, the right state at rest); infinite for a wave moving away.
    pub fn wave_arrivals(&self) -> (f64, f64) {
        let exact = self.exact();
        let c = exact.mixture_sound_speed();
        let (rho_star, v_star) = exact.star();
        let rho_r = exact.rho_gas_right * (1.0 + exact.dust_to_gas);
        let rho_l = exact.rho_gas_left * (1.0 + exact.dust_to_gas);
        // Each side's outer wave: a shock where the star density exceeds that side's.
        let left = if rho_star > rho_l {
            rho_star * v_star / (rho_star - rho_l)
        } else {
            -c
        };
        let right = if rho_star > rho_r {
            rho_star * v_star / (rho_star - rho_r)
        } else {
            c
        };
        let (xl, xr) = self.gas_ends();
        (
            crate::scenes::arrival(xl, left),
            crate::scenes::arrival(xr, right),
        )
    }

    /// Equal-mass particles at density ρ_l | ρ_r with fixed walls, shifted by `shift` spacings.
    fn tube(&self, rho_l: f64, rho_r: f64, shift: f64) -> Particles<V1> {
        let g = &self.gas;
        let dx_l = 0.5 / self.nx_left as f64;
        let m = rho_l * dx_l;
        let dx_r = m / rho_r;
        let nx_right = (0.5 / dx_r).round() as usize;
        let mut x = crate::lattice::line(-0.5 + shift * dx_l, self.nx_left, dx_l);
        x.extend(crate::lattice::line(shift * dx_r, nx_right, dx_r));
        let n = x.len();
        let hfact = g.hydro().hfact;
        let h: Vec<f64> = x
            .iter()
            .map(|p| hfact * m / if p.0 < 0.0 { rho_l } else { rho_r })
            .collect();
        let mut p = Particles::new(x, vec![m; n], h);
        let nb = self.boundary_layers;
        p.kind = crate::particles::tube_walls(n, nb);
        p
    }

    pub fn errors_of(&self, sim: &Simulation<V1>) -> ShockErrors {
        let p = &sim.particles;
        let exact = self.exact();
        let (mut e, mut max) = (ShockErrors::default(), ShockErrors::default());
        let mut count = 0usize;
        let two_fluid = sim
            .dust_options()
            .is_some_and(|d| d.method == DustMethod::TwoFluid);
        let (mut n_gas, mut n_dust) = (0usize, 0usize);
        for i in (0..p.len()).filter(|&i| !p.is_fixed(i)) {
            let s = exact.state(p.x[i].0, sim.time);
            if two_fluid {
                // Each phase against its own density; the velocity of both against the mixture's.
                if p.is_dust(i) {
                    e.rho_dust += (p.rho[i] - s.rho_dust).abs();
                    n_dust += 1;
                } else {
                    e.rho_gas += (p.rho[i] - s.rho_gas).abs();
                    n_gas += 1;
                }
            } else {
                let eps = p.dust_fraction(i);
                e.rho_gas += ((1.0 - eps) * p.rho[i] - s.rho_gas).abs();
                e.rho_dust += (eps * p.rho[i] - s.rho_dust).abs();
                n_gas += 1;
                n_dust += 1;
            }
            // The mixture's velocity is the barycentric one (with strong drag all phases share it).
            e.v += (p.v[i].0 - s.v).abs();
            max.rho_gas = max.rho_gas.max(s.rho_gas);
            max.rho_dust = max.rho_dust.max(s.rho_dust);
            max.v = max.v.max(s.v.abs());
            count += 1;
        }
        let nf = count.max(1) as f64;
        let (ng, nd) = (n_gas.max(1) as f64, n_dust.max(1) as f64);
        ShockErrors {
            rho_gas: e.rho_gas / (ng * max.rho_gas),
            rho_dust: e.rho_dust / (nd * max.rho_dust.max(f64::MIN_POSITIVE)),
            // The star region's |v*| is the largest, even before the particles sample it.
            v: e.v / (nf * max.v.max(exact.star().1.abs()).max(f64::MIN_POSITIVE)),
        }
    }
}

impl crate::scenes::Scene for DustyShockScene {
    fn name(&self) -> &'static str {
        "dustyshock"
    }
    fn size(&self) -> (f64, String) {
        let per_phase = self.nx_left as f64 * (1.0 + self.rho_gas_right / self.gas.rho_gas);
        (
            2.0 * per_phase,
            format!(
                "setup.nx_left = {} and setup.rho_gas_right = {:e}",
                self.nx_left, self.rho_gas_right
            ),
        )
    }
    fn dimension(&self) -> usize {
        1
    }
    fn visit_setup(&mut self, v: &mut Visitor) {
        v.count(
            "nx_left",
            &mut self.nx_left,
            8,
            1_000_000,
            "particles across the left half (x < 0)",
        );
        v.real(
            "rho_gas_right",
            &mut self.rho_gas_right,
            Range::POSITIVE,
            "gas density for x > 0 (setup.rho_gas is the left's)",
        );
        v.count(
            "boundary_layers",
            &mut self.boundary_layers,
            0,
            20,
            "fixed particles at each end",
        );
        self.gas.visit(v);
    }
    dusty_physics!();

    fn default_renders(&self) -> Vec<RenderSpec> {
        vec![
            RenderSpec::profile("gas_density", Quantity::GasDensity),
            RenderSpec::profile("dust_density", Quantity::DustDensity),
            RenderSpec::profile("velocity", Quantity::Vx),
        ]
    }

    fn exact_profile(&self, quantity: Quantity) -> Option<ExactProfile> {
        let exact = self.exact();
        let f: ExactProfile = match quantity {
            Quantity::GasDensity => Arc::new(move |x, t| exact.state(x, t).rho_gas),
            Quantity::DustDensity => Arc::new(move |x, t| exact.state(x, t).rho_dust),
            Quantity::Vx => Arc::new(move |x, t| exact.state(x, t).v),
            _ => return None,
        };
        Some(f)
    }

    fn warnings(&self) -> Vec<String> {
        crate::scenes::tube_warnings(
            "dustyshock",
            self.gas_ends(),
            self.wave_arrivals(),
            self.gas.t_end,
            self.boundary_layers > 0,
        )
    }

    fn errors(&self, sim: &AnySimulation) -> Vec<(String, f64)> {
        let AnySimulation::One(s) = sim else {
            return Vec::new();
        };
        let e = self.errors_of(s);
        vec![
            ("L1_rho_gas".into(), e.rho_gas),
            ("L1_rho_dust".into(), e.rho_dust),
            ("L1_velocity".into(), e.v),
        ]
    }
}
