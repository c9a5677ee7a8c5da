//! Multi-resolution deposit for fast mode: a particle whose smoothing length spans many pixels is
//! drawn on a coarser grid and interpolated back, so that its cost no longer grows as h².
//!
//! Level L has pixels 2^L times larger than the image's, aligned with it: coarse pixel I covers
//! the image pixels [2^L I, 2^L (I + 1)). A particle goes to the coarsest level on which its
//! smoothing length spans at least [`H_MIN`] coarse pixels (so h of at least 2·H_MIN image pixels;
//! smaller particles stay on the image, drawn exactly as without levels), and is normalised there
//! as on the image: mass / (pixel area · Σ weights over its whole footprint). After the deposit,
//! the levels are prolonged coarsest first, each added into the next finer one down to the image,
//! by cell-centred bilinear interpolation: fine pixel i lies in coarse pixel P = ⌊i/2⌋ on the side
//! of P − 1 (i even) or P + 1 (i odd), and gets 3/4 of P and 1/4 of that neighbour per axis.
//!
//! Mass. Each coarse pixel gives 3/4 + 3/4 + 1/4 + 1/4 = 2 of its value per axis to fine pixels
//! of half its size, so the prolongation conserves Σ value × area as long as every fine pixel it
//! feeds is kept. Each level therefore holds two grids:
//! - *inner*: particles whose support lies inside the image. The grid covers the image
//!   ([0, ⌈n/2^L⌉) pixels per axis, the last one possibly overhanging it), and the shares that
//!   the prolongation would send across the image's edge are reflected back into the pixel
//!   they would have crossed from, so nothing leaves it: such a particle puts exactly its mass
//!   into the image, as it does without levels. (Its weight there is its kernel's tail: the
//!   reflection changes the edge pixels by a fraction of that tail.)
//! - *outer*: the other particles (crossing the image's edge, or just outside it), on a grid one
//!   coarse pixel wider on each side (the ring that can still reach the image through the
//!   interpolation), prolonged without reflection and cut to the image at the end. The image
//!   receives exactly the part of each such particle's multi-level footprint that lies on it:
//!   two views side by side (split at a multiple of 2^L pixels) receive together exactly its
//!   mass. That share differs from the single-level one by the level's interpolation error.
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
/// length in pixels of its level) being between H_MIN and 2·H_MIN, and its error goes as 1/h_L².
/// With 4, smooth fields stay within ~5e-4 rms of the single-level image even in the worst case
/// (h just over 2·H_MIN pixels), half the 1e-3 aimed at; 3 would reach 7.6e-4 to 1.0e-3 there.
/// Measured with `cargo run --release -p phasma-render --example levels_accuracy` (cubic kernel;
/// max / rms; "single": the single-level fast mode, "exact": the exact mode's pixel integrals):
///
/// | H_MIN = 4 | vs single | vs exact | (single vs exact) |
/// |---|---|---|---|
/// | one particle, of its peak, h = 17 px (level 2, h_L = 4.3) | 8.2e-3 / 1.6e-3 | 9.0e-3 / 1.8e-3 | 8.0e-4 / 1.8e-4 |
/// | one particle, h = 12 px (level 1, h_L = 6) | 3.3e-3 / 6.9e-4 | 4.8e-3 / 9.8e-4 | 1.6e-3 / 3.5e-4 |
/// | one particle, h = 100 px (level 4, h_L = 6.3) | 3.8e-3 / 8.0e-4 | 3.8e-3 / 8.1e-4 | 2.3e-5 / 5.1e-6 |
/// | lattice 36³ (h = 1.2 × spacing), column, h = 17 px, relative, inside | 1.1e-3 / 5.1e-4 | 1.1e-3 / 5.0e-4 | 2.4e-5 / 1.3e-5 |
/// | same, whole image (with the cube's edges) | 3.5e-3 / 5.9e-4 | 3.7e-3 / 6.0e-4 | 3.0e-4 / 4.8e-5 |
/// | lattice, column, h = 8.1 px (worst case: level 1, h_L = 4.03), inside | 1.0e-3 / 4.8e-4 | 9.0e-4 / 4.3e-4 | 1.1e-4 / 5.6e-5 |
/// | lattice, slice between lattice planes, h = 17 px, inside | 1.7e-3 / 8.5e-4 | 1.7e-3 / 8.3e-4 | 3.9e-5 / 2.0e-5 |
/// | Plummer 10⁵, ±6.5 on 512², column, relative where Σ > 1e-3 of the peak | 1.8e-3 / 3.7e-4 | 7.8e-3 / 6.2e-4 | 7.8e-3 / 4.6e-4 |
/// | same, of the peak | 2.2e-5 / 2.3e-6 | 7.2e-3 / 1.7e-4 | 7.2e-3 / 1.7e-4 |
/// | Plummer, slice z = 0, relative where > 1e-3 of the peak | 4.3e-3 / 6.3e-4 | 6.7e-2 / 3.6e-3 | 6.7e-2 / 3.5e-3 |
///
/// One particle differs from its single-level image by at most ~0.15 (level pixel / h)² of its
/// peak (0.2 is the tested bound). With H_MIN = 3 the lattice's worst case (h = 6 px) reaches
/// 7.6e-4 rms inside and 1.0e-3 over the whole image; with H_MIN = 6 (2.2 times the CPU time of
/// 4 on the 36³ lattice at 512²), 2.3e-4 rms inside in its worst case (h = 12 px). The quintic kernel's errors are about half
/// the cubic's, Wendland C4's about the same. (Without the narrowing of h on coarse levels,
/// `to_level` in levels.rs, every figure is 4–5 times larger.)
pub const H_MIN: f64 = 4.0;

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
    let ring = if outer { 1 } else { 0 };
    Geom {
        xmin: g.xmin - ring as f64 * f * g.dx,
        ymin: g.ymin - ring as f64 * f * g.dy,
        dx: f * g.dx,
        dy: f * g.dy,
        nx: g.nx.div_ceil(1 << l) + 2 * ring,
        ny: g.ny.div_ceil(1 << l) + 2 * ring,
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
/// Sampling at coarse pixel centres and interpolating to the fine pixels ±Δ/4 from them (weights
/// 3/4 at −Δ/4 and 1/4 at +3Δ/4) spreads a value with variance 3Δ²/16 per axis; from level l
/// down to the image that adds up to (3/16)(Δ_l² + … + Δ_1²) = (4^l − 1)/4 · dx². The
/// footprint's own variance is h² μ (μ from [`Profile::plane_variance`]), so h'² = h² − that/μ:
/// this removes the O(Δ²) blur of smooth fields (4–5 times smaller errors than without it); the
/// shape of a single footprint still differs from the image's at O(Δ²/h²).
fn to_level<const C: usize>(
    s: &Splat<C>,
    l: u32,
    outer: bool,
    prof: &Profile,
    g: &Geom,
) -> Splat<C> {
    let f = (1u64 << l) as f64;
    let blur = (f * f - 1.0) / 4.0 * 0.5 * (g.dx * g.dx + g.dy * g.dy);
    let mu = prof.plane_variance(s.q0sq);
    // (At the levels chosen the correction is a few per cent of h; the bound never acts.)
    let h = if mu > 0.0 {
        (s.h * s.h - blur / mu).max(0.5 * s.h * s.h).sqrt()
    } else {
        s.h
    };
    let ring = if outer { 1.0 } else { 0.0 };
    Splat {
        u: s.u / f + ring,
        v: s.v / f + ring,
        h,
        ..*s
    }
}

/// The prolongation along one axis: for each fine pixel, its coarse sources and weights.
struct Stencil {
    off: Vec<u32>,
    src: Vec<(u32, f64)>,
}

impl Stencil {
    /// Outer grids: coarse grid with its ring onto the fine one with its ring (`fine_ring`) or
    /// onto the image. `n_fine` counts the fine pixels without the ring.
    fn outer(n_fine: usize, fine_ring: bool) -> Stencil {
        let r = fine_ring as i64;
        let mut st = Stencil {
            off: vec![0],
            src: Vec::new(),
        };
        for k in 0..n_fine as i64 + 2 * r {
            let i = k - r;
            let p = i >> 1;
            let n = if i & 1 == 1 { p + 1 } else { p - 1 };
            // Stored coarse index = global + 1 (the ring).
            st.src.push(((p + 1) as u32, 0.75));
            st.src.push(((n + 1) as u32, 0.25));
            st.off.push(st.src.len() as u32);
        }
        st
    }

    /// Inner grids: [0, ⌈n/2⌉) coarse pixels onto [0, n) fine ones, the shares that would fall
    /// outside reflected back across the edge (fine −1 → 0, n → n − 1, n + 1 → n − 2), so that the
    /// weights from each coarse pixel still sum to 2.
    fn inner(n_fine: usize) -> Stencil {
        let n = n_fine as i64;
        let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n_fine];
        for c in 0..n_fine.div_ceil(2) as i64 {
            for (t, w) in [
                (2 * c - 1, 0.25),
                (2 * c, 0.75),
                (2 * c + 1, 0.75),
                (2 * c + 2, 0.25),
            ] {
                let t = if t < 0 {
                    -1 - t
                } else if t >= n {
                    2 * n - 1 - t
                } else {
                    t
                };
                let row = &mut rows[t.clamp(0, n - 1) as usize];
                match row.iter_mut().find(|(s, _)| *s == c as u32) {
                    Some(e) => e.1 += w,
                    None => row.push((c as u32, w)),
                }
            }
        }
        let mut st = Stencil {
            off: vec![0],
            src: Vec::new(),
        };
        for row in rows {
            st.src.extend(row);
            st.off.push(st.src.len() as u32);
        }
        st
    }

    #[inline]
    fn of(&self, k: usize) -> &[(u32, f64)] {
        &self.src[self.off[k] as usize..self.off[k + 1] as usize]
    }
}

