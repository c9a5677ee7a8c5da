//! Sink particles: point masses that pull on the gas and on each other, feel the gas's pull, and
//! swallow the gas that falls inside their accretion radius bound to them (Bate, Bonnell & Price
//! 1995; PHANTOM's form, Price et al. 2018 §2.8). G = 1.
//!
//! Gravity between a sink and a gas particle is softened with the cubic-spline kernel over the
//! sink's `softening` radius (exactly Newtonian beyond it: a planet's pull on the disc is
//! Keplerian outside its softening); between sinks over `[sinks] softening` (0: Newtonian).
//!
//! **Integration** (symplectic for a fixed n, as PHANTOM's `step_extern`): the gas's pull on the
//! sinks is the slow force and goes with the gas's kicks; the sinks' pull on each other and the
//! central mass's are the fast forces, integrated by `n` leapfrog substeps inside the drift,
//! `n = ⌈dt / dt_sinks⌉` from the step's start, dt_sinks = C / √(G (M_i + M_j) g(r_ij)) over pairs
//! with C `[sinks] timestep_factor` (and the central mass's C/Ω, with its own `timestep_factor`).
//! With n = 1 this is the ordinary kick–drift–kick.
//!
//! **Accretion** happens between the drift and the force evaluation (as PHANTOM does), so each
//! accreted particle's pair forces were applied to both sides in the opening kick and to neither
//! in the closing one: mass, linear and angular momentum of gas plus sinks are conserved to
//! round-off. A particle is accreted by a sink if it lies inside that sink's accretion radius,
//! is bound to it (½|Δv|² + G(M + m) φ(|Δx|) < 0, φ the softened potential per unit mass) and has
//! less specific angular momentum about it than a circular orbit at the accretion radius
//! (|Δx × Δv|² < G M r_acc), so gas that would orbit out again is left alone; of several such
//! sinks, the one it is most bound to. The sink moves to the pair's centre of
//! mass with its momentum, and the angular momentum of the particle's motion about it goes into
//! the sink's spin; the energy the merger dissipates is kept in [`SinkRun::dissipated`] (the
//! diagnostics add it back, so the total energy is still a check of the integration).
//!
//! [`plugin`] is the sinks' part in a run: where in the step each of these happens.

pub mod creation;
pub mod plugin;

use crate::dim::{Vector, from_dvec3};
use crate::external::ExternalForces;
use crate::particles::Particles;
use glam::DVec3;
use rayon::prelude::*;

/// One sink particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sink {
    pub m: f64,
    pub x: DVec3,
    pub v: DVec3,
    /// Gas inside this radius, bound to the sink, is accreted (0: the sink accretes nothing).
    pub accretion_radius: f64,
    /// The radius within which its pull on the gas is softened (Newtonian beyond; 0: never).
    pub softening: f64,
    /// Angular momentum accreted about itself (part of the total angular momentum).
    pub spin: DVec3,
    pub accreted_mass: f64,
    /// The part of `accreted_mass` that was dust.
    pub accreted_dust_mass: f64,
    pub accreted_count: u64,
    /// When it formed from the gas (`None`: it was there from the start).
    pub formed_at: Option<f64>,
}

impl Sink {
    /// A sink of mass `m` at `x` moving with `v`, not yet having accreted anything.
    pub fn new(m: f64, x: DVec3, v: DVec3, accretion_radius: f64, softening: f64) -> Sink {
        Sink {
            m,
            x,
            v,
            accretion_radius,
            softening,
            spin: DVec3::ZERO,
            accreted_mass: 0.0,
            accreted_dust_mass: 0.0,
            accreted_count: 0,
            formed_at: None,
        }
    }

    /// Checks the sink's values; `k` (from 1) names it in the message.
    pub fn validate(&self, k: usize) -> Result<(), String> {
        let finite = self.x.is_finite() && self.v.is_finite();
        if !(self.m > 0.0 && self.m.is_finite() && finite) {
            return Err(format!(
                "sink {k}: mass must be > 0 and position and velocity finite, got m = {}, x = {}, \
                 v = {}",
                self.m, self.x, self.v
            ));
        }
        for (name, v) in [
            ("accretion_radius", self.accretion_radius),
            ("softening", self.softening),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("sink {k}: {name} must be ≥ 0, got {v}"));
            }
        }
        Ok(())
    }
}

