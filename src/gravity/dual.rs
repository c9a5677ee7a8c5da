//! The gravity pass by symmetric node–node interactions: a dual-tree walk (Dehnen 2000, 2002;
//! his falcON), the default (`far_field = "node-node"`).
//!
//! The walk visits pairs of nodes. Two nodes A and B whose sizes (every particle within s of the
//! centre of mass) satisfy s_A + s_B + ½|s_A − s_B| < θ r interact once for both (the larger
//! size counts 1.5 times: a large node's own series sets the error where it meets a small one,
//! a halo's node and a compact core): each gets the other's
//! monopole and quadrupole as a Taylor series of ψ = Σ m/|x − x_b| about its own centre of mass,
//! to fourth order (the same derivative tensors serve both sides, with the odd orders' signs
//! flipped). Otherwise the larger node is opened (both, high in the tree, so that the halves
//! run in parallel), down to pairs of leaves, whose particles interact pair by pair, each pair
//! once for both (Newtonian a tile at a time, [`super::tiles`], where beyond both kernels, else
//! softened with the grad-h term, as [`super::walk`]). Where a node–node interaction holds particles within a
//! kernel of each other (possible when a node holds one wide particle, as in the sparse halo of a
//! Plummer sphere), those pairs get what softening changes in them, found by a descent that
//! goes only where the nodes' boxes are within a kernel; opening such nodes instead would open
//! every node that holds a wide particle. A node's own pairs are its children's own and the
//! children's mutual ones. After the walk each node's series is shifted to its children's
//! centres and added, down to the leaves, where it is evaluated at each particle.
//!
//! What this conserves: every pair's force is antisymmetric by construction, and so is every
//! node–node interaction (the series' truncation keeps Σ m a of A equal and opposite to B's:
//! the quadrupoles are the particles' own second moments), so total momentum is conserved to
//! rounding. The cost is O(N): no walk per particle, and the far field once per pair of nodes.
//!
//! With individual timesteps the walk skips pairs of nodes that hold no active particle and
//! gives the series only to the nodes that do. The pass writes the same bits for any number of
//! threads: the two halves of a parallel step write disjoint nodes and particles.
//!
//! Errors and costs against the leaf walk: BENCHMARKS.md ("Self-gravity").

use super::lanes::{MUTUAL_MAX, mutual_newtonian};
use super::moments::Moments;
use super::softening::Softening;
use super::tiles;
use super::walk::{Body, GravityStats, Outputs, Sources, softened_terms};
use crate::dim::Vector;
use crate::hydro::Active;
use crate::parallel::DisjointSlice;
use crate::tree::Tree;
use glam::DVec3;
use phasma_render::KernelShape;
use rayon::prelude::*;
use std::marker::PhantomData;

/// Pairs of nodes holding at least this many particles together are split on two threads.
const PARALLEL_FROM: usize = 4096;

/// A Taylor series of ψ (per unit G: the potential is −G ψ, the pull G ∇ψ) about a node's centre
/// of mass: ψ(c + e) = c0 + c1·e + ½ c2:ee + ⅙ c3:eee + ¹⁄₂₄ c4:eeee, the tensors symmetric and
/// stored by their distinct components in lexicographic order (c2: xx, xy, xz, yy, yz, zz; c3:
/// xxx, xxy, …, zzz; c4: xxxx, xxxy, …, zzzz). The fourth order holds the monopoles only: it is
/// the sink side's share of the error at third order in size over distance, which the sources'
/// (their octupoles, absent) leaves smaller for nodes filled about evenly.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Field {
    c0: f64,
    c1: [f64; 3],
    c2: [f64; 6],
    c3: [f64; 10],
    c4: [f64; 15],
}

/// What the tensor contractions below take: f64, or [`Two`] of them side by side.
trait Lane: Copy + std::ops::Add<Output = Self> + std::ops::Mul<f64, Output = Self> {}
impl Lane for f64 {}
impl Lane for Two {}

/// A symmetric matrix times `d`.
#[inline(always)]
fn dot2<T: Lane>(m: &[T; 6], [x, y, z]: [f64; 3]) -> [T; 3] {
    [
        m[0] * x + m[1] * y + m[2] * z,
        m[1] * x + m[3] * y + m[4] * z,
        m[2] * x + m[4] * y + m[5] * z,
    ]
}

/// A symmetric rank-3 tensor contracted once with `d`.
#[inline(always)]
fn dot3<T: Lane>(c: &[T; 10], [x, y, z]: [f64; 3]) -> [T; 6] {
    [
        c[0] * x + c[1] * y + c[2] * z,
        c[1] * x + c[3] * y + c[4] * z,
        c[2] * x + c[4] * y + c[5] * z,
        c[3] * x + c[6] * y + c[7] * z,
        c[4] * x + c[7] * y + c[8] * z,
        c[5] * x + c[8] * y + c[9] * z,
    ]
}

