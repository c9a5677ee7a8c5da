//! One-fluid dust in the terminal-velocity approximation (Laibe & Price 2014; Price & Laibe 2015;
//! several species as Hutchison et al. 2018), evolved as PHANTOM does through s_k = √(ε_k ρ).
//!
//! The particles are the mixture: ρ is the mixture's density, v its barycentric velocity, and the
//! gas has ρ_g = (1 − ε) ρ with ε = Σ_k ε_k. With T = Σ_k ε_k t_k and D_k = (t_k − T)/ρ_g (species
//! k drifts against the barycentre at (t_k − T) ∇P/ρ_g),
//!
//! dv/dt = −∇P/ρ (the hydro force pass, with P = P(ρ_g, u))
//! ds_a/dt = −½ Σ_b (m_b s_b/ρ_b) (D_a + D_b) (P_a − P_b) F̄_ab/r_ab − ½ s_a (∇·v)_a
//! du_a/dt = [hydro terms]/(1 − ε_a) − 1/(2ρ_g,a) Σ_b Σ_k (m_b s_a s_b/ρ_b)(D_a + D_b)(P_a − P_b)(u_a − u_b) F̄_ab/r_ab
//!
//! with F̄ the mean of the two kernel gradients. Each dust sum is antisymmetric in a ↔ b, so the
//! dust mass Σ m ε changes only through the time integration, and the last term is exactly what
//! keeps Σ m (1 − ε) u fixed while dust moves between particles. The hydro terms are divided by
//! (1 − ε) because only the gas holds thermal energy (du/dt = −(P/ρ_g) ∇·v).

use crate::dim::Vector;
use crate::dust::drag::DragState;
use crate::dust::{DustOptions, MAX_SPECIES};
use crate::hydro::force::Neighbour;
use crate::hydro::terms::{Pair, PairTerms};
use crate::parallel::DisjointSlice;
use crate::particles::Particles;
use rayon::prelude::*;

/// What the force pass reads of every particle, rebuilt each evaluation after the EOS.
#[derive(Clone, Debug, Default)]
pub struct OneFluidWork {
    pub species: usize,
    /// Per particle (particle-major): s_k for every species, then D_k = (t_k − T)/ρ_g.
    pub sd: Vec<f64>,
    /// 1/(1 − ε) per particle.
    pub gas_inv: Vec<f64>,
    /// The smallest diffusion timestep C h²/(c_s² T) over the free particles.
    pub dt: f64,
    /// Free particles whose (unlimited) stopping time of some species exceeds h/c_s.
    pub outside: usize,
    /// Free particles.
    pub counted: usize,
}

/// s_k = √(ε_k ρ) for each species of each particle, from dust fractions ε_k.
pub fn s_from_fractions(rho: &[f64], eps: &[Vec<f64>]) -> Vec<f64> {
    let ns = eps.len();
    let mut s = vec![0.0; rho.len() * ns];
    for (i, &r) in rho.iter().enumerate() {
        for (k, e) in eps.iter().enumerate() {
            s[i * ns + k] = (e[i] * r).max(0.0).sqrt();
        }
    }
    s
}

/// Dust fraction of each species at particle `i`.
#[inline]
pub fn fractions<V: Vector>(p: &Particles<V>, i: usize, out: &mut [f64]) {
    let ns = p.dust_species();
    if let Some(s) = p.dust_s() {
        for (k, o) in out.iter_mut().enumerate().take(ns) {
            let sk = s[i * ns + k];
            *o = sk * sk / p.rho[i];
        }
    }
}

