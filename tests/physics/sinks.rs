//! Sink particles: a test particle orbiting a sink keeps its energy and angular momentum over
//! 100 orbits; a binary of sinks substepped inside long gas steps keeps its orbit; a cloud
//! falling onto a sink keeps mass, linear and angular momentum of gas plus sink to round-off
//! through hundreds of accretion events; a locally isothermal EOS can follow a sink.

use glam::DVec3;
use phasma::boundary::Domain;
use phasma::eos::Eos;
use phasma::hydro::HydroOptions;
use phasma::integrate::Simulation;
use phasma::lattice;
use phasma::particles::Particles;
use phasma::sinks::{Sink, SinkOptions, SinkRun};
use phasma_render::Kernel;

/// One gas particle of negligible mass at `x` moving at `v`, and the given sinks.
fn with_sinks(x: DVec3, v: DVec3, sinks: Vec<Sink>, options: SinkOptions) -> Simulation<DVec3> {
    let mut sim = crate::common::test_particle(x, v);
    sim.add_physics(Box::new(SinkRun::new(sinks, options)))
        .unwrap();
    sim
}

use crate::common::drifts;

#[test]
fn a_test_particle_orbiting_a_sink_keeps_energy_and_angular_momentum_over_100_orbits() {
    let two_pi = 2.0 * std::f64::consts::PI;
    let sink = || vec![Sink::new(1.0, DVec3::ZERO, DVec3::ZERO, 0.0, 0.0)];
    let options = SinkOptions {
        timestep_factor: 0.01,
        ..SinkOptions::default()
    };
    // Circular at r = 1 (period 2π), the step from the criterion C √(r/|a|).
    let mut sim = with_sinks(DVec3::X, DVec3::Y, sink(), options);
    sim.run_until(100.0 * two_pi, |_, _| {});
    let (de, dl) = drifts(&sim);
    let r = sim.particles.x[0].length();
    eprintln!(
        "circular, {} steps: energy {de:.2e}, L {dl:.2e}, r − 1 = {:.1e}",
        sim.steps,
        r - 1.0
    );
    assert!(
        de < 1e-6 && dl < 1e-12 && (r - 1.0).abs() < 1e-4,
        "{de:e} {dl:e} {r}"
    );
    // e = 0.5 from pericentre with a fixed step: symplectic, the energy error bounded.
    let mut sim = with_sinks(
        DVec3::new(0.5, 0.0, 0.0),
        DVec3::new(0.0, 3f64.sqrt(), 0.0),
        sink(),
        SinkOptions {
            timestep_factor: 1.0,
            ..options
        },
    );
    sim.timestep.dt_max = 5e-4;
    sim.run_until(100.0 * two_pi, |_, _| {});
    let (de, dl) = drifts(&sim);
    // No spurious apsidal precession: the Runge–Lenz vector v × L − G M r̂ (towards pericentre)
    // keeps its direction.
    let sink = sim.sinks().unwrap().list[0];
    let (x, v) = (sim.particles.x[0] - sink.x, sim.particles.v[0] - sink.v);
    let lenz = v.cross(x.cross(v)) - x.normalize();
    let turn = lenz.angle_between(DVec3::X);
    eprintln!(
        "eccentric, {} steps: energy {de:.2e}, L {dl:.2e}, pericentre turned {turn:.1e} rad",
        sim.steps
    );
    assert!(de < 1e-6 && dl < 1e-12, "{de:e} {dl:e}");
    assert!(turn < 1e-3, "{turn}");
}