/// A symmetric rank-4 tensor contracted once with `d`.
#[inline(always)]
fn dot4(c: &[f64; 15], [x, y, z]: [f64; 3]) -> [f64; 10] {
    [
        c[0] * x + c[1] * y + c[2] * z,
        c[1] * x + c[3] * y + c[4] * z,
        c[2] * x + c[4] * y + c[5] * z,
        c[3] * x + c[6] * y + c[7] * z,
        c[4] * x + c[7] * y + c[8] * z,
        c[5] * x + c[8] * y + c[9] * z,
        c[6] * x + c[10] * y + c[11] * z,
        c[7] * x + c[11] * y + c[12] * z,
        c[8] * x + c[12] * y + c[13] * z,
        c[9] * x + c[13] * y + c[14] * z,
    ]
}

impl Field {
    fn add(&mut self, o: &Field) {
        self.c0 += o.c0;
        for (a, b) in self.c1.iter_mut().zip(o.c1) {
            *a += b;
        }
        for (a, b) in self.c2.iter_mut().zip(o.c2) {
            *a += b;
        }
        for (a, b) in self.c3.iter_mut().zip(o.c3) {
            *a += b;
        }
        for (a, b) in self.c4.iter_mut().zip(o.c4) {
            *a += b;
        }
    }

    /// The series' coefficients about the centre moved by `e` (nested, as Horner's rule):
    /// c3' = c3 + c4·e, c2' = c2 + (c3 + ½ c4·e)·e, c1' = c1 + (c2 + ½ (c3 + ⅓ c4·e)·e)·e, and
    /// c0' likewise; the last three are the value, gradient and Hessian there.
    #[inline(always)]
    fn expand(&self, e: [f64; 3]) -> (f64, [f64; 3], [f64; 6], [f64; 10]) {
        let u = dot4(&self.c4, e);
        let mix = |w: f64| {
            let mut t = self.c3;
            for (t, u) in t.iter_mut().zip(u) {
                *t += w * u;
            }
            t
        };
        let (c3_1, c3_2, c3_3, c3_4) = (mix(1.0), mix(0.5), mix(1.0 / 3.0), mix(0.25));
        let stage2 = |t: &[f64; 10], w: f64| {
            let v = dot3(t, e);
            let mut m = self.c2;
            for (m, v) in m.iter_mut().zip(v) {
                *m += w * v;
            }
            m
        };
        let (c2_1, c2_2, c2_3) = (
            stage2(&c3_2, 1.0),
            stage2(&c3_3, 0.5),
            stage2(&c3_4, 1.0 / 3.0),
        );
        let stage1 = |m: &[f64; 6], w: f64| {
            let v = dot2(m, e);
            [
                self.c1[0] + w * v[0],
                self.c1[1] + w * v[1],
                self.c1[2] + w * v[2],
            ]
        };
        let (c1_1, c1_2) = (stage1(&c2_2, 1.0), stage1(&c2_3, 0.5));
        let c0_1 = self.c0 + c1_2[0] * e[0] + c1_2[1] * e[1] + c1_2[2] * e[2];
        (c0_1, c1_1, c2_1, c3_1)
    }

    /// The same polynomial about a centre moved by `d`.
    fn shifted(&self, d: [f64; 3]) -> Field {
        let (c0, c1, c2, c3) = self.expand(d);
        Field {
            c0,
            c1,
            c2,
            c3,
            c4: self.c4,
        }
    }

    /// ∇ψ and ψ at offset `e` from the centre.
    #[inline(always)]
    fn at(&self, e: [f64; 3]) -> ([f64; 3], f64) {
        let (value, grad, _, _) = self.expand(e);
        (grad, value)
    }
}

/// Both sides of a node pair at once: lane 0 the series on `a` (from b's moments), lane 1 the
/// series on `b` (from a's). The same arithmetic on two sources, in one SSE2 register (LLVM
/// turns these element-wise loops into packed instructions).
#[derive(Clone, Copy, Debug, Default)]
struct Two([f64; 2]);

impl Two {
    #[inline(always)]
    fn of(a: f64, b: f64) -> Two {
        Two([a, b])
    }
}

impl std::ops::Add for Two {
    type Output = Two;
    #[inline(always)]
    fn add(self, o: Two) -> Two {
        Two([self.0[0] + o.0[0], self.0[1] + o.0[1]])
    }
}

impl std::ops::Sub for Two {
    type Output = Two;
    #[inline(always)]
    fn sub(self, o: Two) -> Two {
        Two([self.0[0] - o.0[0], self.0[1] - o.0[1]])
    }
}

impl std::ops::Mul for Two {
    type Output = Two;
    #[inline(always)]
    fn mul(self, o: Two) -> Two {
        Two([self.0[0] * o.0[0], self.0[1] * o.0[1]])
    }
}

impl std::ops::Mul<f64> for Two {
    type Output = Two;
    #[inline(always)]
    fn mul(self, s: f64) -> Two {
        Two([self.0[0] * s, self.0[1] * s])
    }
}

