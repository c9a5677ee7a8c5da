//! Parallel deposit without per-thread images: particles are binned into square tiles by the pixel
//! under their centre and sorted by tile (locality). A "small" particle — one whose footprint stays
//! within its tile's 3 × 3 neighbourhood — is drawn by its tile's task straight into the shared
//! image. Tiles are run in nine colour phases ((tx mod 3, ty mod 3)), so two tiles that run at the
//! same time are three tiles apart and their neighbourhoods never overlap. Larger particles are
//! normalised in a parallel pre-pass and then drawn tile by tile, each task clipped to its own tile.
//! The order in which any pixel receives its contributions is fixed (phase, tile, particle), so
//! the image is bit-for-bit the same for any number of threads. In fast mode, particles whose h
//! spans many pixels are first sent to coarser grids (`levels`), each deposited the same way.

use crate::rows::{Spans, spans};
use crate::splat::{Mode, Rect, Scratch, Splat, weights};
use crate::tables::Profile;
use crate::view::Geom;
use rayon::prelude::*;

/// Footprints larger than this many pixels are normalised analytically (see `deposit`).
const HUGE_FOOTPRINT: usize = 1 << 24;

/// Default tile side in pixels.
pub const DEFAULT_TILE: usize = 64;

/// A raw pointer that tasks may share: each task writes only pixels no concurrent task touches.
#[derive(Clone, Copy)]
struct SharedImage<const C: usize>(*mut [f64; C]);
// SAFETY: the colouring (see the module docs) makes concurrent writes disjoint.
unsafe impl<const C: usize> Send for SharedImage<C> {}
unsafe impl<const C: usize> Sync for SharedImage<C> {}

impl<const C: usize> SharedImage<C> {
    /// Pointer to pixel `k` (a method, so closures capture the whole Sync wrapper).
    ///
    /// # Safety
    /// `k` must be inside the image.
    #[inline(always)]
    unsafe fn at(self, k: usize) -> *mut [f64; C] {
        // SAFETY: the caller keeps k in bounds.
        unsafe { self.0.add(k) }
    }
}

/// Add `factor[c] · w` of the rectangle `r` (weights in `w`, stride r.width()) into the image.
///
/// # Safety
/// `r` must lie inside the image and no other thread may be writing the same pixels.
#[inline]
unsafe fn add_into<const C: usize>(
    img: SharedImage<C>,
    nx: usize,
    r: &Rect,
    w: &[f64],
    factor: [f64; C],
) {
    let rw = r.width();
    for (k, j) in (r.j0..r.j1).enumerate() {
        let src = &w[k * rw..(k + 1) * rw];
        let base = j as usize * nx + r.i0 as usize;
        // SAFETY: the caller guarantees the row segment is in the image and exclusively ours.
        let dst = unsafe { std::slice::from_raw_parts_mut(img.at(base), rw) };
        for (d, &s) in dst.iter_mut().zip(src) {
            for c in 0..C {
                d[c] += factor[c] * s;
            }
        }
    }
}

