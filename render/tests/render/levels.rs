//! The multi-level fast mode (`RenderOptions::multilevel`, on by default): particles with h of at
//! least 2·H_MIN pixels are drawn on coarser grids and interpolated back.

use crate::common::{Rng, cloud};
use phasma_render::*;

const KERNELS: [Kernel; 3] = Kernel::ALL;

fn single() -> RenderOptions {
    RenderOptions::default().with_multilevel(None)
}

/// One particle of mass m at (x, y, 0) with h, on the view.
fn one(view: &View, x: f64, y: f64, h: f64, m: f64, opts: &RenderOptions) -> (Grid, Grid) {
    let (px, py, pz, pm, ph) = ([x], [y], [0.0], [m], [h]);
    let p = Particles::new_3d(&px, &py, &pz, &pm, &ph);
    (
        column_density(&p, view, opts).unwrap(),
        slice_density(&p, &view.clone().with_slice(0.3 * h), opts).unwrap(),
    )
}

/// The plane integral of m W(√(R² + dz²), h) for the slice at dz = 0.3 h (computed by the
/// renderer's single-level path, where it is exact: checked by one_particle.rs and fields.rs).
fn slice_mass(h: f64, m: f64, k: Kernel) -> f64 {
    // A view large enough for the whole footprint, single level.
    let big = View::square([0.0, 0.0], 3.0 * h, 64);
    one(&big, 0.0, 0.0, h, m, &single().with_kernel(k))
        .1
        .integral()
}

#[test]
fn large_particles_inside_the_image_deposit_exactly_their_mass() {
    // 256² pixels of 1/128 over [−1, 1]²; h from 8.5 to 300 pixels (levels 1 to 5), the support
    // inside the image, some touching its edges; and odd sizes (255 × 201) so that the coarse
    // grids' last pixels overhang the image.
    let mut rng = Rng(17);
    for (w, hgt) in [(256, 256), (255, 201)] {
        let view = View::new(
            [-1.0, 1.0],
            [-1.0, -1.0 + 2.0 * hgt as f64 / w as f64],
            w,
            hgt,
        );
        let px = 2.0 / w as f64;
        let ymax = -1.0 + 2.0 * hgt as f64 / w as f64;
        for k in KERNELS {
            let opts = RenderOptions::default().with_kernel(k);
            for h_px in [8.5, 11.0, 17.0, 30.0, 47.0] {
                let h = h_px * px;
                let reach = k.radius() * h;
                for trial in 0..6 {
                    // Anywhere the support fits, and (trials 0–3) against one of the edges.
                    let fx = rng.uniform();
                    let fy = rng.uniform();
                    let (lo_x, hi_x) = (-1.0 + reach + 1e-9, 1.0 - reach - 1e-9);
                    let (lo_y, hi_y) = (-1.0 + reach + 1e-9, ymax - reach - 1e-9);
                    if lo_x >= hi_x || lo_y >= hi_y {
                        continue;
                    }
                    let (x, y) = match trial {
                        0 => (lo_x, lo_y + fy * (hi_y - lo_y)),
                        1 => (hi_x, lo_y + fy * (hi_y - lo_y)),
                        2 => (lo_x + fx * (hi_x - lo_x), lo_y),
                        3 => (lo_x + fx * (hi_x - lo_x), hi_y),
                        _ => (lo_x + fx * (hi_x - lo_x), lo_y + fy * (hi_y - lo_y)),
                    };
                    let (col, cut) = one(&view, x, y, h, 1.7, &opts);
                    let e = (col.integral() / 1.7 - 1.0).abs();
                    assert!(
                        e < 1e-12,
                        "{k} {w}x{hgt} h={h_px}px at ({x}, {y}): column {e:e}"
                    );
                    let want = slice_mass(h, 1.7, k);
                    let e = (cut.integral() / want - 1.0).abs();
                    assert!(
                        e < 1e-12,
                        "{k} {w}x{hgt} h={h_px}px at ({x}, {y}): slice {e:e}"
                    );
                }
            }
        }
    }
    // Many particles at once, h from 0.3 to 60 pixels, all inside: the total is exact.
    let view = View::square([0.0, 0.0], 1.0, 200);
    let c = cloud(3000, 0.003, 0.6, 3);
    let keep: Vec<usize> = (0..c.x.len())
        .filter(|&b| c.x[b].abs() + 2.0 * c.h[b] < 1.0 && c.y[b].abs() + 2.0 * c.h[b] < 1.0)
        .collect();
    let pick = |a: &[f64]| keep.iter().map(|&b| a[b]).collect::<Vec<_>>();
    let (x, y, z, m, h) = (pick(&c.x), pick(&c.y), pick(&c.z), pick(&c.m), pick(&c.h));
    assert!(h.iter().filter(|&&h| h > 0.08).count() > 50);
    let p = Particles::new_3d(&x, &y, &z, &m, &h);
    let total: f64 = m.iter().sum();
    let g = column_density(&p, &view, &RenderOptions::default()).unwrap();
    assert!((g.integral() / total - 1.0).abs() < 1e-12);
}