/// A traceless quadrupole `q` (xx, xy, xz, yy, yz, zz) contracted with the derivative tensors
/// of 1/r at `x`, given g_n = ∂ⁿ(1/r)/∂(r²/2)ⁿ: Q:D₂, Q:D₃ and Q:D₄.
#[inline(always)]
fn quadrupole_terms(
    q: &[Two; 6],
    x: [f64; 3],
    g2: f64,
    g3: f64,
    g4: f64,
) -> (Two, [Two; 3], [Two; 6]) {
    let qx = [
        q[0] * x[0] + q[1] * x[1] + q[2] * x[2],
        q[1] * x[0] + q[3] * x[1] + q[4] * x[2],
        q[2] * x[0] + q[4] * x[1] + q[5] * x[2],
    ];
    let xqx = qx[0] * x[0] + qx[1] * x[1] + qx[2] * x[2];
    let qd3: [Two; 3] = std::array::from_fn(|i| xqx * (g3 * x[i]) + qx[i] * (2.0 * g2));
    let [x0, x1, x2] = x;
    let [q0, q1, q2] = qx;
    let (a, b) = (xqx * g4, xqx * g3);
    let c = 2.0 * g3;
    let e = 2.0 * g2;
    let qd4 = [
        a * (x0 * x0) + q0 * (c * 2.0 * x0) + b + q[0] * e,
        a * (x0 * x1) + (q1 * x0 + q0 * x1) * c + q[1] * e,
        a * (x0 * x2) + (q2 * x0 + q0 * x2) * c + q[2] * e,
        a * (x1 * x1) + q1 * (c * 2.0 * x1) + b + q[3] * e,
        a * (x1 * x2) + (q2 * x1 + q1 * x2) * c + q[4] * e,
        a * (x2 * x2) + q2 * (c * 2.0 * x2) + b + q[5] * e,
    ];
    (xqx * g2, qd3, qd4)
}

/// Adds the series that nodes `a` and `b` give each other to theirs (`on_a`: a's from b, `on_b`:
/// b's from a; either may be left out): the derivative tensors D_n of 1/r at r = com_a − com_b
/// serve both, D_n(−r) = (−1)ⁿ D_n(r).
fn add_mutual_fields(a: &Moments, b: &Moments, on_a: Option<&mut Field>, on_b: Option<&mut Field>) {
    let d = a.com - b.com;
    let x = [d.x, d.y, d.z];
    let r2 = d.length_squared();
    let rinv = 1.0 / r2.sqrt();
    let rinv2 = rinv * rinv;
    let g0 = rinv;
    let g1 = -g0 * rinv2;
    let g2 = -3.0 * g1 * rinv2;
    let g3 = -5.0 * g2 * rinv2;
    let g4 = -7.0 * g3 * rinv2;
    // The monopole's tensors per unit mass: D₁, D₂, D₃ (written out: these loops are the
    // walk's hottest outside the pairs).
    let [x0, x1, x2] = x;
    let d1 = [g1 * x0, g1 * x1, g1 * x2];
    let (xx, xy, xz, yy, yz, zz) = (x0 * x0, x0 * x1, x0 * x2, x1 * x1, x1 * x2, x2 * x2);
    let d2 = [
        g2 * xx + g1,
        g2 * xy,
        g2 * xz,
        g2 * yy + g1,
        g2 * yz,
        g2 * zz + g1,
    ];
    let (h0, h1, h2) = (g2 * x0, g2 * x1, g2 * x2);
    let d3 = [
        g3 * xx * x0 + 3.0 * h0,
        g3 * xx * x1 + h1,
        g3 * xx * x2 + h2,
        g3 * xy * x1 + h0,
        g3 * xy * x2,
        g3 * xz * x2 + h0,
        g3 * yy * x1 + 3.0 * h1,
        g3 * yy * x2 + h2,
        g3 * yz * x2 + h1,
        g3 * zz * x2 + 3.0 * h2,
    ];
    let (x4, y4, z4) = (g3 * xx, g3 * yy, g3 * zz);
    let d4 = [
        g4 * xx * xx + 6.0 * x4 + 3.0 * g2,
        g4 * xx * xy + 3.0 * g3 * xy,
        g4 * xx * xz + 3.0 * g3 * xz,
        g4 * xx * yy + x4 + y4 + g2,
        g4 * xx * yz + g3 * yz,
        g4 * xx * zz + x4 + z4 + g2,
        g4 * xy * yy + 3.0 * g3 * xy,
        g4 * xy * yz + g3 * xz,
        g4 * xy * zz + g3 * xy,
        g4 * xz * zz + 3.0 * g3 * xz,
        g4 * yy * yy + 6.0 * y4 + 3.0 * g2,
        g4 * yy * yz + 3.0 * g3 * yz,
        g4 * yy * zz + y4 + z4 + g2,
        g4 * yz * zz + 3.0 * g3 * yz,
        g4 * zz * zz + 6.0 * z4 + 3.0 * g2,
    ];
    // A source's octupole O (the third moment) contracted with D₃ and D₄, given its trace
    // t_i = O_ikk: O:D₃ = g₃ O:xxx + 3 g₂ x·t, (O:D₄)_i = g₄ x_i O:xxx + 3 g₃ (x_i x·t +
    // (O:xx)_i) + 3 g₂ t_i.
    let o: [Two; 10] = std::array::from_fn(|k| Two::of(b.oct[k], a.oct[k]));
    let oxx = dot2(&dot3(&o, x), x);
    let oxxx = oxx[0] * x0 + oxx[1] * x1 + oxx[2] * x2;
    let t = [o[0] + o[3] + o[5], o[1] + o[6] + o[8], o[2] + o[7] + o[9]];
    let xt = t[0] * x0 + t[1] * x1 + t[2] * x2;
    let od3 = oxxx * g3 + xt * (3.0 * g2);
    let od4: [Two; 3] = std::array::from_fn(|i| {
        oxxx * (g4 * x[i]) + (xt * x[i] + oxx[i]) * (3.0 * g3) + t[i] * (3.0 * g2)
    });
    // Each side's series from the other's mass m: `odd` = −1 flips the odd orders on b (the
    // view from the other end). The octupole enters as −⅙ O:D₃ and −⅙ O:D₄ (the third term of
    // ψ(r − e) = Σ (−1)ⁿ/n! eⁿ:Dₙ(r)).
    let m = Two::of(b.mass, a.mass);
    let odd = Two::of(1.0, -1.0);
    let quad: [Two; 6] = std::array::from_fn(|k| Two::of(b.quad[k], a.quad[k]));
    let (qd2, qd3, qd4) = quadrupole_terms(&quad, x, g2, g3, g4);
    let sixth = 1.0 / 6.0;
    let c0 = m * g0 + qd2 * sixth - odd * od3 * sixth;
    let c1: [Two; 3] = std::array::from_fn(|i| odd * (m * d1[i] + qd3[i] * sixth) - od4[i] * sixth);
    let c2: [Two; 6] = std::array::from_fn(|s| m * d2[s] + qd4[s] * sixth);
    let om = odd * m;
    for (lane, f) in [on_a, on_b].into_iter().enumerate() {
        let Some(f) = f else { continue };
        f.c0 += c0.0[lane];
        for (f, c) in f.c1.iter_mut().zip(c1) {
            *f += c.0[lane];
        }
        for (f, c) in f.c2.iter_mut().zip(c2) {
            *f += c.0[lane];
        }
        let (om, m) = (om.0[lane], m.0[lane]);
        for (c, d) in f.c3.iter_mut().zip(d3) {
            *c += om * d;
        }
        for (c, d) in f.c4.iter_mut().zip(d4) {
            *c += m * d;
        }
    }
}

