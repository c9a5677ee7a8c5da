//! Cooling against its own solutions: a uniform box at rest under β-cooling at a fixed Ω decays
//! as u₀ exp(−Ω t/β) (Gammie 2001's law), to the leapfrog's second order in the step, with global
//! and with individual timesteps; the cooling's step limit is what keeps u positive where the
//! hydro's own step would drive it negative; bad input names its key.

use phasma::cooling::{CoolingLaw, CoolingOptions, CoolingRun};
use phasma::integrate::{Simulation, TimestepOptions, Timestepping};
use phasma::scenes::cooling_box::CoolingBox;

/// A box of 12 across with β-cooling at Ω = 1: β and C_cool as given.
fn cooling_box(beta: f64, timestep_factor: f64) -> CoolingBox {
    CoolingBox {
        nx: 12,
        cooling: CoolingOptions {
            law: CoolingLaw::Beta,
            beta,
            omega: Some(1.0),
            timestep_factor,
        },
        ..CoolingBox::default()
    }
}

/// Runs `scene` to `t_end` and returns the largest relative error of the box's mean u against
/// the exponential over the run, the smallest u of any particle seen, and the steps taken.
fn decay(scene: &CoolingBox, t_end: f64, timestepping: Timestepping) -> (f64, f64, usize) {
    let mut sim: Simulation<glam::DVec3> = scene.build_3d().unwrap();
    sim.set_timestep(TimestepOptions {
        timestepping,
        ..Default::default()
    })
    .unwrap();
    let (mut worst, mut lowest, mut steps) = (0.0f64, f64::INFINITY, 0);
    while sim.time < t_end * (1.0 - 1e-12) {
        sim.step(t_end);
        steps += 1;
        let u = sim.particles.u.as_deref().unwrap();
        let mean = u.iter().sum::<f64>() / u.len() as f64;
        lowest = u.iter().copied().fold(lowest, f64::min);
        let exact = scene.exact_u(sim.time).unwrap();
        worst = worst.max((mean / exact - 1.0).abs());
    }
    (worst, lowest, steps)
}

#[test]
fn beta_cooling_follows_the_exponential_at_second_order_with_global_and_individual_steps() {
    // t_cool = 0.2: the cooling's limit (C_cool t_cool = 0.01 and 0.005) is shorter than the
    // hydro's Courant step (~0.04), so it sets the step; three cooling times.
    let t_end = 0.6;
    let (coarse, _, n_coarse) = decay(&cooling_box(0.2, 0.05), t_end, Timestepping::Global);
    let (fine, _, n_fine) = decay(&cooling_box(0.2, 0.025), t_end, Timestepping::Global);
    // The independent truth for the scheme: per step the kick-drift-kick, whose du/dt is
    // evaluated at the predicted u, multiplies u by λ with λ² + (3x/2 − 1)λ − x/2 = 0
    // (x = Ω dt/β), λ = 1 − x + x²/2 + x³/4 + …, against e^(−x): after a time t the mean u is
    // high by (Ω t/β)(5/12)x², 3.1e-3 at x = 0.05 over three cooling times.
    let predicted = 3.0 * 5.0 / 12.0 * 0.05f64.powi(2);
    assert!(
        (coarse / predicted - 1.0).abs() < 0.1,
        "C_cool = 0.05: mean u off by {coarse:.3e}, the scheme's error is {predicted:.3e}"
    );
    let order = (coarse / fine).log2();
    assert!(
        (1.8..2.2).contains(&order),
        "halving the step: {coarse:.3e} → {fine:.3e} (order {order:.2}, {n_coarse} and {n_fine} steps)"
    );
    let (individual, _, _) = decay(&cooling_box(0.2, 0.05), t_end, Timestepping::Individual);
    assert!(
        individual < 1.1 * predicted,
        "individual timesteps: mean u off by {individual:.2e}"
    );
}

#[test]
fn the_cooling_step_limit_keeps_u_positive_where_the_hydros_step_would_not() {
    // t_cool = 0.01 with C_cool = 1: the limit is t_cool itself, under which an explicit half
    // kick multiplies u by at least 1/2.
    let scene = cooling_box(0.01, 1.0);
    // The hydro's own step (the same box, not cooling) is longer than 2 t_cool, past which
    // one half kick of −u Ω/β would take u below zero.
    let mut hot: Simulation<glam::DVec3> = CoolingBox {
        cooling: CoolingOptions::default(),
        ..scene.clone()
    }
    .build_3d_without_cooling()
    .unwrap();
    let courant = hot.step(1.0).dt;
    assert!(
        courant > 2.0 * scene.cooling.beta,
        "the hydro's step {courant} would not overshoot"
    );
    let (_, lowest, steps) = decay(&scene, 0.05, Timestepping::Global);
    assert!(lowest > 0.0, "u fell to {lowest}");
    assert!(steps >= 5, "{steps} steps over five cooling times");
}

#[test]
fn cooling_refuses_what_it_cannot_run_naming_the_key() {
    // No star and no Ω.
    let no_omega = CoolingBox {
        cooling: CoolingOptions {
            law: CoolingLaw::Beta,
            omega: None,
            ..CoolingOptions::default()
        },
        ..CoolingBox::default()
    };
    let err = no_omega.build_3d().err().unwrap();
    assert!(err.contains("cooling.omega"), "{err}");
    // A bad β and a bad C_cool.
    for (options, key) in [
        (
            CoolingOptions {
                beta: 0.0,
                ..cooling_box(1.0, 0.05).cooling
            },
            "cooling.beta",
        ),
        (
            CoolingOptions {
                timestep_factor: 1.5,
                ..cooling_box(1.0, 0.05).cooling
            },
            "cooling.timestep_factor",
        ),
    ] {
        let err = options.validate().err().unwrap();
        assert!(err.contains(key), "{err}");
    }
    // Isothermal gas has no thermal energy to cool.
    let mut iso = phasma::scenes::freefall::Freefall::default()
        .build_3d()
        .unwrap();
    let err = iso
        .add_physics(Box::new(CoolingRun::new(cooling_box(1.0, 0.05).cooling)))
        .err()
        .unwrap();
    assert!(
        err.contains("[cooling]") && err.contains("adiabatic"),
        "{err}"
    );
}
