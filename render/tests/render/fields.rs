//! Known fields: a uniform periodic cube and a Gaussian blob.

use crate::common::periodic_cube;
use phasma_render::*;

#[test]
fn uniform_cube_column_is_rho_times_depth_and_slice_is_rho() {
    let rho0 = 2.0;
    let [x, y, z, m, h] = periodic_cube(20, rho0);
    let p = Particles::new_3d(&x, &y, &z, &m, &h);
    let view = View::new([0.1, 0.9], [0.1, 0.9], 80, 80);
    for mode in [Mode::Fast, Mode::Exact] {
        for k in Kernel::ALL {
            let opts = RenderOptions::default().with_mode(mode).with_kernel(k);
            let h: Vec<f64> = h.iter().map(|h| h * k.default_hfact() / 1.2).collect();
            let p = Particles { h: &h, ..p };
            let col = column_density(&p, &view, &opts).unwrap();
            for v in &col.data {
                assert!(
                    (v / rho0 - 1.0).abs() < 0.01,
                    "{mode:?} {k}: column {v} vs {rho0}"
                );
            }
            // Slices through the middle and off a lattice plane.
            for zc in [0.5, 0.4375] {
                let s = slice_density(&p, &view.clone().with_slice(zc), &opts).unwrap();
                for v in &s.data {
                    assert!(
                        (v / rho0 - 1.0).abs() < 0.01,
                        "{mode:?} {k} z={zc}: slice {v}"
                    );
                }
            }
        }
    }
    // A normalised slice of a constant is that constant; the unnormalised one is close to it.
    let rho = vec![rho0; x.len()];
    let a = vec![3.0; x.len()];
    let p = p.with_density(&rho);
    let opts = RenderOptions::default();
    let s = slice(&p, &a, true, &view.clone().with_slice(0.5), &opts).unwrap();
    assert!(s.data.iter().all(|v| (v - 3.0).abs() < 1e-9));
    let s = slice(&p, &a, false, &view.clone().with_slice(0.5), &opts).unwrap();
    assert!(s.data.iter().all(|v| (v / 3.0 - 1.0).abs() < 0.01));
    // Density-weighted projection of a constant is that constant.
    let pr = project(&p, &a, Weighting::DensityWeighted, &view, &opts).unwrap();
    assert!(pr.data.iter().all(|v| (v - 3.0).abs() < 1e-9));
    // Column integral of A = A ρ-independent volume integral: A × depth.
    let pr = project(&p, &a, Weighting::ColumnIntegral, &view, &opts).unwrap();
    assert!(pr.data.iter().all(|v| (v / 3.0 - 1.0).abs() < 0.01));
}

#[test]
fn gaussian_blob_matches_its_analytic_column_density() {
    // ρ = M (2πσ²)^(-3/2) exp(−r²/2σ²) on a lattice with masses ρ(r_b) Δ³ and h = 1.2 Δ.
    let (sigma, mtot) = (0.25, 3.0);
    let n = 56;
    let l = 4.0 * sigma;
    let d = 2.0 * l / n as f64;
    let norm = mtot / (2.0 * std::f64::consts::PI * sigma * sigma).powf(1.5);
    let (mut x, mut y, mut z, mut m) = (vec![], vec![], vec![], vec![]);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let r = [i, j, k].map(|a| -l + (a as f64 + 0.5) * d);
                let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
                x.push(r[0]);
                y.push(r[1]);
                z.push(r[2]);
                m.push(norm * (-r2 / (2.0 * sigma * sigma)).exp() * d * d * d);
            }
        }
    }
    let h = vec![1.2 * d; x.len()];
    let p = Particles::new_3d(&x, &y, &z, &m, &h);
    let view = View::square([0.0, 0.0], 0.75, 96);
    let g = column_density(&p, &view, &RenderOptions::default()).unwrap();
    let peak = mtot / (2.0 * std::f64::consts::PI * sigma * sigma);
    let mut worst = 0.0f64;
    for j in 0..g.height {
        for i in 0..g.width {
            let (xc, yc) = g.centre(i, j);
            let want = peak * (-(xc * xc + yc * yc) / (2.0 * sigma * sigma)).exp();
            worst = worst.max((g.at(i, j) - want).abs() / peak);
        }
    }
    // Stated tolerance: 1% of the peak with h/σ = 0.17 (the kernel's smoothing of the blob).
    assert!(worst < 0.01, "Gaussian blob: error {worst} of the peak");
    // And a slice through its centre matches ρ(x, y, 0).
    let s = slice_density(&p, &view.with_slice(0.0), &RenderOptions::default()).unwrap();
    let mut worst = 0.0f64;
    for j in 0..s.height {
        for i in 0..s.width {
            let (xc, yc) = s.centre(i, j);
            let want = norm * (-(xc * xc + yc * yc) / (2.0 * sigma * sigma)).exp();
            worst = worst.max((s.at(i, j) - want).abs() / norm);
        }
    }
    assert!(
        worst < 0.015,
        "Gaussian blob slice: error {worst} of the peak"
    );
}
