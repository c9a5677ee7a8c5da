//! Kelvin–Helmholtz in 2D: the seeded mode grows at the rate linear theory gives for the
//! smoothed profile, energy is conserved, and nothing blows up.

use phasma::integrate::Simulation;
use phasma::scenes::kelvin_helmholtz::{KelvinHelmholtz, ModeMonitor, growth_fit, mode_amplitude};

/// Steps to `t_end` recording (t, mode amplitude) every step.
fn amplitudes(sim: &mut Simulation<glam::DVec2>, t_end: f64) -> Vec<(f64, f64)> {
    let mut out = vec![];
    sim.initialise();
    sim.run_until(t_end, |s, _| {
        out.push((s.time, mode_amplitude(&s.particles)))
    });
    out
}

/// The largest least-squares slope of ln(amplitude) over windows of width `w` in [t0, t1].
fn max_growth_rate(series: &[(f64, f64)], t0: f64, t1: f64, w: f64) -> f64 {
    let mut best = f64::MIN;
    let mut start = t0;
    while start + w <= t1 {
        let pts: Vec<(f64, f64)> = series
            .iter()
            .filter(|(t, _)| *t >= start && *t <= start + w)
            .map(|&(t, a)| (t, a.ln()))
            .collect();
        let n = pts.len() as f64;
        let (st, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        let (mt, my) = (st / n, sy / n);
        let (num, den) = pts.iter().fold((0.0, 0.0), |a, p| {
            (a.0 + (p.0 - mt) * (p.1 - my), a.1 + (p.0 - mt).powi(2))
        });
        best = best.max(num / den);
        start += 0.05;
    }
    best
}

/// 64² to t = 2: no blow-up, energy to 1e-3; the growth rate of the seeded mode in its linear
/// phase (the steepest least-squares slope of ln amplitude over 0.4 in time) within 10% of the
/// compressible linear-theory rate for this profile, σ = 2.83 (measured 2.64 at 64², 2.98 at 128²:
/// the incompressible rate for the profile is 3.03), at 64² to t = 2 and at 128² to t = 1.
#[test]
fn kelvin_helmholtz_grows_at_the_linear_rate() {
    let kh = KelvinHelmholtz {
        n: 64,
        ..KelvinHelmholtz::default()
    };
    let sigma = kh.linear_growth_rate();
    assert!(sigma > 2.0 && sigma < 4.0, "linear theory gives {sigma}");
    let mut sim = kh.build_2d().unwrap();
    let e0 = {
        sim.initialise();
        sim.diagnostics().total_energy
    };
    let series = amplitudes(&mut sim, kh.t_end);
    let d = sim.diagnostics();
    assert!(d.total_energy.is_finite() && d.kinetic.is_finite());
    assert!(sim.particles.x.iter().all(|x| x.is_finite()));
    let de = (d.total_energy - e0) / e0;
    assert!(de.abs() < 1e-3, "energy error {de}");
    let rate64 = max_growth_rate(&series, 0.3, 1.3, 0.4);
    println!("KH 64²: energy {de:.2e}, growth rate {rate64:.3} (linear theory {sigma:.3})");
    assert!(
        (rate64 / sigma - 1.0).abs() < 0.1,
        "growth rate {rate64} vs linear theory {sigma}"
    );
    let a_end = series.last().unwrap().1;
    assert!(
        a_end > 0.01,
        "the mode did not grow: amplitude {a_end} at t = 2"
    );

    let kh128 = KelvinHelmholtz {
        n: 128,
        ..KelvinHelmholtz::default()
    };
    let mut sim = kh128.build_2d().unwrap();
    let series = amplitudes(&mut sim, 1.0);
    let rate128 = max_growth_rate(&series, 0.3, 1.0, 0.4);
    // The run's own measurement (summary.json's growth_rate_measured: the monitor's amplitude at
    // every step, fitted by the library's rule) agrees with this test's at the default size.
    let monitor = sim
        .module::<ModeMonitor>()
        .expect("the scene tracks its mode");
    let fit = growth_fit(&monitor.history).expect("a growing phase");
    println!(
        "KH 128²: growth rate {rate128:.3}; the run's measurement {:.3} from t = {:.2}",
        fit.rate, fit.window_start
    );
    assert!(
        (fit.rate / sigma - 1.0).abs() < 0.1,
        "measured at 128² {} vs linear theory {sigma}",
        fit.rate
    );
    assert!(
        (rate128 / sigma - 1.0).abs() < 0.1,
        "growth rate at 128² {rate128} vs linear theory {sigma}"
    );
}
