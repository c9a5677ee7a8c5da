//! Multi-resolution deposit for fast mode: a particle whose smoothing length spans many pixels is
//! drawn on a coarser grid and interpolated back, so that its cost no longer grows as h².
//!
//! Level L has pixels 2^L times larger than the image's, aligned with it: coarse pixel I covers
//! the image pixels [2^L I, 2^L (I + 1)). A particle goes to the coarsest level on which its
//! smoothing length spans at least [`H_MIN`] coarse pixels (so h of at least 2·H_MIN image pixels;
//! smaller particles stay on the image, drawn exactly as without levels), and is normalised there
//! as on the image: mass / (pixel area · Σ weights over its whole footprint). After the deposit,
//! the levels are prolonged coarsest first, each added into the next finer one down to the image,
//! by cell-centred interpolation, one axis after the other: fine pixel i lies in coarse pixel
//! P = ⌊i/2⌋, a quarter of a coarse pixel from its centre, and gets the six-point Lagrange
//! interpolation of the coarse pixels P − 3 … P + 2 (i even) or P − 2 … P + 3 (i odd), exact for
//! polynomials of degree 5 (weights in [`WEIGHTS`]). Its negative lobes leave small negative
//! values (up to ~2e-4 of a particle's peak) just beyond the edges of footprints; after each of
//! the two 1D passes they are handed to their neighbours ([`fixed`]), which keeps every channel's
//! sum, so pixels are not negative (where every particle's weight is non-negative).
//!
//! Mass. The weights of each fine pixel sum to 1 and are the same for every pair of fine
//! pixels, so each coarse pixel gives 2 of its value per axis to fine pixels of half its size: the
//! prolongation conserves Σ value × area as long as every fine pixel it feeds is kept (and so
//! does the fix-up, which moves values within a grid). Each level therefore holds two grids:
//! - *inner*: particles whose support lies inside the image. The grid covers the image
//!   ([0, ⌈n/2^L⌉) pixels per axis, the last one possibly overhanging it), and the shares that
//!   the prolongation would send across the image's edge are reflected back into the pixel
//!   they would have crossed from, so nothing leaves it: such a particle puts exactly its mass
//!   into the image, as it does without levels. (Its weight there is its kernel's tail: the
//!   reflection changes the edge pixels by a fraction of that tail.)
//! - *outer*: the other particles (crossing the image's edge, or just outside it), on a grid
//!   [`RING`] coarse pixels wider on each side (the ring that can still reach the image through
//!   the interpolation and its fix-up), prolonged without reflection and cut to the image at the
//!   end. The image receives exactly the part of each such particle's multi-level footprint
//!   that lies on it (fixed up within the image): two views side by side (split at a multiple
//!   of 2^L pixels) receive together exactly its mass. That share differs from the single-level
//!   one by the level's interpolation error.
//!   These particles use only levels whose pixels tile the image (2^L divides its width and
//!   height), so that in a view of exactly one period of a periodic box a particle across one
//!   edge and its periodic image across the other still put exactly its mass into the image.

use crate::splat::{Mode, Rect, Splat};
use crate::tables::Profile;
use crate::tiles::{deposit_grid, deposit_placed};
use crate::view::Geom;
use rayon::prelude::*;

