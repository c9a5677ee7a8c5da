//! Two-fluid dust (Laibe & Price 2012a,b): dust as its own particles, with its own mass,
//! velocity and smoothing length, coupled to the gas by drag alone.
//!
//! The drag between gas particle a and dust particle j (Laibe & Price 2012a eq. 43) is
//!
//! dv_a/dt = −ν Σ_j m_j Q_aj (v_aj · r̂_aj) r̂_aj,   dv_j/dt = +ν Σ_a m_a Q_aj (v_aj · r̂_aj) r̂_aj,
//! Q_aj = K_aj D_aj(r, max(h_a, h_j)) / (ρ_a ρ_j),
//!
//! with ν the dimension and D the "double-hump" drag kernel q² W(q), normalised to one, which
//! Laibe & Price found the most accurate. K_aj = ρ_a ρ_j / (t_s (ρ_a + ρ_j)) for the pair's
//! stopping time from the drag law.
//!
//! **The update is analytic, so any t_s is stable.** Each pair's impulse over dt is the explicit
//! one times φ(x) = (1 − e^{−x})/x with x = dt (R_a + R_j), where R_a is the fastest rate at which
//! a's velocity relaxes to its drag partners': the largest eigenvalue of ν Σ_j m_j Q_aj r̂ r̂ᵀ.
//! Among isotropic partners (a uniform mixture) that is Σ_j m_j Q_aj, and R_gas + R_dust is
//! exactly 1/t_s, so the relative velocity decays as e^{−dt/t_s} for any dt (the dusty box is
//! exact to round-off on a lattice); for a lone pair it is the pair's own rate ν Q (m_a + m_j),
//! which its impulse then relaxes exactly. No particle's impulse exceeds a full relaxation along
//! any direction, however long the step. (With the plain sum instead of the eigenvalue, a lone
//! pair in 3D overshoots by ν: its relative velocity would flip and grow.) Impulses come in equal and opposite pairs (momentum is conserved to round-off), and the
//! kinetic energy they remove, Σ_pairs J·(v̄_a − v̄_j) with v̄ the mean of the velocities before
//! and after, is given to each gas particle from its own pairs, so energy is conserved to
//! round-off too.
//!
//! The integrator applies the drag for half a step before and after the hydro's kick–drift–kick
//! (Strang splitting: second order).

use crate::boundary::Domain;
use crate::dim::{Vector, pow_dim};
use crate::dust::DustOptions;
use crate::dust::drag::DragState;
use crate::parallel::{DisjointSlice, PerThread};
use crate::particles::Particles;
use crate::tree::{Candidates, Tree};
use phasma_render::KernelShape;
use rayon::prelude::*;

/// Per-thread buffers of the drag passes.
#[derive(Default)]
pub struct DragScratch<V: Vector> {
    stack: Vec<u32>,
    cand: Candidates<V>,
    /// The leaf's free candidates split by kind: gas, dust (each particle looks at the other).
    split: [Candidates<V>; 2],
    r2: Vec<f64>,
}

/// Arrays the drag passes reuse from step to step.
#[derive(Default)]
pub struct TwoFluidWork<V: Vector> {
    /// R per particle.
    rate: Vec<f64>,
    /// Velocities before the drag.
    v_old: Vec<V>,
    /// Each leaf's drag partners, from the last rate walk.
    leaves: Vec<LeafPartners<V>>,
    pub scratch: PerThread<DragScratch<V>>,
    /// The shortest stopping time of any gas–dust pair at the last evaluation.
    pub t_s_min: f64,
    /// Free gas particles whose h exceeds c_s t_s of their dust (the stopping length is not
    /// resolved), and free gas particles with dust partners, at the last rate pass.
    pub outside: usize,
    pub counted: usize,
}

/// 1 / ∫ q² f(q) dV in `dim` dimensions (q in units of h): the drag kernel's normalisation.
pub fn drag_norm<K: KernelShape>(dim: usize) -> f64 {
    // Simpson's rule; f is a piecewise polynomial of low degree, so this is exact to ~1e-14.
    let n = 4096;
    let r = K::RADIUS;
    let dq = r / n as f64;
    let surface = match dim {
        1 => 2.0,
        2 => 2.0 * std::f64::consts::PI,
        _ => 4.0 * std::f64::consts::PI,
    };
    let g = |q: f64| q * q * K::f(q) * q.powi(dim as i32 - 1);
    let mut sum = g(0.0) + g(r);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        sum += w * g(i as f64 * dq);
    }
    1.0 / (surface * sum * dq / 3.0)
}

