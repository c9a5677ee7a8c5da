//! One particle, h from 0.05 to 100 pixels, at a pixel centre and off it.

use crate::common::FTable;
use phasma_render::*;

fn render_one(
    h_px: f64,
    offset: [f64; 2],
    mode: Mode,
    k: Kernel,
    levels: bool,
) -> (Grid, [f64; 3]) {
    let dx = 1.0 / 64.0;
    let h = h_px * dx;
    // Enough pixels for the whole support, and a few more.
    let n = ((2.0 * k.radius() * h_px).ceil() as usize + 8).max(16);
    let half = 0.5 * n as f64 * dx;
    let view = View::square([0.0, 0.0], half, n);
    // Pixel centres are at (i + 0.5) dx − half; put the particle at one, plus the offset.
    let c = 0.5 * dx - half + (n / 2) as f64 * dx;
    let pos = [c + offset[0] * dx, c + offset[1] * dx, 0.3];
    let m = 2.5;
    let (px, py, pz, pm, ph) = ([pos[0]], [pos[1]], [pos[2]], [m], [h]);
    let p = Particles::new_3d(&px, &py, &pz, &pm, &ph);
    let mut opts = RenderOptions::default().with_kernel(k).with_mode(mode);
    if !levels {
        opts = opts.with_multilevel(None);
    }
    (column_density(&p, &view, &opts).unwrap(), pos)
}

#[test]
fn mass_is_conserved_for_any_h() {
    for mode in [Mode::Fast, Mode::Exact] {
        for k in Kernel::ALL {
            for h_px in [
                0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.7, 10.0, 33.0, 100.0,
            ] {
                for off in [[0.0, 0.0], [0.31, -0.17], [0.5, 0.5], [-0.45, 0.02]] {
                    if k != Kernel::CubicM4 && h_px > 40.0 {
                        continue; // the largest images once, for the default kernel
                    }
                    let (g, _) = render_one(h_px, off, mode, k, true);
                    let total = g.integral();
                    assert!(
                        (total / 2.5 - 1.0).abs() < 1e-6,
                        "{mode:?} {k} h={h_px}px off={off:?}: mass {total} instead of 2.5"
                    );
                }
            }
        }
    }
}

/// For h ≫ pixel both modes give the projected kernel at the pixel centres to 1e-3 of the peak
/// (the pixel average differs from the centre value by ~ (pixel/h)²/4, so h ≥ 20 pixels) when
/// every particle is sampled on the image (`multilevel` off), and with the default multi-level
/// fast mode, which draws these particles on grids of 2^L pixels with h of H_MIN to 2·H_MIN of
/// them and interpolates them back (see `H_MIN`).
#[test]
fn resolved_profile_is_the_projected_kernel() {
    for k in Kernel::ALL {
        let truth = FTable::new(k);
        for (mode, levels) in [
            (Mode::Fast, false),
            (Mode::Exact, false),
            (Mode::Fast, true),
        ] {
            for h_px in [20.0, 40.0] {
                let (g, pos) = render_one(h_px, [0.23, 0.4], mode, k, levels);
                let h = h_px / 64.0;
                let peak = 2.5 * truth.f(0.0) / (h * h);
                let mut worst = 0.0f64;
                for j in 0..g.height {
                    for i in 0..g.width {
                        let (x, y) = g.centre(i, j);
                        let q = ((x - pos[0]).powi(2) + (y - pos[1]).powi(2)).sqrt() / h;
                        let want = 2.5 * truth.f(q) / (h * h);
                        worst = worst.max((g.at(i, j) - want).abs() / peak);
                    }
                }
                assert!(
                    worst < 1e-3,
                    "{k} {mode:?} levels {levels} h={h_px}px: profile error {worst}"
                );
            }
        }
    }
}