/// The least number of coarse pixels a smoothing length spans on the level it is drawn on
/// (default of [`RenderOptions::multilevel`](crate::RenderOptions::multilevel)).
///
/// It trades accuracy for speed: a large particle costs ~(2R h_L)² pixels, h_L (its smoothing
/// length in pixels of its level) being between H_MIN and 2·H_MIN, and its error, with the
/// six-point Lagrange prolongation (`WEIGHTS` in levels.rs), falls as ~1/h_L⁴. With 4, a single
/// particle stays within 1e-3 of its peak of the single-level image in the worst case (h just over
/// 2^L·H_MIN pixels), and within 1e-3 of the exact mode wherever the single-level fast mode is
/// (h ≳ 16 pixels; below, the single-level mode's own point sampling, ~(pixel/h)²/4 of the peak,
/// dominates, and the levels add nothing to it); with 3 a particle with h just over 12 pixels
/// (level 2, h_L = 3) is 3.0e-3 off. Measured with
/// `cargo run --release -p phasma-render --example levels_accuracy` (cubic kernel;
/// max / rms; "single": the single-level fast mode, "exact": the exact mode's pixel integrals):
///
/// | H_MIN = 4 | vs single | vs exact | (single vs exact) |
/// |---|---|---|---|
/// | one particle, of its peak, h = 17 px (level 2, h_L = 4.3) | 4.5e-4 / 8.6e-5 | 6.0e-4 / 1.6e-4 | 8.0e-4 / 1.8e-4 |
/// | one particle, h = 64.5 px (level 4, h_L = 4.03) | 9.5e-4 / 1.2e-4 | 8.9e-4 / 1.2e-4 | 5.6e-5 / 1.2e-5 |
/// | one particle, h = 12 px (level 1, h_L = 6) | 1.5e-4 / 2.2e-5 | 1.5e-3 / 3.5e-4 | 1.6e-3 / 3.5e-4 |
/// | one particle, h = 100 px (level 4, h_L = 6.3) | 8.8e-5 / 1.6e-5 | 8.5e-5 / 1.6e-5 | 2.3e-5 / 5.1e-6 |
/// | lattice 36³ (h = 1.2 × spacing), column, h = 17 px, relative, inside | 3.4e-4 / 1.3e-4 | 3.2e-4 / 1.2e-4 | 2.4e-5 / 1.3e-5 |
/// | same, whole image (with the cube's edges) | 4.0e-4 / 1.3e-4 | 4.9e-4 / 1.2e-4 | 3.0e-4 / 4.8e-5 |
/// | lattice, column, h = 8.1 px (worst case: level 1, h_L = 4.03), inside | 3.3e-4 / 1.6e-4 | 2.5e-4 / 1.1e-4 | 1.1e-4 / 5.6e-5 |
/// | lattice, slice between lattice planes, h = 17 px, inside | 7.0e-4 / 2.4e-4 | 6.7e-4 / 2.2e-4 | 3.9e-5 / 2.0e-5 |
/// | Plummer 10⁵, ±6.5 on 512², column, relative where Σ > 1e-3 of the peak | 1.2e-4 / 1.9e-5 | 7.8e-3 / 4.6e-4 | 7.8e-3 / 4.6e-4 |
/// | same, of the peak | 1.3e-6 / 1.4e-7 | 7.2e-3 / 1.7e-4 | 7.2e-3 / 1.7e-4 |
/// | Plummer, slice z = 0, relative where > 1e-3 of the peak | 5.5e-4 / 6.2e-5 | 6.7e-2 / 3.5e-3 | 6.7e-2 / 3.5e-3 |
///
/// (The cell-centred bilinear prolongation used before, with h narrowed on coarse levels, gave
/// 8.2e-3 / 1.6e-3 for the particle with h = 17 px, 1.1e-3 / 5.1e-4 for the lattice at 17 px.)
/// The quintic kernel's errors are about a fifth of the cubic's (≤ 1.5e-4 of a particle's peak);
/// Wendland C4's are up to 2.5e-3 of the peak in the worst case (h = 64.5 px), within 1e-3 from
/// h_L ≈ 5. With H_MIN = 3 the lattice's worst case (h = 6 px) reaches 9.3e-4 / 4.5e-4 inside;
/// H_MIN = 6 costs 2.2 times the CPU time of 4 on the 36³ lattice at 512².
pub const H_MIN: f64 = 4.0;

/// The default H_MIN of each kernel: [`H_MIN`] for the cubic and quintic splines, 6 for
/// Wendland C4, whose single-particle error at H_MIN = 4 reaches 1.7e-3 (h = 33 px) and 2.5e-3
/// (h = 64.5 px) of the peak against the exact mode; at 6 it is at most 6.4e-4 from h = 24 px up
/// and never worse than the single-level fast mode's own 1.3e-3 at h = 17 px
/// (`cargo run --release -p phasma-render --example levels_accuracy -- wendland-c4`).
pub fn default_h_min(kernel: crate::Kernel) -> f64 {
    match kernel {
        crate::Kernel::WendlandC4 => 6.0,
        crate::Kernel::CubicM4 | crate::Kernel::QuinticM6 => H_MIN,
    }
}

