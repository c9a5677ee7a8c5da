//! A kd-tree over the particles: parallel build, per-leaf neighbour candidates, periodic images.
//!
//! The build splits each node at the median of its longest axis, so the shape of the tree depends
//! only on N and the leaf size; the particle arrays are then permuted into tree order, making every
//! node a contiguous index range. Neighbour finding is done once per leaf (as PHANTOM does): one
//! walk collects every particle that can interact with any particle of the leaf, with its periodic
//! image already applied, and the per-particle loops run over that short list.
//!
//! Nodes carry the maximum smoothing length of their particles (refitted after each density pass)
//! for gather-scatter searches; mass moments for self-gravity can be added to [`Node`] later.

use crate::boundary::Domain;
use crate::dim::Vector;
use rayon::prelude::*;

/// Nodes with more particles than this are built with their children in parallel.
const PARALLEL_BUILD_MIN: usize = 4096;

/// One tree node: the bounding box of its particles, their largest h and their index range.
#[derive(Clone, Copy, Debug, Default)]
pub struct Node<V: Vector> {
    /// Centre of the bounding box of the particle positions.
    pub centre: V,
    /// Half-widths of that box.
    pub half: V,
    /// Largest smoothing length in the node.
    pub hmax: f64,
    /// Particles start..end (in tree order).
    pub start: u32,
    pub end: u32,
    /// Offset from this node to its second child; the first child is the next node. Zero for a
    /// leaf. (Relative, so that subtrees are built in parallel into disjoint slices.)
    pub right: u32,
}

impl<V: Vector> Node<V> {
    #[inline(always)]
    pub fn is_leaf(&self) -> bool {
        self.right == 0
    }
    #[inline(always)]
    pub fn len(&self) -> usize {
        (self.end - self.start) as usize
    }
    #[inline(always)]
    pub fn is_empty(&self) -> bool {
        self.end == self.start
    }
}

/// The kd-tree. Owns its node array and the build order, both reused from step to step.
#[derive(Clone, Debug)]
pub struct Tree<V: Vector> {
    pub nodes: Vec<Node<V>>,
    /// Indices of the leaf nodes, in particle order.
    pub leaves: Vec<u32>,
    /// Maximum number of particles in a leaf.
    pub leaf_size: usize,
    /// The permutation of the last build (new index → old index).
    order: Vec<u32>,
}

/// Number of nodes in the subtree of `n` particles (the shape depends only on n).
fn subtree_nodes(n: usize, leaf_size: usize) -> usize {
    if n <= leaf_size {
        1
    } else {
        let nl = n / 2;
        1 + subtree_nodes(nl, leaf_size) + subtree_nodes(n - nl, leaf_size)
    }
}

impl<V: Vector> Tree<V> {
    pub fn new(leaf_size: usize) -> Self {
        assert!(leaf_size >= 1);
        Tree {
            nodes: Vec::new(),
            leaves: Vec::new(),
            leaf_size,
            order: Vec::new(),
        }
    }

    /// Builds the tree over `x` and returns the permutation that puts the particles in tree order
    /// (`new[i] = old[order[i]]`). The caller permutes its arrays with it; node ranges refer to the
    /// permuted order. Node boxes are computed from the positions as permuted.
    pub fn build(&mut self, x: &[V]) -> &[u32] {
        self.build_canonical(x, None)
    }