/// Fills `work` from the particles after the density pass and the EOS: the pair loop's s and D,
/// 1/(1 − ε), the diffusion timestep and the validity counts.
pub fn prepare<V: Vector>(
    p: &Particles<V>,
    opts: &DustOptions,
    gamma: f64,
    work: &mut OneFluidWork,
) {
    let ns = p.dust_species();
    let n = p.len();
    let s = p.dust_s().expect("one-fluid dust allocates s");
    work.species = ns;
    work.sd.resize(2 * ns * n, 0.0);
    work.gas_inv.resize(n, 0.0);
    let c = opts.diffusion_courant;
    let (dt, outside, counted) = work
        .sd
        .par_chunks_mut(2 * ns)
        .zip(work.gas_inv.par_iter_mut())
        .enumerate()
        .map(|(i, (sd, gas_inv))| {
            let (cs, h) = (p.cs[i], p.h[i]);
            let si = &s[i * ns..(i + 1) * ns];
            let eps = p.dust_fraction(i);
            let rho_gas = (1.0 - eps) * p.rho[i];
            *gas_inv = 1.0 / (1.0 - eps);
            let mut ts = [0.0; MAX_SPECIES];
            let (t_mean, too_long) = stopping_times(p, opts, gamma, i, &mut ts);
            for k in 0..ns {
                sd[k] = si[k];
                sd[ns + k] = (ts[k] - t_mean) / rho_gas;
            }
            if p.is_fixed(i) {
                return (f64::INFINITY, 0, 0);
            }
            let dt = if t_mean > 0.0 {
                c * h * h / (cs * cs * t_mean)
            } else {
                f64::INFINITY
            };
            (dt, usize::from(too_long), 1)
        })
        .reduce(
            || (f64::INFINITY, 0, 0),
            |a, b| (a.0.min(b.0), a.1 + b.1, a.2 + b.2),
        );
    work.dt = dt;
    work.outside = outside;
    work.counted = counted;
}

/// The stopping time of each species at particle `i` (into `ts`, capped at h/c_s with the
/// flux limiter), their mean T = Σ ε_k t_k, and whether any uncapped one exceeds h/c_s (the
/// method's criterion).
fn stopping_times<V: Vector>(
    p: &Particles<V>,
    opts: &DustOptions,
    gamma: f64,
    i: usize,
    ts: &mut [f64; MAX_SPECIES],
) -> (f64, bool) {
    let mut eps = [0.0; MAX_SPECIES];
    fractions(p, i, &mut eps);
    let (rho, cs) = (p.rho[i], p.cs[i]);
    let rho_gas = (1.0 - p.dust_fraction(i)) * rho;
    let crossing = p.h[i] / cs;
    let (mut t_mean, mut too_long) = (0.0, false);
    for k in 0..p.dust_species() {
        let t = opts.stopping_time(
            k,
            &DragState {
                rho_gas,
                rho_dust: eps[k] * rho,
                rho_total: rho,
                cs,
                gamma,
                dv2: 0.0,
            },
        );
        too_long |= t > crossing;
        ts[k] = if opts.flux_limiter {
            t.min(crossing)
        } else {
            t
        };
        t_mean += eps[k] * ts[k];
    }
    (t_mean, too_long)
}

/// The force pass's view of one-fluid dust: the records and where ds/dt goes.
pub struct OneFluidPass<'a> {
    pub work: &'a OneFluidWork,
    /// ds/dt, particle-major like s.
    pub ds: DisjointSlice<'a, f64>,
}

/// One particle's dust sums over its neighbours.
pub struct DustSums {
    ds: [f64; MAX_SPECIES],
    heat: f64,
}

impl DustSums {
    #[inline(always)]
    pub fn new() -> Self {
        DustSums {
            ds: [0.0; MAX_SPECIES],
            heat: 0.0,
        }
    }

    /// Adds neighbour b of particle a: `w` = (m_b/ρ_b)(P_a − P_b) F̄_ab/r_ab, `du` = u_a − u_b.
    #[inline(always)]
    pub fn add(&mut self, work: &OneFluidWork, a: usize, b: usize, w: f64, du: f64) {
        let ns = work.species;
        let (ra, rb) = (
            &work.sd[2 * ns * a..2 * ns * (a + 1)],
            &work.sd[2 * ns * b..2 * ns * (b + 1)],
        );
        for k in 0..ns {
            let t = w * rb[k] * (ra[ns + k] + rb[ns + k]);
            self.ds[k] += t;
            self.heat += ra[k] * t * du;
        }
    }