/// Levels stop where the image would be less than this many coarse pixels across (its longer
/// side): particles larger than that are drawn there with h of more than H_MIN coarse pixels
/// (their visible part is a small piece of their kernel's top, drawn finely enough).
const N_MIN: usize = 16;

/// The coarsest level allowed for this image.
fn top_level(g: &Geom) -> u32 {
    let n = g.nx.max(g.ny);
    let mut l = 0;
    while (n >> (l + 1)) >= N_MIN {
        l += 1;
    }
    l
}

/// The grid of level `l` ≥ 1: the inner one (pixel (0, 0) is coarse pixel (0, 0)), or the outer
/// one with its ring (pixel (0, 0) is coarse pixel (−1, −1)).
fn level_geom(g: &Geom, l: u32, outer: bool) -> Geom {
    let f = (1u64 << l) as f64;
    let ring = if outer { RING } else { 0 };
    Geom {
        xmin: g.xmin - ring as f64 * f * g.dx,
        ymin: g.ymin - ring as f64 * f * g.dy,
        dx: f * g.dx,
        dy: f * g.dy,
        nx: g.nx.div_ceil(1 << l) + 2 * ring as usize,
        ny: g.ny.div_ceil(1 << l) + 2 * ring as usize,
    }
}

/// Where a splat is drawn: level (0: the image) and whether on the outer grid, packed as
/// level × 2 + outer.
fn place<const C: usize>(s: &Splat<C>, prof: &Profile, g: &Geom, h_min: f64, top: u32) -> u8 {
    // The smoothing length that sets the level is the footprint's radius over R: h for
    // projections, less for a slice near the edge of a particle (whose footprint is smaller).
    let h_px = s.reach(prof) / prof.radius / g.dx.max(g.dy);
    let mut l = 0;
    while l < top && h_px >= h_min * (2u64 << l) as f64 {
        l += 1;
    }
    if l == 0 {
        return 0;
    }
    let image = Rect {
        i0: 0,
        i1: g.nx as i64,
        j0: 0,
        j1: g.ny as i64,
    };
    let bb = s.bbox(prof, g);
    let outer = bb.intersect(&image) != bb;
    if outer {
        // Levels whose pixels tile the image exactly (2^L divides its width and height), so that
        // a particle across one edge and its periodic image across the other, in a view of one
        // period of a periodic box, are drawn on grids that coincide, and share its mass exactly.
        l = l.min(g.nx.trailing_zeros().min(g.ny.trailing_zeros()));
        if l == 0 {
            return 0;
        }
    }
    (l * 2) as u8 + outer as u8
}

/// The splat in the pixel units of its level's grid, its smoothing length narrowed so that, once
/// interpolated down to the image, its footprint has the second moment it has on the image.
///
/// A prolongation that spreads a value with variance b Δ² per axis ([`BLUR`]) adds, from level l
/// down to the image, b (Δ_l² + … + Δ_1²) = 4b (4^l − 1)/3 · dx². The footprint's own variance is
/// h² μ (μ from [`Profile::plane_variance`]), so h'² = h² − that/μ removes that O(Δ²) blur. With
/// the cell-centred bilinear prolongation (b = 3/16) this made errors 4–5 times smaller; the
/// Lagrange one used now adds no variance (b = 0), and h is kept.
fn to_level<const C: usize>(
    s: &Splat<C>,
    l: u32,
    outer: bool,
    prof: &Profile,
    g: &Geom,
) -> Splat<C> {
    let f = (1u64 << l) as f64;
    let blur = BLUR * 4.0 * (f * f - 1.0) / 3.0 * 0.5 * (g.dx * g.dx + g.dy * g.dy);
    let mu = prof.plane_variance(s.q0sq);
    // (At the levels chosen the correction is a few per cent of h; the bound never acts.)
    let h = if mu > 0.0 && blur > 0.0 {
        (s.h * s.h - blur / mu).max(0.5 * s.h * s.h).sqrt()
    } else {
        s.h
    };
    let ring = if outer { RING as f64 } else { 0.0 };
    Splat {
        u: s.u / f + ring,
        v: s.v / f + ring,
        h,
        ..*s
    }
}

