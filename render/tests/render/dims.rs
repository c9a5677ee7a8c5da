//! 2D data rendered directly, 1D data plotted with the L1 error.

use phasma_render::*;

#[test]
fn uniform_2d_lattice_renders_its_surface_density() {
    // A periodic square lattice at surface density 3 (with images around it).
    let n = 40;
    let d = 1.0 / n as f64;
    let (mut x, mut y) = (vec![], vec![]);
    for sx in -1..=1 {
        for sy in -1..=1 {
            for j in 0..n {
                for i in 0..n {
                    x.push((i as f64 + 0.5) * d + sx as f64);
                    y.push((j as f64 + 0.5) * d + sy as f64);
                }
            }
        }
    }
    let m = vec![3.0 * d * d; x.len()];
    let h = vec![1.2 * d; x.len()];
    let rho = vec![3.0; x.len()];
    let a: Vec<f64> = x.iter().map(|_| 2.0).collect();
    let p = Particles::new_2d(&x, &y, &m, &h).with_density(&rho);
    let view = View::new([0.0, 1.0], [0.0, 1.0], 50, 50);
    for mode in [Mode::Fast, Mode::Exact] {
        let opts = RenderOptions::default().with_mode(mode);
        let g = column_density(&p, &view, &opts).unwrap();
        assert!(
            g.data.iter().all(|v| (v / 3.0 - 1.0).abs() < 0.01),
            "{mode:?}"
        );
        let s = slice(&p, &a, true, &view, &opts).unwrap();
        assert!(s.data.iter().all(|v| (v - 2.0).abs() < 1e-9));
    }
    // One 2D particle puts exactly its mass in the plane, whatever its size.
    for h_px in [0.1, 0.6, 3.0, 11.0] {
        let h = [h_px / 50.0];
        let p = Particles::new_2d(&[0.503], &[0.49], &[1.5], &h);
        let g = column_density(&p, &view, &RenderOptions::default()).unwrap();
        assert!((g.integral() / 1.5 - 1.0).abs() < 1e-6, "h={h_px}px");
    }
}

#[test]
fn one_dimensional_plot_reports_the_l1_error() {
    let x: Vec<f64> = (0..100).map(|i| i as f64 / 100.0).collect();
    let y: Vec<f64> = x.iter().map(|x| x * x + 0.01).collect();
    let f = |x: f64| x * x;
    let plot = LinePlot {
        x: &x,
        y: &y,
        style: Style1D::Line,
        exact: Some(&f),
        annotation: Annotation::new("x", "u", "").with_time(1.0),
    };
    let (img, l1) = line_plot(&plot, 800).unwrap();
    assert_eq!((img.width(), img.height()), (800, 600));
    // Relative to the curve's largest value, 0.99².
    assert!((l1.unwrap() - 0.01 / (0.99 * 0.99)).abs() < 1e-12);
    // 1D particles cannot make an image.
    let h = vec![0.02; 100];
    let p = Particles {
        dim: 1,
        x: &x,
        y: &[],
        z: &[],
        mass: &h,
        h: &h,
        rho: &[],
    };
    assert!(
        column_density(
            &p,
            &View::square([0.5, 0.0], 0.5, 8),
            &RenderOptions::default()
        )
        .is_err()
    );
    // Mismatched lengths are an error.
    let bad = LinePlot {
        x: &x,
        y: &y[..5],
        style: Style1D::Points,
        exact: None,
        annotation: Annotation::default(),
    };
    assert!(line_plot(&bad, 800).is_err());
}
