//! The gravity pass: one tree walk per leaf, as PHANTOM does.
//!
//! Seen from a leaf (centre of mass c, size s_leaf: every particle within it), a node at
//! distance r from c whose size is s_node is
//! - **in the leaf's expansion** when 2 s_leaf + s_node < θ r and every pair it holds is beyond
//!   both softening lengths (r > s_leaf + s_node + R max h): its monopole and quadrupole are
//!   summed into a Taylor series of the field about c (the acceleration, its gradient and the
//!   monopoles' second derivatives), evaluated at each particle ([`FarField::Expansion`]; the
//!   leaf's size counts twice because the expansion's error grows as (s_leaf/r)³ with a larger
//!   coefficient than the multipole's);
//! - **evaluated at each particle** when s_leaf + s_node < θ r (PHANTOM's criterion) and it is
//!   beyond the softening (or always, with [`FarField::PerParticle`]);
//! - a leaf that is well separated but holds particles whose kernels may reach the leaf's (a
//!   sparse region's large h): its multipole all the same, and for those particles the softened
//!   pair in place of the point mass the multipole counted;
//! - otherwise opened; near leaves act particle by particle — those that may be within a
//!   softening length with the kernel-softened force, its grad-h term and the softened potential,
//!   the rest Newtonian in vector lanes. Each pair's terms are symmetric in the two particles,
//!   so the near field conserves momentum to rounding.
//!
//! Errors against direct summation and costs: BENCHMARKS.md ("Self-gravity").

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
    /// leaves.
    far: Vec<u32>,
    each: Vec<u32>,
    near: Vec<u32>,
    /// Far leaves holding particles whose kernels may reach the leaf's, and those particles
    /// (position, mass, h, ζ/Ω): the multipole counted them as point masses.
    corrected: Vec<u32>,
    fix_x: Vec<DVec3>,
    fix_m: Vec<f64>,
    fix_h: Vec<f64>,
    fix_zeta: Vec<f64>,
    /// The near leaves' particles that may lie within a softening length of one of the leaf's:
    /// position, mass, h and ζ/Ω.
    x: Vec<DVec3>,
    m: Vec<f64>,
    h: Vec<f64>,
    zeta: Vec<f64>,
    /// The rest of them, Newtonian for every particle of the leaf: x, y, z and mass, apart (the
    /// pair loop then runs in vector lanes).
    far_x: [Vec<f64>; 3],
    far_m: Vec<f64>,
}

/// Independent accumulators of the Newtonian pair loop (the compiler does not reassociate
/// floating-point sums, so the loop is written in lanes for SIMD).
const LANES: usize = 4;

/// One particle of a softened pair: position, h and ζ/Ω.
struct Body {
    x: DVec3,
    h: f64,
    zeta: f64,
}

/// The pull and potential (per unit G) on `me` of a particle of mass `m`: softened with both
/// kernels, with the grad-h terms, Newtonian beyond both supports; at the same place only the
/// potential of the kernels' centres.
#[inline(always)]
fn softened_pair<K: KernelShape>(
    softening: &Softening,
    me: &Body,
    other: &Body,
    m: f64,
) -> (DVec3, f64) {
    let radius = K::RADIUS;
    let dx = me.x - other.x;
    let r2 = dx.length_squared();
    let (hinv_a, hinv_b) = (1.0 / me.h, 1.0 / other.h);
    if r2 == 0.0 {
        let (_, p0) = softening.mass_and_potential(0.0);
        return (DVec3::ZERO, -0.5 * m * p0 * (hinv_a + hinv_b));
    }
    let r = r2.sqrt();
    let rinv = 1.0 / r;
    let (qa, qb) = (r * hinv_a, r * hinv_b);
    if qa >= radius && qb >= radius {
        return (dx * (-m * rinv * rinv * rinv), -m * rinv);
    }
    let (ma, pa) = softening.mass_and_potential(qa);
    let (mb, pb) = softening.mass_and_potential(qb);
    // ∇W = F r̂ at both smoothing lengths (F ≤ 0): the grad-h terms.
    let norm = K::NORM[2];
    let fa = norm * K::df(qa) * (hinv_a * hinv_a) * (hinv_a * hinv_a);
    let fb = norm * K::df(qb) * (hinv_b * hinv_b) * (hinv_b * hinv_b);
    let radial = 0.5 * (ma + mb) * rinv * rinv + 0.5 * (me.zeta * fa + other.zeta * fb);
    (
        dx * (-m * radial * rinv),
        -0.5 * m * (pa * hinv_a + pb * hinv_b),
    )
}

