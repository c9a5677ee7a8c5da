//! The momentum and energy equations of grad-h SPH with shock capturing (Price et al. 2018,
//! eqs. 34–43):
//!
//! dv_a/dt = −Σ_b m_b [ (P_a + q^a_ab)/(ρ_a² Ω_a) F_ab(h_a) + (P_b + q^b_ab)/(ρ_b² Ω_b) F_ab(h_b) ] r̂_ab
//! du_a/dt = Σ_b m_b (P_a + q^a_ab)/(ρ_a² Ω_a) (v_ab·r̂_ab) F_ab(h_a) + conductivity
//!
//! with F = ∂W/∂r, q^a_ab = −½ ρ_a v_sig,a (v_ab·r̂_ab) for approaching pairs, v_sig,a = α_a c_a + β
//! |v_ab·r̂_ab|, and conductivity Σ m_b α_u v_sig^u (u_a − u_b) ½ [F(h_a)/(Ω_a ρ_a) + F(h_b)/(Ω_b ρ_b)],
//! v_sig^u = sqrt(|P_a − P_b| / ρ̄_ab). Every pair term is antisymmetric in a ↔ b, so momentum is
//! conserved to round-off and the q terms' work reappears exactly as heat.

use crate::boundary::Domain;
use crate::dim::{Vector, pow_dim};
use crate::hydro::terms::{Pair, PairTerms};
use crate::hydro::{Active, ShockCapturing};
use crate::parallel::{DisjointSlice, PerThread, with_wide_vectors};
use crate::particles::Particles;
use crate::timestep::{TimestepOptions, particle_dt};
use crate::tree::{Candidates, Tree};
use phasma_render::KernelShape;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// Per-thread buffers of the force pass.
#[derive(Default)]
pub struct ForceScratch<V: Vector> {
    stack: Vec<u32>,
    cand: Candidates<V>,
    /// Squared distances from the current particle to every candidate.
    r2: Vec<f64>,
    /// (R h_j)² of every candidate, gathered once per leaf.
    reach2: Vec<f64>,
    /// Slots of the candidates that interact with the current particle.
    pairs: Vec<u32>,
}

/// Everything the pair loop reads of a neighbour, interleaved in one record so that a neighbour
/// costs one or two cache lines instead of one per array. Rebuilt every evaluation (O(N)), after
/// the tree order is fixed, so it is never permuted.
#[derive(Clone, Copy, Debug, Default)]
pub struct Neighbour<V: Vector> {
    pub v: V,
    pub m: f64,
    /// (R h)²: the neighbour's own kernel reach.
    pub reach2: f64,
    pub inv_h: f64,
    /// σ_d / h^(d+1): F = that × df/dq.
    pub grad_norm: f64,
    /// P / (ρ² Ω).
    pub pro2: f64,
    /// 1 / (ρ Ω).
    pub inv_rho_omega: f64,
    pub rho: f64,
    pub p: f64,
    pub cs: f64,
    pub alpha: f64,
    pub u: f64,
}

/// Per-particle records for the pair loop, reused from step to step.
#[derive(Default, Debug, Clone)]
pub struct ForceWork<V: Vector> {
    records: Vec<Neighbour<V>>,
}

/// Counters from one force pass.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ForceStats {
    /// Interacting pairs (counted from each side).
    pub pairs: u64,
    /// Candidates examined.
    pub candidates: u64,
}

impl ForceStats {
    fn add(mut self, o: ForceStats) -> ForceStats {
        self.pairs += o.pairs;
        self.candidates += o.candidates;
        self
    }
}

/// The timestep limiter of individual timesteps (Saitoh & Makino 2009), applied in the force pass
/// where each particle's neighbours are at hand: every computed particle i, with stable step
/// dt_i, bounds each neighbour j to 2 dt_i.
pub struct Limiter<'a> {
    pub timestep: &'a TimestepOptions,
    /// The step each particle is on (its last one for those computed now).
    pub step: &'a [f64],
    /// In and out: the bound on each particle's next step from its neighbours, as f64 bits
    /// (positive floats order like their bits, so an atomic minimum on the bits is a minimum on
    /// the values, and the result does not depend on the order of the threads).
    pub bound: &'a [AtomicU64],
}