#[test]
fn a_binary_of_sinks_is_substepped_inside_long_gas_steps() {
    // Equal masses 0.5 at separation 1: relative orbit period 2π, the sinks' step C/√(G M g)
    // = 0.02 against gas steps of 0.5: 25 substeps per step.
    let v = 0.5;
    let sinks = vec![
        Sink::new(
            0.5,
            DVec3::new(0.5, 0.0, 0.0),
            DVec3::new(0.0, v, 0.0),
            0.0,
            0.0,
        ),
        Sink::new(
            0.5,
            DVec3::new(-0.5, 0.0, 0.0),
            DVec3::new(0.0, -v, 0.0),
            0.0,
            0.0,
        ),
    ];
    let options = SinkOptions {
        timestep_factor: 0.02,
        ..SinkOptions::default()
    };
    // The gas particle far out on a circular orbit about the pair.
    let far = DVec3::new(50.0, 0.0, 0.0);
    let mut sim = with_sinks(far, DVec3::new(0.0, 50f64.powf(-0.5), 0.0), sinks, options);
    sim.timestep.dt_max = 0.5;
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut most = 0;
    sim.run_until(100.0 * two_pi, |s, _| {
        most = most.max(s.sinks().unwrap().substeps)
    });
    let s = sim.sinks().unwrap();
    let separation = (s.list[0].x - s.list[1].x).length();
    let (de, dl) = drifts(&sim);
    eprintln!(
        "binary: {} gas steps of {} substeps, energy {de:.2e}, L {dl:.2e}, separation − 1 = \
         {:.1e}",
        sim.steps,
        most,
        separation - 1.0
    );
    assert_eq!(most, 25);
    assert!(
        sim.steps < 1300,
        "{} steps: the gas step was not 0.5",
        sim.steps
    );
    assert!(de < 1e-6 && dl < 1e-12, "{de:e} {dl:e}");
    assert!((separation - 1.0).abs() < 1e-4, "{separation}");
}

#[test]
fn accretion_keeps_mass_momentum_and_angular_momentum_to_round_off() {
    // A cold uniform sphere (radius 1, mass 0.05) rotating and drifting, around a sink of mass 1
    // with accretion radius 0.1: it falls in over a free-fall time (~1.1).
    let dx = 2.0 / 16.0;
    let x: Vec<DVec3> = lattice::cubic(DVec3::splat(-1.0 + 0.5 * dx), [16; 3], dx)
        .into_iter()
        .filter(|x| x.length() < 1.0)
        .collect();
    let n = x.len();
    let m = 0.05 / n as f64;
    let mut p = Particles::new(x.clone(), vec![m; n], vec![1.2 * dx; n]);
    let omega = DVec3::new(0.1, 0.0, 0.3);
    let drift = DVec3::new(0.05, -0.02, 0.01);
    p.v = x.iter().map(|&x| omega.cross(x) + drift).collect();
    // Adiabatic, so that the energy the shocks near the sink dissipate stays in the gas and the
    // total energy (with what the mergers released) checks the bookkeeping.
    p.u = Some(vec![3.6e-4; n]);
    let mut sim = Simulation::new(
        p,
        Domain::open(),
        HydroOptions::new(Kernel::CubicM4),
        Eos::Adiabatic { gamma: 5.0 / 3.0 },
    )
    .unwrap();
    let sink = Sink::new(1.0, DVec3::ZERO, DVec3::ZERO, 0.1, 0.05);
    sim.add_physics(Box::new(SinkRun::new(vec![sink], SinkOptions::default())))
        .unwrap();
    sim.run_until(1.0, |_, _| {});
    let first = sim.history[0].clone();
    let (mut dm, mut dp, mut dl) = (0.0f64, 0.0f64, 0.0f64);
    for d in &sim.history {
        dm = dm.max((d.mass - first.mass).abs() / first.mass);
        dp = dp.max((d.momentum - first.momentum).length() / d.momentum_scale);
        dl = dl.max(
            (d.angular_momentum - first.angular_momentum).length()
                / first.angular_momentum.length(),
        );
    }
    let s = &sim.sinks().unwrap().list[0];
    let last = sim.history.last().unwrap();
    let de = (last.total_energy - first.total_energy).abs() / first.total_energy.abs();
    eprintln!(
        "{} steps, {} of {n} particles accreted ({:.3e} of mass): mass {dm:.1e}, momentum \
         {dp:.1e}, angular momentum {dl:.1e}; sink spin {:.3e}, energy dissipated {:.3e} (total \
         energy changed by {:.1e} of |E|)",
        sim.steps,
        s.accreted_count,
        s.accreted_mass,
        s.spin.length(),
        sim.sinks().unwrap().dissipated,
        de
    );
    assert!(s.accreted_count > 200, "only {} accreted", s.accreted_count);
    assert_eq!(s.accreted_count as usize + sim.particles.len(), n);
    assert!(
        dm < 1e-12 && dp < 1e-12 && dl < 1e-12,
        "{dm:e} {dp:e} {dl:e}"
    );
    // The sink took the gas's spin: its own angular momentum is a sizeable part of the total.
    assert!(s.spin.length() > 1e-3 * first.angular_momentum.length());
    // Energy is not conserved exactly through a merger (a removed particle's pressure pushed its
    // neighbours in the opening kick and is missing from the closing one), but with what the
    // mergers release counted it stays within 2% here, where the released energy is half |E|
    // (measured at the step's start velocities instead of the predicted end ones: 11%).
    assert!(de < 0.02, "total energy changed by {de:.2e} of |E|");
}

