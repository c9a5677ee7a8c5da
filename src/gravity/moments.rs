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
    /// Q_ij = Σ m (3 x_i x_j − |x|² δ_ij) about the centre of mass: xx, xy, xz, yy, yz, zz.
    pub quad: [f64; 6],
    /// No particle of the node is farther than this from its centre of mass.
    pub size: f64,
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
    fn of_particles<V: Vector>(x: &[V], m: &[f64]) -> Moments {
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
        let mut size2: f64 = 0.0;
        for (x, &m) in x.iter().zip(m) {
            let d = x.to_dvec3() - com;
            add_quad(&mut quad, d, m);
            size2 = size2.max(d.length_squared());
        }
        Moments {
            mass,
            com,
            quad,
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
            size = size.max(d.length() + c.size);
        }
        Moments {
            mass,
            com,
            quad,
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