/// The prolongation's 1D weights: (offset from the parent coarse pixel P = ⌊i/2⌋, weight) for an
/// even fine pixel i, at −Δ/4 from P's centre (Δ: the coarse pixel); an odd one, at +Δ/4, takes
/// them mirrored. They are those of the Lagrange interpolation through the six nearest coarse
/// centres (P − 3 … P + 2), exact for polynomials of degree 5: the coarse pixels hold point values
/// of the footprint at their centres, as the image's pixels do at theirs.
const WEIGHTS: [(i64, f64); 6] = [
    (-3, 63.0 / 8192.0),
    (-2, -495.0 / 8192.0),
    (-1, 1155.0 / 4096.0),
    (0, 3465.0 / 4096.0),
    (1, -693.0 / 8192.0),
    (2, 77.0 / 8192.0),
];

/// The variance per axis, in coarse pixels², that the prolongation adds to a field:
/// Σ w (offset + 1/4)² over [`WEIGHTS`], zero as for any interpolation exact for quadratics (the
/// cell-centred bilinear one, 1/4 and 3/4, added 3/16, which `to_level` compensated by narrowing h).
const BLUR: f64 = 0.0;

/// Width of the outer grids' ring, in pixels of their level. The prolongation alone needs 6:
/// fine pixel −6 takes coarse pixels down to ⌊−6/2⌋ − 3 = −6. The positivity fix-up ([`fixed`])
/// of a pixel depends on the pixels within 2 FIX_REACH = 6 of it, so on a grid it is as on an
/// unbounded one except within 6 pixels of the ring's edge, at distances ≥ RING − 6 from the
/// image; prolonged, such a zone starts at 2 × its distance − 6 on the finer grid. With 12 the
/// zone stays 6 pixels of each level from the image, and the image (which reads its level-1
/// pixels up to 3 out) sees none of it: what an image receives from a particle does not depend on
/// the grids' ends, so views side by side still share each particle's mass exactly.
const RING: i64 = 12;

/// The weights of fine pixel i: (global coarse index, weight).
fn fine_sources(i: i64) -> impl Iterator<Item = (i64, f64)> {
    let p = i >> 1;
    let odd = i & 1 == 1;
    WEIGHTS
        .iter()
        .map(move |&(o, w)| (if odd { p - o } else { p + o }, w))
}

/// The prolongation along one axis: for each fine pixel, its coarse sources and weights.
struct Stencil {
    off: Vec<u32>,
    src: Vec<(u32, f64)>,
    /// The fine pixels [lo, hi) (an even number of them, the first one even) whose weights are
    /// [`WEIGHTS`] unchanged (away from the reflecting edges), and the stored coarse index of the
    /// parent of pixel lo: the fast path of [`prolong_add`].
    lo: usize,
    hi: usize,
    parent: usize,
}

impl Stencil {
    /// Outer grids: coarse grid with its ring onto the fine one with its ring (`fine_ring`) or
    /// onto the image. `n_fine` counts the fine pixels without the ring.
    fn outer(n_fine: usize, fine_ring: bool) -> Stencil {
        let r = if fine_ring { RING } else { 0 };
        let nc = n_fine.div_ceil(2) as i64 + 2 * RING;
        let mut st = Stencil {
            off: vec![0],
            src: Vec::new(),
            lo: 0,
            hi: 0,
            parent: 0,
        };
        for k in 0..n_fine as i64 + 2 * r {
            let i = k - r;
            for (c, w) in fine_sources(i) {
                // Stored coarse index = global + ring.
                let c = c + RING;
                debug_assert!((0..nc).contains(&c), "outer stencil: source {c} of {nc}");
                st.src.push((c as u32, w));
            }
            st.off.push(st.src.len() as u32);
        }
        st.find_regular(r, RING);
        st
    }