#[test]
fn a_locally_isothermal_eos_can_follow_a_sink() {
    let eos = Eos::LocallyIsothermal {
        cs0: 0.05,
        r0: 1.0,
        q: 0.5,
        sink: Some(1),
    };
    let x = vec![DVec3::new(3.0, 4.0, 0.0), DVec3::new(-3.0, 0.0, 0.0)];
    let p = Particles::new(x, vec![1e-9; 2], vec![0.1; 2]);
    let mut sim =
        Simulation::new(p, Domain::open(), HydroOptions::new(Kernel::CubicM4), eos).unwrap();
    let sinks = vec![
        Sink::new(1.0, DVec3::ZERO, DVec3::ZERO, 0.0, 0.0),
        Sink::new(1e-3, DVec3::new(3.0, 0.0, 0.0), DVec3::ZERO, 0.0, 0.0),
    ];
    sim.add_physics(Box::new(SinkRun::new(sinks, SinkOptions::default())))
        .unwrap();
    sim.initialise();
    let p = &sim.particles;
    for i in 0..2 {
        let r = (p.x[i] - DVec3::new(3.0, 0.0, 0.0)).length();
        let want = 0.05 / r.sqrt();
        assert!((p.cs[i] - want).abs() < 1e-15, "{} against {want}", p.cs[i]);
    }
    // A sink that does not exist is refused by name.
    let eos = Eos::LocallyIsothermal {
        cs0: 0.05,
        r0: 1.0,
        q: 0.5,
        sink: Some(5),
    };
    let p = Particles::new(vec![DVec3::ZERO], vec![1.0], vec![0.1]);
    let mut sim =
        Simulation::new(p, Domain::open(), HydroOptions::new(Kernel::CubicM4), eos).unwrap();
    let err = sim
        .add_physics(Box::new(SinkRun::new(
            vec![Sink::new(1.0, DVec3::X, DVec3::ZERO, 0.0, 0.0)],
            SinkOptions::default(),
        )))
        .unwrap_err();
    assert!(err.contains("sink 6"), "{err}");
}

/// A cold uniform sphere collapsing (the `freefall` scene, 16 spacings across) with sink
/// creation on: `rho_crit` as given, h_acc = 0.15 R. Runs to `t_end` t_ff and returns the
/// sinks, the particles left, and the largest changes of mass and momentum over the run (over
/// the initial mass and Σ m|v| at the end).
fn collapse(rho_crit_over_rho0: f64, t_end: f64) -> (Vec<Sink>, usize, f64, f64) {
    use phasma::scenes::freefall::Freefall;
    use phasma::sinks::CreationOptions;
    let scene = Freefall {
        n: 16,
        ..Freefall::default()
    };
    let rho0 = scene.mass / (4.0 / 3.0 * std::f64::consts::PI * scene.radius.powi(3));
    let mut sim = scene.build_3d().unwrap();
    let options = SinkOptions {
        creation: CreationOptions {
            create: true,
            rho_crit: rho_crit_over_rho0 * rho0,
            accretion_radius: 0.15 * scene.radius,
            ..CreationOptions::default()
        },
        ..SinkOptions::default()
    };
    sim.add_physics(Box::new(SinkRun::new(Vec::new(), options)))
        .unwrap();
    sim.initialise();
    let first = sim.diagnostics();
    let (mut dm, mut dp) = (0.0f64, 0.0f64);
    let t_stop = t_end * scene.t_ff();
    while sim.time < t_stop {
        sim.step(t_stop);
        let d = sim.diagnostics();
        dm = dm.max((d.mass - first.mass).abs() / first.mass);
        dp = dp.max((d.momentum - first.momentum).length() / d.momentum_scale.max(1e-300));
    }
    let sinks = sim.module::<SinkRun>().unwrap().list.clone();
    (sinks, sim.particles.len(), dm, dp)
}