/// What a pair needs to know of its drag: Q_aj, and the pair's stopping time.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_q<V: Vector, K: KernelShape>(
    opts: &DustOptions,
    gamma: f64,
    norm: f64,
    r: f64,
    h: f64,
    rho_gas: f64,
    rho_dust: f64,
    cs: f64,
    dv2: f64,
) -> (f64, f64) {
    let q = r / h;
    let d = norm * q * q * K::f(q) / pow_dim::<V>(h);
    let ts = opts.stopping_time(
        0,
        &DragState {
            rho_gas,
            rho_dust,
            rho_total: rho_gas + rho_dust,
            cs,
            gamma,
            dv2,
        },
    );
    let k = rho_gas * rho_dust / (ts * (rho_gas + rho_dust));
    (k * d / (rho_gas * rho_dust), ts)
}

/// The largest eigenvalue of the symmetric 3×3 matrix (xx, yy, zz, xy, xz, yz), by the
/// trigonometric closed form (Smith 1961).
fn largest_eigenvalue(a: &[f64; 6]) -> f64 {
    let [xx, yy, zz, xy, xz, yz] = *a;
    let off = xy * xy + xz * xz + yz * yz;
    if off == 0.0 {
        return xx.max(yy).max(zz);
    }
    let q = (xx + yy + zz) / 3.0;
    let p2 = (xx - q).powi(2) + (yy - q).powi(2) + (zz - q).powi(2) + 2.0 * off;
    let p = (p2 / 6.0).sqrt();
    // B = (A − qI)/p; r = det(B)/2.
    let (bxx, byy, bzz, bxy, bxz, byz) = (
        (xx - q) / p,
        (yy - q) / p,
        (zz - q) / p,
        xy / p,
        xz / p,
        yz / p,
    );
    let det = bxx * (byy * bzz - byz * byz) - bxy * (bxy * bzz - byz * bxz)
        + bxz * (bxy * byz - byy * bxz);
    let phi = (0.5 * det).clamp(-1.0, 1.0).acos() / 3.0;
    q + 2.0 * p * phi.cos()
}

/// φ(x) = (1 − e^{−x})/x, 1 at x = 0.
#[inline(always)]
fn relaxation(x: f64) -> f64 {
    if x > 1e-8 {
        -(-x).exp_m1() / x
    } else {
        1.0 - 0.5 * x
    }
}

/// One drag partner of a particle: its index, Q, and the gas-minus-dust separation (periodic
/// image applied).
#[derive(Clone, Copy, Debug, Default)]
struct Partner<V: Vector> {
    j: u32,
    q: f64,
    sep: V,
}

/// The drag partners of one leaf's particles, found by the rate walk and used again by the
/// kick and the heat (no second or third tree walk, no second pair law).
#[derive(Clone, Debug, Default)]
pub struct LeafPartners<V: Vector> {
    /// Particle k of the leaf has partners[starts[k]..starts[k + 1]].
    starts: Vec<u32>,
    partners: Vec<Partner<V>>,
}