    /// Inner grids: [0, ⌈n/2⌉) coarse pixels onto [0, n) fine ones, the shares that would fall
    /// outside reflected back across the edge (fine −1 → 0, n → n − 1, n + 1 → n − 2, …), so that
    /// the weights from each coarse pixel still sum to 2.
    fn inner(n_fine: usize) -> Stencil {
        let n = n_fine as i64;
        let nc = n_fine.div_ceil(2) as i64;
        let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n_fine];
        // Every fine pixel that any coarse pixel feeds, in or out of the image.
        for t in -8..n + 8 {
            for (c, w) in fine_sources(t) {
                if !(0..nc).contains(&c) {
                    continue;
                }
                let mut t = t;
                while !(0..n).contains(&t) {
                    t = if t < 0 { -1 - t } else { 2 * n - 1 - t };
                }
                let row = &mut rows[t as usize];
                match row.iter_mut().find(|(s, _)| *s == c as u32) {
                    Some(e) => e.1 += w,
                    None => row.push((c as u32, w)),
                }
            }
        }
        let mut st = Stencil {
            off: vec![0],
            src: Vec::new(),
            lo: 0,
            hi: 0,
            parent: 0,
        };
        for row in rows {
            st.src.extend(row);
            st.off.push(st.src.len() as u32);
        }
        st.find_regular(0, 0);
        st
    }

    /// Set [lo, hi) and the parent: fine pixel k is global pixel k − `r`, and coarse pixel c is
    /// stored at c + `shift`.
    fn find_regular(&mut self, r: i64, shift: i64) {
        let n = self.off.len() - 1;
        let regular = |k: usize| {
            let row = self.of(k);
            row.len() == WEIGHTS.len()
                && row
                    .iter()
                    .zip(fine_sources(k as i64 - r))
                    .all(|(&(c, w), (g, v))| c as i64 == g + shift && w == v)
        };
        let mut lo = 0;
        while lo < n && !(regular(lo) && (lo as i64 - r) & 1 == 0) {
            lo += 1;
        }
        let mut hi = lo;
        while hi + 1 < n && regular(hi) && regular(hi + 1) {
            hi += 2;
        }
        self.lo = lo;
        self.hi = hi;
        self.parent = if hi > lo {
            (((lo as i64 - r) >> 1) + shift) as usize
        } else {
            0
        };
    }

    #[inline]
    fn of(&self, k: usize) -> &[(u32, f64)] {
        &self.src[self.off[k] as usize..self.off[k + 1] as usize]
    }
}

/// How far (in pixels) the positivity fix-up of [`fixed`] moves a pixel's content: as far as the
/// prolongation's negative lobes reach beyond a footprint's edge.
const FIX_REACH: i64 = 3;

/// The value at `j` of a line of pixels `v` (None outside it) after the positivity fix-up on
/// channel `r`: a pixel whose channel r is negative hands (all channels of) its content to the
/// pixels within [`FIX_REACH`] of it, in proportion to their positive parts of channel r — all of
/// it, or the part α = S/(2 FIX_REACH d) of it (d: its deficit, S: their positive parts summed)
/// where that is less, so that no pixel, which gives at most 1/(2 FIX_REACH) of its value to each
/// of the at most 2 FIX_REACH pixels that draw on it, turns negative. Each pixel's content is
/// moved, not scaled, so every channel's sum over the line is kept.
#[inline]
fn fixed<const C: usize>(v: &impl Fn(i64) -> Option<[f64; C]>, j: i64, r: usize) -> [f64; C] {
    let pos = |k: i64| v(k).map_or(0.0, |a| a[r].max(0.0));
    let around = |k: i64| (k - FIX_REACH..=k + FIX_REACH).filter(move |&m| m != k);
    // The part of its content that pixel k hands on, and the positive parts around it summed.
    let alpha = |k: i64| match v(k) {
        Some(a) if a[r] < 0.0 => {
            let s: f64 = around(k).map(pos).sum();
            if s > 0.0 {
                ((s / (-2.0 * FIX_REACH as f64 * a[r])).min(1.0), s)
            } else {
                (0.0, 1.0)
            }
        }
        _ => (0.0, 1.0),
    };
    let me = v(j).unwrap();
    let mut out = me;
    if me[r] < 0.0 {
        let (al, _) = alpha(j);
        for o in out.iter_mut() {
            *o *= 1.0 - al;
        }
    } else if me[r] > 0.0 {
        for k in around(j) {
            let (al, s) = alpha(k);
            if al > 0.0 {
                let f = al * me[r] / s;
                let a = v(k).unwrap();
                for c in 0..C {
                    out[c] += f * a[c];
                }
            }
        }
    }
    out
}