/// Asks for the cache lines of `f` (a hint: no effect on results).
#[inline(always)]
fn prefetch(f: &Field) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let p = (f as *const Field).cast::<i8>();
        for line in (0..size_of::<Field>()).step_by(64) {
            // SAFETY: a prefetch reads nothing; the addresses lie within `f`.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.add(line)) };
        }
    }
}

/// The dual walk's own arrays, kept from pass to pass.
#[derive(Default)]
pub struct DualScratch {
    fields: Vec<Field>,
    /// The pairs' sums per particle (per unit G): pull x, y, z and potential.
    sums: [Vec<f64>; 4],
    /// Per node: holds a particle this pass computes.
    busy: Vec<bool>,
}

/// What the walk reads and where it writes.
struct Walk<'a, V: Vector, K> {
    tree: &'a Tree<V>,
    moments: &'a [Moments],
    softening: &'a Softening,
    src: &'a Sources<'a, V>,
    theta2: f64,
    radius: f64,
    busy: Option<&'a [bool]>,
    /// Leaf pairs a tile at a time ([`tiles`]: this processor has AVX-512).
    tiles: bool,
    fields: DisjointSlice<'a, Field>,
    sums: [DisjointSlice<'a, f64>; 4],
    kernel: PhantomData<fn() -> K>,
}