/// The relaxation rates R of every particle, the shortest pair stopping time and the validity
/// counts, from the particles as they are (positions, densities and sound speeds of the last
/// evaluation, the current velocities), and each particle's drag partners for [`kick`]. Each
/// drag update computes them first.
pub fn rates<V: Vector, K: KernelShape>(
    p: &mut Particles<V>,
    tree: &Tree<V>,
    domain: &Domain<V>,
    opts: &DustOptions,
    gamma: f64,
    work: &mut TwoFluidWork<V>,
) {
    let n = p.len();
    work.scratch.ensure();
    work.rate.resize(n, 0.0);
    work.leaves
        .resize_with(tree.leaves.len(), LeafPartners::default);
    let norm = drag_norm::<K>(V::DIM);
    let nu = V::DIM as f64;
    let kinds = p
        .kind
        .as_deref()
        .expect("two-fluid dust has particle kinds");
    let (x, h, m, rho, cs, v) = (
        &p.x[..],
        &p.h[..],
        &p.m[..],
        &p.rho[..],
        &p.cs[..],
        &p.v[..],
    );
    let rate_out = DisjointSlice::new(&mut work.rate);
    let scratch = &work.scratch;
    let (t_min, outside, counted) = work
        .leaves
        .par_iter_mut()
        .zip(tree.leaves.par_iter())
        .map(|(cache, &leaf)| {
            scratch.with(|s| {
                let node = &tree.nodes[leaf as usize];
                let (start, end) = (node.start as usize, node.end as usize);
                let mut t_min = f64::INFINITY;
                let (mut outside, mut counted) = (0usize, 0usize);
                cache.starts.clear();
                cache.partners.clear();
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
                for part in &mut s.split {
                    part.clear();
                }
                for k in 0..s.cand.len() {
                    let j = s.cand.index[k];
                    let kind = kinds[j as usize];
                    if !kind.is_fixed() {
                        s.split[usize::from(kind.is_dust())].push(s.cand.position(k), j);
                    }
                }
                for i in start..end {
                    cache.starts.push(cache.partners.len() as u32);
                    if kinds[i].is_fixed() {
                        // SAFETY: this leaf owns i.
                        unsafe { rate_out.write(i, 0.0) };
                        continue;
                    }
                    let dust_i = kinds[i].is_dust();
                    let other = &s.split[usize::from(!dust_i)];
                    other.distances_squared(x[i], &mut s.r2);
                    // Σ m Q r̂ r̂ᵀ: xx, yy, zz, xy, xz, yz.
                    let mut tensor = [0.0f64; 6];
                    let mut unresolved = false;
                    for (k, &r2) in s.r2.iter().enumerate() {
                        let j = other.index[k] as usize;
                        let hmax = h[i].max(h[j]);
                        let reach = K::RADIUS * hmax;
                        if !(r2 < reach * reach && r2 > 0.0) {
                            continue;
                        }
                        // Every pair quantity is formed gas-first, so both sides compute the
                        // same numbers (bit for bit away from periodic images, whose offsets
                        // each side forms from its own position).
                        let (g, d) = if dust_i { (j, i) } else { (i, j) };
                        let sep = if dust_i {
                            other.position(k) - x[i]
                        } else {
                            x[i] - other.position(k)
                        };
                        let r = r2.sqrt();
                        let (q, ts) = pair_q::<V, K>(
                            opts,
                            gamma,
                            norm,
                            r,
                            hmax,
                            rho[g],
                            rho[d],
                            cs[g],
                            (v[g] - v[d]).length_squared(),
                        );
                        let w = m[j] * q;
                        let rhat = sep * (1.0 / r);
                        let c = |k: usize| if k < V::DIM { rhat[k] } else { 0.0 };
                        let (ex, ey, ez) = (c(0), c(1), c(2));
                        tensor[0] += w * ex * ex;
                        tensor[1] += w * ey * ey;
                        tensor[2] += w * ez * ez;
                        tensor[3] += w * ex * ey;
                        tensor[4] += w * ex * ez;
                        tensor[5] += w * ey * ez;
                        t_min = t_min.min(ts);
                        unresolved |= !dust_i && h[i] > cs[i] * ts;
                        cache.partners.push(Partner {
                            j: j as u32,
                            q,
                            sep,
                        });
                    }
                    // SAFETY: this leaf owns i.
                    unsafe { rate_out.write(i, nu * largest_eigenvalue(&tensor)) };
                    if !dust_i && cache.partners.len() > *cache.starts.last().unwrap() as usize {
                        counted += 1;
                        outside += usize::from(unresolved);
                    }
                }
                cache.starts.push(cache.partners.len() as u32);
                (t_min, outside, counted)
            })
        })
        .reduce(
            || (f64::INFINITY, 0, 0),
            |a, b| (a.0.min(b.0), a.1 + b.1, a.2 + b.2),
        );
    work.outside = outside;
    work.counted = counted;
    work.t_s_min = t_min;
}

