//! The gravity pass: one tree walk per leaf, as PHANTOM does.
//!
//! Seen from a leaf (centre of mass c, size s_leaf: every particle within it), a node at
//! distance r from c whose size is s_node is
//! - **in the leaf's expansion** when 2 s_leaf + s_node < θ r and it lies beyond the leaf's
//!   kernels (r > s_leaf + s_node + R h_leaf): its monopole and quadrupole are summed into a
//!   Taylor series of the field about c (the acceleration, its gradient and the monopoles'
//!   second derivatives), evaluated at each particle ([`FarField::Expansion`]; the leaf's size
//!   counts twice because the expansion's error grows as (s_leaf/r)³ with a larger coefficient
//!   than the multipole's);
//! - **evaluated at each particle** (four particles at a time) when s_leaf + s_node < θ r
//!   (PHANTOM's criterion) and beyond the leaf's kernels (or always, with
//!   [`FarField::PerParticle`]);
//! - otherwise **left to each particle's own walk** when it may pass the criterion from some of
//!   the leaf's particles (s_node < θ (r + s_leaf − s_node)), and opened for the whole leaf when
//!   it can pass from none. From a particle at distance d, a node is a multipole when
//!   s_node < θ (d − s_node) and d − s_node > R h_i (the accepted nodes are summed four at a
//!   time after the walk); otherwise it is opened, down to leaves, whose particles act pair by
//!   pair: Newtonian in vector lanes where the pair is beyond both kernels
//!   (r ≥ R max(h_i, h_j)), else with the kernel-softened force, its grad-h term ζ/Ω (Price &
//!   Monaghan 2007) and the softened potential. Each pair's terms are symmetric in the two
//!   particles.
//!
//! A node taken as a multipole may still hold a particle whose own kernel reaches the particle
//! (its largest h says so): those pairs get what softening changes in them, found by descending
//! only where a node's largest h reaches ([`soften_inside`]). Opening such nodes instead would
//! open every node that holds one wide particle (the sparse halo of a Plummer sphere).
//!
//! Per particle, the near field costs what a Barnes–Hut walk costs there (the near zone scales
//! with the node, not with the leaf's size plus the node's), while the leaf's shared walk and
//! expansion take the far field once for all its particles.
//!
//! Errors against direct summation and costs: BENCHMARKS.md ("Self-gravity").

use super::lanes::{newtonian, node_field, nodes_at_particle, nodes_at_particles};
use super::moments::Moments;
use super::softening::Softening;
use super::{FarField, GravityOptions};
use crate::dim::{Vector, from_dvec3};
use crate::hydro::Active;
use crate::parallel::{DisjointSlice, PerThread, with_wide_vectors};
use crate::tree::Tree;
use glam::{DMat3, DVec3};
use phasma_render::KernelShape;
use rayon::prelude::*;

/// Per-thread buffers of the walk.
#[derive(Default)]
pub struct GravityScratch {
    stack: Vec<u32>,
    /// Nodes well separated from the whole leaf, from each of its particles, and the near
    /// nodes, which each particle walks on its own.
    far: Vec<u32>,
    each: Vec<u32>,
    near: Vec<u32>,
    /// The stack of one particle's own walk through the near nodes.
    own: Vec<u32>,
    /// Nodes taken as multipoles by the whole leaf where some particle's kernel in them may
    /// still reach the leaf: each particle looks in them for the pairs to soften.
    patch: Vec<u32>,
    /// The stack of one particle's walk through those.
    patching: Vec<u32>,
    /// The nodes one particle's own walk took as multipoles, summed in lanes after it, and
    /// those of them that hold a kernel reaching the particle.
    accepted: Vec<u32>,
    wide: Vec<u32>,
    /// The leaf's particles the pass computes (the active ones), their positions x, y and z
    /// apart, and the field of the leaf's per-particle nodes at each (x, y, z, potential).
    members: Vec<usize>,
    at: [Vec<f64>; 3],
    field: [Vec<f64>; 4],
}

/// One particle of a softened pair: position, h and ζ/Ω.
pub(super) struct Body {
    pub x: DVec3,
    pub h: f64,
    pub hinv: f64,
    pub zeta: f64,
}

impl Body {
    #[inline(always)]
    pub fn of<V: Vector>(src: &Sources<V>, j: usize) -> Body {
        Body {
            x: src.x[j].to_dvec3(),
            h: src.h[j],
            hinv: src.hinv[j],
            zeta: src.zeta[j],
        }
    }
}

