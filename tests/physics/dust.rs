//! Dust, both methods, against the analytic solutions of `exact::dusty`, and where each method
//! is known to fail (with the run-time advice that says so).
//!
//! The stopping time decides: one-fluid (terminal velocity) needs t_s < h/c_s, two-fluid needs
//! h < c_s t_s. In the dusty wave (ρ_g = ρ_d = 1, c_s = 1, wavelength 1) t_s = 1/(2K).

use glam::{DVec2, DVec3};
use phasma::dim::{V1, Vector};
use phasma::dust::{DragLaw, DustMethod};
use phasma::integrate::Simulation;
use phasma::scenes::dusty::{DustyBoxScene, DustyShockScene, DustyWaveScene, WaveErrors};

fn run<V: Vector>(sim: &mut Simulation<V>, t: f64) {
    sim.run_until(t, |_, _| {});
}

fn wave(method: DustMethod, k_drag: f64, nx: usize) -> DustyWaveScene {
    let mut w = DustyWaveScene {
        nx,
        ..DustyWaveScene::default()
    };
    w.gas.dust.method = method;
    w.gas.dust.k_drag = vec![k_drag];
    w
}

/// Runs a 1D wave to `t`; its errors and the largest fraction of particles outside the
/// method's criterion.
fn wave_1d(w: &DustyWaveScene, t: f64) -> (WaveErrors, f64, Simulation<V1>) {
    let mut sim = w.build_dim::<V1>().unwrap();
    run(&mut sim, t);
    let e = w.errors_of(&sim);
    let (_, worst) = sim.dust_advice().unwrap();
    (e, worst.fraction(), sim)
}

// ---- dusty box ------------------------------------------------------------------------------

/// Two-fluid: Δv follows exp(−t/t_s) at every step, whether t_s is longer or shorter than the
/// step; momentum to round-off, energy to 1e-6. (In 1D the decay is exact to round-off; in 2D
/// and 3D the dust drifts by Δv t_s against the gas lattice, which changes the kernel sums of
/// the drag rate at the 1e-4 level.)
fn two_fluid_box<V: Vector>(dim: usize, nx: usize, k_drag: f64) {
    let mut b = DustyBoxScene {
        dim,
        nx,
        cross_section: if dim == 2 { 16 } else { 12 },
        ..DustyBoxScene::default()
    };
    b.gas.dust.method = DustMethod::TwoFluid;
    b.gas.dust.k_drag = vec![k_drag];
    let exact = b.exact();
    let t_s = exact.stopping_time();
    let mut sim = b.build_dim::<V>().unwrap();
    sim.initialise();
    let start = sim.diagnostics();
    let (mut worst, mut longest_step) = (0.0f64, 0.0f64);
    while sim.time < 0.1 - 1e-12 {
        let r = sim.step(0.1);
        longest_step = longest_step.max(r.dt);
        let m = b.measure(&sim);
        let want = exact.delta_v(sim.time);
        // While the difference is measurable (down to 1e-3 of its start, ~7 t_s).
        if want.abs() > 1e-3 * exact.delta_v(0.0).abs() {
            worst = worst.max(((m.v_dust - m.v_gas) / want - 1.0).abs());
        }
    }
    let end = sim.diagnostics();
    assert!(
        worst < 1e-3,
        "{dim}D K = {k_drag}: Δv off by {worst:e} of exp(−t/t_s)"
    );
    let dp = (end.momentum - start.momentum).length() / start.momentum_scale;
    assert!(
        dp < 1e-13,
        "{dim}D K = {k_drag}: momentum changed by {dp:e}"
    );
    let de = (end.total_energy - start.total_energy).abs() / start.total_energy;
    assert!(de < 1e-6, "{dim}D K = {k_drag}: energy changed by {de:e}");
    // Kinetic energy went into heat.
    assert!(end.thermal > start.thermal);
    eprintln!(
        "{dim}D two-fluid box, t_s = {t_s:.3e}, longest step {longest_step:.3e}: Δv error \
         {worst:.2e}, momentum {dp:.1e}, energy {de:.1e}"
    );
}