/// Applies the drag for `dt` with the rates and partners of the last [`rates`]: the velocities
/// of gas and dust, then the heat into the gas's u (from the velocities before and after).
pub fn kick<V: Vector>(p: &mut Particles<V>, tree: &Tree<V>, dt: f64, work: &mut TwoFluidWork<V>) {
    let nu = V::DIM as f64;
    work.v_old.clear();
    work.v_old.extend_from_slice(&p.v);
    let kinds = p
        .kind
        .as_deref()
        .expect("two-fluid dust has particle kinds");
    let (rate, v_old, m) = (&work.rate[..], &work.v_old[..], &p.m[..]);
    // The impulse per unit mass of the gas particle's partner along r̂: −dt ν Q φ (v_gd · r̂).
    let impulse = |g: usize, d: usize, e: &Partner<V>| -> (V, f64) {
        let r = e.sep.length();
        let rhat = e.sep * (1.0 / r);
        let jr =
            -dt * nu * e.q * relaxation(dt * (rate[g] + rate[d])) * (v_old[g] - v_old[d]).dot(rhat);
        (rhat, jr)
    };
    let pairs = |i: usize, dust_i: bool, e: &Partner<V>| {
        let j = e.j as usize;
        if dust_i { (j, i) } else { (i, j) }
    };
    {
        let v_out = DisjointSlice::new(&mut p.v);
        for_each_with_partners(&work.leaves, tree, |i, partners| {
            let dust_i = kinds[i].is_dust();
            // Gas: J/m_g = m_d jr r̂; dust: −J/m_d = −m_g jr r̂.
            let sign = if dust_i { -1.0 } else { 1.0 };
            let mut dv = V::ZERO;
            for e in partners {
                let (g, d) = pairs(i, dust_i, e);
                let (rhat, jr) = impulse(g, d, e);
                dv += rhat * (sign * m[e.j as usize] * jr);
            }
            // SAFETY: each i is visited once (its leaf owns it).
            unsafe { v_out.write(i, v_old[i] + dv) };
        });
    }
    let Some(u) = p.u.as_deref_mut() else {
        return;
    };
    let v_new = &p.v[..];
    let u_out = DisjointSlice::new(u);
    for_each_with_partners(&work.leaves, tree, |i, partners| {
        if kinds[i].is_dust() {
            return;
        }
        let mut heat = 0.0;
        for e in partners {
            let (g, d) = pairs(i, false, e);
            let (rhat, jr) = impulse(g, d, e);
            // −J·(v̄_g − v̄_d)/m_g, J = m_g m_d jr r̂.
            let vbar = (v_old[g] + v_new[g] - v_old[d] - v_new[d]) * 0.5;
            heat -= m[d] * jr * rhat.dot(vbar);
        }
        // SAFETY: each i is visited once (its leaf owns it).
        unsafe { u_out.write(i, u_out.get(i) + heat) };
    });
}