/// The Newtonian pull and potential (per unit G) at `xi` of the point masses `x`, `m`.
#[inline(always)]
fn newtonian(xi: DVec3, x: &[Vec<f64>; 3], m: &[f64]) -> (DVec3, f64) {
    let n = m.len();
    let (px, py, pz) = (&x[0][..n], &x[1][..n], &x[2][..n]);
    let mut ax = [0.0; LANES];
    let mut ay = [0.0; LANES];
    let mut az = [0.0; LANES];
    let mut phi = [0.0; LANES];
    let whole = n - n % LANES;
    let mut k = 0;
    while k < whole {
        for l in 0..LANES {
            let (dx, dy, dz) = (xi.x - px[k + l], xi.y - py[k + l], xi.z - pz[k + l]);
            let r2 = dx * dx + dy * dy + dz * dz;
            let rinv = 1.0 / r2.sqrt();
            let mr = m[k + l] * rinv;
            let mr3 = mr * rinv * rinv;
            ax[l] -= dx * mr3;
            ay[l] -= dy * mr3;
            az[l] -= dz * mr3;
            phi[l] -= mr;
        }
        k += LANES;
    }
    for k in whole..n {
        let (dx, dy, dz) = (xi.x - px[k], xi.y - py[k], xi.z - pz[k]);
        let r2 = dx * dx + dy * dy + dz * dz;
        let rinv = 1.0 / r2.sqrt();
        let mr = m[k] * rinv;
        let mr3 = mr * rinv * rinv;
        ax[0] -= dx * mr3;
        ay[0] -= dy * mr3;
        az[0] -= dz * mr3;
        phi[0] -= mr;
    }
    let add = |s: [f64; LANES]| (s[0] + s[1]) + (s[2] + s[3]);
    (DVec3::new(add(ax), add(ay), add(az)), add(phi))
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
}

impl GravityStats {
    fn merge(self, o: GravityStats) -> GravityStats {
        GravityStats {
            particles: self.particles + o.particles,
            far_nodes: self.far_nodes + o.far_nodes,
            near_pairs: self.near_pairs + o.near_pairs,
        }
    }
}

/// The particles' state the pass reads.
pub struct Sources<'a, V: Vector> {
    pub x: &'a [V],
    pub m: &'a [f64],
    pub h: &'a [f64],
    /// ζ/Ω of the grad-h term, from the density pass.
    pub zeta: &'a [f64],
}

/// Where the pass writes: the acceleration it adds to, and its own copies of the gravitational
/// acceleration (x, y, z per particle) and the potential per unit mass.
pub struct Outputs<'a, V: Vector> {
    pub a: DisjointSlice<'a, V>,
    pub gravity: DisjointSlice<'a, f64>,
    pub potential: DisjointSlice<'a, f64>,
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

