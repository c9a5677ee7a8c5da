//! Individual timesteps: the Sedov blast on power-of-two bins with the limiter against the global
//! step, and the failure the limiter exists to prevent.

use glam::DVec3 as V3;
use phasma::integrate::{Simulation, Timestepping};
use phasma::scenes::sedov::{Sedov, measured_shock_radius};

struct Outcome {
    energy: f64,
    momentum: f64,
    radius: f64,
    updates: u64,
    blocks: u64,
    woken: u64,
}

fn run(
    sedov: &Sedov,
    courant: f64,
    timestepping: Timestepping,
    limiter: bool,
    dt_max: f64,
) -> Outcome {
    let mut sim: Simulation<V3> = sedov.build_3d().unwrap();
    sim.timestep.courant = courant;
    sim.timestep.dt_max = dt_max;
    sim.timestep.timestepping = timestepping;
    sim.timestep.limiter = limiter;
    sim.initialise();
    let e0 = sim.diagnostics().total_energy;
    let (mut updates, mut woken) = (0, 0);
    sim.run_until(sedov.t_end, |_, r| {
        updates += r.updates;
        woken += r.woken;
    });
    let d = sim.diagnostics();
    let h = sim.particles.h.iter().sum::<f64>() / sim.particles.len() as f64;
    Outcome {
        energy: (d.total_energy - e0) / e0,
        momentum: d.momentum.length() / d.momentum_scale,
        radius: measured_shock_radius(&sim.particles, 0.25 * h, 0.5),
        updates,
        blocks: sim.steps,
        woken,
    }
}

/// Sedov 3D (16 across, C_cour = 0.05: the global-step test's set-up), as one block from t = 0 to
/// the end and as blocks of t_end/20 (the pipeline ends blocks at each frame): with individual
/// timesteps and the limiter, energy to 2e-4 (PHANTOM's tolerance; measured 3.9e-5 and 6.5e-6,
/// the global step 9.3e-5) and the shock radius within 1% of the global step's, in under half
/// the particle updates; momentum is not conserved exactly with individual steps (pairs are not
/// kicked together), so it is bounded, not at round-off. Without the limiter the ambient gas keeps
/// the long step it took before the shock arrived, the shock runs into gas that does not
/// respond, and the blast is wrong by tens of percent (asserted: the radius more than 10% short
/// and the energy off by more than 10%).
#[test]
fn sedov_with_individual_timesteps_matches_the_global_step() {
    let sedov = Sedov {
        nx: 16,
        ..Sedov::default()
    };
    let courant = 0.05;
    let global = run(&sedov, courant, Timestepping::Global, true, f64::INFINITY);
    let one_block = run(
        &sedov,
        courant,
        Timestepping::Individual,
        true,
        f64::INFINITY,
    );
    let blocks = run(
        &sedov,
        courant,
        Timestepping::Individual,
        true,
        sedov.t_end / 20.0,
    );
    let free = run(
        &sedov,
        courant,
        Timestepping::Individual,
        false,
        f64::INFINITY,
    );
    let exact = sedov.exact().shock_radius(sedov.t_end);
    for (name, o) in [
        ("global", &global),
        ("individual, one block", &one_block),
        ("individual, 20 blocks", &blocks),
        ("no limiter", &free),
    ] {
        println!(
            "{name}: energy {:.3e}, momentum {:.3e}, radius {:.5} ({:+.2}% of exact), updates {}, blocks {}, woken {}",
            o.energy,
            o.momentum,
            o.radius,
            100.0 * (o.radius / exact - 1.0),
            o.updates,
            o.blocks,
            o.woken
        );
    }
    for ind in [&one_block, &blocks] {
        assert!(ind.energy.abs() < 2e-4, "energy error {}", ind.energy);
        let dr = ind.radius / global.radius - 1.0;
        assert!(
            dr.abs() < 0.01,
            "radius {:.3}% off the global step's",
            100.0 * dr
        );
        assert!(ind.momentum < 1e-4, "momentum error {}", ind.momentum);
        assert!(ind.woken > 0, "the limiter never woke a particle");
        assert!(
            (ind.updates as f64) < 0.5 * global.updates as f64,
            "{} updates against {} with the global step",
            ind.updates,
            global.updates
        );
    }
    // Without the limiter: the failure it prevents.
    let dr_free = free.radius / global.radius - 1.0;
    assert!(
        dr_free < -0.1 && free.energy.abs() > 0.1,
        "without the limiter the blast should fail: radius {:+.2}%, energy {:.3e}",
        100.0 * dr_free,
        free.energy
    );
}

/// The bins, counted per block, hold every particle; the same run on one and two threads agrees
/// bit for bit (the limiter's atomic minimum does not depend on the order of the threads).
#[test]
fn individual_timesteps_are_deterministic_and_counted() {
    let sedov = Sedov {
        nx: 12,
        t_end: 0.01,
        ..Sedov::default()
    };
    let go = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sim: Simulation<V3> = sedov.build_3d().unwrap();
            sim.timestep.timestepping = Timestepping::Individual;
            let mut reports = Vec::new();
            sim.run_until(sedov.t_end, |_, r| reports.push(*r));
            (sim, reports)
        })
    };
    let (a, ra) = go(1);
    let (b, rb) = go(2);
    let n = a.particles.len() as u64;
    for r in &ra {
        assert_eq!(r.bins.iter().sum::<u64>(), n, "bins {:?}", r.bins);
        assert!(r.updates >= n && r.updates <= n * r.substeps as u64);
        assert!(
            r.bins.iter().filter(|&&c| c > 0).count() > 1,
            "one bin only: {:?}",
            r.bins
        );
    }
    assert_eq!(ra.len(), rb.len());
    for (x, y) in a.particles.x.iter().zip(&b.particles.x) {
        assert_eq!(x, y);
    }
    for (x, y) in a
        .particles
        .u
        .as_ref()
        .unwrap()
        .iter()
        .zip(b.particles.u.as_ref().unwrap())
    {
        assert_eq!(x.to_bits(), y.to_bits());
    }
}

/// A shear flow in a periodic box, where particles cross the box edges all the time and nearly
/// all share one bin: individual timesteps must give the global step's answer (measured at
/// 64², t = 1: energy error 7.0e-7 against 1.09e-6, mode amplitude 0.027603 against 0.027604).
/// This caught positions wrapped inside a block, which made a refitted leaf span the whole box
/// beyond what the periodic search allows (energy error 0.47).
#[test]
fn kelvin_helmholtz_with_individual_timesteps_matches_the_global_step() {
    use phasma::scenes::kelvin_helmholtz::{KelvinHelmholtz, mode_amplitude};
    let kh = KelvinHelmholtz {
        n: 64,
        t_end: 1.0,
        ..KelvinHelmholtz::default()
    };
    let go = |timestepping: Timestepping| {
        let mut sim = kh.build_2d().unwrap();
        sim.timestep.timestepping = timestepping;
        sim.initialise();
        let e0 = sim.diagnostics().total_energy;
        sim.run_until(kh.t_end, |_, _| {});
        let e = (sim.diagnostics().total_energy - e0) / e0;
        (e, mode_amplitude(&sim.particles))
    };
    let (eg, ag) = go(Timestepping::Global);
    let (ei, ai) = go(Timestepping::Individual);
    println!(
        "KH 64²: energy {eg:.3e} / {ei:.3e}, amplitude {ag:.6} / {ai:.6} (global / individual)"
    );
    assert!(ei.abs() < 1e-5, "energy error {ei}");
    assert!((ai / ag - 1.0).abs() < 0.01, "amplitude {ai} against {ag}");
}