/// Calls `f(i, partners)` for every particle with drag partners, leaves in parallel.
fn for_each_with_partners<V: Vector>(
    leaves: &[LeafPartners<V>],
    tree: &Tree<V>,
    f: impl Fn(usize, &[Partner<V>]) + Sync,
) {
    leaves
        .par_iter()
        .zip(tree.leaves.par_iter())
        .for_each(|(cache, &leaf)| {
            let node = &tree.nodes[leaf as usize];
            for (k, i) in (node.start as usize..node.end as usize).enumerate() {
                let (a, b) = (cache.starts[k] as usize, cache.starts[k + 1] as usize);
                if a < b {
                    f(i, &cache.partners[a..b]);
                }
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use phasma_render::{CubicM4, QuinticM6, WendlandC4};

    #[test]
    fn the_largest_eigenvalue_is_found() {
        // diag(1, 2, 3) rotated: eigenvalues kept.
        let (c, s) = (0.6f64, 0.8f64);
        // R = rotation about z by θ (cos 0.6, sin 0.8): A = R diag(1, 2, 3) Rᵀ.
        let xx = c * c * 1.0 + s * s * 2.0;
        let yy = s * s * 1.0 + c * c * 2.0;
        let xy = c * s * (1.0 - 2.0);
        let l = largest_eigenvalue(&[xx, yy, 3.0, xy, 0.0, 0.0]);
        assert!((l - 3.0).abs() < 1e-12, "{l}");
        let l = largest_eigenvalue(&[xx, yy, 0.5, xy, 0.0, 0.0]);
        assert!((l - 2.0).abs() < 1e-12, "{l}");
        // A rank-one r̂ r̂ᵀ: 1.
        let e = glam::DVec3::new(1.0, 2.0, -2.0) / 3.0;
        let l = largest_eigenvalue(&[
            e.x * e.x,
            e.y * e.y,
            e.z * e.z,
            e.x * e.y,
            e.x * e.z,
            e.y * e.z,
        ]);
        assert!((l - 1.0).abs() < 1e-12, "{l}");
    }

    /// A lone gas–dust pair in 3D, kicked for a hundred stopping times: the relative velocity
    /// along the pair relaxes towards zero without overshooting, momentum is kept, and the heat
    /// is the kinetic energy lost.
    #[test]
    fn a_lone_pair_relaxes_without_overshoot_for_any_step() {
        use crate::particles::ParticleKind;
        use glam::DVec3;
        let x = vec![DVec3::ZERO, DVec3::new(0.3, 0.4, 0.0)];
        let mut p = Particles::new(x, vec![1.0, 0.5], vec![1.0, 1.0]);
        p.kind = Some(vec![ParticleKind::Gas, ParticleKind::Dust]);
        p.v = vec![DVec3::ZERO, DVec3::new(0.6, 0.8, 0.0)];
        p.rho = vec![1.0, 1.0];
        p.cs = vec![1.0, 0.0];
        p.u = Some(vec![1.0, 0.0]);
        let mut tree = Tree::new(8);
        let order = tree.build(&p.x).to_vec();
        let mut scratch = crate::particles::PermuteScratch::default();
        p.permute(&order, &mut scratch);
        tree.refit_hmax(&p.h);
        let opts = DustOptions {
            method: crate::dust::DustMethod::TwoFluid,
            drag: crate::dust::DragLaw::ConstantTs,
            stopping_time: vec![1e-3],
            ..DustOptions::default()
        };
        let mut work = TwoFluidWork::default();
        let energy = |p: &Particles<DVec3>| {
            (0..2)
                .map(|i| 0.5 * p.m[i] * p.v[i].length_squared() + p.m[i] * p.u.as_ref().unwrap()[i])
                .sum::<f64>()
        };
        let (e0, p0) = (energy(&p), p.v[0] * p.m[0] + p.v[1] * p.m[1]);
        let domain = Domain::open();
        let g = (0..2).find(|&i| !p.is_dust(i)).unwrap();
        let d = 1 - g;
        for _ in 0..3 {
            let before = (p.v[g] - p.v[d]).dot(p.x[g] - p.x[d]);
            rates::<DVec3, CubicM4>(&mut p, &tree, &domain, &opts, 1.0, &mut work);
            kick(&mut p, &tree, 0.1, &mut work);
            let after = (p.v[g] - p.v[d]).dot(p.x[g] - p.x[d]);
            // Towards zero, never past it.
            assert!(
                after * before >= 0.0 && after.abs() < 0.01 * before.abs(),
                "{before} → {after}"
            );
        }
        let p1 = p.v[0] * p.m[0] + p.v[1] * p.m[1];
        assert!((p1 - p0).length() < 1e-15);
        assert!((energy(&p) - e0).abs() < 1e-14, "{} {}", energy(&p), e0);
    }

    /// ∫ D dV = 1 checked by an independent sum over a fine lattice in 2D.
    #[test]
    fn the_drag_kernel_is_normalised() {
        for dim in 1..=3 {
            for (c, k) in [
                (drag_norm::<CubicM4>(dim), "cubic"),
                (drag_norm::<QuinticM6>(dim), "quintic"),
                (drag_norm::<WendlandC4>(dim), "wendland"),
            ] {
                assert!(c > 0.0 && c.is_finite(), "{k} {dim}D");
            }
        }
        let c = drag_norm::<CubicM4>(2);
        let dx = 1e-3;
        let mut sum = 0.0;
        let n = (2.0 / dx) as i64 + 1;
        for i in -n..=n {
            for j in -n..=n {
                let q = ((i as f64 * dx).powi(2) + (j as f64 * dx).powi(2)).sqrt();
                sum += c * q * q * CubicM4::f(q) * dx * dx;
            }
        }
        assert!((sum - 1.0).abs() < 1e-5, "∫ D dA = {sum}");
    }
}
