//! Density and smoothing length together (grad-h SPH), and the SPH velocity gradient.
//!
//! For each particle we solve ρ_sum(h) = ρ(h) ≡ m (hfact/h)^d by Newton–Raphson on h, falling
//! back to bisection when a Newton step leaves the bracket, to a relative tolerance on h. The
//! neighbour candidates are collected once per leaf with a margin; a particle whose h grows past
//! the margin makes its leaf collect again. Each iteration's kernel sums also give Ω, ∇·v and ∇×v,
//! so the converged particle (usually after one iteration) needs no further pass; ρ is then
//! m (hfact/h)^d at the new h, as in PHANTOM.

use crate::boundary::Domain;
use crate::dim::{Vector, pow_dim};
use crate::hydro::Active;
use crate::hydro::terms::{DensityPair, DensityTerms};
use crate::parallel::{DisjointSlice, PerThread, with_wide_vectors};
use crate::particles::{ParticleKind, Particles};
use crate::tree::{Candidates, Tree};
use phasma_render::KernelShape;
use rayon::prelude::*;

/// The candidate radius is this factor times R·h_max of the leaf: room for h to grow during the
/// iterations without a second tree walk.
const SEARCH_MARGIN: f64 = 1.05;
/// Newton–Raphson iterations before giving up on a particle (then bisection takes over).
const MAX_NEWTON: u32 = 30;
/// Times a leaf may widen its search before a particle's h is capped (an isolated particle in
/// an open domain has no root: its h would grow without end).
const MAX_WIDENINGS: u32 = 40;
/// Bisection iterations (each halves the bracket: 60 reach round-off from any start).
const MAX_BISECTION: u32 = 60;

/// Per-thread buffers of the density pass.
#[derive(Default)]
pub struct DensityScratch<V: Vector> {
    stack: Vec<u32>,
    cand: Candidates<V>,
    /// Squared distances to every candidate.
    r2: Vec<f64>,
    /// Slots of the candidates inside the current particle's search radius.
    slots: Vec<u32>,
    near: Near,
    /// The leaf's smoothing lengths when the pass began (an isolated particle keeps its own).
    h_start: Vec<f64>,
}

/// The candidates inside a particle's search radius, as flat arrays: everything in the kernel
/// sums that does not depend on h is computed once per particle, so that each h iteration is one
/// branch-free, vectorisable loop with no square roots and no indirect loads.
#[derive(Default)]
struct Near {
    r: Vec<f64>,
    m: Vec<f64>,
    /// (v_ab · r_ab) / r (zero for r = 0).
    div: Vec<f64>,
    /// The components of (v_ab × r_ab) / r that the dimension has (see [`curl_axes`]).
    curl: [Vec<f64>; 3],
    /// Slot of each entry in the candidate list.
    slot: Vec<u32>,
}

/// The components of v × r that can be non-zero: none in 1D, z in 2D, all three in 3D.
const fn curl_axes(dim: usize) -> &'static [usize] {
    match dim {
        1 => &[],
        2 => &[2],
        _ => &[0, 1, 2],
    }
}

/// Kernel sums of one particle at one h.
#[derive(Clone, Copy, Debug, Default)]
struct Sums {
    /// ρ_sum = Σ m W(h).
    rho: f64,
    /// Σ m ∂W/∂h.
    drho_dh: f64,
    /// Σ m (v_ab · r_ab) F/r (times the kernel normalisation): ∇·v before the −1/(Ωρ) factor.
    div: f64,
    /// Σ m (v_ab × r_ab) F/r.
    curl: glam::DVec3,
}

/// The particle fields the kernel sums read at the neighbours.
#[derive(Clone, Copy)]
struct Fields<'a, V: Vector> {
    v: &'a [V],
    /// Accelerations of the last force evaluation (read only with `RATE`).
    a: &'a [V],
}

/// Counters from one density pass.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DensityStats {
    /// Particles whose density was computed.
    pub particles: u64,
    /// Sum over particles of the h iterations (kernel sums) each needed.
    pub iterations: u64,
    /// Sum over particles of the neighbours inside R·h.
    pub neighbours: u64,
    /// Sum over leaves of the candidates collected.
    pub candidates: u64,
    /// Leaves that had to collect their candidates again because h grew past the margin.
    pub recollections: u64,
    /// Particles that needed the bisection fallback.
    pub bisections: u64,
}