#[test]
fn two_fluid_dustybox_decays_exactly_for_stopping_times_above_and_below_the_step() {
    // t_s = 0.5, far above the step.
    two_fluid_box::<V1>(1, 64, 1.0);
    // t_s = 1/600, below the step: the analytic (implicit) path.
    two_fluid_box::<V1>(1, 64, 300.0);
    two_fluid_box::<DVec2>(2, 32, 300.0);
    two_fluid_box::<DVec3>(3, 32, 300.0);
}

#[test]
fn two_fluid_epstein_drag_takes_its_stopping_time_from_the_gas() {
    // Grains of ρ_grain s = 1e-3 in gas of ρ = 2 (both phases), c_s = 1: t_s = ρ_grain s /
    // (ρ v_th) = 3.9e-4, below the step. A slow drift (0.01 c_s) keeps Kwok's correction at 1e-5.
    let mut b = DustyBoxScene {
        v_dust: 0.01,
        ..DustyBoxScene::default()
    };
    b.gas.dust.method = DustMethod::TwoFluid;
    b.gas.dust.drag = DragLaw::Epstein;
    b.gas.dust.grain_size = vec![1e-3 / b.gas.dust.grain_density];
    let v_th = (8.0 / (std::f64::consts::PI * 5.0 / 3.0)).sqrt();
    let t_s = 1e-3 / (2.0 * v_th);
    assert!((b.exact().stopping_time() / t_s - 1.0).abs() < 1e-12);
    let exact = b.exact();
    let mut sim = b.build_dim::<V1>().unwrap();
    let mut worst = 0.0f64;
    while sim.time < 5.0 * t_s {
        sim.step(1.0);
        let m = b.measure(&sim);
        worst = worst.max(((m.v_dust - m.v_gas) / exact.delta_v(sim.time) - 1.0).abs());
    }
    assert!(worst < 1e-3, "{worst:e}");
}

#[test]
fn the_implicit_drag_is_used_where_the_stopping_time_is_below_the_step() {
    let mut b = DustyBoxScene::default();
    b.gas.dust.method = DustMethod::TwoFluid;
    b.gas.dust.k_drag = vec![300.0];
    let mut sim = b.build_dim::<V1>().unwrap();
    let r = sim.step(0.1);
    assert!(r.dt > 2.0 * b.exact().stopping_time(), "dt {}", r.dt);
}

#[test]
fn one_fluid_dustybox_is_the_terminal_velocity_limit() {
    for (k_drag, warns) in [(1e4, false), (1.0, true)] {
        let mut b = DustyBoxScene::default();
        b.gas.dust.k_drag = vec![k_drag];
        let exact = b.exact();
        let mut sim = b.build_dim::<V1>().unwrap();
        run(&mut sim, 0.1);
        let m = b.measure(&sim);
        // One fluid has no Δv in a uniform box: its error is exactly the exact Δv left.
        let expected = (-0.1 / exact.stopping_time()).exp();
        assert!(
            (m.delta_v_error - expected).abs() < 1e-9,
            "K = {k_drag}: {} against {expected}",
            m.delta_v_error
        );
        // The mixture stays uniform and moves at the barycentric velocity.
        let p = &sim.particles;
        for i in 0..p.len() {
            let eps = p.dust_fraction(i);
            assert!((eps - 0.5).abs() < 1e-12, "ε = {eps}");
            assert!((p.v[i].0 - 0.5).abs() < 1e-12);
        }
        let (_, worst) = sim.dust_advice().unwrap();
        assert_eq!(worst.fraction() == 1.0, warns, "K = {k_drag}: {worst:?}");
        if warns {
            assert!(worst.message().unwrap().contains("t_s < h/c_s"));
        }
    }
}

// ---- dusty wave inside each method's range ---------------------------------------------------