/// The `[sinks]` options: how sinks pull on each other and how they are substepped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SinkOptions {
    /// Softening radius of sink–sink gravity (0: Newtonian).
    pub softening: f64,
    /// C in the sinks' timestep C/Ω (and in the gas's C √(r/|a|) near a sink).
    pub timestep_factor: f64,
    /// The most substeps of the sinks' orbits per gas step: the gas step is shortened to keep
    /// within it.
    pub max_substeps: u32,
    /// Sinks born from the gas ([`creation`]).
    pub creation: CreationOptions,
}

/// When gas becomes a sink (Bate, Bonnell & Price 1995): the `[sinks]` keys of [`creation`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CreationOptions {
    pub create: bool,
    /// The density a particle must exceed.
    pub rho_crit: f64,
    /// The new sinks' accretion radius h_acc: the candidate's neighbourhood, and the radius
    /// within which they swallow gas.
    pub accretion_radius: f64,
    /// The largest thermal over gravitational energy α of the neighbourhood.
    pub alpha_max: f64,
    /// The largest α + β, β its rotational over gravitational energy.
    pub alpha_beta_max: f64,
    /// No sink forms closer than this to another (PHANTOM's r_crit); `None`: 2 h_acc.
    pub min_separation: Option<f64>,
}

impl CreationOptions {
    /// The closest a new sink may form to an existing one.
    pub fn separation(&self) -> f64 {
        self.min_separation.unwrap_or(2.0 * self.accretion_radius)
    }
}

impl Default for CreationOptions {
    fn default() -> Self {
        CreationOptions {
            create: false,
            rho_crit: 1e10,
            accretion_radius: 0.0,
            alpha_max: 0.5,
            alpha_beta_max: 1.0,
            min_separation: None,
        }
    }
}

impl Default for SinkOptions {
    fn default() -> Self {
        SinkOptions {
            softening: 0.0,
            timestep_factor: 0.25,
            max_substeps: 1000,
            creation: CreationOptions::default(),
        }
    }
}

impl crate::options::Section for SinkOptions {
    fn name(&self) -> &'static str {
        "sinks"
    }

    fn doc(&self) -> &'static str {
        "Sink particles: their gravity on each other and their substeps"
    }

    fn visit(&mut self, v: &mut crate::options::Visitor) {
        use crate::options::Range;
        v.real(
            "softening",
            &mut self.softening,
            Range::NON_NEGATIVE,
            "softening radius of sink–sink gravity (0: Newtonian)",
        );
        v.real(
            "timestep_factor",
            &mut self.timestep_factor,
            Range::closed(1e-6, 1.0),
            "C in the sinks' step C/Ω (substeps) and the gas's C √(r/|a|) near a sink",
        );
        let mut most = self.max_substeps as usize;
        v.count(
            "max_substeps",
            &mut most,
            1,
            1_000_000,
            "most substeps of the sinks per gas step (the gas step is shortened to keep within it)",
        );
        self.max_substeps = most as u32;
        let c = &mut self.creation;
        v.flag(
            "create",
            &mut c.create,
            "gas becomes sinks where it collapses (Bate, Bonnell & Price 1995): above rho_crit, \
             converging, at its neighbourhood's potential minimum, and bound (needs [gravity])",
        );
        v.real(
            "rho_crit",
            &mut c.rho_crit,
            Range::POSITIVE,
            "the density a particle must exceed to become a sink",
        );
        v.real(
            "accretion_radius",
            &mut c.accretion_radius,
            Range::NON_NEGATIVE,
            "h_acc of the sinks born from the gas: the neighbourhood tested, and the radius they \
             swallow gas within (a candidate's 2h must lie inside it)",
        );
        v.real(
            "alpha_max",
            &mut c.alpha_max,
            Range::POSITIVE,
            "largest thermal over gravitational energy α of the neighbourhood (1/2)",
        );
        v.real(
            "alpha_beta_max",
            &mut c.alpha_beta_max,
            Range::POSITIVE,
            "largest α + β, β the rotational over gravitational energy (1)",
        );
        v.optional_real(
            "min_separation",
            &mut c.min_separation,
            Range::NON_NEGATIVE,
            "no sink forms closer than this to another (PHANTOM's r_crit); \"default\" takes \
             twice accretion_radius",
        );
    }
}