#[test]
fn views_side_by_side_share_a_particle_exactly() {
    // A particle across the line x = 0 between two views (split at 192 pixels of 1/64, a
    // multiple of every level's 2^L used here): their masses add up to its mass, to rounding.
    // Likewise four views at a corner.
    let px = 1.0 / 64.0;
    let left = View::new([-3.0, 0.0], [-3.0, 3.0], 192, 384);
    let right = View::new([0.0, 3.0], [-3.0, 3.0], 192, 384);
    let quads = [
        View::new([-3.0, 0.0], [-3.0, 0.0], 192, 192),
        View::new([0.0, 3.0], [-3.0, 0.0], 192, 192),
        View::new([-3.0, 0.0], [0.0, 3.0], 192, 192),
        View::new([0.0, 3.0], [0.0, 3.0], 192, 192),
    ];
    for k in KERNELS {
        let opts = RenderOptions::default().with_kernel(k);
        for h_px in [9.0, 20.0, 37.0] {
            let h = h_px * px;
            for x in [-0.31 * h, 0.013, 0.7 * h] {
                let y = 0.21 * h;
                let a = one(&left, x, y, h, 1.0, &opts);
                let b = one(&right, x, y, h, 1.0, &opts);
                let sum = a.0.integral() + b.0.integral();
                assert!((sum - 1.0).abs() < 1e-12, "{k} h={h_px}px x={x}: {sum}");
                let want = slice_mass(h, 1.0, k);
                let sum = a.1.integral() + b.1.integral();
                assert!(
                    (sum / want - 1.0).abs() < 1e-12,
                    "{k} h={h_px}px slice: {sum}"
                );
                let sum: f64 = quads
                    .iter()
                    .map(|v| one(v, x, y, h, 1.0, &opts).0.integral())
                    .sum();
                assert!((sum - 1.0).abs() < 1e-12, "{k} h={h_px}px corner: {sum}");
            }
        }
    }
}

#[test]
fn a_particle_and_its_periodic_image_fill_one_period_exactly() {
    // A view of exactly one period, a particle across its right edge and its image one period
    // to the left: the two put exactly its mass into the view, for widths with few or no factors
    // of two (levels of the particles across the edge are limited to those that tile the view).
    for n in [96, 100, 101, 128] {
        let view = View::square([0.0, 0.0], 1.0, n);
        let px = 2.0 / n as f64;
        for k in KERNELS {
            let opts = RenderOptions::default().with_kernel(k);
            // (R h < n/2 pixels: the particle and one image cover the view, inside it in y.)
            for h_px in [9.0, 13.5] {
                let h = h_px * px;
                let (x, y) = (1.0 - 0.4 * h, 0.01);
                let a = one(&view, x, y, h, 1.0, &opts);
                let b = one(&view, x - 2.0, y, h, 1.0, &opts);
                let sum = a.0.integral() + b.0.integral();
                assert!((sum - 1.0).abs() < 1e-12, "{k} {n}² h={h_px}px: {sum}");
            }
        }
    }
}