/// The pair's terms per unit G and per unit mass of the other particle: the pull on `me` is
/// −m k (x_me − x_other) and its potential m p, with (k, p) symmetric in the two particles (so
/// one evaluation serves both). Softened with both kernels, with the grad-h terms, Newtonian
/// beyond both supports; at the same place only the potential of the kernels' centres.
#[inline(always)]
pub(super) fn softened_terms<K: KernelShape>(
    softening: &Softening,
    me: &Body,
    other: &Body,
) -> (f64, f64) {
    let dx = me.x - other.x;
    let r2 = dx.length_squared();
    let (hinv_a, hinv_b) = (me.hinv, other.hinv);
    if r2 == 0.0 {
        let (_, p0) = softening.mass_and_potential(0.0);
        return (0.0, -0.5 * p0 * (hinv_a + hinv_b));
    }
    let r = r2.sqrt();
    let rinv = 1.0 / r;
    let radius = K::RADIUS;
    let (qa, qb) = (r * hinv_a, r * hinv_b);
    if qa >= radius && qb >= radius {
        return (rinv * rinv * rinv, -rinv);
    }
    let (ma, pa) = softening.mass_and_potential(qa);
    let (mb, pb) = softening.mass_and_potential(qb);
    // ∇W = F r̂ at both smoothing lengths (F ≤ 0): the grad-h terms.
    let norm = K::NORM[2];
    let fa = norm * K::df(qa) * (hinv_a * hinv_a) * (hinv_a * hinv_a);
    let fb = norm * K::df(qb) * (hinv_b * hinv_b) * (hinv_b * hinv_b);
    let radial = 0.5 * (ma + mb) * rinv * rinv + 0.5 * (me.zeta * fa + other.zeta * fb);
    (radial * rinv, -0.5 * (pa * hinv_a + pb * hinv_b))
}

/// The pull and potential (per unit G) on `me` of a particle of mass `m` ([`softened_terms`]).
#[inline(always)]
fn softened_pair<K: KernelShape>(
    softening: &Softening,
    me: &Body,
    other: &Body,
    m: f64,
) -> (DVec3, f64) {
    let (k, p) = softened_terms::<K>(softening, me, other);
    ((me.x - other.x) * (-m * k), m * p)
}

/// What softening changes, per unit G, in the pull and potential on `me` of the particles of
/// node `k` that a multipole has taken as point masses: the pairs within a kernel of theirs
/// (r < R h_j; the multipole was accepted beyond `me`'s own), found by descending only where a
/// node's largest h reaches `me`. A node of the tree whose hmax comes from one wide particle
/// (the halo of a Plummer sphere) is taken as a multipole and corrected here, not opened for it.
#[inline(always)]
fn soften_inside<V: Vector, K: KernelShape>(
    tree: &Tree<V>,
    moments: &[Moments],
    softening: &Softening,
    src: &Sources<V>,
    me: &Body,
    k: u32,
    stack: &mut Vec<u32>,
) -> (DVec3, f64, usize) {
    let radius = K::RADIUS;
    let (mut acc, mut phi, mut pairs) = (DVec3::ZERO, 0.0, 0);
    stack.clear();
    stack.push(k);
    while let Some(k) = stack.pop() {
        let n = &tree.nodes[k as usize];
        let mo = &moments[k as usize];
        if (me.x - mo.com).length() - mo.size >= radius * n.hmax {
            continue;
        }
        if !n.is_leaf() {
            stack.push(k + n.right);
            stack.push(k + 1);
            continue;
        }
        for j in n.start as usize..n.end as usize {
            let xj = src.x[j].to_dvec3();
            let dx = me.x - xj;
            let r2 = dx.length_squared();
            let reach = radius * src.h[j];
            if r2 >= reach * reach {
                continue;
            }
            let other = Body::of(src, j);
            let m = src.m[j];
            let (a, p) = softened_pair::<K>(softening, me, &other, m);
            let rinv = 1.0 / r2.sqrt();
            acc += a + dx * (m * rinv * rinv * rinv);
            phi += p + m * rinv;
            pairs += 1;
        }
    }
    (acc, phi, pairs)
}

/// What one pass did: the work per particle, for benchmarks.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GravityStats {
    pub particles: u64,
    /// Far nodes summed, over the leaves (each once per leaf with the expansion, once per
    /// particle without).
    pub far_nodes: u64,
    /// Particle pairs of the near field.
    pub near_pairs: u64,
    /// Those of them within reach of a kernel, computed softened.
    pub softened_pairs: u64,
}