/// Computes a, du/dt (when u is evolved) and the Courant signal speed of every free particle (or
/// of the `active` ones). Needs ρ, Ω, P, c_s from the density pass and the tree's hmax refitted
/// to the current h. `pair_courant` (individual timesteps) makes the Courant signal speed take
/// the pair's faster sound speed. `terms` are the modules' pair terms ([`NoTerms`] for the hydro
/// alone); `separate_kinds` keeps the pairs to one particle kind (two-fluid dust).
///
/// [`NoTerms`]: crate::hydro::terms::NoTerms
#[allow(clippy::too_many_arguments)]
pub fn compute<V: Vector, K: KernelShape, T: PairTerms>(
    p: &mut Particles<V>,
    tree: &Tree<V>,
    domain: &Domain<V>,
    shock: &ShockCapturing,
    work: &mut ForceWork<V>,
    scratch: &PerThread<ForceScratch<V>>,
    active: Option<&Active>,
    limiter: Option<&Limiter>,
    pair_courant: bool,
    terms: &T,
    separate_kinds: bool,
) -> ForceStats {
    let norm = K::NORM[V::DIM - 1];
    let r2k = K::RADIUS * K::RADIUS;
    let alpha_fixed = shock.alpha_max;
    {
        let p = &*p;
        (0..p.len())
            .into_par_iter()
            .map(|i| {
                let (h, rho) = (p.h[i], p.rho[i]);
                let ro = rho * p.omega[i];
                let inv_h = 1.0 / h;
                Neighbour {
                    v: p.v[i],
                    m: p.m[i],
                    reach2: r2k * h * h,
                    inv_h,
                    grad_norm: norm * inv_h / pow_dim::<V>(h),
                    pro2: p.p[i] / (ro * rho),
                    inv_rho_omega: 1.0 / ro,
                    rho,
                    p: p.p[i],
                    cs: p.cs[i],
                    alpha: p.alpha.as_ref().map_or(alpha_fixed, |a| a[i]),
                    u: p.u.as_ref().map_or(0.0, |u| u[i]),
                }
            })
            .collect_into_vec(&mut work.records);
    }
    let fixed_kinds = p.kind.as_deref();
    // Two-fluid dust: the hydro pairs are gas–gas and dust–dust only (drag is a pass of its own).
    let phases = if separate_kinds {
        p.kind.as_deref()
    } else {
        None
    };
    let evolves_u = p.u.is_some();
    let Particles {
        x,
        a,
        h,
        vsig,
        du,
        divv,
        ..
    } = p;
    let divv = &divv[..];
    let (x, h) = (&x[..], &h[..]);
    let rec = &work.records[..];
    let a_out = DisjointSlice::new(a);
    let du_out = du.as_deref_mut().map(DisjointSlice::new);
    let vsig_out = DisjointSlice::new(vsig);
    let beta = shock.beta;
    let disc_viscosity = shock.disc_viscosity;
    let alpha_u = shock.alpha_u;

    let leaves = active.map_or(&tree.leaves[..], |a| a.leaves);
    leaves
        .par_iter()
        .map(|&leaf| {
            scratch.with(|s| {
                with_wide_vectors(
                    #[inline(always)]
                    || {
                        let node = &tree.nodes[leaf as usize];
                        let (start, end) = (node.start as usize, node.end as usize);
                        let mut stats = ForceStats::default();
                        tree.gather_scatter(
                            x,
                            h,
                            domain,
                            node.centre,
                            node.half,
                            K::RADIUS * node.hmax,
                            K::RADIUS,
                            &mut s.stack,
                            &mut s.cand,
                        );
                        stats.candidates += s.cand.len() as u64 * (end - start) as u64;
                        s.reach2.clear();
                        s.reach2.extend(
                            s.cand
                                .index
                                .iter()
                                .map(|&j| r2k * h[j as usize] * h[j as usize]),
                        );
                        for i in (start..end).filter(|&i| Active::has(active, i)) {
                            let me = &rec[i];
                            if fixed_kinds.is_some_and(|k| k[i].is_fixed()) {
                                // SAFETY (all writes here): this leaf owns start..end.
                                unsafe {
                                    a_out.write(i, V::ZERO);
                                    if let Some(du) = &du_out {
                                        du.write(i, 0.0);
                                    }
                                    vsig_out.write(i, me.cs);
                                    terms.fixed(i);
                                }
                                continue;
                            }
                            let (xi, vi) = (x[i], me.v);
                            let ci = me.cs;
                            let r2i = me.reach2;
                            let mut acc = V::ZERO;
                            let mut dudt = 0.0;
                            let mut vsig_max = ci;
                            let mut sums = terms.start();
                            s.cand.distances_squared(xi, &mut s.r2);
                            // Compact the interacting candidates first (branch-free), so that the pair
                            // loop below has no unpredictable branch.
                            s.pairs.clear();
                            s.pairs.resize(s.r2.len(), 0);
                            let mut count = 0;
                            match phases {
                                None => {
                                    for (k, (&r2, &r2j)) in s.r2.iter().zip(&s.reach2).enumerate() {
                                        s.pairs[count] = k as u32;
                                        count += usize::from((r2 < r2i || r2 < r2j) && r2 > 0.0);
                                    }
                                }
                                Some(kinds) => {
                                    let dust_i = kinds[i].is_dust();
                                    for (k, (&r2, &r2j)) in s.r2.iter().zip(&s.reach2).enumerate() {
                                        s.pairs[count] = k as u32;
                                        let j = s.cand.index[k] as usize;
                                        count += usize::from(
                                            (r2 < r2i || r2 < r2j)
                                                && r2 > 0.0
                                                && kinds[j].is_dust() == dust_i,
                                        );
                                    }
                                }
                            }
                            stats.pairs += count as u64;
                            for &k in &s.pairs[..count] {
                                let k = k as usize;
                                let r2 = s.r2[k];
                                let dx = xi - s.cand.position(k);
                                let nb = &rec[s.cand.index[k] as usize];
                                let r = r2.sqrt();
                                let rinv = 1.0 / r;
                                // The kernels are zero beyond their support, so no test is needed.
                                let fa = me.grad_norm * K::df(r * me.inv_h);
                                let fb = nb.grad_norm * K::df(r * nb.inv_h);
                                let proj = (vi - nb.v).dot(dx) * rinv;
                                // Viscosity acts on approaching pairs only: proj⁻ = min(proj, 0).
                                let approach = proj.min(0.0);
                                let vsig_a = me.alpha * ci - beta * approach;
                                let vsig_b = nb.alpha * nb.cs - beta * approach;
                                // With individual timesteps the Courant signal speed takes the
                                // pair's faster sound speed: a cold particle beside hot gas
                                // must resolve the hot gas's sound crossing its kernel (with its
                                // own c_s only, a blast's cold neighbours took steps too long
                                // and the Sedov energy error rose 15×). The global step keeps
                                // PHANTOM's own-c_s form, whose minimum the hot gas sets anyway
                                // except where the cold gas has the smaller h.
                                let c_courant = if pair_courant { ci.max(nb.cs) } else { ci };
                                vsig_max = vsig_max.max(c_courant - beta * approach);
                                // (P + q)/(ρ²Ω) with q/(ρ²Ω) = −½ v_sig proj⁻ / (ρ Ω), times F.
                                // The q term's velocity factor: proj⁻ (shocks), or for discs the
                                // whole proj times h/r (receding pairs too: a shear viscosity).
                                let (wa, wb) = if disc_viscosity {
                                    (proj * rinv / me.inv_h, proj * rinv / nb.inv_h)
                                } else {
                                    (approach, approach)
                                };
                                let ga = (me.pro2 - 0.5 * vsig_a * wa * me.inv_rho_omega) * fa;
                                let gb = (nb.pro2 - 0.5 * vsig_b * wb * nb.inv_rho_omega) * fb;
                                acc -= dx * (nb.m * (ga + gb) * rinv);
                                terms.add(
                                    &mut sums,
                                    &Pair {
                                        i,
                                        j: s.cand.index[k] as usize,
                                        dx,
                                        rinv,
                                        fa,
                                        fb,
                                        proj,
                                        me,
                                        nb,
                                    },
                                );
                                if evolves_u {
                                    dudt += nb.m * ga * proj;
                                    if alpha_u > 0.0 {
                                        let vsig_u = if T::CONDUCTIVITY_FROM_VELOCITY {
                                            proj.abs()
                                        } else {
                                            ((me.p - nb.p).abs() * 2.0 / (me.rho + nb.rho)).sqrt()
                                        };
                                        dudt += nb.m
                                            * alpha_u
                                            * vsig_u
                                            * (me.u - nb.u)
                                            * 0.5
                                            * (fa * me.inv_rho_omega + fb * nb.inv_rho_omega);
                                    }
                                }
                            }
                            // Two-fluid dust feels no pressure and no viscosity: only the drag (and
                            // its Courant condition from approaching dust neighbours, kept above).
                            if phases.is_some_and(|k| k[i].is_dust()) {
                                acc = V::ZERO;
                                dudt = 0.0;
                            }
                            // SAFETY: this leaf owns i.
                            unsafe { terms.finish(&sums, i, me, divv, &mut acc, &mut dudt) };
                            unsafe {
                                a_out.write(i, acc);
                                if let Some(du) = &du_out {
                                    du.write(i, dudt);
                                }
                                vsig_out.write(i, vsig_max);
                            }
                            if let Some(lim) = limiter {
                                // i's own criteria. (Bounding by min(dt_i, 2 step_i), which
                                // passes a chain of short steps on at once, was tried: on the
                                // Sedov blast it cost 20% more updates for a larger energy
                                // error, 1.8e-4 against 3.9e-5.)
                                let dt_i = particle_dt(h[i], vsig_max, acc, lim.timestep);
                                // Only neighbours on a step longer than dt_i can need the bound
                                // (any other already satisfies dt_next ≤ 2 step ≤ 2 dt_i).
                                let bound = (2.0 * dt_i).to_bits();
                                for &k in &s.pairs[..count] {
                                    let j = s.cand.index[k as usize] as usize;
                                    if lim.step[j] > dt_i {
                                        lim.bound[j].fetch_min(bound, Ordering::Relaxed);
                                    }
                                }
                            }
                        }
                        stats
                    },
                )
            })
        })
        .reduce(ForceStats::default, ForceStats::add)
}