impl SinkOptions {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.softening >= 0.0 && self.softening.is_finite()) {
            return Err(format!(
                "sinks.softening must be ≥ 0, got {}",
                self.softening
            ));
        }
        if !(self.timestep_factor > 0.0 && self.timestep_factor <= 1.0) {
            return Err(format!(
                "sinks.timestep_factor must be in (0, 1], got {}",
                self.timestep_factor
            ));
        }
        if self.max_substeps == 0 {
            return Err("sinks.max_substeps must be ≥ 1".into());
        }
        let c = &self.creation;
        if c.create {
            if !(c.rho_crit > 0.0 && c.rho_crit.is_finite()) {
                return Err(format!("sinks.rho_crit must be > 0, got {}", c.rho_crit));
            }
            if !(c.accretion_radius > 0.0 && c.accretion_radius.is_finite()) {
                return Err(format!(
                    "sinks.accretion_radius must be > 0 to create sinks, got {}",
                    c.accretion_radius
                ));
            }
            for (key, v) in [
                ("alpha_max", c.alpha_max),
                ("alpha_beta_max", c.alpha_beta_max),
            ] {
                if !(v > 0.0 && v.is_finite()) {
                    return Err(format!("sinks.{key} must be > 0, got {v}"));
                }
            }
        }
        Ok(())
    }
}

/// The softened pull at separation² `r2` with softening radius `eps`: (g, φ) such that the
/// acceleration towards a mass M is M g Δx and its potential M φ. Cubic-spline softening
/// (Price & Monaghan 2007) with support `eps` (h = eps/2): exactly 1/r³ and −1/r beyond it.
#[inline]
pub fn pull(r2: f64, eps: f64) -> (f64, f64) {
    if r2 >= eps * eps {
        let inv_r = 1.0 / r2.sqrt();
        return (inv_r * inv_r * inv_r, -inv_r);
    }
    let h = 0.5 * eps;
    let q = r2.sqrt() / h;
    let (q2, q3) = (q * q, q * q * q);
    // f(q)/q (the force over r in units of 1/h³) and the potential in units of 1/h.
    let (f_over_q, phi) = if q < 1.0 {
        (
            4.0 / 3.0 - 1.2 * q2 + 0.5 * q3,
            2.0 / 3.0 * q2 - 0.3 * q2 * q2 + 0.1 * q2 * q3 - 1.4,
        )
    } else {
        (
            8.0 / 3.0 - 3.0 * q + 1.2 * q2 - q3 / 6.0 - 1.0 / (15.0 * q3),
            4.0 / 3.0 * q2 - q3 + 0.3 * q2 * q2 - q2 * q3 / 30.0 - 1.6 + 1.0 / (15.0 * q),
        )
    };
    (f_over_q / (h * h * h), phi / h)
}

/// The sinks of a run and their integrator state.
#[derive(Clone, Debug, PartialEq)]
pub struct SinkRun {
    pub list: Vec<Sink>,
    pub options: SinkOptions,
    /// Each sink's acceleration from the gas at the last force evaluation (the slow force).
    pub a_gas: Vec<DVec3>,
    /// Energy dissipated by mergers so far.
    pub dissipated: f64,
    /// Substeps of the last step, and the sinks' own timestep.
    pub substeps: u32,
    pub dt: f64,
}

/// Gas particles per chunk of the gas–sink pass (fixed, so that the sums are the same for any
/// thread count).
const CHUNK: usize = 2048;

impl SinkRun {
    pub fn new(list: Vec<Sink>, options: SinkOptions) -> SinkRun {
        let n = list.len();
        SinkRun {
            list,
            options,
            a_gas: vec![DVec3::ZERO; n],
            dissipated: 0.0,
            substeps: 1,
            dt: f64::INFINITY,
        }
    }

    /// The accelerations of the sinks from each other and from the central mass, and their
    /// timestep C/√(G M g) over pairs (and about the central mass).
    fn fast(&self, external: Option<&ExternalForces>, a: &mut Vec<DVec3>) -> f64 {
        let s = &self.list;
        a.clear();
        a.resize(s.len(), DVec3::ZERO);
        let c = self.options.timestep_factor;
        let mut dt = f64::INFINITY;
        for i in 0..s.len() {
            for j in i + 1..s.len() {
                let d = s[j].x - s[i].x;
                let (g, _) = pull(d.length_squared(), self.options.softening);
                a[i] += d * (s[j].m * g);
                a[j] -= d * (s[i].m * g);
                dt = dt.min(c / ((s[i].m + s[j].m) * g).sqrt());
            }
            if let Some(ext) = external {
                let (g, _) = ext.gravity(s[i].x);
                a[i] += g;
                dt = dt.min(ext.timestep(s[i].x, g));
            }
        }
        dt
    }