    /// Writes ds/dt of particle `a` (with the compression term −½ s ∇·v) and returns its dust
    /// heating, to be added to du/dt.
    ///
    /// # Safety
    /// The caller owns particle `a` in this pass.
    #[inline(always)]
    pub unsafe fn finish(&self, pass: &OneFluidPass, a: usize, rho: f64, divv: f64) -> f64 {
        let work = pass.work;
        let ns = work.species;
        for k in 0..ns {
            let s = work.sd[2 * ns * a + k];
            unsafe {
                pass.ds
                    .write(a * ns + k, -0.5 * self.ds[k] - 0.5 * s * divv)
            };
        }
        -0.5 * self.heat * work.gas_inv[a] / rho
    }
}

/// One-fluid dust's terms in the force pass: ds/dt and the dust heating.
impl PairTerms for OneFluidPass<'_> {
    type Sums = DustSums;

    #[inline(always)]
    fn start(&self) -> DustSums {
        DustSums::new()
    }

    #[inline(always)]
    fn add<V: Vector>(&self, sums: &mut DustSums, pair: &Pair<'_, V>) {
        let (me, nb) = (pair.me, pair.nb);
        let w = nb.m / nb.rho * (me.p - nb.p) * 0.5 * (pair.fa + pair.fb) * pair.rinv;
        sums.add(self.work, pair.i, pair.j, w, me.u - nb.u);
    }

    #[inline(always)]
    unsafe fn finish<V: Vector>(
        &self,
        sums: &DustSums,
        i: usize,
        me: &Neighbour<V>,
        divv: &[f64],
        _acc: &mut V,
        dudt: &mut f64,
    ) {
        // SAFETY: the caller owns i.
        let heat = unsafe { sums.finish(self, i, me.rho, divv[i]) };
        // Only the gas holds thermal energy: the hydro terms heat a fraction 1 − ε of the
        // particle's mass.
        *dudt = *dudt * self.work.gas_inv[i] + heat;
    }

    #[inline(always)]
    unsafe fn fixed(&self, i: usize) {
        let ns = self.work.species;
        for k in 0..ns {
            // SAFETY: the caller owns i.
            unsafe { self.ds.write(i * ns + k, 0.0) };
        }
    }
}

impl Default for DustSums {
    fn default() -> Self {
        Self::new()
    }
}

/// The velocities of the gas and of each species at particle `i`, from the barycentric velocity
/// and the terminal drift (t_k − T)∇P/ρ_g, with ∇P/ρ = −a (the pressure force is the particle's
/// whole acceleration in a dusty-gas scene without other forces; the viscosity's share is
/// included, which is small away from shocks). Returns v_gas and fills `v_dust`.
pub fn phase_velocities<V: Vector>(
    p: &Particles<V>,
    opts: &DustOptions,
    gamma: f64,
    i: usize,
    v_dust: &mut [V],
) -> V {
    let ns = p.dust_species();
    let mut eps = [0.0; MAX_SPECIES];
    fractions(p, i, &mut eps);
    let eps_total = p.dust_fraction(i);
    let mut ts = [0.0; MAX_SPECIES];
    let (t_mean, _) = stopping_times(p, opts, gamma, i, &mut ts);
    // ∇P/ρ_g = −a ρ/ρ_g.
    let grad_p_on_rho_gas = p.a[i] * (-1.0 / (1.0 - eps_total));
    let mut v_gas = p.v[i];
    for k in 0..ns {
        let drift = grad_p_on_rho_gas * (ts[k] - t_mean);
        v_dust[k] = p.v[i] + drift;
        // ρ v = ρ_g v_g + Σ ρ_k v_k.
        v_gas -= drift * (eps[k] / (1.0 - eps_total));
    }
    v_gas
}
