//! Example figures: a Plummer sphere (column density and a slice) and a 1D plot against an
//! analytic curve.
//!
//!     CARGO_TARGET_DIR=/work/target-render cargo run -p phasma-render --release --example figures -- OUTDIR

use phasma_render::plummer;

use phasma_render::colour::{ColourScale, Limits};
use phasma_render::plot::{Annotation, LinePlot, Style1D, line_plot, save};
use phasma_render::{Mode, Particles, RenderOptions, View, column_density, slice_density};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "figures".into());
    std::fs::create_dir_all(&out)?;
    // Plummer sphere, h from the analytic density (no neighbour search needed for an example).
    let n = 200_000;
    let (x, y, z, h, m) = plummer::plummer(n);
    let mass = vec![m; n];
    let p = Particles::new_3d(&x, &y, &z, &mass, &h);
    let view = View::square([0.0, 0.0], 3.0, 512);
    let opts = RenderOptions::default().with_mode(Mode::Exact);
    let col = column_density(&p, &view, &opts)?;
    let ann = Annotation::new("x", "y", "column density [M R⁻²]").with_time(0.2);
    for (map, w) in [("red", 800), ("magma", 2000)] {
        let cs = ColourScale::named(map)?
            .log()
            .with_limits(Limits::Percentile(1.0, 99.9));
        save(
            format!("{out}/plummer-column-{map}-{w}.png"),
            &col,
            &cs,
            &ann,
            Some(w),
        )?;
    }
    let sl = slice_density(&p, &view.clone().with_slice(0.0), &opts)?;
    let cs = ColourScale::named("viridis")?.log();
    let ann = Annotation::new("x", "y", "density [M R⁻³]").with_time(0.2);
    save(
        format!("{out}/plummer-slice-800.png"),
        &sl,
        &cs,
        &ann,
        Some(800),
    )?;
    save(
        format!("{out}/plummer-slice-bare.png"),
        &sl,
        &cs,
        &ann,
        None,
    )?;

    // 1D: a sampled sine wave with noise against the exact curve (noise from a second, small
    // Plummer draw's coordinates: any fixed uniform-ish numbers do).
    let xs: Vec<f64> = (0..200).map(|i| i as f64 / 200.0).collect();
    let (noise, _, _, _, _) = plummer::plummer(200);
    let ys: Vec<f64> = xs
        .iter()
        .zip(&noise)
        .map(|(x, n)| (2.0 * std::f64::consts::PI * x).sin() + 0.01 * n.tanh())
        .collect();
    let f = |x: f64| (2.0 * std::f64::consts::PI * x).sin();
    let mut ann = Annotation::new("x", "v", "");
    ann.time = Some(0.2);
    let lp = LinePlot {
        x: &xs,
        y: &ys,
        style: Style1D::Points,
        exact: Some(&f),
        annotation: ann,
    };
    let (img, l1) = line_plot(&lp, 800)?;
    phasma_render::output::write_png(format!("{out}/wave-800.png"), &img)?;
    println!("wrote {out}/; 1D L1 error {l1:?}");
    Ok(())
}
