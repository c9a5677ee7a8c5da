//! Accuracy of the multi-level fast mode (`RenderOptions::multilevel`) against the single-level
//! fast mode and the exact mode, for several H_MIN: the figures at `phasma_render::H_MIN`.
//!
//!     CARGO_TARGET_DIR=/work/target-render cargo run -p phasma-render --release --example levels_accuracy
//!
//! (a) one particle, h = 8.5 to 100 pixels, at four sub-pixel offsets (errors over its footprint,
//!     relative to its peak); (b) a uniform cubic lattice of 36³ particles filling [0, 1]³,
//!     h = 1.2 × spacing, seen whole on 512² (h = 17 pixels) and on the pixels that give each H_MIN
//!     its worst case (h just over 2 H_MIN pixels): column density and the slice z = 0.5,
//!     pointwise relative errors inside [0.1, 0.9]² (the field is smooth there) and over the whole
//!     image (which includes the cube's edges); (c) a Plummer sphere of 10⁵ particles with h from
//!     its analytic density, ±6.5 on 512² (h from 1 to 80 pixels): pointwise relative errors where
//!     the column density is above 10⁻³ of its peak, and relative to the peak.

use phasma_render::plummer;

use phasma_render::{
    Grid, Kernel, Mode, Particles, RenderOptions, View, column_density, slice_density,
};

/// (max, rms) of an error.
type MaxRms = (f64, f64);

/// (max, rms) of |a − b| / |b| over the pixels `keep` selects.
fn pointwise(a: &Grid, b: &Grid, keep: impl Fn(usize, usize) -> bool) -> (f64, f64) {
    let (mut mx, mut s2, mut n) = (0.0f64, 0.0, 0usize);
    for j in 0..a.height {
        for i in 0..a.width {
            let (x, y) = (a.at(i, j), b.at(i, j));
            if keep(i, j) && y > 0.0 {
                let e = (x - y).abs() / y;
                mx = mx.max(e);
                s2 += e * e;
                n += 1;
            }
        }
    }
    (mx, (s2 / n.max(1) as f64).sqrt())
}

/// (max |a − b|, rms(a − b)) over the pixels where b > 0, both over max |b|.
fn of_peak(a: &Grid, b: &Grid) -> (f64, f64) {
    let peak = b.data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let (mut mx, mut s2, mut n) = (0.0f64, 0.0, 0usize);
    for (x, y) in a.data.iter().zip(&b.data) {
        if *y > 0.0 {
            mx = mx.max((x - y).abs());
            s2 += (x - y) * (x - y);
            n += 1;
        }
    }
    (mx / peak, (s2 / n.max(1) as f64).sqrt() / peak)
}

fn e(v: (f64, f64)) -> String {
    format!("{:.1e} / {:.1e}", v.0, v.1)
}