impl<V: Vector, K: KernelShape> Walk<'_, V, K> {
    #[inline(always)]
    fn busy(&self, k: u32) -> bool {
        self.busy.is_none_or(|b| b[k as usize])
    }

    fn body(&self, i: usize) -> Body {
        Body::of(self.src, i)
    }

    /// Node `k`'s two children.
    #[inline(always)]
    fn halves(&self, k: u32) -> (u32, u32) {
        (k + 1, k + self.tree.nodes[k as usize].right)
    }

    /// Adds a pull and potential to particle `i`'s sums.
    ///
    /// # Safety
    /// No other thread may touch particle `i`'s sums during the call.
    #[inline(always)]
    unsafe fn add_to(&self, i: usize, a: DVec3, phi: f64) {
        let s = &self.sums;
        unsafe {
            s[0].write(i, s[0].get(i) + a.x);
            s[1].write(i, s[1].get(i) + a.y);
            s[2].write(i, s[2].get(i) + a.z);
            s[3].write(i, s[3].get(i) + phi);
        }
    }

    /// The pairs of node `k` among its own particles.
    fn own(&self, k: u32) -> GravityStats {
        if !self.busy(k) {
            return GravityStats::default();
        }
        let n = &self.tree.nodes[k as usize];
        if n.is_leaf() {
            return self.leaf_pairs(k, None);
        }
        let (c1, c2) = (k + 1, k + n.right);
        let (s1, s2) = if n.len() >= PARALLEL_FROM {
            rayon::join(|| self.own(c1), || self.own(c2))
        } else {
            (self.own(c1), self.own(c2))
        };
        s1.merge(s2).merge(self.mutual(c1, c2))
    }

    /// The interactions between disjoint nodes `a` and `b`.
    fn mutual(&self, a: u32, b: u32) -> GravityStats {
        if !(self.busy(a) || self.busy(b)) {
            return GravityStats::default();
        }
        let (na, nb) = (&self.tree.nodes[a as usize], &self.tree.nodes[b as usize]);
        if na.is_empty() || nb.is_empty() {
            return GravityStats::default();
        }
        let (ma, mb) = (&self.moments[a as usize], &self.moments[b as usize]);
        if ma.mass > 0.0 && mb.mass > 0.0 {
            let r2 = (ma.com - mb.com).length_squared();
            let sizes = ma.size + mb.size;
            // The larger node's size counts 1.5 times and the smaller's half: a large node's own
            // series is its error where it meets a small one (a halo's node and a compact core).
            let weighed = sizes + 0.5 * (ma.size - mb.size).abs();
            if weighed * weighed < self.theta2 * r2 {
                // SAFETY: this call owns nodes a and b (the walk's two halves are disjoint).
                let field =
                    |k: u32| unsafe { &mut self.fields.range_mut(k as usize..k as usize + 1)[0] };
                // The two series' lines are asked for now, to arrive while the tensors are
                // computed (the fields of a large tree are out of cache).
                for k in [a, b] {
                    prefetch(field(k));
                }
                add_mutual_fields(
                    ma,
                    mb,
                    self.busy(a).then(|| field(a)),
                    self.busy(b).then(|| field(b)),
                );
                let far = GravityStats {
                    far_nodes: 2,
                    ..GravityStats::default()
                };
                // A kernel of one may still reach the other (a wide particle of a sparse halo
                // in a node of small ones): those pairs get what softening changes.
                let beyond = sizes + self.radius * na.hmax.max(nb.hmax);
                return if r2 < beyond * beyond {
                    far.merge(self.soften_between(a, b))
                } else {
                    far
                };
            }
        }
        match (na.is_leaf(), nb.is_leaf()) {
            (true, true) => self.leaf_pairs(a, Some(b)),
            (true, false) => {
                let (b1, b2) = self.halves(b);
                self.mutual(a, b1).merge(self.mutual(a, b2))
            }
            (false, true) => {
                let (a1, a2) = self.halves(a);
                self.mutual(a1, b).merge(self.mutual(a2, b))
            }
            (false, false) if na.len() + nb.len() >= PARALLEL_FROM => {
                let ((a1, a2), (b1, b2)) = (self.halves(a), self.halves(b));
                let (s1, s2) = rayon::join(|| self.mutual(a1, b1), || self.mutual(a2, b2));
                let (s3, s4) = rayon::join(|| self.mutual(a1, b2), || self.mutual(a2, b1));
                s1.merge(s2).merge(s3).merge(s4)
            }
            (false, false) => {
                if ma.size >= mb.size {
                    let (a1, a2) = self.halves(a);
                    self.mutual(a1, b).merge(self.mutual(a2, b))
                } else {
                    let (b1, b2) = self.halves(b);
                    self.mutual(a, b1).merge(self.mutual(a, b2))
                }
            }
        }
    }

    /// Whether the boxes of nodes `a` and `b` come within a kernel (R h_max of either) of each
    /// other: where they do not, no pair between them is softened.
    fn boxes_within_a_kernel(&self, a: u32, b: u32) -> bool {
        let (na, nb) = (&self.tree.nodes[a as usize], &self.tree.nodes[b as usize]);
        let reach = self.radius * na.hmax.max(nb.hmax);
        let gap = (na.centre - nb.centre).to_dvec3().abs() - (na.half + nb.half).to_dvec3();
        gap.max(DVec3::ZERO).length_squared() < reach * reach
    }

    /// The softened pair of particle `i` (`me`) and `j`, once for both: adds j's pull and
    /// potential to its sums and returns i's.
    ///
    /// # Safety
    /// No other thread may touch particle `j`'s sums during the call.
    #[inline(always)]
    unsafe fn softened_pair(&self, me: &Body, i: usize, j: usize) -> (DVec3, f64) {
        let src = self.src;
        let other = self.body(j);
        let dx = me.x - other.x;
        let (k, p) = softened_terms::<K>(self.softening, me, &other);
        // SAFETY: passed on from the caller.
        unsafe { self.add_to(j, dx * (src.m[i] * k), src.m[i] * p) };
        (dx * (-src.m[j] * k), src.m[j] * p)
    }

    /// What softening changes in the pairs between nodes `a` and `b` that a node–node
    /// interaction took as point masses: found by descending only where the nodes' boxes lie
    /// within a kernel of each other.
    fn soften_between(&self, a: u32, b: u32) -> GravityStats {
        let (na, nb) = (&self.tree.nodes[a as usize], &self.tree.nodes[b as usize]);
        if !self.boxes_within_a_kernel(a, b) {
            return GravityStats::default();
        }
        let split_a = !na.is_leaf() && (nb.is_leaf() || na.len() >= nb.len());
        if split_a {
            let (a1, a2) = self.halves(a);
            return self.soften_between(a1, b).merge(self.soften_between(a2, b));
        }
        if !nb.is_leaf() {
            let (b1, b2) = self.halves(b);
            return self.soften_between(a, b1).merge(self.soften_between(a, b2));
        }
        let src = self.src;
        let mut stats = GravityStats::default();
        for i in na.start as usize..na.end as usize {
            let me = self.body(i);
            for j in nb.start as usize..nb.end as usize {
                let dx = me.x - src.x[j].to_dvec3();
                let r2 = dx.length_squared();
                let reach = self.radius * me.h.max(src.h[j]);
                if r2 >= reach * reach {
                    continue;
                }
                let other = self.body(j);
                let (k, p) = softened_terms::<K>(self.softening, &me, &other);
                let rinv = 1.0 / r2.sqrt();
                let (k, p) = (k - rinv * rinv * rinv, p + rinv);
                // SAFETY: this call owns nodes a and b.
                unsafe {
                    self.add_to(i, dx * (-src.m[j] * k), src.m[j] * p);
                    self.add_to(j, dx * (src.m[i] * k), src.m[i] * p);
                }
                stats.softened_pairs += 2;
            }
        }
        stats
    }

    /// The pairs between leaf `a`'s particles and leaf `b`'s (or among `a`'s own, with each
    /// particle's own potential, when `b` is None), each pair once for both.
    fn leaf_pairs(&self, a: u32, b: Option<u32>) -> GravityStats {
        if self.tiles {
            return self.leaf_tiles(a, b);
        }
        let src = self.src;
        let na = &self.tree.nodes[a as usize];
        let theirs = b.map(|b| {
            let nb = &self.tree.nodes[b as usize];
            nb.start as usize..nb.end as usize
        });
        let mut stats = GravityStats::default();
        for i in na.start as usize..na.end as usize {
            let all = theirs.clone().unwrap_or(i + 1..na.end as usize);
            let me = self.body(i);
            let mi = src.m[i];
            let (mut acc, mut phi) = (DVec3::ZERO, 0.0);
            if b.is_none() {
                // The particle's own kernel: the potential of its centre.
                phi += mi * softened_terms::<K>(self.softening, &me, &me).1;
            }
            stats.near_pairs += 2 * all.len() as u64;
            for from in all.clone().step_by(MUTUAL_MAX) {
                let range = from..(from + MUTUAL_MAX).min(all.end);
                let (x, m, h) = (
                    [
                        &src.apart[0][range.clone()],
                        &src.apart[1][range.clone()],
                        &src.apart[2][range.clone()],
                    ],
                    &src.m[range.clone()],
                    &src.h[range.clone()],
                );
                // SAFETY: this call owns leaves a and b, and `range` does not hold i.
                let (a_i, p_i, mut inside) = unsafe {
                    let s = &self.sums;
                    mutual_newtonian(
                        me.x,
                        mi,
                        self.radius * me.h,
                        self.radius,
                        x,
                        m,
                        h,
                        [
                            s[0].range_mut(range.clone()),
                            s[1].range_mut(range.clone()),
                            s[2].range_mut(range.clone()),
                            s[3].range_mut(range.clone()),
                        ],
                    )
                };
                acc += a_i;
                phi += p_i;
                stats.softened_pairs += 2 * inside.count_ones() as u64;
                // The pairs within a kernel, softened.
                while inside != 0 {
                    let j = from + inside.trailing_zeros() as usize;
                    inside &= inside - 1;
                    // SAFETY: as above.
                    let (a, p) = unsafe { self.softened_pair(&me, i, j) };
                    acc += a;
                    phi += p;
                }
            }
            // SAFETY: as above.
            unsafe { self.add_to(i, acc, phi) };
        }
        stats
    }
}