#[test]
fn share_of_a_particle_across_the_edge_matches_the_single_level_one() {
    // On-image mass of particles crossing the image's edge, against the single-level fast mode.
    let view = View::square([0.0, 0.0], 1.0, 128);
    let px = 2.0 / 128.0;
    let mut worst = 0.0f64;
    for k in KERNELS {
        let ml = RenderOptions::default().with_kernel(k);
        let sl = single().with_kernel(k);
        for h_px in [8.5, 13.0, 21.0, 40.0] {
            let h = h_px * px;
            for d in [-0.9, -0.5, -0.1, 0.0, 0.3, 0.77] {
                // Centre at distance d·R·h from the right edge (negative: outside), and at a corner.
                let x = 1.0 - d * k.radius() * h;
                for y in [0.1, x] {
                    let a = one(&view, x, y, h, 1.0, &ml).0.integral();
                    let b = one(&view, x, y, h, 1.0, &sl).0.integral();
                    worst = worst.max((a - b).abs());
                }
            }
        }
    }
    eprintln!("on-image share across the edge: differs by at most {worst:.1e} of the mass");
    assert!(worst < 5e-4, "{worst}");
}

/// A periodic cubic lattice of n³ particles in [0, 1]³ at density 2, with its images in x and y.
fn lattice(n: usize) -> [Vec<f64>; 5] {
    crate::common::periodic_cube(n, 2.0)
}

/// (max, rms) of the pointwise relative difference.
fn rel(a: &Grid, b: &Grid) -> (f64, f64) {
    let e: Vec<f64> = a
        .data
        .iter()
        .zip(&b.data)
        .map(|(x, y)| (x - y).abs() / y.abs())
        .collect();
    let max = e.iter().fold(0.0f64, |m, &v| m.max(v));
    (
        max,
        (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt(),
    )
}

#[test]
fn smooth_field_agrees_with_exact_mode() {
    // The documented figures (H_MIN): a lattice with h = 1.2 × spacing differs from the exact
    // mode by ~1.5e-4 rms and ~4.5e-4 at most, where h spans just over H_MIN pixels of its level
    // (the worst case) or 2·H_MIN. Checked here at 3e-4 rms and 1e-3 at most.
    let [x, y, z, m, h] = lattice(16);
    let p = Particles::new_3d(&x, &y, &z, &m, &h);
    let h_px = |res: usize| 1.2 / 16.0 * res as f64;
    // The views see [0, 1]² (all inside the periodic copies), h = 8.1, 12 and 17 pixels.
    for res in [108, 160, 227] {
        assert!(h_px(res) > 2.0 * H_MIN);
        let view = View::new([0.0, 1.0], [0.0, 1.0], res, res);
        for (what, cut) in [("column", None), ("slice", Some(0.45))] {
            let run = |o: &RenderOptions| match cut {
                None => column_density(&p, &view, o).unwrap(),
                Some(z) => slice_density(&p, &view.clone().with_slice(z), o).unwrap(),
            };
            let ml = run(&RenderOptions::default());
            let exact = run(&RenderOptions::default().with_mode(Mode::Exact));
            let sl = run(&single());
            let (max, rms) = rel(&ml, &exact);
            let (smax, srms) = rel(&ml, &sl);
            eprintln!(
                "lattice h = {:.1} px {what}: vs exact {max:.1e} / {rms:.1e}, vs single level {smax:.1e} / {srms:.1e}",
                h_px(res)
            );
            assert!(rms < 3e-4 && max < 1e-3, "{res}² {what}: {max} / {rms}");
            assert!(srms < 3e-4 && smax < 1e-3, "{res}² {what}: {smax} / {srms}");
        }
    }
}

#[test]
fn one_resolved_particle_matches_the_exact_mode() {
    // The renderer's aim: fast and exact agree to 1e-3 of the peak where h ≫ pixel, with the
    // levels on (the single-level fast mode is itself within 1e-3 from h ≈ 16 pixels). Worst
    // cases: h just over 2^L H_MIN pixels (h_L ≈ 4), at and off pixel centres. Every kernel,
    // each with its default H_MIN (Wendland C4 takes 6: its single-level fast mode reaches
    // 1e-3 of the exact one only from h ≈ 24 pixels, so its cases start there).
    for k in KERNELS {
        let sizes: &[f64] = match k {
            Kernel::WendlandC4 => &[24.5, 33.0, 47.0, 64.5, 100.0],
            _ => &[16.2, 17.0, 20.0, 33.0, 47.0, 64.5, 100.0],
        };
        one_kernel_matches_exact(k, sizes);
    }
}

fn one_kernel_matches_exact(k: Kernel, sizes: &[f64]) {
    for &h_px in sizes {
        let n = (2.0 * k.radius() * h_px) as usize + 40;
        let view = View::square([0.0, 0.0], 0.5 * n as f64, n);
        for off in [[0.0, 0.0], [0.31, -0.17], [0.5, 0.5], [-0.45, 0.02]] {
            let fast = RenderOptions::default().with_kernel(k);
            assert_eq!(fast.multilevel, Some(default_h_min(k)));
            let a = one(&view, off[0], off[1], h_px, 1.0, &fast).0;
            let opts = RenderOptions::default()
                .with_kernel(k)
                .with_mode(Mode::Exact);
            let b = one(&view, off[0], off[1], h_px, 1.0, &opts).0;
            let peak = b.data.iter().fold(0.0f64, |m, &v| m.max(v));
            let e = a
                .data
                .iter()
                .zip(&b.data)
                .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()))
                / peak;
            assert!(
                e < 1e-3,
                "{k:?} h={h_px}px off={off:?}: {e:.2e} of the peak"
            );
        }
    }
}