/// Add the prolongation of `coarse` (`cnx` pixels per row) into `fine` (`fnx` per row), with
/// the stencils along x and y. With `clamp` (the channel, non-negative in every splat, that
/// sets the sign), each of the two 1D passes is followed by the fix-up of [`fixed`]: the
/// interpolation's small negative lobes at the edges of footprints are handed to their
/// neighbours, along y and then along x, the sum of every channel over the grid unchanged.
/// Rows (and, for the fix-up along y, columns) are computed independently, so the result does
/// not depend on threads.
fn prolong_add<const C: usize>(
    coarse: &[[f64; C]],
    cnx: usize,
    fine: &mut [[f64; C]],
    fnx: usize,
    sx: &Stencil,
    sy: &Stencil,
    clamp: Option<usize>,
) {
    let fny = fine.len() / fnx;
    // Along y: fine rows at coarse resolution in x, and per row the columns where channel r is
    // negative.
    let mut mix = vec![[0.0f64; C]; fny * cnx];
    let negs: Vec<Vec<usize>> = mix
        .par_chunks_mut(cnx)
        .enumerate()
        .map(|(j, m)| {
            for &(q, w) in sy.of(j) {
                let src = &coarse[q as usize * cnx..][..cnx];
                for (x, a) in m.iter_mut().zip(src) {
                    for c in 0..C {
                        x[c] += w * a[c];
                    }
                }
            }
            match clamp {
                Some(r) => (0..cnx).filter(|&i| m[i][r] < 0.0).collect(),
                None => Vec::new(),
            }
        })
        .collect();
    // The fix-up along y of the pixels within FIX_REACH of those, from the values before any
    // fix; applied to each row as the pass along x reads it.
    let fixes: Vec<Vec<(usize, [f64; C])>> = match clamp {
        Some(r) if negs.iter().any(|n| !n.is_empty()) => {
            let reach = FIX_REACH as usize;
            (0..fny)
                .into_par_iter()
                .map(|j| {
                    let mut cols: Vec<usize> = negs
                        [j.saturating_sub(reach)..(j + reach + 1).min(fny)]
                        .iter()
                        .flatten()
                        .copied()
                        .collect();
                    cols.sort_unstable();
                    cols.dedup();
                    cols.into_iter()
                        .map(|i| {
                            let col = |k: i64| {
                                (0..fny as i64)
                                    .contains(&k)
                                    .then(|| mix[k as usize * cnx + i])
                            };
                            (i, fixed(&col, j as i64, r))
                        })
                        .collect()
                })
                .collect()
        }
        _ => Vec::new(),
    };
    // Along x, into a line that is fixed up before it is added to the fine row.
    fine.par_chunks_mut(fnx).enumerate().for_each_init(
        || (vec![[0.0f64; C]; fnx], vec![[0.0f64; C]; cnx]),
        |(line, own), (j, row)| {
            let mut mix = &mix[j * cnx..][..cnx];
            if let Some(f) = fixes.get(j).filter(|f| !f.is_empty()) {
                own.copy_from_slice(mix);
                for &(i, a) in f {
                    own[i] = a;
                }
                mix = own;
            }
            line.fill([0.0; C]);
            for i in (0..sx.lo).chain(sx.hi..fnx) {
                for &(p, w) in sx.of(i) {
                    let a = &mix[p as usize];
                    for c in 0..C {
                        line[i][c] += w * a[c];
                    }
                }
            }
            // Pairs of fine pixels (even, odd) with the same parent P: coarse P − 3 … P + 3.
            let w = WEIGHTS.map(|(_, w)| w);
            let pairs = line[sx.lo..sx.hi].chunks_exact_mut(2);
            for (q, pair) in pairs.enumerate() {
                let m: &[[f64; C]; 7] = mix[sx.parent + q - 3..][..7].try_into().unwrap();
                for c in 0..C {
                    let (mut e, mut o) = (0.0, 0.0);
                    for k in 0..6 {
                        e += w[k] * m[k][c];
                        o += w[k] * m[6 - k][c];
                    }
                    pair[0][c] = e;
                    pair[1][c] = o;
                }
            }
            if let Some(r) = clamp {
                let reach = FIX_REACH as usize;
                let mut near = Vec::new();
                for i in (0..fnx).filter(|&i| line[i][r] < 0.0) {
                    near.extend(i.saturating_sub(reach)..(i + reach + 1).min(fnx));
                }
                if !near.is_empty() {
                    near.sort_unstable();
                    near.dedup();
                    let v = |k: i64| (0..fnx as i64).contains(&k).then(|| line[k as usize]);
                    let f: Vec<_> = near.iter().map(|&i| fixed(&v, i as i64, r)).collect();
                    for (&i, a) in near.iter().zip(f) {
                        line[i] = a;
                    }
                }
            }
            for (d, a) in row.iter_mut().zip(line.iter()) {
                for c in 0..C {
                    d[c] += a[c];
                }
            }
        },
    );
}