impl DensityStats {
    pub fn mean_iterations(&self) -> f64 {
        self.iterations as f64 / self.particles.max(1) as f64
    }
    pub fn mean_neighbours(&self) -> f64 {
        self.neighbours as f64 / self.particles.max(1) as f64
    }
    pub fn merge(mut self, o: DensityStats) -> DensityStats {
        self.particles += o.particles;
        self.iterations += o.iterations;
        self.neighbours += o.neighbours;
        self.candidates += o.candidates;
        self.recollections += o.recollections;
        self.bisections += o.bisections;
        self
    }
}

/// Independent accumulators in the kernel sums: floating-point sums are not reassociated by the
/// compiler, so the loop is written in lanes to let it run in SIMD. The order of the additions is
/// fixed by the neighbour list, so results do not depend on the thread count.
const LANES: usize = 4;

/// The kernel sums of one particle at smoothing length `h` over its near list, in one pass: the
/// density and its h derivative for the Newton–Raphson step, and the velocity gradient, so that
/// the converged iteration needs no extra pass. Kernels vanish beyond their support, so entries
/// past R·h (the search margin) add zero and need no test.
#[inline(always)]
fn kernel_sums<V: Vector, K: KernelShape>(near: &Near, h: f64) -> Sums {
    let hinv = 1.0 / h;
    let d = V::DIM as f64;
    let axes = curl_axes(V::DIM);
    let n = near.r.len();
    let (r, m, div) = (&near.r[..n], &near.m[..n], &near.div[..n]);
    let curl: [&[f64]; 3] = [&near.curl[0][..], &near.curl[1][..], &near.curl[2][..]];
    let mut sum_f = [0.0; LANES];
    let mut sum_dh = [0.0; LANES];
    let mut sum_div = [0.0; LANES];
    let mut sum_curl = [[0.0; LANES]; 3];
    let nc = axes.len();
    let whole = n - n % LANES;
    // One lane-wise step over `LANES` entries starting at k (fixed-size arrays, fully unrolled,
    // so that the accumulators stay in vector registers).
    macro_rules! lanes {
        ($k:expr) => {{
            let k = $k;
            let r4: &[f64; LANES] = r[k..k + LANES].try_into().unwrap();
            let m4: &[f64; LANES] = m[k..k + LANES].try_into().unwrap();
            let d4: &[f64; LANES] = div[k..k + LANES].try_into().unwrap();
            let mut q = [0.0; LANES];
            let mut fd = [(0.0, 0.0); LANES];
            for l in 0..LANES {
                q[l] = r4[l] * hinv;
                fd[l] = K::f_df(q[l]);
            }
            for l in 0..LANES {
                let (f, df) = fd[l];
                sum_f[l] += m4[l] * f;
                sum_dh[l] -= m4[l] * (d * f + q[l] * df);
                // ∇_a W = r̂ F with F = σ df/dq / h^(d+1); the 1/r is in `div` and `curl`.
                let g = m4[l] * df;
                sum_div[l] += g * d4[l];
            }
            if nc > 0 {
                for c in 0..3 {
                    if c < nc {
                        let c4: &[f64; LANES] = curl[c][k..k + LANES].try_into().unwrap();
                        for l in 0..LANES {
                            sum_curl[c][l] += m4[l] * fd[l].1 * c4[l];
                        }
                    }
                }
            }
        }};
    }
    let mut k0 = 0;
    while k0 < whole {
        lanes!(k0);
        k0 += LANES;
    }
    for k in whole..n {
        let q = r[k] * hinv;
        let (f, df) = K::f_df(q);
        sum_f[0] += m[k] * f;
        sum_dh[0] -= m[k] * (d * f + q * df);
        let g = m[k] * df;
        sum_div[0] += g * div[k];
        for c in 0..nc {
            sum_curl[c][0] += g * curl[c][k];
        }
    }
    let add = |s: [f64; LANES]| (s[0] + s[1]) + (s[2] + s[3]);
    let norm = K::NORM[V::DIM - 1] / pow_dim::<V>(h);
    let mut curl3 = [0.0; 3];
    for (c, &axis) in axes.iter().enumerate() {
        curl3[axis] = add(sum_curl[c]) * norm * hinv;
    }
    Sums {
        rho: add(sum_f) * norm,
        drho_dh: add(sum_dh) * norm * hinv,
        div: add(sum_div) * norm * hinv,
        curl: glam::DVec3::from_array(curl3),
    }
}