impl GravityStats {
    pub(super) fn merge(self, o: GravityStats) -> GravityStats {
        GravityStats {
            particles: self.particles + o.particles,
            far_nodes: self.far_nodes + o.far_nodes,
            near_pairs: self.near_pairs + o.near_pairs,
            softened_pairs: self.softened_pairs + o.softened_pairs,
        }
    }
}

/// The particles' state the pass reads.
pub struct Sources<'a, V: Vector> {
    pub x: &'a [V],
    pub m: &'a [f64],
    pub h: &'a [f64],
    /// 1/h.
    pub hinv: &'a [f64],
    /// ζ/Ω of the grad-h term, from the density pass.
    pub zeta: &'a [f64],
    /// The positions again as x, y and z apart, for the Newtonian pair loop's vector lanes.
    pub apart: &'a [Vec<f64>; 3],
}

/// Where the pass writes: the acceleration it adds to, and its own copies of the gravitational
/// acceleration (x, y, z per particle) and the potential per unit mass.
pub struct Outputs<'a, V: Vector> {
    pub a: DisjointSlice<'a, V>,
    pub gravity: DisjointSlice<'a, f64>,
    pub potential: DisjointSlice<'a, f64>,
}

impl<V: Vector> Outputs<'_, V> {
    /// Particle `i`'s gravitational acceleration and potential: added to its acceleration and
    /// kept in gravity's arrays.
    ///
    /// # Safety
    /// No other thread may touch particle `i` during the call.
    #[inline(always)]
    pub(super) unsafe fn write(&self, i: usize, acc: DVec3, phi: f64) {
        unsafe {
            self.a.write(i, self.a.get(i) + from_dvec3::<V>(acc));
            self.gravity.write(3 * i, acc.x);
            self.gravity.write(3 * i + 1, acc.y);
            self.gravity.write(3 * i + 2, acc.z);
            self.potential.write(i, phi);
        }
    }
}

/// The far field about a leaf's centre (per unit G): acceleration, potential, the
/// acceleration's gradient J_ij = ∂a_i/∂x_j and its second derivatives T_ijk.
#[derive(Clone, Copy)]
struct Expansion {
    a: DVec3,
    phi: f64,
    j: DMat3,
    t: [DMat3; 3],
}

impl Default for Expansion {
    /// No field (glam's default matrix is the identity, not zero).
    fn default() -> Self {
        Expansion {
            a: DVec3::ZERO,
            phi: 0.0,
            j: DMat3::ZERO,
            t: [DMat3::ZERO; 3],
        }
    }
}

impl Expansion {
    /// Adds a node seen at offset `d` = centre − com: its monopole to second order in the
    /// offset from the centre, its quadrupole to first.
    #[inline(always)]
    fn add(&mut self, mo: &Moments, d: DVec3) {
        let (a, phi) = node_field(mo, d);
        self.a += a;
        self.phi += phi;
        let r2 = d.length_squared();
        let rinv = 1.0 / r2.sqrt();
        let rinv2 = rinv * rinv;
        let r3 = rinv * rinv2;
        let (r5, r7) = (r3 * rinv2, r3 * rinv2 * rinv2);
        let r9 = r7 * rinv2;
        let m = mo.mass;
        let qd = mo.quad_dot(d);
        let dqd = d.dot(qd);
        let dd = [d.x, d.y, d.z];
        let qdv = [qd.x, qd.y, qd.z];
        let q = mo.quad;
        let qm = [[q[0], q[1], q[2]], [q[1], q[3], q[4]], [q[2], q[4], q[5]]];
        for i in 0..3 {
            for jj in 0..3 {
                let delta = if i == jj { 1.0 } else { 0.0 };
                // Monopole: −M (δ_ij/r³ − 3 d_i d_j/r⁵); quadrupole: Q_ij/r⁵ −
                // 5 (Qd_i d_j + Qd_j d_i)/r⁷ − 2.5 (dQd) δ_ij/r⁷ + 17.5 (dQd) d_i d_j/r⁹.
                let mono = -m * (delta * r3 - 3.0 * dd[i] * dd[jj] * r5);
                let quad = qm[i][jj] * r5
                    - 5.0 * (qdv[i] * dd[jj] + qdv[jj] * dd[i]) * r7
                    - 2.5 * dqd * delta * r7
                    + 17.5 * dqd * dd[i] * dd[jj] * r9;
                self.j.col_mut(jj)[i] += mono + quad;
                for k in 0..3 {
                    let djk = if jj == k { 1.0 } else { 0.0 };
                    let dik = if i == k { 1.0 } else { 0.0 };
                    // −M [−3 (δ_ij d_k + δ_ik d_j + δ_jk d_i)/r⁵ + 15 d_i d_j d_k/r⁷].
                    let t = -m
                        * (-3.0 * (delta * dd[k] + dik * dd[jj] + djk * dd[i]) * r5
                            + 15.0 * dd[i] * dd[jj] * dd[k] * r7);
                    self.t[i].col_mut(k)[jj] += t;
                }
            }
        }
    }