/// One level's grid and its pixels per row.
struct LevelImage<const C: usize> {
    data: Vec<[f64; C]>,
    nx: usize,
}

/// Deposit every splat into a fresh nx × ny image of C channels (row-major, row 0 at the bottom).
///
/// In fast mode with `h_min` given, particles whose smoothing length spans at least 2·`h_min`
/// pixels are drawn on coarser grids and interpolated back (see `levels`); exact mode, and fast
/// mode with `h_min` = None, draw every particle on the image.
pub(crate) fn deposit<const C: usize>(
    splats: &[Splat<C>],
    prof: &Profile,
    g: &Geom,
    mode: Mode,
    tile: usize,
    h_min: Option<f64>,
) -> Vec<[f64; C]> {
    match (mode, h_min) {
        (Mode::Fast, Some(h)) => deposit_levels(splats, prof, g, tile, h),
        _ => deposit_grid(splats, prof, g, mode, tile),
    }
}

/// The multi-level fast-mode deposit (see the module docs) of `splats` onto the image `g`.
fn deposit_levels<const C: usize>(
    splats: &[Splat<C>],
    prof: &Profile,
    g: &Geom,
    tile: usize,
    h_min: f64,
) -> Vec<[f64; C]> {
    let top = top_level(g);
    let timing = std::env::var_os("PHASMA_RENDER_TIMING").is_some();
    let t0 = std::time::Instant::now();
    // The image's own particles first: their levels are found in the same pass as their tiles.
    let (mut image, places) = deposit_placed(
        splats,
        prof,
        g,
        Mode::Fast,
        tile,
        Some(|s: &Splat<C>| place(s, prof, g, h_min, top)),
    );
    let deepest = places.par_iter().map(|&p| p >> 1).max().unwrap_or(0) as u32;
    if deepest == 0 {
        // Only small particles: exactly the single-level deposit.
        return image;
    }
    // Splats per (level, grid), in input order.
    let mut lists: Vec<[Vec<Splat<C>>; 2]> = (0..=deepest).map(|_| [vec![], vec![]]).collect();
    for (b, &p) in places.iter().enumerate() {
        let (l, outer) = ((p >> 1) as u32, p & 1 == 1);
        if l > 0 {
            lists[l as usize][outer as usize].push(to_level(&splats[b], l, outer, prof, g));
        }
    }
    if timing {
        let count: Vec<[usize; 2]> = lists.iter().map(|[a, b]| [a.len(), b.len()]).collect();
        let small = places.iter().filter(|&&p| p >> 1 == 0).count();
        eprintln!(
            "  levels: {small} on the image, [inner, outer] per level from 1: {:?} ({:.3} s)",
            &count[1..],
            t0.elapsed().as_secs_f64()
        );
    }
    // The positivity fix-up of the prolongation, on the last channel (the weights of a ratio, or
    // the one field), where no particle brings a negative amount of it.
    let clamp = splats
        .par_iter()
        .all(|s| s.mass[C - 1] >= 0.0)
        .then_some(C - 1);
    // Tiles large enough that a particle with h < 2 h_min level pixels is a small one (drawn by
    // its tile's task), and small enough that a coarse grid still splits into many tiles.
    let need = ((2.0 * prof.radius * h_min).ceil() as usize + 2).next_multiple_of(8);
    // Coarsest first: each grid gets its own deposit plus the prolongation of the one above.
    let mut above: [Option<LevelImage<C>>; 2] = [None, None];
    for l in (1..=deepest).rev() {
        for outer in [false, true] {
            let gl = level_geom(g, l, outer);
            let here = &lists[l as usize][outer as usize];
            let from = above[outer as usize].take();
            if here.is_empty() && from.is_none() {
                continue;
            }
            let mut data = if here.is_empty() {
                vec![[0.0; C]; gl.nx * gl.ny]
            } else {
                deposit_grid(here, prof, &gl, Mode::Fast, (tile >> l).max(need))
            };
            if let Some(c) = from {
                let (sx, sy) = stencils(g, l, outer);
                prolong_add(&c.data, c.nx, &mut data, gl.nx, &sx, &sy, clamp);
            }
            above[outer as usize] = Some(LevelImage { data, nx: gl.nx });
        }
    }
    drop(lists);
    for outer in [false, true] {
        if let Some(c) = above[outer as usize].take() {
            let (sx, sy) = stencils(g, 0, outer);
            prolong_add(&c.data, c.nx, &mut image, g.nx, &sx, &sy, clamp);
        }
    }
    if timing {
        eprintln!("  levels done: {:.3} s", t0.elapsed().as_secs_f64());
    }
    image
}