/// With `DivvRate::FromAcceleration`: Σ m (a_ab · r_ab) F/r and the rows of Σ m v_ab ⊗ r_ab F/r
/// (for ∇·a and the velocity-gradient tensor of Cullen & Dehnen's d(∇·v)/dt), before the kernel
/// normalisation.
#[derive(Clone, Copy, Default)]
struct RateSums {
    div_a: f64,
    grad_v: [glam::DVec3; 3],
}

impl RateSums {
    #[inline(always)]
    fn add<V: Vector>(&mut self, g: f64, dx: V, dv: V, da: V) {
        self.div_a += g * da.dot(dx);
        let (gdv, dx3) = (dv.to_dvec3() * g, dx.to_dvec3());
        self.grad_v[0] += dx3 * gdv.x;
        self.grad_v[1] += dx3 * gdv.y;
        self.grad_v[2] += dx3 * gdv.z;
    }

    /// Times the kernel normalisation at h.
    fn normalised<V: Vector, K: KernelShape>(self, h: f64) -> RateSums {
        let scale = K::NORM[V::DIM - 1] / pow_dim::<V>(h) / h;
        RateSums {
            div_a: self.div_a * scale,
            grad_v: self.grad_v.map(|row| row * scale),
        }
    }
}

/// Fills `near` with the candidates within `radius` of particle `i` and their h-independent
/// factors. With `RATE` it also returns the rate sums at `h_rate` (the starting h, where the h
/// iterations usually end), while the neighbour's fields are at hand.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn fill_near<V: Vector, K: KernelShape, const RATE: bool>(
    near: &mut Near,
    slots: &mut Vec<u32>,
    r2: &[f64],
    cand: &Candidates<V>,
    radius: f64,
    xi: V,
    i: usize,
    fields: Fields<V>,
    m: &[f64],
    h_rate: f64,
    phases: Option<&[ParticleKind]>,
) -> RateSums {
    // Branch-free compaction: about a third of the candidates fall outside, unpredictably.
    let r2_search = radius * radius;
    slots.clear();
    slots.resize(r2.len(), 0);
    let mut count = 0;
    match phases {
        None => {
            for (k, &r2k) in r2.iter().enumerate() {
                slots[count] = k as u32;
                count += usize::from(r2k < r2_search);
            }
        }
        // Two-fluid dust: gas and dust each sum their own kind only.
        Some(kinds) => {
            let dust_i = kinds[i].is_dust();
            for (k, &r2k) in r2.iter().enumerate() {
                slots[count] = k as u32;
                let j = cand.index[k] as usize;
                count += usize::from(r2k < r2_search && kinds[j].is_dust() == dust_i);
            }
        }
    }
    let slots = &slots[..count];
    near.slot.clear();
    near.slot.extend_from_slice(slots);
    near.r.clear();
    near.r.extend(slots.iter().map(|&k| r2[k as usize].sqrt()));
    near.m.clear();
    near.m
        .extend(slots.iter().map(|&k| m[cand.index[k as usize] as usize]));
    let axes = curl_axes(V::DIM);
    near.div.resize(count, 0.0);
    for c in &mut near.curl[..axes.len()] {
        c.resize(count, 0.0);
    }
    let [c0, c1, c2] = &mut near.curl;
    let (vi, ai) = (fields.v[i], fields.a[i]);
    let hinv_rate = 1.0 / h_rate;
    let mut rate = RateSums::default();
    for (n, (&k, &r)) in slots.iter().zip(&near.r).enumerate() {
        let k = k as usize;
        let j = cand.index[k] as usize;
        let dx = xi - cand.position(k);
        let dv = vi - fields.v[j];
        let rinv = if r > 0.0 { 1.0 / r } else { 0.0 };
        near.div[n] = dv.dot(dx) * rinv;
        let cross = dv.cross3(dx) * rinv;
        match V::DIM {
            1 => {}
            2 => c0[n] = cross.z,
            _ => {
                c0[n] = cross.x;
                c1[n] = cross.y;
                c2[n] = cross.z;
            }
        }
        if RATE {
            let (_, df) = K::f_df(r * hinv_rate);
            rate.add(near.m[n] * df * rinv, dx, dv, ai - fields.a[j]);
        }
    }
    rate
}