    /// [`Tree::build`], starting the partition from the particles sorted by `ids` when they
    /// are a permutation of 0..n: the tree (and the order it puts the particles in) then depends
    /// only on the positions and the ids, not on the order the particles came in, so a run
    /// restarted from a snapshot rebuilds exactly the tree the original run had.
    pub fn build_canonical(&mut self, x: &[V], ids: Option<&[u32]>) -> &[u32] {
        let n = x.len();
        self.order.clear();
        let canonical = ids.is_some_and(|ids| {
            // order[id] = i; a duplicate or out-of-range id leaves the current order.
            self.order.resize(n, u32::MAX);
            if ids.len() != n {
                return false;
            }
            for (i, &id) in ids.iter().enumerate() {
                if (id as usize) >= n || self.order[id as usize] != u32::MAX {
                    return false;
                }
                self.order[id as usize] = i as u32;
            }
            true
        });
        if !canonical {
            self.order.clear();
            self.order.extend(0..n as u32);
            // Unique ids that are not 0..n (after accretion removed some): sorted by id all the
            // same, so the tree still depends on positions and ids only.
            if let Some(ids) = ids.filter(|ids| ids.len() == n) {
                self.order.par_sort_unstable_by_key(|&i| ids[i as usize]);
            }
        }
        let total = subtree_nodes(n.max(1), self.leaf_size);
        self.nodes.clear();
        self.nodes.resize(total, Node::default());
        if n > 0 {
            build_node(x, &mut self.order, 0, &mut self.nodes, self.leaf_size);
        }
        self.leaves.clear();
        let nodes = &self.nodes;
        self.leaves
            .extend((0..nodes.len() as u32).filter(|&i| nodes[i as usize].is_leaf()));
        &self.order
    }

    /// Recomputes every node's hmax from the particles' h (after the density pass changed h).
    pub fn refit_hmax(&mut self, h: &[f64]) {
        // Leaves in parallel, then interior nodes bottom-up (children come after their parent).
        let nodes = &mut self.nodes;
        nodes.par_iter_mut().for_each(|node| {
            if node.is_leaf() {
                node.hmax = h[node.start as usize..node.end as usize]
                    .iter()
                    .fold(0.0, |a, &b| f64::max(a, b));
            }
        });
        for i in (0..nodes.len()).rev() {
            if !nodes[i].is_leaf() {
                let l = nodes[i + 1].hmax;
                let r = nodes[i + nodes[i].right as usize].hmax;
                nodes[i].hmax = l.max(r);
            }
        }
    }

    /// Recomputes every node's box and hmax from the particles as they now are, keeping the tree's
    /// shape and the particle order: after a drift that moved the particles but did not warrant a
    /// rebuild (individual timesteps drift everyone on every substep). Boxes may then overlap;
    /// the searches stay exact, only less tight.
    pub fn refit(&mut self, x: &[V], h: &[f64]) {
        let nodes = &mut self.nodes;
        nodes.par_iter_mut().for_each(|node| {
            if node.is_leaf() {
                let range = node.start as usize..node.end as usize;
                let mut lo = V::splat(f64::INFINITY);
                let mut hi = V::splat(f64::NEG_INFINITY);
                for &p in &x[range.clone()] {
                    lo = lo.min_elem(p);
                    hi = hi.max_elem(p);
                }
                node.centre = (lo + hi) * 0.5;
                node.half = (hi - lo) * 0.5;
                node.hmax = h[range].iter().fold(0.0, |a, &b| f64::max(a, b));
            }
        });
        for i in (0..nodes.len()).rev() {
            if !nodes[i].is_leaf() {
                let (l, r) = (nodes[i + 1], nodes[i + nodes[i].right as usize]);
                let lo = (l.centre - l.half).min_elem(r.centre - r.half);
                let hi = (l.centre + l.half).max_elem(r.centre + r.half);
                let node = &mut nodes[i];
                node.centre = (lo + hi) * 0.5;
                node.half = (hi - lo) * 0.5;
                node.hmax = l.hmax.max(r.hmax);
            }
        }
    }

    /// Gather search: every particle within `radius` of the box (`centre`, `half`), with its position
    /// moved to the periodic image nearest the box. `out` is cleared first.
    #[allow(clippy::too_many_arguments)]
    pub fn gather(
        &self,
        x: &[V],
        domain: &Domain<V>,
        centre: V,
        half: V,
        radius: f64,
        stack: &mut Vec<u32>,
        out: &mut Candidates<V>,
    ) {
        self.candidates(x, &[], domain, centre, half, radius, None, stack, out)
    }