    /// The sinks' timestep (for the gas step's limit: `max_substeps` of them).
    pub fn update_timestep(&mut self, external: Option<&ExternalForces>) -> f64 {
        let mut a = Vec::new();
        self.dt = self.fast(external, &mut a);
        self.dt
    }

    /// The opening half kick by the gas, then the drift over `dt`: `n` leapfrog substeps in the
    /// sinks' own field and the central mass's.
    pub fn open_and_drift(&mut self, half: f64, dt: f64, external: Option<&ExternalForces>) {
        for (s, a) in self.list.iter_mut().zip(&self.a_gas) {
            s.v += *a * half;
        }
        let mut a = Vec::new();
        let dt_fast = self.fast(external, &mut a);
        let n = if dt_fast.is_finite() {
            ((dt / dt_fast).ceil() as u32).clamp(1, self.options.max_substeps)
        } else {
            1
        };
        let sub = dt / n as f64;
        for _ in 0..n {
            for (s, a) in self.list.iter_mut().zip(&a) {
                s.v += *a * (0.5 * sub);
                s.x += s.v * sub;
            }
            self.fast(external, &mut a);
            for (s, a) in self.list.iter_mut().zip(&a) {
                s.v += *a * (0.5 * sub);
            }
        }
        self.substeps = n;
    }

    /// The closing half kick by the gas.
    pub fn close(&mut self, half: f64) {
        for (s, a) in self.list.iter_mut().zip(&self.a_gas) {
            s.v += *a * half;
        }
    }

    /// Adds the sinks' pull to the free particles' accelerations and returns the sinks'
    /// accelerations from those particles, and the particles' shortest timestep C √(r/|a|) near
    /// a sink.
    pub fn pull_on_gas<V: Vector>(&self, p: &mut Particles<V>) -> (Vec<DVec3>, f64) {
        let back = self.gas_pull(p);
        let kinds = p.kind.as_deref();
        let x = &p.x;
        let dt =
            p.a.par_iter_mut()
                .enumerate()
                .map(|(i, a)| {
                    if kinds.is_some_and(|k| k[i].is_fixed()) {
                        return f64::INFINITY;
                    }
                    let (acc, dt) = self.pull_at(x[i].to_dvec3());
                    *a += from_dvec3::<V>(acc);
                    dt
                })
                .reduce(|| f64::INFINITY, f64::min);
        (back, dt)
    }

    /// The sinks' pull on a gas particle at `x`, and its timestep C √(r/|a|) near them (for
    /// individual timesteps, where each particle is evaluated on its own).
    pub fn pull_at(&self, x: DVec3) -> (DVec3, f64) {
        let c = self.options.timestep_factor;
        let mut acc = DVec3::ZERO;
        let mut dt = f64::INFINITY;
        for s in &self.list {
            let d = x - s.x;
            let r2 = d.length_squared();
            let (g, _) = pull(r2, s.softening);
            let a = d * (-s.m * g);
            acc += a;
            let a_len = a.length();
            if a_len > 0.0 {
                dt = dt.min(c * (r2.sqrt() / a_len).sqrt());
            }
        }
        (acc, dt)
    }

    /// The gas's pull on the sinks from the free particles where they are now, summed in fixed
    /// chunks (for individual timesteps: every substep, with the inactive particles at their
    /// drifted positions).
    pub fn gas_pull<V: Vector>(&self, p: &Particles<V>) -> Vec<DVec3> {
        let ns = self.list.len();
        let list = &self.list;
        let chunks: Vec<Vec<DVec3>> = (0..p.len())
            .collect::<Vec<_>>()
            .par_chunks(CHUNK)
            .map(|c| {
                let mut back = vec![DVec3::ZERO; ns];
                for &i in c.iter().filter(|&&i| !p.is_fixed(i)) {
                    let xi = p.x[i].to_dvec3();
                    for (s, b) in list.iter().zip(back.iter_mut()) {
                        let d = xi - s.x;
                        let (g, _) = pull(d.length_squared(), s.softening);
                        *b += d * (p.m[i] * g);
                    }
                }
                back
            })
            .collect();
        let mut back = vec![DVec3::ZERO; ns];
        for b in chunks {
            for (t, b) in back.iter_mut().zip(b) {
                *t += b;
            }
        }
        back
    }