#[test]
fn one_fluid_dustywave_with_small_grains_matches_the_exact_wave() {
    // K = 1000: t_s = 5e-4 against h/c_s = 7.8e-3 (128 particles), to t = 1 (0.7 periods).
    let (e, outside, sim) = wave_1d(&wave(DustMethod::OneFluid, 1000.0, 128), 1.0);
    assert!(e.max() < 5e-3, "{e:?}");
    assert_eq!(outside, 0.0);
    let (first, last) = (sim.history[0].clone(), sim.history.last().unwrap().clone());
    let de = ((last.total_energy - first.total_energy) / first.total_energy).abs();
    let dm = ((last.dust_mass - first.dust_mass) / first.dust_mass).abs();
    assert!(de < 1e-10 && dm < 1e-10, "energy {de:e}, dust mass {dm:e}");
    eprintln!("one-fluid dustywave K = 1000: {e:?}, energy {de:.1e}, dust mass {dm:.1e}");
}

#[test]
fn one_fluid_dustywave_in_2d_and_3d() {
    let mut w = wave(DustMethod::OneFluid, 1000.0, 64);
    w.cross_section = 16;
    w.dim = 2;
    let mut sim = w.build_dim::<DVec2>().unwrap();
    run(&mut sim, 0.5);
    let e2 = w.errors_of(&sim);
    assert!(e2.max() < 6e-3, "2D {e2:?}");
    w.dim = 3;
    w.cross_section = 12;
    w.nx = 32;
    let mut sim = w.build_dim::<DVec3>().unwrap();
    run(&mut sim, 0.2);
    let e3 = w.errors_of(&sim);
    assert!(e3.max() < 2e-2, "3D {e3:?}");
    eprintln!("one-fluid dustywave 2D (64 × 16, t = 0.5): {e2:?}; 3D (32 × 12², t = 0.2): {e3:?}");
}

#[test]
fn two_fluid_dustywave_with_large_grains_matches_the_exact_wave() {
    // K = 1: t_s = 0.5, c_s t_s = 0.5 ≫ h.
    let (e, outside, sim) = wave_1d(&wave(DustMethod::TwoFluid, 1.0, 128), 1.0);
    assert!(e.max() < 6e-3, "{e:?}");
    assert_eq!(outside, 0.0);
    let (first, last) = (sim.history[0].clone(), sim.history.last().unwrap().clone());
    let de = ((last.total_energy - first.total_energy) / first.total_energy).abs();
    assert!(de < 1e-8, "energy {de:e}");
    let mut w = wave(DustMethod::TwoFluid, 1.0, 32);
    w.dim = 2;
    w.cross_section = 16;
    let mut sim = w.build_dim::<DVec2>().unwrap();
    run(&mut sim, 0.3);
    let e2 = w.errors_of(&sim);
    assert!(e2.max() < 2e-2, "2D {e2:?}");
    eprintln!("two-fluid dustywave K = 1: 1D {e:?}, energy {de:.1e}; 2D (32 × 16, t = 0.3) {e2:?}");
}

#[test]
fn multigrain_one_fluid_dustywave_matches_the_exact_multigrain_wave() {
    // Three species with t_k = 1.7e-4, 5e-4, 1.7e-3 sharing one gas.
    let mut w = wave(DustMethod::OneFluid, 1000.0, 128);
    w.gas.dust.k_drag = vec![3000.0, 1000.0, 300.0];
    w.gas.dust_to_gas = vec![0.1, 0.3, 0.6];
    let (e, outside, _) = wave_1d(&w, 1.0);
    assert!(e.max() < 5e-3, "{e:?}");
    assert_eq!(outside, 0.0);
    // Two half species are one species, particle for particle.
    let one = wave(DustMethod::OneFluid, 1000.0, 128);
    let mut halves = one.clone();
    halves.gas.dust.k_drag = vec![500.0, 500.0];
    halves.gas.dust_to_gas = vec![0.5, 0.5];
    let (_, _, a) = wave_1d(&one, 0.3);
    let (_, _, b) = wave_1d(&halves, 0.3);
    assert_eq!(a.steps, b.steps);
    let (mut dv, mut drho) = (0.0f64, 0.0f64);
    for i in 0..a.particles.len() {
        dv = dv.max((a.particles.v[i].0 - b.particles.v[i].0).abs());
        drho = drho.max((a.particles.rho[i] - b.particles.rho[i]).abs());
    }
    // Round-off against a perturbation of 1e-4.
    assert!(dv < 1e-12 && drho < 1e-12, "Δv {dv:e}, Δρ {drho:e}");
    eprintln!("multigrain one-fluid dustywave (3 species): {e:?}");
}