/// The rate sums at h over the near list (for a particle whose h iterations moved away from the
/// starting h).
fn rate_sums<V: Vector, K: KernelShape>(
    near: &Near,
    cand: &Candidates<V>,
    xi: V,
    i: usize,
    fields: Fields<V>,
    h: f64,
) -> RateSums {
    let hinv = 1.0 / h;
    let (vi, ai) = (fields.v[i], fields.a[i]);
    let mut rate = RateSums::default();
    for ((&k, &r), &mj) in near.slot.iter().zip(&near.r).zip(&near.m) {
        if r > 0.0 {
            let k = k as usize;
            let j = cand.index[k] as usize;
            let (_, df) = K::f_df(r * hinv);
            let dx = xi - cand.position(k);
            rate.add(mj * df / r, dx, vi - fields.v[j], ai - fields.a[j]);
        }
    }
    rate
}

/// A module's density terms of particle `i` over its near list at its converged `h`.
#[inline(always)]
fn module_sums<V: Vector, K: KernelShape, T: DensityTerms>(
    terms: &T,
    near: &Near,
    cand: &Candidates<V>,
    xi: V,
    i: usize,
    h: f64,
) -> T::Sums {
    let hinv = 1.0 / h;
    let norm = K::NORM[V::DIM - 1] / pow_dim::<V>(h);
    let mut sums = T::Sums::default();
    for ((&k, &r), &m) in near.slot.iter().zip(&near.r).zip(&near.m) {
        let q = r * hinv;
        if q >= K::RADIUS {
            continue;
        }
        let k = k as usize;
        let (f, df) = K::f_df(q);
        let pair = DensityPair {
            i,
            j: cand.index[k] as usize,
            dx: xi - cand.position(k),
            r,
            q,
            h,
            m,
            w: norm * f,
            f: norm * df * hinv,
        };
        terms.add(&mut sums, &pair);
    }
    sums
}