    /// The force evaluation's part: the sinks' pull added to the gas, the gas's pull on the
    /// sinks kept for their kicks. Returns the gas's timestep near the sinks and the gas step's
    /// limit from the sinks' substeps.
    pub fn gravity<V: Vector>(
        &mut self,
        p: &mut Particles<V>,
        external: Option<&ExternalForces>,
    ) -> f64 {
        let (a_gas, dt) = self.pull_on_gas(p);
        self.a_gas = a_gas;
        let dt_sinks = self.update_timestep(external);
        dt.min(dt_sinks * self.options.max_substeps as f64)
    }

    /// Total energy of gas and sinks together (kinetic, thermal, the gas's and sinks' potential in
    /// each other's field and the central mass's), summed in fixed chunks: used before and after
    /// the mergers, between the drift and the closing kick, to measure what they dissipated. The
    /// velocities are those predicted for the step's end, v + a `half` (the half-step velocity
    /// would bias the measure by v·a dt/2 per particle, large for gas falling in).
    pub fn energy<V: Vector>(
        &self,
        p: &Particles<V>,
        external: Option<&ExternalForces>,
        half: f64,
    ) -> f64 {
        let gas: f64 = (0..p.len())
            .collect::<Vec<_>>()
            .par_chunks(CHUNK)
            .map(|c| {
                c.iter()
                    .filter(|&&i| !p.is_fixed(i))
                    .map(|&i| particle_energy(p, i, &self.list, external, half))
                    .sum::<f64>()
            })
            .collect::<Vec<f64>>()
            .iter()
            .sum();
        let kinetic: f64 = self
            .list
            .iter()
            .zip(&self.a_gas)
            .map(|(s, a)| 0.5 * s.m * (s.v + *a * half).length_squared())
            .sum();
        gas + kinetic + self.own_potential(external)
    }

    /// The sinks' potential energy in each other's field and the central mass's.
    pub fn own_potential(&self, external: Option<&ExternalForces>) -> f64 {
        let s = &self.list;
        let mut e = 0.0;
        for i in 0..s.len() {
            if let Some(ext) = external {
                e += s[i].m * ext.gravity(s[i].x).1;
            }
            for j in i + 1..s.len() {
                let (_, phi) = pull((s[j].x - s[i].x).length_squared(), self.options.softening);
                e += s[i].m * s[j].m * phi;
            }
        }
        e
    }

    /// The potential energy per unit mass of a gas particle at `x` in the sinks' field.
    pub fn potential_at(&self, x: DVec3) -> f64 {
        self.list
            .iter()
            .map(|s| s.m * pull((x - s.x).length_squared(), s.softening).1)
            .sum()
    }

    /// Finds the free particles to accrete: (particle, sink) pairs in particle order.
    pub fn candidates<V: Vector>(&self, p: &Particles<V>) -> Vec<(usize, usize)> {
        let list = &self.list;
        if list.iter().all(|s| s.accretion_radius == 0.0) {
            return Vec::new();
        }
        (0..p.len())
            .into_par_iter()
            .filter_map(|i| {
                if p.is_fixed(i) {
                    return None;
                }
                let (xi, vi) = (p.x[i].to_dvec3(), p.v[i].to_dvec3());
                let mut best: Option<(usize, f64)> = None;
                for (k, s) in list.iter().enumerate() {
                    let d = xi - s.x;
                    let r2 = d.length_squared();
                    if r2 >= s.accretion_radius * s.accretion_radius {
                        continue;
                    }
                    let dv = vi - s.v;
                    // The pair's energy in the softened potential the particle feels.
                    let phi = pull(r2, s.softening).1;
                    let energy = 0.5 * dv.length_squared() + (s.m + p.m[i]) * phi;
                    let j2 = d.cross(dv).length_squared();
                    if energy < 0.0
                        && j2 < s.m * s.accretion_radius
                        && best.is_none_or(|(_, e)| energy < e)
                    {
                        best = Some((k, energy));
                    }
                }
                best.map(|(k, _)| (i, k))
            })
            .collect()
    }