thread_local! {
    /// Each thread's list of a tile's pairs within a kernel (reused: it is 10 kB).
    static NEAR: std::cell::RefCell<Box<tiles::Near>> =
        std::cell::RefCell::new(tiles::Near::new());
}

impl<V: Vector, K: KernelShape> Walk<'_, V, K> {
    /// [`Self::leaf_pairs`] by [`tiles::mutual_tile`]: between two leaves, the kernel test only
    /// where the leaves' boxes lie within a kernel of each other; then the pairs it listed
    /// softened in lanes ([`tiles::soften`]) and added up here.
    fn leaf_tiles(&self, a: u32, b: Option<u32>) -> GravityStats {
        use tiles::TILE;
        let src = self.src;
        let na = &self.tree.nodes[a as usize];
        let side = |r: &std::ops::Range<usize>| tiles::Side {
            x: [
                &src.apart[0][r.clone()],
                &src.apart[1][r.clone()],
                &src.apart[2][r.clone()],
            ],
            m: &src.m[r.clone()],
            h: &src.h[r.clone()],
            // SAFETY: this call owns leaves a and b, whose ranges are disjoint, and each tile
            // takes one range or two disjoint ones.
            sums: unsafe { self.sums.each_ref().map(|s| s.range_mut(r.clone())) },
        };
        let blocks = |n: &crate::tree::Node<V>| {
            let end = n.end as usize;
            (n.start as usize..end)
                .step_by(TILE)
                .map(move |from| from..(from + TILE).min(end))
        };
        let mut stats = GravityStats::default();
        let Some(b) = b else {
            // A leaf's own pairs: each block with itself and with the blocks after it, and
            // each particle's own kernel (the potential at its centre).
            let n = na.len();
            stats.near_pairs = (n * n.saturating_sub(1)) as u64;
            for i in na.start as usize..na.end as usize {
                let me = self.body(i);
                let own = softened_terms::<K>(self.softening, &me, &me).1;
                // SAFETY: as above.
                unsafe { self.add_to(i, DVec3::ZERO, src.m[i] * own) };
            }
            for (x, ra) in blocks(na).enumerate() {
                stats = stats.merge(self.tile(side(&ra), None, &ra, &ra));
                for rb in blocks(na).skip(x + 1) {
                    stats = stats.merge(self.tile(side(&ra), Some(side(&rb)), &ra, &rb));
                }
            }
            return stats;
        };
        let nb = &self.tree.nodes[b as usize];
        stats.near_pairs = 2 * (na.len() * nb.len()) as u64;
        if !self.boxes_within_a_kernel(a, b) {
            for ra in blocks(na) {
                for rb in blocks(nb) {
                    tiles::mutual_tile(side(&ra), Some(side(&rb)), self.radius, None);
                }
            }
            return stats;
        }
        for ra in blocks(na) {
            for rb in blocks(nb) {
                stats = stats.merge(self.tile(side(&ra), Some(side(&rb)), &ra, &rb));
            }
        }
        stats
    }

    /// One tile with the kernel test (particles `ra` against `rb`, or among `ra`'s own when
    /// `b` is None), then its pairs within a kernel softened and added to both particles' sums.
    fn tile(
        &self,
        a: tiles::Side,
        b: Option<tiles::Side>,
        ra: &std::ops::Range<usize>,
        rb: &std::ops::Range<usize>,
    ) -> GravityStats {
        let src = self.src;
        let kernels = |r: &std::ops::Range<usize>| tiles::Kernels {
            hinv: &src.hinv[r.clone()],
            zeta: &src.zeta[r.clone()],
        };
        NEAR.with_borrow_mut(|near| {
            tiles::mutual_tile(a, b, self.radius, Some(near));
            if near.len == 0 {
                return GravityStats::default();
            }
            tiles::soften(near, kernels(ra), kernels(rb), self.softening, K::NORM[2]);
            // The pairs come in the order of a's particles: each one's sums are added once.
            let mut mine = (near.i[0] as usize, DVec3::ZERO, 0.0);
            for n in 0..near.len {
                let (i, j) = (ra.start + near.i[n] as usize, rb.start + near.j[n] as usize);
                if near.i[n] as usize != mine.0 {
                    // SAFETY: the caller owns both ranges.
                    unsafe { self.add_to(ra.start + mine.0, mine.1, mine.2) };
                    mine = (near.i[n] as usize, DVec3::ZERO, 0.0);
                }
                let dx = src.x[i].to_dvec3() - src.x[j].to_dvec3();
                let (k, p) = (near.k[n], near.p[n]);
                // SAFETY: as above.
                unsafe { self.add_to(j, dx * (src.m[i] * k), src.m[i] * p) };
                mine.1 -= dx * (src.m[j] * k);
                mine.2 += src.m[j] * p;
            }
            // SAFETY: as above.
            unsafe { self.add_to(ra.start + mine.0, mine.1, mine.2) };
            GravityStats {
                softened_pairs: 2 * near.len as u64,
                ..GravityStats::default()
            }
        })
    }
}