fn main() {
    let h_mins = [2.0, 3.0, 4.0, 6.0, 8.0];
    let kernel = std::env::args()
        .nth(1)
        .map(|k| k.parse::<Kernel>().expect("kernel name"))
        .unwrap_or_default();
    let base = RenderOptions::default().with_kernel(kernel);
    let single = base.with_multilevel(None);
    let exact = base.with_mode(Mode::Exact);
    println!("kernel {kernel}; each cell: max / rms\n");

    // (a) One particle.
    println!("(a) one particle, relative to its peak (worst of four offsets)");
    println!("| h [px] | H_MIN | level | vs single | vs exact | single vs exact |");
    println!("|---|---|---|---|---|---|");
    for h_px in [8.5, 12.0, 17.0, 24.0, 33.0, 47.0, 64.5, 100.0] {
        let n = (2.0 * kernel.radius() * h_px) as usize + 64;
        let view = View::square([0.0, 0.0], 0.5 * n as f64, n);
        // Per H_MIN: (H_MIN, vs single, vs exact, single vs exact), worst over the offsets.
        let mut row: Vec<(f64, MaxRms, MaxRms, MaxRms)> = Vec::new();
        for (k, off) in [[0.0, 0.0], [0.31, -0.17], [0.5, 0.5], [-0.45, 0.02]]
            .iter()
            .enumerate()
        {
            let (x, y, z, m, h) = ([off[0]], [off[1]], [0.0], [1.0], [h_px]);
            let p = Particles::new_3d(&x, &y, &z, &m, &h);
            let s = column_density(&p, &view, &single).unwrap();
            let ex = column_density(&p, &view, &exact).unwrap();
            for (i, &hm) in h_mins.iter().enumerate() {
                let ml = column_density(&p, &view, &base.with_multilevel(Some(hm))).unwrap();
                let (a, b, c) = (of_peak(&ml, &s), of_peak(&ml, &ex), of_peak(&s, &ex));
                if k == 0 {
                    row.push((hm, a, b, c));
                } else {
                    let r = &mut row[i];
                    r.1 = (r.1.0.max(a.0), r.1.1.max(a.1));
                    r.2 = (r.2.0.max(b.0), r.2.1.max(b.1));
                    r.3 = (r.3.0.max(c.0), r.3.1.max(c.1));
                }
            }
        }
        for (hm, a, b, c) in row {
            let mut l = 0;
            while h_px >= hm * (2u64 << l) as f64 {
                l += 1;
            }
            println!("| {h_px} | {hm} | {l} | {} | {} | {} |", e(a), e(b), e(c));
        }
    }

    // (b) Uniform lattice.
    let nl = 36;
    let sp = 1.0 / nl as f64;
    let (mut x, mut y, mut z) = (vec![], vec![], vec![]);
    for k in 0..nl {
        for j in 0..nl {
            for i in 0..nl {
                x.push((i as f64 + 0.5) * sp);
                y.push((j as f64 + 0.5) * sp);
                z.push((k as f64 + 0.5) * sp);
            }
        }
    }
    let np = x.len();
    let (m, h) = (vec![1.0 / np as f64; np], vec![1.2 * sp; np]);
    let p = Particles::new_3d(&x, &y, &z, &m, &h);
    let all = |_: usize, _: usize| true;
    println!(
        "\n(b) lattice 36³, h = 1.2 × spacing, pointwise relative: inside [0.1, 0.9]² | whole image"
    );
    println!(
        "| render | pixels | h [px] | H_MIN | level | vs single | vs exact | single vs exact |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (name, cut) in [("column", None), ("slice z=0.5", Some(0.5))] {
        for &hm in &h_mins {
            // 512² (h = 17 px), and the worst case for this H_MIN: h just over 2 H_MIN pixels
            // (h spans just over H_MIN pixels of its level).
            let worst = (2.0 * hm * 1.005 * nl as f64 / 1.2).ceil() as usize;
            for res in [512, worst] {
                let view = View::new([0.0, 1.0], [0.0, 1.0], res, res);
                let run = |o: &RenderOptions| match cut {
                    None => column_density(&p, &view, o).unwrap(),
                    Some(zc) => slice_density(&p, &view.clone().with_slice(zc), o).unwrap(),
                };
                let (s, ex) = (run(&single), run(&exact));
                let (a, b) = (res / 10, res - res / 10);
                let inner = |i: usize, j: usize| (a..b).contains(&i) && (a..b).contains(&j);
                let ml = run(&base.with_multilevel(Some(hm)));
                let h_px = 1.2 * res as f64 / nl as f64;
                let mut l = 0;
                while h_px >= hm * (2u64 << l) as f64 {
                    l += 1;
                }
                println!(
                    "| {name} | {res}² | {h_px:.1} | {hm} | {l} | {} \\| {} | {} \\| {} | {} \\| {} |",
                    e(pointwise(&ml, &s, inner)),
                    e(pointwise(&ml, &s, all)),
                    e(pointwise(&ml, &ex, inner)),
                    e(pointwise(&ml, &ex, all)),
                    e(pointwise(&s, &ex, inner)),
                    e(pointwise(&s, &ex, all)),
                );
            }
        }
    }

    // (c) Plummer sphere.
    let n = 100_000;
    let (x, y, z, h, m) = plummer::plummer(n);
    let mass = vec![m; n];
    let p = Particles::new_3d(&x, &y, &z, &mass, &h);
    let view = View::square([0.0, 0.0], 6.5, 512);
    println!(
        "\n(c) Plummer 1e5, ±6.5 on 512²: pointwise relative where Σ > 1e-3 of the peak | relative to the peak"
    );
    println!("| render | H_MIN | vs single | vs exact | single vs exact |");
    println!("|---|---|---|---|---|");
    for (name, cut) in [("column", None), ("slice z=0", Some(0.0))] {
        let run = |o: &RenderOptions| match cut {
            None => column_density(&p, &view, o).unwrap(),
            Some(zc) => slice_density(&p, &view.clone().with_slice(zc), o).unwrap(),
        };
        let (s, ex) = (run(&single), run(&exact));
        let peak = ex.data.iter().fold(0.0f64, |a, &b| a.max(b));
        let bright = |i: usize, j: usize| ex.at(i, j) > 1e-3 * peak;
        for &hm in &h_mins {
            let ml = run(&base.with_multilevel(Some(hm)));
            println!(
                "| {name} | {hm} | {} \\| {} | {} \\| {} | {} \\| {} |",
                e(pointwise(&ml, &s, bright)),
                e(of_peak(&ml, &s)),
                e(pointwise(&ml, &ex, bright)),
                e(of_peak(&ml, &ex)),
                e(pointwise(&s, &ex, bright)),
                e(of_peak(&s, &ex)),
            );
        }
    }
}