/// The stencils (x, y) that prolong level `l` + 1 onto level `l` (0: the image).
fn stencils(g: &Geom, l: u32, outer: bool) -> (Stencil, Stencil) {
    let (nx, ny) = (g.nx.div_ceil(1 << l), g.ny.div_ceil(1 << l));
    if outer {
        (Stencil::outer(nx, l > 0), Stencil::outer(ny, l > 0))
    } else {
        (Stencil::inner(nx), Stencil::inner(ny))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every coarse pixel gives a total weight of 2 to the fine pixels kept: for the inner grids
    /// all of it (the mass stays in the image), for the outer ones all but what falls beyond the
    /// fine ring (which cannot reach the image); and the outer stencils read only the ring.
    #[test]
    fn stencils_conserve_the_sum() {
        let w: f64 = WEIGHTS.iter().map(|&(_, w)| w).sum();
        assert_eq!(w, 1.0);
        let m1: f64 = WEIGHTS.iter().map(|&(o, w)| w * (o as f64 + 0.25)).sum();
        let m2: f64 = WEIGHTS
            .iter()
            .map(|&(o, w)| w * (o as f64 + 0.25).powi(2))
            .sum();
        assert!(
            m1.abs() < 1e-15 && (m2 - BLUR).abs() < 1e-15,
            "moments {m1} {m2}"
        );
        for n in [1, 2, 3, 4, 5, 7, 8, 16, 33] {
            let st = Stencil::inner(n);
            let mut given = vec![0.0; n.div_ceil(2)];
            for k in 0..n {
                for &(c, w) in st.of(k) {
                    given[c as usize] += w;
                }
            }
            assert!(
                given.iter().all(|&g| (g - 2.0).abs() < 1e-14),
                "inner n = {n}: {given:?}"
            );
            for ring in [false, true] {
                let st = Stencil::outer(n, ring);
                let nc = n.div_ceil(2) + 2 * RING as usize;
                let mut given = vec![0.0; nc];
                for k in 0..n + 2 * (ring as usize) * RING as usize {
                    for &(c, w) in st.of(k) {
                        assert!((c as usize) < nc, "outer n = {n}: source {c} of {nc}");
                        given[c as usize] += w;
                    }
                }
                // What each coarse pixel (global index stored − RING) sends into the fine range.
                let r = if ring { RING } else { 0 };
                for (c, &g) in given.iter().enumerate() {
                    let i = c as i64 - RING;
                    let want: f64 = (-r - 8..n as i64 + r + 8)
                        .filter(|t| (-r..n as i64 + r).contains(t))
                        .flat_map(|t| fine_sources(t).filter(|&(s, _)| s == i))
                        .map(|(_, w)| w)
                        .sum();
                    assert!(
                        (g - want).abs() < 1e-14,
                        "outer n = {n} ring {ring}: coarse {i}"
                    );
                }
            }
        }
    }

    #[test]
    fn top_level_keeps_n_min_pixels_across() {
        let g = |nx, ny| Geom {
            xmin: 0.0,
            ymin: 0.0,
            dx: 1.0,
            dy: 1.0,
            nx,
            ny,
        };
        assert_eq!(top_level(&g(15, 15)), 0);
        assert_eq!(top_level(&g(32, 4)), 1);
        assert_eq!(top_level(&g(512, 512)), 5);
        assert_eq!(top_level(&g(511, 100)), 4);
    }
}