    /// Gather-scatter search: every particle j within max(`radius`, `kernel_radius` h_j) of the
    /// box, with its periodic image applied. Needs node hmax up to date ([`Tree::refit_hmax`]).
    #[allow(clippy::too_many_arguments)]
    pub fn gather_scatter(
        &self,
        x: &[V],
        h: &[f64],
        domain: &Domain<V>,
        centre: V,
        half: V,
        radius: f64,
        kernel_radius: f64,
        stack: &mut Vec<u32>,
        out: &mut Candidates<V>,
    ) {
        self.candidates(
            x,
            h,
            domain,
            centre,
            half,
            radius,
            Some(kernel_radius),
            stack,
            out,
        )
    }

    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn candidates(
        &self,
        x: &[V],
        h: &[f64],
        domain: &Domain<V>,
        centre: V,
        half: V,
        radius: f64,
        scatter_kernel_radius: Option<f64>,
        stack: &mut Vec<u32>,
        out: &mut Candidates<V>,
    ) {
        out.clear();
        stack.clear();
        stack.push(0);
        while let Some(ni) = stack.pop() {
            let node = &self.nodes[ni as usize];
            // Minimum-image offset between the node and the box, and the gap between them.
            let (d, _) = domain.nearest_image(node.centre - centre);
            let reach = match scatter_kernel_radius {
                Some(kr) => radius.max(kr * node.hmax),
                None => radius,
            };
            let gap = (d.abs() - half - node.half).max_elem(V::ZERO);
            if gap.length_squared() >= reach * reach {
                continue;
            }
            // The node's own image serves all its particles when, in every periodic axis, the
            // node lies within half a period of the box centre; otherwise (a node straddling the
            // box edge) each particle takes the image nearest the box centre. Both are exact
            // while radius + box half-width < L/2, which `Simulation::new` checks.
            let (node_shift, straddles) = domain.image_of_box(node.centre - centre, node.half);
            let image = |xj: V| {
                if straddles {
                    xj + domain.nearest_image(xj - centre).1
                } else {
                    xj + node_shift
                }
            };
            // A node whose farthest point is within `radius` of every point of the box: all of
            // its particles qualify, with no per-particle test and no descent.
            let far = d.abs() + half + node.half;
            if far.length_squared() < radius * radius {
                for j in node.start..node.end {
                    out.push(image(x[j as usize]), j);
                }
                continue;
            }
            if node.is_leaf() {
                out.reserve(node.len());
                for j in node.start..node.end {
                    let xj = image(x[j as usize]);
                    let r = match scatter_kernel_radius {
                        Some(kr) => radius.max(kr * h[j as usize]),
                        None => radius,
                    };
                    let g = ((xj - centre).abs() - half).max_elem(V::ZERO);
                    out.push_if(xj, j, g.length_squared() < r * r);
                }
            } else {
                // Second child first so that the first child is walked first: candidates come out
                // in increasing index order, which keeps memory access forwards.
                stack.push(ni + node.right);
                stack.push(ni + 1);
            }
        }
    }
}

/// Candidate neighbours of one leaf: positions (with periodic shift applied) and indices. The
/// positions are also kept one array per axis, so that the distance loop over all candidates
/// (the first filter of every neighbour loop) runs in SIMD.
#[derive(Clone, Debug, Default)]
pub struct Candidates<V: Vector> {
    pub x: Vec<V>,
    pub index: Vec<u32>,
    axis: [Vec<f64>; 3],
}

impl<V: Vector> Candidates<V> {
    pub fn clear(&mut self) {
        self.x.clear();
        self.index.clear();
        for a in &mut self.axis {
            a.clear();
        }
    }

    #[inline(always)]
    pub(crate) fn push(&mut self, x: V, index: u32) {
        self.x.push(x);
        self.index.push(index);
        for d in 0..V::DIM {
            self.axis[d].push(x[d]);
        }
    }

    /// Room for `n` more candidates, for [`Candidates::push_if`].
    #[inline(always)]
    fn reserve(&mut self, n: usize) {
        self.x.reserve(n);
        self.index.reserve(n);
        for d in 0..V::DIM {
            self.axis[d].reserve(n);
        }
    }

    /// Writes the candidate past the end and keeps it only if `keep`: branch-free, since whether a
    /// leaf's particle is in range is unpredictable. Needs one slot reserved.
    #[inline(always)]
    fn push_if(&mut self, x: V, index: u32, keep: bool) {
        let n = self.index.len();
        assert!(
            self.index.capacity() > n
                && self.x.capacity() > n
                && self.axis[..V::DIM].iter().all(|a| a.capacity() > n)
        );
        let grown = n + usize::from(keep);
        // SAFETY: every array has capacity beyond n (reserved together, and they always have the
        // same length); the slot at n is written before the length may cover it.
        unsafe {
            self.x.as_mut_ptr().add(n).write(x);
            self.x.set_len(grown);
            self.index.as_mut_ptr().add(n).write(index);
            self.index.set_len(grown);
            for d in 0..V::DIM {
                self.axis[d].as_mut_ptr().add(n).write(x[d]);
                self.axis[d].set_len(grown);
            }
        }
    }