/// Runs the density pass over every particle (or the `active` ones). Writes h, ρ, Ω, ∇·v and
/// |∇×v|.
/// With `RATE` (the switch's `DivvRate::FromAcceleration`) it also writes d(∇·v)/dt =
/// ∇·a − tr[(∇v)²] (Cullen & Dehnen 2010, eq. 10) from the accelerations of the last step.
/// `terms` are the modules' additions ([`NoTerms`](crate::hydro::terms::NoTerms): none).
#[allow(clippy::too_many_arguments)]
pub fn compute<V: Vector, K: KernelShape, const RATE: bool, T: DensityTerms>(
    p: &mut Particles<V>,
    tree: &Tree<V>,
    domain: &Domain<V>,
    hfact: f64,
    tolerance: f64,
    scratch: &PerThread<DensityScratch<V>>,
    active: Option<&Active>,
    two_fluid: bool,
    terms: &T,
) -> DensityStats {
    let Particles {
        x,
        v,
        m,
        h,
        rho,
        omega,
        divv,
        curlv,
        a,
        divv_rate,
        kind,
        ..
    } = p;
    let phases = if two_fluid { kind.as_deref() } else { None };
    let (x, v, m) = (&x[..], &v[..], &m[..]);
    let fields = Fields { v, a: &a[..] };
    let rate_out = divv_rate.as_deref_mut().map(DisjointSlice::new);
    assert!(
        !RATE || rate_out.is_some(),
        "RATE needs the divv_rate array"
    );
    let h_out = DisjointSlice::new(h);
    let rho_out = DisjointSlice::new(rho);
    let omega_out = DisjointSlice::new(omega);
    let divv_out = DisjointSlice::new(divv);
    let curlv_out = DisjointSlice::new(curlv);
    let d = V::DIM as f64;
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
                        let mut stats = DensityStats::default();
                        // SAFETY (all DisjointSlice accesses below): this leaf owns start..end.
                        let mut hmax = (start..end)
                            .filter(|&i| Active::has(active, i))
                            .fold(0.0, |a, i| f64::max(a, unsafe { h_out.get(i) }));
                        let hmax_start = hmax;
                        s.h_start.clear();
                        s.h_start
                            .extend((start..end).map(|i| unsafe { h_out.get(i) }));
                        let mut widenings = 0;
                        'collect: loop {
                            let radius = K::RADIUS * hmax * SEARCH_MARGIN;
                            tree.gather(
                                x,
                                domain,
                                node.centre,
                                node.half,
                                radius,
                                &mut s.stack,
                                &mut s.cand,
                            );
                            stats.candidates += s.cand.len() as u64;
                            for i in (start..end).filter(|&i| Active::has(active, i)) {
                                let xi = x[i];
                                let mi = m[i];
                                let mut hi = unsafe { h_out.get(i) };
                                // Candidates within the leaf's radius: complete for any h with R h < radius,
                                // because particle i lies inside the leaf box.
                                s.cand.distances_squared(xi, &mut s.r2);
                                let h_start = hi.min(radius / K::RADIUS);
                                let rate_start = fill_near::<V, K, RATE>(
                                    &mut s.near,
                                    &mut s.slots,
                                    &s.r2,
                                    &s.cand,
                                    radius,
                                    xi,
                                    i,
                                    fields,
                                    m,
                                    h_start,
                                    phases,
                                );
                                let hmax_ok = radius / K::RADIUS;
                                // Alone even within twice the leaf's reach at the start of the pass
                                // (a test particle, or one thrown far out): no h solves
                                // ρ_sum = ρ(h), and widening further only makes h grow without
                                // end, so it keeps the h it came with and the density that
                                // implies. Nearer neighbours are found by widening as usual.
                                if s.near.r.len() <= 1
                                    && radius >= 2.0 * K::RADIUS * hmax_start * SEARCH_MARGIN
                                {
                                    let hi = s.h_start[i - start];
                                    unsafe {
                                        h_out.write(i, hi);
                                        rho_out.write(i, mi * (hfact / hi).powi(V::DIM as i32));
                                        omega_out.write(i, 1.0);
                                        divv_out.write(i, 0.0);
                                        curlv_out.write(i, 0.0);
                                        if let (true, Some(out)) = (RATE, &rate_out) {
                                            out.write(i, 0.0);
                                        }
                                        if T::ACTIVE {
                                            let rho_i = mi * (hfact / hi).powi(V::DIM as i32);
                                            terms.finish(&T::Sums::default(), i, hi, rho_i, 1.0);
                                        }
                                    }
                                    stats.particles += 1;
                                    continue;
                                }
                                let solution =
                                    solve_h::<V, K>(&s.near, mi, hfact, hi, hmax_ok, tolerance);
                                stats.iterations += solution.iterations as u64;
                                stats.bisections += solution.bisected as u64;
                                if solution.h > hmax_ok && widenings < MAX_WIDENINGS {
                                    // h wants to grow beyond what the list covers: store the guess, widen
                                    // and start the leaf again.
                                    unsafe { h_out.write(i, solution.h) };
                                    hmax = hmax.max(solution.h);
                                    stats.recollections += 1;
                                    widenings += 1;
                                    continue 'collect;
                                }
                                // A particle with no neighbours at any h (alone in an open domain) keeps
                                // the widest h searched rather than growing without end.
                                hi = solution.h.min(hmax_ok);
                                let sums = solution.sums;
                                let reach = K::RADIUS * solution.h_sums;
                                let count = s.near.r.iter().filter(|&&r| r < reach).count() as u64;
                                // ρ from h (consistent with h by construction, as in PHANTOM); Ω and the
                                // velocity gradient from the last kernel sums, taken within the tolerance
                                // of this h.
                                let rho_i = mi * (hfact / hi).powi(V::DIM as i32);
                                // Ω = 1 − (∂h/∂ρ) Σ m ∂W/∂h with ∂h/∂ρ = −h/(d ρ).
                                let om = 1.0 + solution.h_sums / (d * rho_i) * sums.drho_dh;
                                let grad_norm = 1.0 / (om * rho_i);
                                unsafe {
                                    h_out.write(i, hi);
                                    rho_out.write(i, rho_i);
                                    omega_out.write(i, om);
                                    divv_out.write(i, -sums.div * grad_norm);
                                    curlv_out.write(i, sums.curl.length() * grad_norm);
                                    if let (true, Some(out)) = (RATE, &rate_out) {
                                        // ∂v_k/∂x_l = −Σ m (v_ab)_k (r_ab)_l F/r / (Ωρ): the rows above
                                        // times −1/(Ωρ); then ∇·a − Σ_kl (∂_l v_k)(∂_k v_l).
                                        let at = solution.h_sums;
                                        let rate = if at == h_start {
                                            rate_start
                                        } else {
                                            rate_sums::<V, K>(&s.near, &s.cand, xi, i, fields, at)
                                        }
                                        .normalised::<V, K>(at);
                                        let (div_a, grad_v) = (rate.div_a, rate.grad_v);
                                        let gv =
                                            glam::DMat3::from_cols(grad_v[0], grad_v[1], grad_v[2])
                                                * (-grad_norm);
                                        let gv2 = gv * gv;
                                        let trace = gv2.x_axis.x + gv2.y_axis.y + gv2.z_axis.z;
                                        out.write(i, -div_a * grad_norm - trace);
                                    }
                                    if T::ACTIVE {
                                        let sums = module_sums::<V, K, T>(
                                            terms, &s.near, &s.cand, xi, i, hi,
                                        );
                                        terms.finish(&sums, i, hi, rho_i, om);
                                    }
                                }
                                stats.neighbours += count;
                                stats.particles += 1;
                            }
                            break;
                        }
                        stats
                    },
                )
            })
        })
        .reduce(DensityStats::default, DensityStats::merge)
}

