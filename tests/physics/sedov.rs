//! The Sedov–Taylor blast against the similarity solution, and the global-timestep integrator's
//! conservation: momentum to round-off, energy to second order in dt.

use phasma::dim::Vector;
use phasma::integrate::Simulation;
use phasma::scenes::sedov::{Sedov, measured_shock_radius};

fn run<V: Vector>(
    mut sim: Simulation<V>,
    sedov: &Sedov,
    courant: f64,
) -> (Simulation<V>, f64, f64) {
    sim.timestep.courant = courant;
    sim.initialise();
    let e0 = sim.diagnostics().total_energy;
    sim.run_until(sedov.t_end, |_, _| {});
    let d = sim.diagnostics();
    let rel_energy = (d.total_energy - e0) / e0;
    let rel_momentum = d.momentum.length() / d.momentum_scale;
    (sim, rel_energy, rel_momentum)
}

fn shock_radius_error<V: Vector>(sim: &Simulation<V>, sedov: &Sedov) -> f64 {
    let h = sim.particles.h.iter().sum::<f64>() / sim.particles.len() as f64;
    let r = measured_shock_radius(&sim.particles, 0.25 * h, 0.5);
    let exact = sedov.exact().shock_radius(sim.time);
    r / exact - 1.0
}

/// 3D, global timestep. Momentum: every pair term is antisymmetric, so Σ m v stays at round-off
/// (1e-12 of Σ m |v|). Energy: the leapfrog's error is O(dt²) in a blast (measured relative errors
/// 1.9e-3, 7.3e-4, 2.0e-4 at C_cour = 0.3, 0.15, 0.075 with 24 particles across; PHANTOM's own
/// test of this blast runs at C_cour = 0.15); the test runs at C_cour = 0.05 and holds 2e-4, and
/// checks the error falls by at least 3× when C_cour halves (second order: 4×).
#[test]
fn sedov_3d_conserves_and_matches_the_similarity_solution() {
    let sedov = Sedov {
        nx: 16,
        ..Sedov::default()
    };
    let (sim, de, dp) = run(sedov.build_3d().unwrap(), &sedov, 0.05);
    let dr = shock_radius_error(&sim, &sedov);
    println!(
        "3D Sedov: energy {de:.3e}, momentum {dp:.3e}, shock radius {:+.2}%",
        100.0 * dr
    );
    assert!(de.abs() < 2e-4, "energy error {de}");
    assert!(dp < 1e-12, "momentum error {dp}");
    assert!(dr.abs() < 0.02, "shock radius off by {:.2}%", 100.0 * dr);

    let (_, de_coarse, _) = run(sedov.build_3d().unwrap(), &sedov, 0.1);
    println!("energy error at C_cour = 0.1: {de_coarse:.3e}");
    assert!(
        de_coarse.abs() > 3.0 * de.abs(),
        "energy error should fall at second order with dt: {de_coarse} at 0.1, {de} at 0.05"
    );
}

/// 2D (cylindrical blast).
#[test]
fn sedov_2d_matches_the_similarity_solution() {
    let sedov = Sedov {
        dim: 2,
        nx: 64,
        ..Sedov::default()
    };
    let (sim, de, dp) = run(sedov.build_2d().unwrap(), &sedov, 0.1);
    let dr = shock_radius_error(&sim, &sedov);
    println!(
        "2D Sedov: energy {de:.3e}, momentum {dp:.3e}, shock radius {:+.2}%",
        100.0 * dr
    );
    assert!(dp < 1e-12, "momentum error {dp}");
    assert!(de.abs() < 5e-4, "energy error {de}");
    assert!(dr.abs() < 0.02, "shock radius off by {:.2}%", 100.0 * dr);
}

/// The diagnostics are kept every step, and they agree with an independent recount.
#[test]
fn diagnostics_time_series_is_kept_every_step() {
    let sedov = Sedov {
        nx: 10,
        t_end: 0.005,
        ..Sedov::default()
    };
    let mut sim = sedov.build_3d().unwrap();
    sim.run_until(sedov.t_end, |_, _| {});
    assert_eq!(sim.history.len() as u64, sim.steps + 1);
    assert!(sim.history.windows(2).all(|w| w[1].time > w[0].time));
    let last = sim.history.last().unwrap();
    let p = &sim.particles;
    let mass: f64 = p.m.iter().sum();
    let kinetic: f64 = (0..p.len())
        .map(|i| 0.5 * p.m[i] * p.v[i].length_squared())
        .sum();
    let thermal: f64 = (0..p.len())
        .map(|i| p.m[i] * p.u.as_ref().unwrap()[i])
        .sum();
    assert!((last.mass - mass).abs() < 1e-12 * mass);
    assert!((last.kinetic - kinetic).abs() < 1e-10 * (kinetic + thermal));
    assert!((last.thermal - thermal).abs() < 1e-10 * (kinetic + thermal));
    assert!(last.max_alpha > 0.0 && last.max_alpha <= 1.0);
    assert!(last.dt > 0.0);
}

/// Without `keep_history` (as the pipeline runs) the simulation keeps the first and the last
/// diagnostics only, the same ones it keeps with it: memory stays flat over a long run.
#[test]
fn without_keep_history_only_the_first_and_last_diagnostics_are_kept() {
    let sedov = Sedov {
        nx: 10,
        t_end: 0.005,
        ..Sedov::default()
    };
    let mut full = sedov.build_3d().unwrap();
    full.run_until(sedov.t_end, |_, _| {});
    let mut flat = sedov.build_3d().unwrap();
    flat.keep_history = false;
    flat.run_until(sedov.t_end, |_, _| {});
    assert!(full.history.len() > 2, "{} steps", full.steps);
    assert_eq!(flat.history.len(), 2);
    assert_eq!(flat.history[0], full.history[0]);
    assert_eq!(flat.history[1], *full.history.last().unwrap());
}