#[test]
fn epstein_drag_gives_the_wave_of_its_stopping_time() {
    // Grains of size s with ρ_grain = 3: t_s = ρ_grain s / (ρ v_th), v_th = √(8/(πγ)) c_s.
    let mut w = wave(DustMethod::OneFluid, 1000.0, 128);
    w.gas.dust.drag = DragLaw::Epstein;
    let v_th = (8.0 / (std::f64::consts::PI * 5.0 / 3.0)).sqrt();
    w.gas.dust.grain_size = vec![5e-4 * 2.0 * v_th / 3.0];
    assert!((w.gas.stopping_time(0) - 5e-4).abs() < 1e-15);
    let (e, _, _) = wave_1d(&w, 1.0);
    assert!(e.max() < 5e-3, "{e:?}");
}

// ---- where each method fails -----------------------------------------------------------------

#[test]
fn two_fluid_over_damps_small_grains_until_resolved_or_one_fluid_is_used() {
    // K = 100: t_s = 5e-3. At 64 particles h = 1.6e-2 > c_s t_s: the drag over-damps the
    // wave, and the advice names the criterion and the cure.
    let (coarse, outside, sim) = wave_1d(&wave(DustMethod::TwoFluid, 100.0, 64), 0.5);
    assert!(coarse.max() > 5e-2, "{coarse:?}");
    assert_eq!(outside, 1.0);
    let (_, worst) = sim.dust_advice().unwrap();
    let m = worst.message().unwrap();
    assert!(m.contains("h < c_s t_s") && m.contains("one-fluid"), "{m}");
    // Cured by resolution (512: h = 2e-3 < c_s t_s)...
    let (fine, outside, _) = wave_1d(&wave(DustMethod::TwoFluid, 100.0, 512), 0.5);
    assert!(fine.max() < 4e-3, "{fine:?}");
    assert_eq!(outside, 0.0);
    // ... or by one fluid at the coarse resolution.
    let (one, outside, _) = wave_1d(&wave(DustMethod::OneFluid, 100.0, 64), 0.5);
    assert!(one.max() < 2e-2, "{one:?}");
    assert_eq!(outside, 0.0);
    // K = 1000 at 128: over-damped by a quarter of the amplitude.
    let (bad, _, _) = wave_1d(&wave(DustMethod::TwoFluid, 1000.0, 128), 1.0);
    assert!(bad.max() > 0.1, "{bad:?}");
    eprintln!(
        "two-fluid K = 100, t = 0.5: 64 → {:.2e}, 512 → {:.2e}; one-fluid 64 → {:.2e}; \
         two-fluid K = 1000 at 128, t = 1: {:.2e}",
        coarse.max(),
        fine.max(),
        one.max(),
        bad.max()
    );
}