    /// Position of candidate `k` (periodic image applied).
    #[inline(always)]
    pub fn position(&self, k: usize) -> V {
        self.x[k]
    }

    /// |x_i − x_k|² for every candidate k, into `out` (replacing its contents). Written as
    /// one zip per dimension so that it compiles to straight SIMD.
    #[inline(always)]
    pub fn distances_squared(&self, xi: V, out: &mut Vec<f64>) {
        out.clear();
        let [ax, ay, az] = &self.axis;
        let sq = |a: f64, b: f64| (a - b) * (a - b);
        match V::DIM {
            1 => out.extend(ax.iter().map(|&x| sq(xi[0], x))),
            2 => out.extend(
                ax.iter()
                    .zip(ay)
                    .map(|(&x, &y)| sq(xi[0], x) + sq(xi[1], y)),
            ),
            _ => out.extend(
                ax.iter()
                    .zip(ay)
                    .zip(az)
                    .map(|((&x, &y), &z)| sq(xi[0], x) + sq(xi[1], y) + sq(xi[2], z)),
            ),
        }
    }

    pub fn len(&self) -> usize {
        self.index.len()
    }
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }
}

/// Builds the subtree rooted at `nodes[0]` over the particles `order` (a sub-slice of the
/// permutation whose first entry will sit at tree index `start`).
fn build_node<V: Vector>(
    x: &[V],
    order: &mut [u32],
    start: usize,
    nodes: &mut [Node<V>],
    leaf_size: usize,
) {
    let n = order.len();
    let (lo, hi) = bounds(x, order);
    let centre = (lo + hi) * 0.5;
    let half = (hi - lo) * 0.5;
    let node = &mut nodes[0];
    node.centre = centre;
    node.half = half;
    node.start = start as u32;
    node.end = (start + n) as u32;
    node.hmax = 0.0;
    if n <= leaf_size {
        node.right = 0;
        return;
    }
    // Split the longest axis at the median.
    let mut axis = 0;
    for k in 1..V::DIM {
        if half[k] > half[axis] {
            axis = k;
        }
    }
    let nl = n / 2;
    order.select_nth_unstable_by(nl, |&a, &b| {
        x[a as usize][axis].total_cmp(&x[b as usize][axis])
    });
    let left_nodes = subtree_nodes(nl, leaf_size);
    node.right = (left_nodes + 1) as u32;
    let (_, children) = nodes.split_at_mut(1);
    let (left, right) = children.split_at_mut(left_nodes);
    let (order_l, order_r) = order.split_at_mut(nl);
    if n >= PARALLEL_BUILD_MIN {
        rayon::join(
            || build_node(x, order_l, start, left, leaf_size),
            || build_node(x, order_r, start + nl, right, leaf_size),
        );
    } else {
        build_node(x, order_l, start, left, leaf_size);
        build_node(x, order_r, start + nl, right, leaf_size);
    }
}

/// Bounding box of the particles `order`.
fn bounds<V: Vector>(x: &[V], order: &[u32]) -> (V, V) {
    let mut lo = V::splat(f64::INFINITY);
    let mut hi = V::splat(f64::NEG_INFINITY);
    if order.len() >= PARALLEL_BUILD_MIN * 4 {
        return order
            .par_chunks(PARALLEL_BUILD_MIN)
            .map(|c| bounds(x, c))
            .reduce(
                || (V::splat(f64::INFINITY), V::splat(f64::NEG_INFINITY)),
                |a, b| (a.0.min_elem(b.0), a.1.max_elem(b.1)),
            );
    }
    for &i in order {
        let p = x[i as usize];
        lo = lo.min_elem(p);
        hi = hi.max_elem(p);
    }
    (lo, hi)
}