/// The gravity of every particle on every particle (or on the `active` ones) by the dual walk:
/// writes the gravitational acceleration and the potential, and adds the acceleration to `a`.
#[allow(clippy::too_many_arguments)]
pub fn evaluate<V: Vector, K: KernelShape>(
    tree: &Tree<V>,
    moments: &[Moments],
    softening: &Softening,
    g: f64,
    opening_angle: f64,
    src: &Sources<V>,
    out: &Outputs<V>,
    active: Option<&Active>,
    scratch: &mut DualScratch,
) -> GravityStats {
    let nodes = &tree.nodes;
    let n = src.m.len();
    let DualScratch { fields, sums, busy } = scratch;
    fields.clear();
    fields.resize(nodes.len(), Field::default());
    for s in sums.iter_mut() {
        s.clear();
        s.resize(n, 0.0);
    }
    let busy: Option<&[bool]> = match active {
        Some(act) => {
            busy.clear();
            busy.resize(nodes.len(), false);
            for &leaf in act.leaves {
                busy[leaf as usize] = true;
            }
            // Children follow their parent, so a reverse sweep sees both before it.
            for k in (0..nodes.len()).rev() {
                let node = &nodes[k];
                if !node.is_leaf() {
                    busy[k] = busy[k + 1] || busy[k + node.right as usize];
                }
            }
            Some(&busy[..])
        }
        None => None,
    };
    let mut stats = if nodes.is_empty() || n == 0 {
        GravityStats::default()
    } else {
        let [sx, sy, sz, sp] = &mut *sums;
        let walk = Walk::<V, K> {
            tree,
            moments,
            softening,
            src,
            theta2: opening_angle * opening_angle,
            radius: K::RADIUS,
            busy,
            tiles: tiles::available(),
            fields: DisjointSlice::new(fields),
            sums: [
                DisjointSlice::new(sx),
                DisjointSlice::new(sy),
                DisjointSlice::new(sz),
                DisjointSlice::new(sp),
            ],
            kernel: PhantomData,
        };
        walk.own(0)
    };
    // Each node's series down to its children's centres (parents come first in the array).
    for k in 0..nodes.len() {
        let node = &nodes[k];
        if node.is_leaf() || !busy.is_none_or(|b| b[k]) {
            continue;
        }
        let from = moments[k].com;
        let f = fields[k];
        for c in [k + 1, k + node.right as usize] {
            if busy.is_none_or(|b| b[c]) {
                let d = moments[c].com - from;
                let shifted = f.shifted([d.x, d.y, d.z]);
                fields[c].add(&shifted);
            }
        }
    }
    let leaves = active.map_or(&tree.leaves[..], |a| a.leaves);
    let sums = &*sums;
    let fields = &*fields;
    stats.particles = leaves
        .par_iter()
        .map(|&leaf| {
            let node = &nodes[leaf as usize];
            let (f, centre) = (&fields[leaf as usize], moments[leaf as usize].com);
            let mut count = 0;
            for i in (node.start as usize..node.end as usize).filter(|&i| Active::has(active, i)) {
                let e = src.x[i].to_dvec3() - centre;
                let (grad, psi) = f.at([e.x, e.y, e.z]);
                let acc = DVec3::new(
                    grad[0] + sums[0][i],
                    grad[1] + sums[1][i],
                    grad[2] + sums[2][i],
                ) * g;
                let phi = (sums[3][i] - psi) * g;
                // SAFETY: this leaf owns particles start..end.
                unsafe { out.write(i, acc, phi) };
                count += 1;
            }
            count
        })
        .sum();
    stats
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mutual_fields(a: &Moments, b: &Moments) -> (Field, Field) {
        let (mut fa, mut fb) = (Field::default(), Field::default());
        add_mutual_fields(a, b, Some(&mut fa), Some(&mut fb));
        (fa, fb)
    }

    /// A node's series, shifted and evaluated, against the direct field of its particles.
    #[test]
    fn the_mutual_series_match_the_particles_fields_and_are_equal_and_opposite() {
        let mut s = 7u64;
        let mut u = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let cloud = |centre: DVec3, u: &mut dyn FnMut() -> f64| -> Vec<(DVec3, f64)> {
            (0..30)
                .map(|_| (centre + DVec3::new(u(), u(), u()), 1.0 + u()))
                .collect()
        };
        let moments = |p: &[(DVec3, f64)]| {
            let (x, m): (Vec<DVec3>, Vec<f64>) = p.iter().copied().unzip();
            Moments::of_particles(&x, &m)
        };
        for distance in [10.0, 20.0] {
            let a = cloud(DVec3::ZERO, &mut u);
            let b = cloud(DVec3::new(0.3, -0.8, 0.5).normalize() * distance, &mut u);
            let (ma, mb) = (moments(&a), moments(&b));
            let (fa, fb) = mutual_fields(&ma, &mb);
            // A's series moved part of the way to a particle of A and evaluated for the rest:
            // the same polynomial (every order of the shift is exercised).
            let (xa, _) = a[3];
            let e = xa - ma.com;
            let (g1, p1) = fa.at([e.x, e.y, e.z]);
            let part = DVec3::new(0.3, -0.2, 0.45);
            let rest = e - part;
            let (g2, p2) = fa
                .shifted([part.x, part.y, part.z])
                .at([rest.x, rest.y, rest.z]);
            for k in 0..3 {
                assert!((g1[k] - g2[k]).abs() < 1e-12 * g1[k].abs().max(1e-3));
            }
            assert!((p1 - p2).abs() < 1e-12 * p1.abs());
            // Against B's particles summed directly: the first terms left out are of fourth order
            // in size over distance.
            let (mut grad, mut psi) = (DVec3::ZERO, 0.0);
            for (x, m) in &b {
                let d = xa - *x;
                grad -= d * (m / d.length().powi(3));
                psi += m / d.length();
            }
            let rel = (DVec3::from(g1) - grad).length() / grad.length();
            let eps = (ma.size + mb.size) / distance;
            assert!(rel < eps.powi(4), "{distance}: {rel:e} against {eps}");
            assert!(((p1 - psi) / psi).abs() < eps.powi(4));
            // Σ m ∇ψ over A from B's series equals minus B's over A's.
            let force = |p: &[(DVec3, f64)], mo: &Moments, f: &Field| {
                p.iter()
                    .map(|(x, m)| {
                        let e = *x - mo.com;
                        DVec3::from(f.at([e.x, e.y, e.z]).0) * *m
                    })
                    .sum::<DVec3>()
            };
            let (on_a, on_b) = (force(&a, &ma, &fa), force(&b, &mb, &fb));
            assert!(
                (on_a + on_b).length() < 1e-12 * on_a.length(),
                "{on_a} against {on_b}"
            );
        }
    }
}