#[test]
fn one_fluid_fails_for_large_grains_where_two_fluid_matches() {
    // K = 3: t_s = 0.17, twenty times h/c_s and an eighth of the wave period.
    let (e, outside, sim) = wave_1d(&wave(DustMethod::OneFluid, 3.0, 128), 1.0);
    assert!(e.max() > 0.2, "{e:?}");
    assert_eq!(outside, 1.0);
    let (_, worst) = sim.dust_advice().unwrap();
    let m = worst.message().unwrap();
    assert!(m.contains("t_s < h/c_s") && m.contains("two-fluid"), "{m}");
    let (two, outside, _) = wave_1d(&wave(DustMethod::TwoFluid, 3.0, 128), 1.0);
    assert!(two.max() < 1e-2, "{two:?}");
    assert_eq!(outside, 0.0);
    eprintln!(
        "K = 3: one-fluid {:.2e}, two-fluid {:.2e}",
        e.max(),
        two.max()
    );
}

#[test]
fn the_flux_limiter_caps_the_stopping_time_at_h_over_cs() {
    // With the limiter every t_s above h/c_s acts as h/c_s: K = 0.1 and K = 0.01 run the same,
    // particle for particle, and in few steps (unlimited, K = 0.1 needs the diffusion timestep
    // of t_s = 5: ~400 000 steps).
    let limited = |k: f64| {
        let mut w = wave(DustMethod::OneFluid, k, 128);
        w.gas.dust.flux_limiter = true;
        let mut sim = w.build_dim::<V1>().unwrap();
        run(&mut sim, 0.5);
        sim
    };
    let (a, b) = (limited(0.1), limited(0.01));
    assert_eq!(a.steps, b.steps);
    assert!(a.steps < 500, "{} steps", a.steps);
    for i in 0..a.particles.len() {
        assert_eq!(a.particles.v[i], b.particles.v[i]);
        let eps = a.particles.dust_fraction(i);
        assert!((0.0..1.0).contains(&eps));
    }
    // Without it the step shrinks to the diffusion limit.
    let mut w = wave(DustMethod::OneFluid, 0.1, 128);
    w.gas.dust.flux_limiter = false;
    let mut sim = w.build_dim::<V1>().unwrap();
    sim.initialise();
    assert!(sim.dt_next < a.history[1].dt / 50.0);
}

// ---- dusty shock -----------------------------------------------------------------------------

#[test]
fn dustyshock_matches_the_coupled_mixture() {
    // One fluid at the standard K = 1000 (t_s = 5e-4 < h/c_s).
    let s = DustyShockScene::default();
    let mut sim = s.build_1d().unwrap();
    run(&mut sim, 0.2);
    let e = s.errors_of(&sim);
    assert!(
        e.rho_gas < 8e-3 && e.rho_dust < 8e-3 && e.v < 1.6e-2,
        "one-fluid {e:?}"
    );
    assert_eq!(sim.dust_advice().unwrap().1.fraction(), 0.0);
    // Two fluid where the stopping length is resolved: K = 100 (c_s t_s = 5e-3) at 512.
    let mut two = DustyShockScene {
        nx_left: 512,
        ..DustyShockScene::default()
    };
    two.gas.dust.method = DustMethod::TwoFluid;
    two.gas.dust.k_drag = vec![100.0];
    let mut sim = two.build_1d().unwrap();
    run(&mut sim, 0.2);
    let e2 = two.errors_of(&sim);
    assert!(
        e2.rho_gas < 1.2e-2 && e2.rho_dust < 1.5e-2 && e2.v < 2.5e-2,
        "two-fluid {e2:?}"
    );
    // Two fluid at K = 1000 and 256: the stopping length is not resolved; it smears the
    // shock five times more than one fluid, and says so.
    let mut bad = DustyShockScene::default();
    bad.gas.dust.method = DustMethod::TwoFluid;
    let mut sim = bad.build_1d().unwrap();
    run(&mut sim, 0.2);
    let e3 = bad.errors_of(&sim);
    assert!(e3.rho_gas > 2e-2, "{e3:?}");
    assert!(sim.dust_advice().unwrap().1.fraction() > 0.9);
    eprintln!("dustyshock: one-fluid {e:?}; two-fluid K = 100 at 512 {e2:?}; K = 1000 {e3:?}");
}