#[test]
fn one_large_particle_is_within_the_stated_error() {
    // H_MIN's figures: one particle differs from the single-level image by at most
    // ~0.25 (coarse pixel / h)⁴ of its peak for the cubic kernel, ~0.65 for Wendland C4 (h
    // spans H_MIN to 2 H_MIN coarse pixels): checked at (coarse pixel / h)⁴, level
    // L = ⌊log₂(h / H_MIN pixels)⌋; and no pixel is negative.
    for k in KERNELS {
        for h_px in [8.2, 15.9, 23.0, 70.0] {
            let n = (2.0 * k.radius() * h_px) as usize + 40;
            let view = View::square([0.0, 0.0], 0.5 * n as f64, n);
            let l = (h_px / H_MIN).log2().floor();
            let bound = (2f64.powf(l) / h_px).powi(4);
            for off in [[0.0, 0.0], [0.31, -0.17], [0.5, 0.5]] {
                let a = one(&view, off[0], off[1], h_px, 1.0, &RenderOptions::default());
                let b = one(&view, off[0], off[1], h_px, 1.0, &single());
                for (x, y) in [(&a.0, &b.0), (&a.1, &b.1)] {
                    let peak = y.data.iter().fold(0.0f64, |m, &v| m.max(v));
                    let e = x
                        .data
                        .iter()
                        .zip(&y.data)
                        .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()))
                        / peak;
                    assert!(
                        e < bound,
                        "{k} h={h_px}px: {e:.2e} of the peak (bound {bound:.2e})"
                    );
                    assert!(x.data.iter().all(|&v| v >= 0.0), "negative pixel");
                }
            }
        }
    }
}

