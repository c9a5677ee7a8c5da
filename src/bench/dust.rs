//! `phasma bench dust`: where each dust method is right. The 1D dusty wave (ρ_g = ρ_d = 1,
//! c_s = 1, wavelength 1, to t = 0.5) over stopping times from 1e-4 to 1 at two resolutions,
//! with one-fluid, one-fluid with the flux limiter, and two-fluid; the error is the largest of
//! the four L1 errors (gas and dust density and velocity) over the amplitude. The chart marks
//! both criteria, which meet at t_s = h/c_s: one-fluid needs t_s below it, two-fluid above.
//! Writes `dustywave_error.png` and its data, `dustywave_error.csv`.

use crate::dim::V1;
use crate::dust::DustMethod;
use crate::scenes::dusty::DustyWaveScene;
use phasma_render::{Annotation, Chart, Series, chart};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// One run of the sweep.
struct Point {
    series: &'static str,
    nx: usize,
    h: f64,
    k_drag: f64,
    t_s: f64,
    errors: [f64; 4],
    outside: f64,
    steps: u64,
    seconds: f64,
}

/// Unlimited one-fluid runs stop this far outside its range: there the diffusion timestep
/// C h²/(ε t_s c_s²) makes a run take hundreds of times the Courant steps (and the error is
/// already of order one).
const ONE_FLUID_LIMIT: f64 = 30.0;

pub fn run(quick: bool, threads: usize, out: &Path) -> Result<(), String> {
    let (resolutions, stopping_times, t_end): (&[usize], Vec<f64>, f64) = if quick {
        (&[64, 128], vec![1e-3, 1e-1], 0.1)
    } else {
        (
            &[64, 256],
            (0..9).map(|i| 10f64.powf(-4.0 + 0.5 * i as f64)).collect(),
            0.5,
        )
    };
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    let mut points = Vec::new();
    for &nx in resolutions {
        for &t_s in &stopping_times {
            // t_s = ρ_g ρ_d / (K ρ) = 1/(2K).
            let k_drag = 1.0 / (2.0 * t_s);
            for (series, method, limiter) in [
                ("one-fluid", DustMethod::OneFluid, false),
                ("one-fluid + flux limiter", DustMethod::OneFluid, true),
                ("two-fluid", DustMethod::TwoFluid, false),
            ] {
                let mut w = DustyWaveScene {
                    nx,
                    ..DustyWaveScene::default()
                };
                w.gas.t_end = t_end;
                w.gas.dust.method = method;
                w.gas.dust.k_drag = vec![k_drag];
                w.gas.dust.flux_limiter = limiter;
                let h = w.gas.hfact.unwrap_or(w.gas.kernel.default_hfact()) / nx as f64;
                if method == DustMethod::OneFluid && !limiter && t_s > ONE_FLUID_LIMIT * h {
                    continue;
                }
                let t0 = Instant::now();
                let (e, outside, steps) = pool.install(|| -> Result<_, String> {
                    let mut sim = w.build_dim::<V1>()?;
                    sim.run_until(t_end, |_, _| {});
                    let e = w.errors_of(&sim);
                    let outside = sim.dust_advice().map_or(0.0, |a| a.1.fraction());
                    Ok((e, outside, sim.steps))
                })?;
                let p = Point {
                    series,
                    nx,
                    h,
                    k_drag,
                    t_s,
                    errors: [e.rho_gas, e.rho_dust, e.v_gas, e.v_dust],
                    outside,
                    steps,
                    seconds: t0.elapsed().as_secs_f64(),
                };
                eprintln!(
                    "{series:>26} nx = {nx:4} t_s = {t_s:.1e}: error {:.2e} ({} steps, {:.1} s)",
                    e.max(),
                    steps,
                    p.seconds
                );
                points.push(p);
            }
        }
    }
    let mut csv = String::from(
        "method,nx,h,k_drag,stopping_time,ts_cs_over_h,error,L1_rho_gas,L1_rho_dust,L1_v_gas,\
         L1_v_dust,fraction_outside_criterion,steps,wall_seconds\n",
    );
    for p in &points {
        let max = p.errors.iter().copied().fold(0.0, f64::max);
        let _ = writeln!(
            csv,
            "{},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{},{:.3}",
            p.series,
            p.nx,
            p.h,
            p.k_drag,
            p.t_s,
            p.t_s / p.h,
            max,
            p.errors[0],
            p.errors[1],
            p.errors[2],
            p.errors[3],
            p.outside,
            p.steps,
            p.seconds
        );
    }
    crate::output::write_text_atomic(&out.join("dustywave_error.csv"), &csv)?;
    // The chart: one line per method and resolution, and each resolution's t_s = h/c_s.
    let mut lines: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for p in &points {
        let max = p.errors.iter().copied().fold(0.0, f64::max);
        lines
            .entry(format!("{}, {} particles", p.series, p.nx))
            .or_default()
            .push((p.t_s, max));
    }
    let (lo, hi) = points
        .iter()
        .map(|p| p.errors.iter().copied().fold(0.0, f64::max))
        .filter(|e| *e > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), e| {
            (lo.min(e), hi.max(e))
        });
    let mut series: Vec<Series> = lines
        .into_iter()
        .map(|(label, points)| Series { label, points })
        .collect();
    for &nx in resolutions {
        let h = points.iter().find(|p| p.nx == nx).map_or(f64::NAN, |p| p.h);
        series.push(Series {
            label: format!("t_s = h/c_s at {nx}: one-fluid left, two-fluid right"),
            points: vec![(h, lo), (h, hi)],
        });
    }
    let c = Chart {
        series,
        log_x: true,
        log_y: true,
        lines_only: false,
        annotation: Annotation {
            title: format!("dusty wave, t = {t_end}: error against stopping time"),
            ..Annotation::new(
                "stopping time t_s (c_s = 1)",
                "largest L1 error / amplitude",
                "",
            )
        },
    };
    let img = chart(&c, 1100).map_err(|e| e.to_string())?;
    let png = out.join("dustywave_error.png");
    phasma_render::output::write_png(&png, &img).map_err(|e| e.to_string())?;
    // A table for BENCHMARKS.md.
    println!("| t_s | {} |", {
        let mut cols = Vec::new();
        for &nx in resolutions {
            for s in ["one-fluid", "one-fluid + limiter", "two-fluid"] {
                cols.push(format!("{s} {nx}"));
            }
        }
        cols.join(" | ")
    });
    println!("|---|{}", "---|".repeat(3 * resolutions.len()));
    for &t_s in &stopping_times {
        let mut row = format!("| {t_s:.0e} |");
        for &nx in resolutions {
            for s in ["one-fluid", "one-fluid + flux limiter", "two-fluid"] {
                let cell = points
                    .iter()
                    .find(|p| p.nx == nx && p.series == s && p.t_s == t_s)
                    .map_or("—".to_string(), |p| {
                        let e = p.errors.iter().copied().fold(0.0, f64::max);
                        // Outside the method's own criterion: flagged.
                        let mark = if p.outside > 0.0 { " ⚠" } else { "" };
                        format!("{e:.1e}{mark}")
                    });
                let _ = write!(row, " {cell} |");
            }
        }
        println!("{row}");
    }
    println!(
        "\n(⚠: the run's advice fired — some particles outside the method's criterion; —: not \
         run, t_s > {ONE_FLUID_LIMIT} h/c_s)\nwrote {} and {}",
        png.display(),
        out.join("dustywave_error.csv").display()
    );
    Ok(())
}