    /// The field at offset `e` from the centre.
    #[inline(always)]
    fn at(&self, e: DVec3) -> (DVec3, f64) {
        let je = self.j * e;
        let te = DVec3::new(
            e.dot(self.t[0] * e),
            e.dot(self.t[1] * e),
            e.dot(self.t[2] * e),
        );
        (
            self.a + je + 0.5 * te,
            self.phi - self.a.dot(e) - 0.5 * e.dot(je) - te.dot(e) / 6.0,
        )
    }
}

/// The gravity of every particle on every particle (or on the `active` ones) by the tree:
/// writes the gravitational acceleration and the potential, and adds the acceleration to `a`.
#[allow(clippy::too_many_arguments)]
pub fn evaluate<V: Vector, K: KernelShape>(
    tree: &Tree<V>,
    moments: &[Moments],
    softening: &Softening,
    options: &GravityOptions,
    src: &Sources<V>,
    out: &Outputs<V>,
    active: Option<&Active>,
    scratch: &PerThread<GravityScratch>,
) -> GravityStats {
    let g = options.g;
    let opening_angle = options.opening_angle;
    let radius = K::RADIUS;
    // A node of size s is far enough from a particle at d > s (1 + 1/θ).
    let accept = 1.0 + 1.0 / opening_angle;
    let leaves = active.map_or(&tree.leaves[..], |a| a.leaves);
    leaves
        .par_iter()
        .map(|&leaf| {
            scratch.with(|s| {
                with_wide_vectors(
                    #[inline(always)]
                    || {
                        let node = &tree.nodes[leaf as usize];
                        let lm = &moments[leaf as usize];
                        let (centre, s_leaf, h_leaf) = (lm.com, lm.size, node.hmax);
                        s.far.clear();
                        s.each.clear();
                        s.near.clear();
                        s.patch.clear();
                        s.stack.clear();
                        s.stack.push(0);
                        while let Some(k) = s.stack.pop() {
                            let n = &tree.nodes[k as usize];
                            let mo = &moments[k as usize];
                            if mo.mass <= 0.0 {
                                continue;
                            }
                            let r = (centre - mo.com).length();
                            if k != leaf {
                                // Well separated from the whole leaf (into its expansion), or from
                                // each of its particles, which all lie within s_leaf of the centre
                                // (evaluated at each), and beyond the leaf's kernels.
                                let sizes = s_leaf + mo.size;
                                let own = radius * h_leaf;
                                // (The expansion's error grows as (s_leaf/r)³ with a larger
                                // coefficient than the multipole's (s_node/r)³: the leaf's size
                                // counts twice.)
                                let whole = sizes + s_leaf < opening_angle * r && r > sizes + own;
                                let each = sizes < opening_angle * r && r > sizes + own;
                                if whole || each {
                                    if whole {
                                        s.far.push(k);
                                    } else {
                                        s.each.push(k);
                                    }
                                    // A kernel of the node's may still reach the leaf.
                                    if r <= sizes + radius * n.hmax {
                                        s.patch.push(k);
                                    }
                                    continue;
                                }
                            }
                            // Left to each particle's own walk where the node may pass the
                            // criterion from some of them (the leaf's farthest particle is within
                            // r + s_leaf of the node); opened here where it passes for none.
                            let farthest = r + s_leaf;
                            if n.is_leaf()
                                || k == leaf
                                || mo.size < opening_angle * (farthest - mo.size)
                            {
                                s.near.push(k);
                            } else {
                                s.stack.push(k + n.right);
                                s.stack.push(k + 1);
                            }
                        }
                        let mut expansion = Expansion::default();
                        let expand = options.far_field == FarField::Expansion;
                        if expand {
                            for &k in &s.far {
                                let mo = &moments[k as usize];
                                expansion.add(mo, centre - mo.com);
                            }
                        }
                        let mut stats = GravityStats::default();
                        s.members.clear();
                        s.members.extend(
                            (node.start as usize..node.end as usize)
                                .filter(|&i| Active::has(active, i)),
                        );
                        for (c, at) in s.at.iter_mut().enumerate() {
                            at.clear();
                            at.extend(s.members.iter().map(|&i| src.apart[c][i]));
                        }
                        for f in s.field.iter_mut() {
                            f.clear();
                            f.resize(s.members.len(), 0.0);
                        }
                        // The nodes every particle of the leaf sees, four particles at a time.
                        {
                            let [fx, fy, fz, fp] = &mut s.field;
                            let at = [&s.at[0][..], &s.at[1][..], &s.at[2][..]];
                            let lists: [&[u32]; 2] = if expand {
                                [&s.each, &[]]
                            } else {
                                [&s.far, &s.each]
                            };
                            for list in lists {
                                nodes_at_particles(list, moments, at, [fx, fy, fz, fp]);
                            }
                        }
                        for (t, &i) in s.members.iter().enumerate() {
                            let xi = src.x[i].to_dvec3();
                            let hi = src.h[i];
                            let (mut acc, mut phi) = if expand {
                                expansion.at(xi - centre)
                            } else {
                                (DVec3::ZERO, 0.0)
                            };
                            acc += DVec3::new(s.field[0][t], s.field[1][t], s.field[2][t]);
                            phi += s.field[3][t];
                            let me = Body::of(src, i);
                            let mut softened = 0;
                            // The near nodes, each particle on its own: a node whose size is
                            // below θ times its distance and which lies beyond both softening
                            // lengths as a multipole, a leaf beyond them as Newtonian point
                            // masses (in vector lanes), the rest pair by pair, softened.
                            let mut pairs = 0;
                            s.own.clear();
                            s.own.extend_from_slice(&s.near);
                            s.accepted.clear();
                            s.wide.clear();
                            while let Some(k) = s.own.pop() {
                                let n = &tree.nodes[k as usize];
                                let mo = &moments[k as usize];
                                if mo.mass <= 0.0 {
                                    continue;
                                }
                                // size < θ (d − size) and d − size > R h_i, in squares.
                                let d2 = (xi - mo.com).length_squared();
                                let needed = (mo.size * accept).max(mo.size + radius * hi);
                                if k != leaf && d2 > needed * needed {
                                    s.accepted.push(k);
                                    let wide = mo.size + radius * n.hmax;
                                    if d2 < wide * wide {
                                        s.wide.push(k);
                                    }
                                } else if n.is_leaf() {
                                    let range = n.start as usize..n.end as usize;
                                    pairs += range.len();
                                    let x = [
                                        &src.apart[0][range.clone()],
                                        &src.apart[1][range.clone()],
                                        &src.apart[2][range.clone()],
                                    ];
                                    let (a, p, inside) = newtonian(
                                        xi,
                                        radius * hi,
                                        radius,
                                        x,
                                        &src.m[range.clone()],
                                        &src.h[range.clone()],
                                    );
                                    acc += a;
                                    phi += p;
                                    if inside == 0 {
                                        continue;
                                    }
                                    softened += inside;
                                    for j in range {
                                        let xj = src.x[j].to_dvec3();
                                        let reach = radius * hi.max(src.h[j]);
                                        if (xi - xj).length_squared() >= reach * reach {
                                            continue;
                                        }
                                        let other = Body::of(src, j);
                                        let (a, p) =
                                            softened_pair::<K>(softening, &me, &other, src.m[j]);
                                        acc += a;
                                        phi += p;
                                    }
                                } else {
                                    s.own.push(k + n.right);
                                    s.own.push(k + 1);
                                }
                            }
                            let (a, p) = nodes_at_particle(xi, moments, &s.accepted);
                            acc += a;
                            phi += p;
                            // The multipoles (the leaf's and this particle's) that hold a kernel
                            // reaching it: what softening changes in those pairs.
                            for &k in s.patch.iter().chain(&s.wide) {
                                let (a, p, inside) = soften_inside::<V, K>(
                                    tree,
                                    moments,
                                    softening,
                                    src,
                                    &me,
                                    k,
                                    &mut s.patching,
                                );
                                acc += a;
                                phi += p;
                                softened += inside;
                            }
                            let nodes = s.accepted.len();
                            stats.near_pairs += pairs as u64;
                            stats.softened_pairs += softened as u64;
                            stats.far_nodes +=
                                (nodes + s.each.len() + if expand { 0 } else { s.far.len() })
                                    as u64;
                            stats.particles += 1;
                            let (acc, phi) = (acc * g, phi * g);
                            // SAFETY: this leaf owns particles start..end.
                            unsafe { out.write(i, acc, phi) };
                        }
                        if expand {
                            stats.far_nodes += s.far.len() as u64;
                        }
                        stats
                    },
                )
            })
        })
        .reduce(GravityStats::default, GravityStats::merge)
}