/// Add the prolongation of `coarse` (`cnx` pixels per row) into `fine` (`fnx` per row), with
/// the stencils along x and y. Rows are independent, so the result does not depend on threads.
fn prolong_add<const C: usize>(
    coarse: &[[f64; C]],
    cnx: usize,
    fine: &mut [[f64; C]],
    fnx: usize,
    sx: &Stencil,
    sy: &Stencil,
) {
    fine.par_chunks_mut(fnx).enumerate().for_each_init(
        || vec![[0.0f64; C]; cnx],
        |mix, (j, row)| {
            mix.fill([0.0; C]);
            for &(q, w) in sy.of(j) {
                let src = &coarse[q as usize * cnx..][..cnx];
                for (x, a) in mix.iter_mut().zip(src) {
                    for c in 0..C {
                        x[c] += w * a[c];
                    }
                }
            }
            for (i, d) in row.iter_mut().enumerate() {
                for &(p, w) in sx.of(i) {
                    let a = &mix[p as usize];
                    for c in 0..C {
                        d[c] += w * a[c];
                    }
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

/// The multi-level fast-mode deposit (see the module docs) of `splats` onto the image `g`.
pub(crate) fn deposit<const C: usize>(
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
                prolong_add(&c.data, c.nx, &mut data, gl.nx, &sx, &sy);
            }
            above[outer as usize] = Some(LevelImage { data, nx: gl.nx });
        }
    }
    drop(lists);
    for outer in [false, true] {
        if let Some(c) = above[outer as usize].take() {
            let (sx, sy) = stencils(g, 0, outer);
            prolong_add(&c.data, c.nx, &mut image, g.nx, &sx, &sy);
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
    /// fine ring (which cannot reach the image).
    #[test]
    fn stencils_conserve_the_sum() {
        for n in [1, 2, 3, 4, 5, 7, 8, 16, 33] {
            let st = Stencil::inner(n);
            let mut given = vec![0.0; n.div_ceil(2)];
            for k in 0..n {
                for &(c, w) in st.of(k) {
                    given[c as usize] += w;
                }
            }
            assert!(given.iter().all(|&g| g == 2.0), "inner n = {n}: {given:?}");
            for ring in [false, true] {
                let st = Stencil::outer(n, ring);
                let nc = n.div_ceil(2) + 2;
                let mut given = vec![0.0; nc];
                for k in 0..n + 2 * ring as usize {
                    for &(c, w) in st.of(k) {
                        assert!((c as usize) < nc, "outer n = {n}: source {c} of {nc}");
                        given[c as usize] += w;
                    }
                }
                // What each coarse pixel (global index stored − 1) sends into the fine range.
                let r = ring as i64;
                for (c, &g) in given.iter().enumerate() {
                    let i = c as i64 - 1;
                    let want: f64 = [
                        (2 * i - 1, 0.25),
                        (2 * i, 0.75),
                        (2 * i + 1, 0.75),
                        (2 * i + 2, 0.25),
                    ]
                    .iter()
                    .filter(|(t, _)| (-r..n as i64 + r).contains(t))
                    .map(|(_, w)| w)
                    .sum();
                    assert_eq!(g, want, "outer n = {n} ring {ring}: coarse {i}");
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