    /// Merges particle `i` into sink `k`: mass, momentum and angular momentum added exactly. The
    /// sink's acceleration becomes the pair's mass-weighted one (until the force evaluation
    /// replaces it), so that its predicted velocity is the pair's.
    pub fn merge<V: Vector>(&mut self, p: &Particles<V>, i: usize, k: usize) {
        let s = &mut self.list[k];
        let a = &mut self.a_gas[k];
        *a = (*a * s.m + p.a[i].to_dvec3() * p.m[i]) / (s.m + p.m[i]);
        let (m, x, v) = (p.m[i], p.x[i].to_dvec3(), p.v[i].to_dvec3());
        let before = s.x.cross(s.v) * s.m + x.cross(v) * m;
        let mass = s.m + m;
        s.x = (s.x * s.m + x * m) / mass;
        s.v = (s.v * s.m + v * m) / mass;
        s.m = mass;
        s.spin += before - s.x.cross(s.v) * mass;
        s.accreted_mass += m;
        s.accreted_dust_mass += if p.is_dust(i) {
            m
        } else {
            m * p.dust_fraction(i)
        };
        s.accreted_count += 1;
    }
}

/// ½ m v² + m (1 − ε) u + m (φ_sinks + φ_external) of particle `i`, with v + a `half` for v.
fn particle_energy<V: Vector>(
    p: &Particles<V>,
    i: usize,
    sinks: &[Sink],
    external: Option<&ExternalForces>,
    half: f64,
) -> f64 {
    let x = p.x[i].to_dvec3();
    let eps = p.dust_fraction(i);
    let u = p.u.as_ref().map_or(0.0, |u| u[i]) * (1.0 - eps);
    let phi: f64 = sinks
        .iter()
        .map(|s| s.m * pull((x - s.x).length_squared(), s.softening).1)
        .sum::<f64>()
        + external.map_or(0.0, |e| e.gravity(x).1);
    let v = p.v[i] + p.a[i] * half;
    p.m[i] * (0.5 * v.length_squared() + u + phi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_softened_pull_is_the_derivative_of_its_potential_and_newtonian_beyond_the_softening() {
        let eps = 0.4;
        for k in 1..200 {
            let r = k as f64 * 0.0025;
            let (g, _) = pull(r * r, eps);
            let dr = 1e-6;
            let (_, p1) = pull((r + dr).powi(2), eps);
            let (_, p0) = pull((r - dr).powi(2), eps);
            // a = −dφ/dr r̂ = −g r r̂ (towards the mass).
            let dphi = (p1 - p0) / (2.0 * dr);
            assert!((dphi - g * r).abs() < 1e-6 * (1.0 + g * r), "r = {r}");
            if r >= eps {
                assert!((g - 1.0 / r.powi(3)).abs() < 1e-12 / r.powi(3));
            }
        }
        // Continuous at the softening radius and finite at the centre.
        let (g0, p0) = pull(0.0, eps);
        assert!((g0 - 4.0 / 3.0 / 0.2f64.powi(3)).abs() < 1e-9 && (p0 + 1.4 / 0.2).abs() < 1e-12);
        let (g1, p1) = pull((eps * (1.0 - 1e-12)).powi(2), eps);
        assert!((g1 * eps.powi(3) - 1.0).abs() < 1e-9 && (p1 * eps + 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_merger_keeps_mass_momentum_and_angular_momentum() {
        let mut p =
            Particles::<DVec3>::new(vec![DVec3::new(1.05, 0.02, -0.01)], vec![1e-3], vec![0.01]);
        p.v[0] = DVec3::new(0.1, 0.9, 0.05);
        let sink = Sink::new(
            1.0,
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
            0.1,
            0.0,
        );
        let mut run = SinkRun::new(vec![sink], SinkOptions::default());
        assert_eq!(run.candidates(&p), vec![(0, 0)]);
        let total = |s: &Sink, with_particle: bool| {
            let (mut m, mut q, mut l) = (s.m, s.v * s.m, s.x.cross(s.v) * s.m + s.spin);
            if with_particle {
                m += p.m[0];
                q += p.v[0] * p.m[0];
                l += p.x[0].cross(p.v[0]) * p.m[0];
            }
            (m, q, l)
        };
        let before = total(&run.list[0], true);
        run.merge(&p, 0, 0);
        let after = total(&run.list[0], false);
        assert!((before.0 - after.0).abs() < 1e-15);
        assert!((before.1 - after.1).length() < 1e-15);
        assert!((before.2 - after.2).length() < 1e-15);
        assert!(run.list[0].spin.length() > 0.0 && run.list[0].accreted_count == 1);
    }
}
