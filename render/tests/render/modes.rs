//! Fast against exact, and exact against brute-force pixel integrals.

use crate::common::{FTable, cloud, max_rel};
use phasma_render::*;

#[test]
fn fast_and_exact_agree_for_resolved_particles() {
    // h from 20 to 38 pixels: the pixel average differs from the centre value by ~ (pixel/h)²/4
    // when every particle is sampled at every pixel (single-level fast mode).
    let c = cloud(200, 0.16, 0.3, 7);
    let p = Particles::new_3d(&c.x, &c.y, &c.z, &c.m, &c.h);
    let view = View::square([0.0, 0.0], 1.0, 256);
    let single = RenderOptions::default().with_multilevel(None);
    let fast = column_density(&p, &view, &single).unwrap();
    let exact =
        column_density(&p, &view, &RenderOptions::default().with_mode(Mode::Exact)).unwrap();
    let e = max_rel(&fast.data, &exact.data);
    assert!(e < 1e-3, "fast vs exact: {e}");
    // The default multi-level fast mode draws them on grids of 4 pixels (h of 5 to 9.5 there),
    // interpolated back by the six-point Lagrange prolongation: as close (see H_MIN).
    let fast = column_density(&p, &view, &RenderOptions::default()).unwrap();
    let e = max_rel(&fast.data, &exact.data);
    assert!(e < 1e-3, "multi-level fast vs exact: {e}");
}

/// The mean of F over the pixel ∩ support box by an N × N midpoint rule.
fn brute_pixel(t: &FTable, m: f64, h: f64, pos: (f64, f64), px: [f64; 4], r: f64, n: usize) -> f64 {
    let (x0, x1) = (px[0].max(pos.0 - r * h), px[1].min(pos.0 + r * h));
    let (y0, y1) = (px[2].max(pos.1 - r * h), px[3].min(pos.1 + r * h));
    if x0 >= x1 || y0 >= y1 {
        return 0.0;
    }
    let (sx, sy) = ((x1 - x0) / n as f64, (y1 - y0) / n as f64);
    let mut s = 0.0;
    for j in 0..n {
        let y = y0 + (j as f64 + 0.5) * sy;
        for i in 0..n {
            let x = x0 + (i as f64 + 0.5) * sx;
            let q = ((x - pos.0).powi(2) + (y - pos.1).powi(2)).sqrt() / h;
            s += t.f(q);
        }
    }
    m / (h * h) * s * sx * sy / ((px[1] - px[0]) * (px[3] - px[2]))
}

#[test]
fn exact_gives_true_pixel_averages() {
    let k = Kernel::CubicM4;
    let t = FTable::new(k);
    // Particles near pixel corners and edges, h from 0.05 to 0.7 pixels on 8 × 8 pixels; and
    // resolved ones (h = 1.5 to 12 pixels, where the vectorised 2 × 2 rule takes over at 4) on 64².
    let cases = [
        (8, 0.05, 0.013, 0.02),
        (8, 0.2, 0.011, 0.24),
        (8, 0.45, -0.03, 0.01),
        (8, 0.7, 0.12, -0.2),
        (64, 1.0, 0.0217, 0.004),
        (64, 1.5, 0.0123, -0.031),
        (64, 2.5, -0.002, 0.011),
        (64, 4.0, 0.0071, 0.002),
        (64, 12.0, -0.013, 0.027),
    ];
    for (n, h_px, ox, oy) in cases {
        let view = View::square([0.0, 0.0], 1.0, n);
        let d = 2.0 / n as f64;
        let sub = if h_px < 1.0 {
            400
        } else if h_px < 5.0 {
            200
        } else {
            40
        };
        let h = h_px * d;
        let pos = (ox, oy);
        let (px, py, pz, pm, ph) = ([pos.0], [pos.1], [0.0], [1.0], [h]);
        let p = Particles::new_3d(&px, &py, &pz, &pm, &ph);
        let g =
            column_density(&p, &view, &RenderOptions::default().with_mode(Mode::Exact)).unwrap();
        let mut worst = 0.0f64;
        let mut peak = 0.0f64;
        for j in 0..n {
            for i in 0..n {
                let px = [
                    -1.0 + i as f64 * d,
                    -1.0 + (i + 1) as f64 * d,
                    -1.0 + j as f64 * d,
                    -1.0 + (j + 1) as f64 * d,
                ];
                let want = brute_pixel(&t, 1.0, h, pos, px, k.radius(), sub);
                peak = peak.max(want);
                worst = worst.max((g.at(i, j) - want).abs());
            }
        }
        eprintln!(
            "exact vs brute force, h = {h_px} px: {:.2e} of the peak",
            worst / peak
        );
        assert!(
            worst < 1e-4 * peak,
            "h={h_px}px: pixel error {} of peak",
            worst / peak
        );
    }
}