/// Gas becomes a sink where it collapses and nowhere else: the collapsing sphere forms exactly
/// one, at its centre, once its density passes the threshold (ρ = 20 ρ₀ at 0.89 t_ff); below
/// the threshold (10³ ρ₀) none forms. Mass and momentum of gas plus sinks are kept to
/// round-off through the creation.
#[test]
fn a_collapsing_sphere_forms_one_sink_at_its_centre_and_none_below_the_threshold() {
    let (none, n0, _, _) = collapse(1e3, 0.92);
    assert!(none.is_empty(), "{} sinks below the threshold", none.len());
    let (sinks, n, dm, dp) = collapse(20.0, 0.92);
    assert_eq!(sinks.len(), 1, "{sinks:?}");
    let s = &sinks[0];
    assert!(s.x.length() < 0.15, "the sink formed at {}", s.x);
    let t_ff = phasma::scenes::freefall::Freefall::default().t_ff();
    let born = s.formed_at.unwrap() / t_ff;
    assert!((0.86..0.92).contains(&born), "formed at {born} t_ff");
    // It holds the particles it formed from, gone from the gas.
    assert_eq!(n0 - n, s.accreted_count as usize, "{} {}", n0, n);
    assert!(s.accreted_count > 20, "from {} particles", s.accreted_count);
    // Round-off: the sums of some 3000 masses in another order.
    assert!(dm < 1e-13, "mass changed by {dm:.2e}");
    assert!(dp < 1e-12, "momentum changed by {dp:.2e} of Σ m|v|");
}

/// The rotating cloud (the `cloud-collapse` scene, 16 spacings across): held up by its pressure
/// and rotation it cannot collapse faster than free fall from rest, so its first sink forms
/// after t_ff — and before 1.5 t_ff, as Bate & Burkert (1997) found for this cloud; mass of
/// gas plus sinks is kept to round-off and angular momentum (spin included) to the tree's
/// accuracy through the formation.
#[test]
fn the_rotating_cloud_forms_its_first_sink_between_one_and_one_and_a_half_free_fall_times() {
    use phasma::scenes::cloud_collapse::CloudCollapse;
    let scene = CloudCollapse {
        n: 16,
        t_end: 1.5 * CloudCollapse::default().t_ff(),
        ..CloudCollapse::default()
    };
    let mut sim = scene.build_3d().unwrap();
    sim.initialise();
    let first = sim.diagnostics();
    let l0 = first.angular_momentum.length();
    let (mut dm, mut dl) = (0.0f64, 0.0f64);
    while sim.time < scene.t_end && sim.module::<SinkRun>().unwrap().list.is_empty() {
        sim.step(scene.t_end);
        let d = sim.diagnostics();
        dm = dm.max((d.mass - first.mass).abs() / first.mass);
        dl = dl.max((d.angular_momentum - first.angular_momentum).length() / l0);
    }
    // A few steps more, past the formation.
    for _ in 0..3 {
        sim.step(scene.t_end);
        let d = sim.diagnostics();
        dm = dm.max((d.mass - first.mass).abs() / first.mass);
        dl = dl.max((d.angular_momentum - first.angular_momentum).length() / l0);
    }
    let sinks = &sim.module::<SinkRun>().unwrap().list;
    assert!(!sinks.is_empty(), "no sink by 1.5 t_ff");
    let born = sinks[0].formed_at.unwrap() / scene.t_ff();
    assert!((1.0..1.5).contains(&born), "first sink at {born} t_ff");
    assert!(dm < 1e-13, "mass changed by {dm:.2e}");
    assert!(dl < 1e-3, "angular momentum changed by {dl:.2e}");
}