/// The outcome of the h iterations for one particle.
struct HSolution {
    /// The new smoothing length.
    h: f64,
    /// The kernel sums of the last evaluation, at `h_sums` (within the tolerance of `h`).
    sums: Sums,
    h_sums: f64,
    iterations: u32,
    bisected: bool,
}

/// The kernel sums at h, the residual f(h) = ρ_sum − ρ(h) and f'(h) = ∂ρ_sum/∂h + d ρ(h)/h.
#[inline(always)]
fn evaluate_h<V: Vector, K: KernelShape>(
    near: &Near,
    mi: f64,
    hfact: f64,
    h: f64,
) -> (Sums, f64, f64) {
    let s = kernel_sums::<V, K>(near, h);
    let rho_h = mi * (hfact / h).powi(V::DIM as i32);
    (s, s.rho - rho_h, s.drho_dh + V::DIM as f64 * rho_h / h)
}

/// Solves ρ_sum(h) = m (hfact/h)^d for h, starting from `h0`. If the root lies above `h_limit`
/// (the neighbour list would be incomplete), returns a value above `h_limit` as the new guess
/// for a wider search.
#[inline(always)]
fn solve_h<V: Vector, K: KernelShape>(
    near: &Near,
    mi: f64,
    hfact: f64,
    h0: f64,
    h_limit: f64,
    tolerance: f64,
) -> HSolution {
    // Plain functions rather than closures, so that they inline into the wide-vector leaf body.
    let evaluate = evaluate_h::<V, K>;
    let mut h = h0.min(h_limit);
    let mut iterations = 0u32;
    // Newton–Raphson.
    while iterations < MAX_NEWTON {
        let (sums, f, df) = evaluate(near, mi, hfact, h);
        iterations += 1;
        let h_new = if df > 0.0 { h - f / df } else { f64::NAN };
        if !(h_new.is_finite() && h_new > 0.5 * h && h_new < 2.0 * h) {
            break;
        }
        if h_new > h_limit || ((h_new - h) / h).abs() < tolerance {
            return HSolution {
                h: h_new,
                sums,
                h_sums: h,
                iterations,
                bisected: false,
            };
        }
        h = h_new;
    }
    // Bisection. ρ(h) ∝ h^-d falls faster than ρ_sum, so f < 0 at small h and f > 0 at large h:
    // grow a bracket around h until the sign changes, then halve it.
    let mut lo = h;
    let mut hi = h;
    let mut flo = evaluate(near, mi, hfact, lo).1;
    iterations += 1;
    while flo > 0.0 && lo > 1e-12 * h0 {
        lo *= 0.5;
        flo = evaluate(near, mi, hfact, lo).1;
        iterations += 1;
    }
    let mut fhi = evaluate(near, mi, hfact, hi).1;
    iterations += 1;
    while fhi < 0.0 {
        hi *= 1.5;
        if hi > h_limit {
            let (sums, _, _) = evaluate(near, mi, hfact, h_limit);
            return HSolution {
                h: hi,
                sums,
                h_sums: h_limit,
                iterations,
                bisected: true,
            };
        }
        fhi = evaluate(near, mi, hfact, hi).1;
        iterations += 1;
    }
    for _ in 0..MAX_BISECTION {
        let mid = 0.5 * (lo + hi);
        let fm = evaluate(near, mi, hfact, mid).1;
        iterations += 1;
        if fm < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if (hi - lo) < tolerance * 0.1 * mid {
            break;
        }
    }
    let h = 0.5 * (lo + hi);
    let (sums, _, _) = evaluate(near, mi, hfact, h);
    HSolution {
        h,
        sums,
        h_sums: h,
        iterations: iterations + 1,
        bisected: true,
    }
}