/// Add `factor[c] · w` of each span, clipped to `clip`, into the image (AVX2 copy if available).
///
/// # Safety
/// `clip` must lie inside the image and no other thread may be writing its pixels.
#[inline]
unsafe fn add_spans<const C: usize>(
    img: SharedImage<C>,
    nx: usize,
    sp: &Spans,
    clip: &Rect,
    factor: [f64; C],
) {
    #[cfg(target_arch = "x86_64")]
    if crate::rows::has_avx2() {
        // SAFETY: the CPU has AVX2; the rest is the caller's promise.
        return unsafe { add_spans_avx2(img, nx, sp, clip, factor) };
    }
    unsafe { add_spans_impl(img, nx, sp, clip, factor) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn add_spans_avx2<const C: usize>(
    img: SharedImage<C>,
    nx: usize,
    sp: &Spans,
    clip: &Rect,
    factor: [f64; C],
) {
    unsafe { add_spans_impl(img, nx, sp, clip, factor) }
}

#[inline(always)]
unsafe fn add_spans_impl<const C: usize>(
    img: SharedImage<C>,
    nx: usize,
    sp: &Spans,
    clip: &Rect,
    factor: [f64; C],
) {
    for r in &sp.rows {
        if r.j < clip.j0 || r.j >= clip.j1 {
            continue;
        }
        let a = r.i0.max(clip.i0);
        let b = (r.i0 + r.len as i64).min(clip.i1);
        if a >= b {
            continue;
        }
        let src = &sp.w[r.off + (a - r.i0) as usize..][..(b - a) as usize];
        let base = r.j as usize * nx + a as usize;
        // SAFETY: inside `clip`, which the caller guarantees is ours and in the image.
        let dst = unsafe { std::slice::from_raw_parts_mut(img.at(base), src.len()) };
        for (d, &w) in dst.iter_mut().zip(src) {
            for c in 0..C {
                d[c] += factor[c] * w as f64;
            }
        }
    }
}

/// Deposit every splat into one grid.
pub(crate) fn deposit_grid<const C: usize>(
    splats: &[Splat<C>],
    prof: &Profile,
    g: &Geom,
    mode: Mode,
    tile: usize,
) -> Vec<[f64; C]> {
    deposit_placed(splats, prof, g, mode, tile, None::<fn(&Splat<C>) -> u8>).0
}

/// Deposit into one grid those splats that `place` (if given) puts on it (code 0), the others
/// skipped; returns the image and, with `place`, every splat's code (computed in the same pass
/// over the splats as their tiles).
pub(crate) fn deposit_placed<const C: usize, P: Fn(&Splat<C>) -> u8 + Sync>(
    splats: &[Splat<C>],
    prof: &Profile,
    g: &Geom,
    mode: Mode,
    tile: usize,
    place: Option<P>,
) -> (Vec<[f64; C]>, Vec<u8>) {
    let (nx, ny) = (g.nx, g.ny);
    let t = tile.max(8);
    let (ntx, nty) = (nx.div_ceil(t), ny.div_ceil(t));
    let image_rect = Rect {
        i0: 0,
        i1: nx as i64,
        j0: 0,
        j1: ny as i64,
    };
    let inv_area = 1.0 / (g.dx * g.dy);
    let timing = std::env::var_os("PHASMA_RENDER_TIMING").is_some();
    let t0 = std::time::Instant::now();
    let lap = |what: &str| {
        if timing {
            eprintln!("  deposit {what}: {:.3} s", t0.elapsed().as_secs_f64());
        }
    };

    // Classify: home tile (or none if the footprint misses the image), small or big.
    const OFF: u32 = u32::MAX;
    let class: Vec<(u32, bool, u8)> = splats
        .par_iter()
        .map(|s| {
            let code = place.as_ref().map_or(0, |f| f(s));
            if code != 0 {
                return (OFF, false, code);
            }
            let bb = s.bbox(prof, g);
            if bb.intersect(&image_rect).is_empty() || s.mass.iter().all(|&m| m == 0.0) {
                return (OFF, false, 0);
            }
            let pi = (s.u.floor() as i64).clamp(0, nx as i64 - 1) as usize;
            let pj = (s.v.floor() as i64).clamp(0, ny as i64 - 1) as usize;
            let (tx, ty) = (pi / t, pj / t);
            let (x0, y0) = ((tx * t) as i64, (ty * t) as i64);
            let ti = t as i64;
            let small = bb.i0 >= x0 - ti
                && bb.i1 <= x0 + 2 * ti
                && bb.j0 >= y0 - ti
                && bb.j1 <= y0 + 2 * ti;
            ((ty * ntx + tx) as u32, small, 0)
        })
        .collect();
    let places: Vec<u8> = if place.is_some() {
        class.par_iter().map(|c| c.2).collect()
    } else {
        Vec::new()
    };

    // Counting sort of small splats by tile; big ones listed apart (input order kept in both).
    let ntiles = ntx * nty;
    let mut start = vec![0usize; ntiles + 1];
    for &(tid, small, _) in &class {
        if small && tid != OFF {
            start[tid as usize + 1] += 1;
        }
    }
    for k in 0..ntiles {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut order = vec![0u32; start[ntiles]];
    let mut big = Vec::new();
    for (b, &(tid, small, _)) in class.iter().enumerate() {
        if tid == OFF {
            continue;
        }
        if small {
            order[fill[tid as usize]] = b as u32;
            fill[tid as usize] += 1;
        } else {
            big.push(b as u32);
        }
    }
    drop(class);
    let sorted: Vec<Splat<C>> = order.par_iter().map(|&b| splats[b as usize]).collect();
    drop(order);
    lap("binned");

    let mut image = vec![[0.0f64; C]; nx * ny];
    let img = SharedImage(image.as_mut_ptr());

    // Small particles: nine phases of independent tiles.
    for phase in 0..9 {
        let (px, py) = (phase % 3, phase / 3);
        let tiles: Vec<usize> = (0..ntiles)
            .filter(|&k| (k % ntx) % 3 == px && (k / ntx) % 3 == py && start[k] < start[k + 1])
            .collect();
        tiles.par_iter().for_each(|&k| {
            with_work(|wk| {
                for s in &sorted[start[k]..start[k + 1]] {
                    if use_spans(s, g, mode) {
                        let sum = spans(s, prof, g, None, true, mode == Mode::Exact, &mut wk.spans);
                        let factor = normalisation(s, sum, inv_area);
                        if sum > 0.0 {
                            // SAFETY: the footprint lies in this tile's 3 × 3 neighbourhood, which
                            // no other task of this phase touches.
                            unsafe { add_spans(img, nx, &wk.spans, &image_rect, factor) };
                        } else {
                            unsafe { add_centre(img, g, s, factor) };
                        }
                        continue;
                    }
                    let scr = &mut wk.scratch;
                    let (sum, r) = weights(s, prof, g, mode, &image_rect, true, scr);
                    let factor = normalisation(s, sum, inv_area);
                    if sum > 0.0 {
                        // SAFETY: r ⊂ this tile's 3 × 3 neighbourhood, which no other task of this
                        // phase touches (tiles of one phase are 3 tiles apart).
                        unsafe { add_into(img, nx, &r, &scr.w, factor) };
                    } else {
                        unsafe { add_centre(img, g, s, factor) };
                    }
                }
            })
        });
    }

    lap("small particles");
    // Big particles: their sums first, then each tile draws its clipped part.
    if !big.is_empty() {
        let sums: Vec<f64> = big
            .par_iter()
            .map(|&b| {
                with_work(|wk| {
                    let s = &splats[b as usize];
                    if s.bbox(prof, g).area() > HUGE_FOOTPRINT {
                        // h of hundreds of pixels: the pixel sum equals the integral to far better
                        // than 1e-9, and summing it would cost far more than the visible part.
                        return s.h * s.h * prof.plane_integral(s.q0sq) * inv_area;
                    }
                    if use_spans(s, g, mode) {
                        return spans(s, prof, g, None, false, mode == Mode::Exact, &mut wk.spans);
                    }
                    let empty = Rect {
                        i0: 0,
                        i1: 0,
                        j0: 0,
                        j1: 0,
                    };
                    weights(s, prof, g, mode, &empty, true, &mut wk.scratch).0
                })
            })
            .collect();
        let bbs: Vec<Rect> = big
            .iter()
            .map(|&b| splats[b as usize].bbox(prof, g))
            .collect();
        (0..ntiles).into_par_iter().for_each(|k| {
            with_work(|wk| {
                let (tx, ty) = ((k % ntx) * t, (k / ntx) * t);
                let trect = Rect {
                    i0: tx as i64,
                    i1: (tx + t).min(nx) as i64,
                    j0: ty as i64,
                    j1: (ty + t).min(ny) as i64,
                };
                for (n, &b) in big.iter().enumerate() {
                    if bbs[n].intersect(&trect).is_empty() {
                        continue;
                    }
                    let s = &splats[b as usize];
                    let factor = normalisation(s, sums[n], inv_area);
                    if sums[n] > 0.0 && use_spans(s, g, mode) {
                        let exact = mode == Mode::Exact;
                        spans(s, prof, g, Some(&trect), true, exact, &mut wk.spans);
                        // SAFETY: clipped to this tile, and tiles are disjoint.
                        unsafe { add_spans(img, nx, &wk.spans, &trect, factor) };
                    } else if sums[n] > 0.0 {
                        let (_, r) = weights(s, prof, g, mode, &trect, false, &mut wk.scratch);
                        // SAFETY: r ⊂ this tile, and tiles are disjoint.
                        unsafe { add_into(img, nx, &r, &wk.scratch.w, factor) };
                    } else {
                        let pi = s.u.floor() as i64;
                        let pj = s.v.floor() as i64;
                        if pi >= trect.i0 && pi < trect.i1 && pj >= trect.j0 && pj < trect.j1 {
                            unsafe { add_centre(img, g, s, factor) };
                        }
                    }
                }
            })
        });
    }
    lap("big particles");
    (image, places)
}

/// Whether the vectorised row spans serve: always in fast mode; in exact mode where h is at
/// least one pixel (up to 4 × 4 Gauss–Legendre pieces per pixel). Smaller particles take the
/// scalar path, which integrates only the part of each pixel inside the support.
#[inline]
fn use_spans<const C: usize>(s: &Splat<C>, g: &Geom, mode: Mode) -> bool {
    mode == Mode::Fast || s.h >= g.dx.max(g.dy)
}

/// Per-thread buffers.
#[derive(Default)]
struct Work {
    spans: Spans,
    scratch: Scratch,
}

thread_local! {
    /// Kept for the life of the thread, so buffers are allocated (and their pages touched) once
    /// rather than per task: with many tasks, fresh buffers cost page faults that serialise threads.
    static WORK: std::cell::RefCell<Work> = std::cell::RefCell::new(Work::default());
}

fn with_work<R>(f: impl FnOnce(&mut Work) -> R) -> R {
    WORK.with_borrow_mut(f)
}

/// The factor turning raw weights into pixel values: mass / (pixel area · S). With S = 0 (no
/// sample point inside the support) the whole mass goes to the pixel under the centre.
#[inline]
fn normalisation<const C: usize>(s: &Splat<C>, sum: f64, inv_area: f64) -> [f64; C] {
    let k = if sum > 0.0 { inv_area / sum } else { inv_area };
    s.mass.map(|m| m * k)
}

/// Put `factor` (the whole mass per pixel area) into the pixel under the particle's centre.
///
/// # Safety
/// As for [`add_into`]: that pixel must be ours.
#[inline]
unsafe fn add_centre<const C: usize>(
    img: SharedImage<C>,
    g: &Geom,
    s: &Splat<C>,
    factor: [f64; C],
) {
    let (i, j) = (s.u.floor(), s.v.floor());
    if i >= 0.0 && j >= 0.0 && (i as usize) < g.nx && (j as usize) < g.ny {
        // SAFETY: in the image; exclusivity is the caller's promise.
        let p = unsafe { &mut *img.at(j as usize * g.nx + i as usize) };
        for c in 0..C {
            p[c] += factor[c];
        }
    }
}