/// A node's acceleration and potential at offset `d` = x − com from it (per unit G).
#[inline(always)]
fn node_field(mo: &Moments, d: DVec3) -> (DVec3, f64) {
    let r2 = d.length_squared();
    let rinv = 1.0 / r2.sqrt();
    let (r3, r5) = (rinv * rinv * rinv, rinv * rinv * rinv * rinv * rinv);
    let qd = mo.quad_dot(d);
    let dqd = d.dot(qd);
    let r7 = r5 * rinv * rinv;
    (
        d * (-mo.mass * r3) + qd * r5 - d * (2.5 * dqd * r7),
        -mo.mass * rinv - 0.5 * dqd * r5,
    )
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
                        s.corrected.clear();
                        s.stack.clear();
                        s.stack.push(0);
                        while let Some(k) = s.stack.pop() {
                            let n = &tree.nodes[k as usize];
                            let mo = &moments[k as usize];
                            if mo.mass <= 0.0 {
                                continue;
                            }
                            if k != leaf {
                                let r = (centre - mo.com).length();
                                let softened = radius * h_leaf.max(n.hmax);
                                // Well separated from the whole leaf (into its expansion), or from
                                // each of its particles, which all lie within s_leaf of the centre
                                // (evaluated at each).
                                let sizes = s_leaf + mo.size;
                                let nearest = r - s_leaf;
                                // (The expansion's error grows as (s_leaf/r)³ with a larger
                                // coefficient than the multipole's (s_node/r)³: the leaf's size
                                // counts twice.)
                                let whole = sizes + s_leaf < opening_angle * r;
                                let each = sizes < opening_angle * r;
                                if whole && r > sizes + softened {
                                    s.far.push(k);
                                    continue;
                                }
                                if each && nearest > mo.size + softened {
                                    s.each.push(k);
                                    continue;
                                }
                                // A leaf well separated but with particles whose kernels may
                                // reach the leaf's: its multipole all the same, and for those
                                // particles the softened pair in place of their Newtonian one.
                                if n.is_leaf() && (whole || each) {
                                    if whole {
                                        s.far.push(k);
                                    } else {
                                        s.each.push(k);
                                    }
                                    s.corrected.push(k);
                                    continue;
                                }
                            }
                            if n.is_leaf() {
                                s.near.push(k);
                            } else {
                                s.stack.push(k + n.right);
                                s.stack.push(k + 1);
                            }
                        }
                        // The near leaves' particles in two lists: those that may be within a softening
                        // length of some particle of the leaf (all pairs within R max(h) are), and those
                        // Newtonian for all of them (|x − c| − s_leaf ≥ R max(h_leaf, h)).
                        s.x.clear();
                        s.m.clear();
                        s.h.clear();
                        s.zeta.clear();
                        for c in &mut s.far_x {
                            c.clear();
                        }
                        s.far_m.clear();
                        for &k in &s.near {
                            let n = &tree.nodes[k as usize];
                            for j in n.start as usize..n.end as usize {
                                let xj = src.x[j].to_dvec3();
                                let reach = radius * h_leaf.max(src.h[j]) + s_leaf;
                                if (xj - centre).length_squared() >= reach * reach {
                                    s.far_x[0].push(xj.x);
                                    s.far_x[1].push(xj.y);
                                    s.far_x[2].push(xj.z);
                                    s.far_m.push(src.m[j]);
                                } else {
                                    s.x.push(xj);
                                    s.m.push(src.m[j]);
                                    s.h.push(src.h[j]);
                                    s.zeta.push(src.zeta[j]);
                                }
                            }
                        }
                        s.fix_x.clear();
                        s.fix_m.clear();
                        s.fix_h.clear();
                        s.fix_zeta.clear();
                        for &k in &s.corrected {
                            let n = &tree.nodes[k as usize];
                            for j in n.start as usize..n.end as usize {
                                let xj = src.x[j].to_dvec3();
                                let reach = radius * h_leaf.max(src.h[j]) + s_leaf;
                                if (xj - centre).length_squared() < reach * reach {
                                    s.fix_x.push(xj);
                                    s.fix_m.push(src.m[j]);
                                    s.fix_h.push(src.h[j]);
                                    s.fix_zeta.push(src.zeta[j]);
                                }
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
                        for i in node.start as usize..node.end as usize {
                            if !Active::has(active, i) {
                                continue;
                            }
                            let xi = src.x[i].to_dvec3();
                            let (hi, zi) = (src.h[i], src.zeta[i]);
                            let (mut acc, mut phi) = if expand {
                                expansion.at(xi - centre)
                            } else {
                                (DVec3::ZERO, 0.0)
                            };
                            let per_particle = if expand { &s.each[..] } else { &s.far[..] };
                            for &k in per_particle.iter().chain(if expand {
                                &[][..]
                            } else {
                                &s.each[..]
                            }) {
                                let mo = &moments[k as usize];
                                let (a, p) = node_field(mo, xi - mo.com);
                                acc += a;
                                phi += p;
                            }
                            let me = Body {
                                x: xi,
                                h: hi,
                                zeta: zi,
                            };
                            for k in 0..s.x.len() {
                                let other = Body {
                                    x: s.x[k],
                                    h: s.h[k],
                                    zeta: s.zeta[k],
                                };
                                let (a, p) = softened_pair::<K>(softening, &me, &other, s.m[k]);
                                acc += a;
                                phi += p;
                            }
                            // Particles of far leaves that the multipole took as point masses
                            // but whose kernels reach this one: their softened pair instead.
                            for k in 0..s.fix_x.len() {
                                let other = Body {
                                    x: s.fix_x[k],
                                    h: s.fix_h[k],
                                    zeta: s.fix_zeta[k],
                                };
                                let mj = s.fix_m[k];
                                let (a, p) = softened_pair::<K>(softening, &me, &other, mj);
                                let d = xi - other.x;
                                let rinv = 1.0 / d.length();
                                acc += a + d * (mj * rinv * rinv * rinv);
                                phi += p + mj * rinv;
                            }
                            let (a_far, phi_far) = newtonian(xi, &s.far_x, &s.far_m);
                            acc += a_far;
                            phi += phi_far;
                            stats.near_pairs += (s.x.len() + s.far_m.len()) as u64;
                            stats.far_nodes +=
                                (s.each.len() + if expand { 0 } else { s.far.len() }) as u64;
                            stats.particles += 1;
                            let (acc, phi) = (acc * g, phi * g);
                            // SAFETY: this leaf owns particles start..end.
                            unsafe {
                                out.a.write(i, out.a.get(i) + from_dvec3::<V>(acc));
                                out.gravity.write(3 * i, acc.x);
                                out.gravity.write(3 * i + 1, acc.y);
                                out.gravity.write(3 * i + 2, acc.z);
                                out.potential.write(i, phi);
                            }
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
