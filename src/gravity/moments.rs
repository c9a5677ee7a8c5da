//! Mass moments of the tree's nodes: mass, centre of mass, the traceless quadrupole about it and
//! the radius about it that holds every particle. Formed from the particles for the leaves (in
//! parallel), then for each interior node from its two children (parallel-axis theorem), so a
//! refit after the particles moved costs one pass over them and one over the nodes.

use crate::dim::Vector;
use crate::tree::Tree;
use glam::DVec3;
use rayon::prelude::*;

/// One node's moments.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moments {
    pub mass: f64,
    /// Centre of mass.
    pub com: DVec3,
    /// No particle of the node is farther than this from its centre of mass (next to the mass
    /// and the centre: the walk's test reads these three, one cache line).
    pub size: f64,
    /// Q_ij = Σ m (3 x_i x_j − |x|² δ_ij) about the centre of mass: xx, xy, xz, yy, yz, zz.
    pub quad: [f64; 6],
    /// Σ m |x|² about the centre of mass (with Q, the whole second moment).
    pub trace: f64,
    /// O_ijk = Σ m x_i x_j x_k about the centre of mass: xxx, xxy, xxz, xyy, xyz, xzz, yyy, yyz,
    /// yzz, zzz (the dual walk's octupoles).
    pub oct: [f64; 10],
}

impl Moments {
    /// Q·d.
    #[inline(always)]
    pub fn quad_dot(&self, d: DVec3) -> DVec3 {
        let q = &self.quad;
        DVec3::new(
            q[0] * d.x + q[1] * d.y + q[2] * d.z,
            q[1] * d.x + q[3] * d.y + q[4] * d.z,
            q[2] * d.x + q[4] * d.y + q[5] * d.z,
        )
    }

    /// The moments of particles `x`, `m` (the range of one leaf).
    pub(super) fn of_particles<V: Vector>(x: &[V], m: &[f64]) -> Moments {
        let mass: f64 = m.iter().sum();
        if mass <= 0.0 {
            return Moments::default();
        }
        let com = x
            .iter()
            .zip(m)
            .fold(DVec3::ZERO, |s, (x, &m)| s + x.to_dvec3() * m)
            / mass;
        let mut quad = [0.0; 6];
        let (mut trace, mut oct) = (0.0, [0.0; 10]);
        let mut size2: f64 = 0.0;
        for (x, &m) in x.iter().zip(m) {
            let d = x.to_dvec3() - com;
            add_quad(&mut quad, d, m);
            trace += m * d.length_squared();
            add_oct(&mut oct, d, m, None);
            size2 = size2.max(d.length_squared());
        }
        Moments {
            mass,
            com,
            quad,
            trace,
            oct,
            size: size2.sqrt(),
        }
    }

    /// The moments of two nodes together.
    fn combine(a: &Moments, b: &Moments) -> Moments {
        let mass = a.mass + b.mass;
        if mass <= 0.0 {
            return Moments::default();
        }
        let com = (a.com * a.mass + b.com * b.mass) / mass;
        let mut quad = [0.0; 6];
        let (mut trace, mut oct) = (0.0, [0.0; 10]);
        let mut size: f64 = 0.0;
        for c in [a, b] {
            if c.mass <= 0.0 {
                continue;
            }
            let d = c.com - com;
            for (q, qc) in quad.iter_mut().zip(c.quad) {
                *q += qc;
            }
            add_quad(&mut quad, d, c.mass);
            trace += c.trace + c.mass * d.length_squared();
            for (o, oc) in oct.iter_mut().zip(c.oct) {
                *o += oc;
            }
            add_oct(&mut oct, d, c.mass, Some(c));
            size = size.max(d.length() + c.size);
        }
        Moments {
            mass,
            com,
            quad,
            trace,
            oct,
            size,
        }
    }
}

/// Adds m (3 d d − |d|² I) to `quad`.
#[inline(always)]
fn add_quad(quad: &mut [f64; 6], d: DVec3, m: f64) {
    let r2 = d.length_squared();
    quad[0] += m * (3.0 * d.x * d.x - r2);
    quad[1] += m * 3.0 * d.x * d.y;
    quad[2] += m * 3.0 * d.x * d.z;
    quad[3] += m * (3.0 * d.y * d.y - r2);
    quad[4] += m * 3.0 * d.y * d.z;
    quad[5] += m * (3.0 * d.z * d.z - r2);
}

/// Adds m d_i d_j d_k to `oct`, and with a child's moments `c` (shifted by d to its parent's
/// centre) also its second moment's cross terms S_ij d_k + S_ik d_j + S_jk d_i, where
/// S = (Q + Σ m |x|² I)/3.
#[inline(always)]
fn add_oct(oct: &mut [f64; 10], d: DVec3, m: f64, c: Option<&Moments>) {
    const TRIPLES: [[usize; 3]; 10] = [
        [0, 0, 0],
        [0, 0, 1],
        [0, 0, 2],
        [0, 1, 1],
        [0, 1, 2],
        [0, 2, 2],
        [1, 1, 1],
        [1, 1, 2],
        [1, 2, 2],
        [2, 2, 2],
    ];
    const S2: [[usize; 3]; 3] = [[0, 1, 2], [1, 3, 4], [2, 4, 5]];
    let v = [d.x, d.y, d.z];
    let second = c.map(|c| {
        let mut s = [0.0; 6];
        for (k, sk) in s.iter_mut().enumerate() {
            let diagonal = matches!(k, 0 | 3 | 5);
            *sk = (c.quad[k] + if diagonal { c.trace } else { 0.0 }) / 3.0;
        }
        s
    });
    for (slot, [i, j, k]) in TRIPLES.into_iter().enumerate() {
        oct[slot] += m * v[i] * v[j] * v[k];
        if let Some(s) = &second {
            oct[slot] += s[S2[i][j]] * v[k] + s[S2[i][k]] * v[j] + s[S2[j][k]] * v[i];
        }
    }
}

/// Fills `out` with the moments of every node of `tree` over the particles `x`, `m` (in tree
/// order). Children follow their parent in the node array, so a reverse sweep sees both
/// children of a node before it.
pub fn refit<V: Vector>(tree: &Tree<V>, x: &[V], m: &[f64], out: &mut Vec<Moments>) {
    let nodes = &tree.nodes;
    out.clear();
    out.resize(nodes.len(), Moments::default());
    out.par_iter_mut()
        .zip(nodes.par_iter())
        .for_each(|(mo, n)| {
            if n.is_leaf() {
                let (s, e) = (n.start as usize, n.end as usize);
                *mo = Moments::of_particles(&x[s..e], &m[s..e]);
            }
        });
    for k in (0..nodes.len()).rev() {
        let n = &nodes[k];
        if !n.is_leaf() {
            out[k] = Moments::combine(&out[k + 1], &out[k + n.right as usize]);
        }
    }
}