#[test]
fn small_particles_are_drawn_exactly_as_without_levels() {
    // h below 2·H_MIN pixels everywhere: bit-for-bit the single-level image.
    let c = cloud(5000, 0.002, 0.07, 11);
    let p = Particles::new_3d(&c.x, &c.y, &c.z, &c.m, &c.h).with_density(&c.rho);
    let view = View::square([0.0, 0.0], 1.0, 200); // h < 7 pixels
    let cut = view.clone().with_slice(0.05);
    let both = |o: &RenderOptions| {
        [
            column_density(&p, &view, o).unwrap(),
            project(&p, &c.a, Weighting::DensityWeighted, &view, o).unwrap(),
            slice(&p, &c.a, true, &cut, o).unwrap(),
            slice_density(&p, &cut, o).unwrap(),
        ]
    };
    assert_eq!(both(&RenderOptions::default()), both(&single()));
    // With large particles in the left half: pixels they cannot reach (their support plus two
    // coarse pixels) are bit-for-bit the single-level ones.
    let mut big = cloud(300, 0.1, 0.2, 12);
    for x in big.x.iter_mut() {
        *x = -1.0 + 0.5 * (*x + 1.0) * 0.5; // x in [−1, −0.5]
    }
    let cat = |a: &[f64], b: &[f64]| [a, b].concat();
    let (x, y, z) = (cat(&c.x, &big.x), cat(&c.y, &big.y), cat(&c.z, &big.z));
    let (m, h, rho, a) = (
        cat(&c.m, &big.m),
        cat(&c.h, &big.h),
        cat(&c.rho, &big.rho),
        cat(&c.a, &big.a),
    );
    let p = Particles::new_3d(&x, &y, &z, &m, &h).with_density(&rho);
    let render = |o: &RenderOptions| {
        [
            column_density(&p, &view, o).unwrap(),
            project(&p, &a, Weighting::DensityWeighted, &view, o).unwrap(),
            slice(&p, &a, true, &cut, o).unwrap(),
        ]
    };
    let (ml, sl) = (render(&RenderOptions::default()), render(&single()));
    let mut differ = 0;
    let mut same = 0;
    for (gm, gs) in ml.iter().zip(&sl) {
        for j in 0..gm.height {
            for i in 0..gm.width {
                let (cx, _) = gm.centre(i, j);
                // Large particles end before x = −0.5 + 2 × 0.2 (+ 2 coarse pixels of 8 px).
                if cx > -0.5 + 0.4 + 16.0 * 0.01 {
                    assert_eq!(gm.at(i, j).to_bits(), gs.at(i, j).to_bits(), "({i}, {j})");
                    same += 1;
                } else if gm.at(i, j) != gs.at(i, j) {
                    differ += 1;
                }
            }
        }
    }
    assert!(same > 10000 && differ > 1000, "{same} {differ}");
}

#[test]
fn thread_count_does_not_change_multi_level_images() {
    // Large particles (h from 1 to 120 pixels), many across the edges, in all three renders with
    // one and two channels: bit-for-bit the same for 1, 2 and 3 threads.
    let c = cloud(6000, 0.01, 1.2, 21);
    let p = Particles::new_3d(&c.x, &c.y, &c.z, &c.m, &c.h).with_density(&c.rho);
    let view = View::new([-1.0, 1.0], [-0.8, 0.8], 200, 160);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let o = RenderOptions::default();
        pool.install(|| {
            [
                column_density(&p, &view, &o).unwrap(),
                project(&p, &c.a, Weighting::Normalised, &view, &o).unwrap(),
                slice(&p, &c.a, true, &view.clone().with_slice(0.1), &o).unwrap(),
            ]
        })
    };
    let one = run(1);
    assert_ne!(one[0], column_density(&p, &view, &single()).unwrap());
    for t in [2, 3] {
        assert_eq!(one, run(t), "{t} threads");
    }
}

#[test]
fn ratios_are_taken_after_the_levels_are_summed() {
    // A constant quantity through normalised and density-weighted renders of large particles
    // is that constant to rounding: both channels are interpolated alike.
    let c = cloud(2000, 0.05, 0.5, 31);
    let p = Particles::new_3d(&c.x, &c.y, &c.z, &c.m, &c.h).with_density(&c.rho);
    let a = vec![2.5; c.x.len()];
    let view = View::square([0.0, 0.0], 1.2, 160);
    let o = RenderOptions::default();
    let grids = [
        project(&p, &a, Weighting::DensityWeighted, &view, &o).unwrap(),
        project(&p, &a, Weighting::Normalised, &view, &o).unwrap(),
        slice(&p, &a, true, &view.clone().with_slice(0.2), &o).unwrap(),
    ];
    for g in grids {
        assert!(g.data.iter().all(|&v| v == 0.0 || (v - 2.5).abs() < 1e-12));
        assert!(g.data.iter().filter(|&&v| v != 0.0).count() > 10000);
    }
}

#[test]
fn multilevel_option_is_checked() {
    let (x, h) = ([0.0], [0.1]);
    let p = Particles::new_3d(&x, &x, &x, &h, &h);
    let view = View::square([0.0, 0.0], 1.0, 16);
    for bad in [0.5, f64::NAN, -1.0] {
        let o = RenderOptions::default().with_multilevel(Some(bad));
        assert!(matches!(
            column_density(&p, &view, &o),
            Err(RenderError::BadOption(_))
        ));
    }
}
