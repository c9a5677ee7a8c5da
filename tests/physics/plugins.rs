//! The plug-in interface: modules run in the order of their ranks, whatever order a scene adds
//! them in (so that the sums they add to are formed alike), and a run holds one module of a type.

use glam::DVec3;
use phasma::boundary::Domain;
use phasma::eos::Eos;
use phasma::external::{ExternalForces, ExternalRun};
use phasma::hydro::HydroOptions;
use phasma::integrate::Simulation;
use phasma::particles::Particles;
use phasma::sinks::{Sink, SinkOptions, SinkRun};
use phasma_render::Kernel;

/// A ring of gas around a central mass, a planet sink outside it: the gas feels its pressure,
/// the mass and the planet, so each particle's acceleration is a sum of three parts.
fn ring(external_first: bool) -> Simulation<DVec3> {
    ring_with(external_first, true)
}

fn ring_with(external_first: bool, planet: bool) -> Simulation<DVec3> {
    let n = 96;
    let x: Vec<DVec3> = (0..n)
        .map(|i| {
            let phi = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            let r = 1.0 + 0.02 * ((7 * i) % 5) as f64;
            DVec3::new(r * phi.cos(), r * phi.sin(), 0.01 * ((3 * i) % 4) as f64)
        })
        .collect();
    let mut p = Particles::new(x.clone(), vec![1e-6; n], vec![0.15; n]);
    p.v = x
        .iter()
        .map(|x| DVec3::new(-x.y, x.x, 0.0) / x.length().powf(1.5))
        .collect();
    let mut sim = Simulation::new(
        p,
        Domain::open(),
        HydroOptions::new(Kernel::CubicM4),
        Eos::Isothermal { cs: 0.05 },
    )
    .unwrap();
    let star = || {
        Box::new(ExternalRun::new(ExternalForces {
            gm: 1.0,
            ..ExternalForces::default()
        }))
    };
    let with_planet = planet;
    let planet = || {
        let a: f64 = 2.0;
        let sink = Sink::new(
            1e-3,
            DVec3::new(a, 0.0, 0.0),
            DVec3::new(0.0, a.powf(-0.5), 0.0),
            0.0,
            0.1,
        );
        Box::new(SinkRun::new(vec![sink], SinkOptions::default()))
    };
    if !with_planet {
        sim.add_physics(star()).unwrap();
    } else if external_first {
        sim.add_physics(star()).unwrap();
        sim.add_physics(planet()).unwrap();
    } else {
        sim.add_physics(planet()).unwrap();
        sim.add_physics(star()).unwrap();
    }
    sim
}

#[test]
fn modules_run_in_rank_order_whatever_order_a_scene_adds_them_in() {
    let (mut a, mut b) = (ring(true), ring(false));
    for _ in 0..40 {
        a.step(f64::INFINITY);
        b.step(f64::INFINITY);
    }
    assert!(a.steps == 40 && a.time > 0.0);
    let differ = differing(&a, &b);
    assert_eq!(
        differ,
        0,
        "{differ} of {} particles differ",
        a.particles.len()
    );
    assert_eq!(a.sinks().unwrap().list, b.sinks().unwrap().list);
    assert_eq!(a.history, b.history);
}

#[test]
fn a_second_module_of_a_type_is_refused_naming_it() {
    let mut sim = ring(true);
    let err = sim
        .add_physics(Box::new(ExternalRun::new(ExternalForces::default())))
        .unwrap_err();
    assert!(err.contains("already has external forces"), "{err}");
    // Nor after the first step, whatever it is.
    sim.step(f64::INFINITY);
    let err = sim
        .add_physics(Box::new(SinkRun::new(
            vec![Sink::new(1.0, DVec3::X, DVec3::ZERO, 0.0, 0.0)],
            SinkOptions::default(),
        )))
        .unwrap_err();
    assert!(err.contains("before the first step"), "{err}");
}

/// Particles whose positions or velocities differ between two runs.
fn differing(a: &Simulation<DVec3>, b: &Simulation<DVec3>) -> usize {
    let (pa, pb) = (&a.particles, &b.particles);
    (0..pa.len())
        .filter(|&i| pa.x[i] != pb.x[i] || pa.v[i] != pb.v[i])
        .count()
}

#[test]
fn each_module_restores_its_own_record_and_a_restart_refuses_records_that_do_not_match() {
    let mut a = ring(true);
    for _ in 0..5 {
        a.step(f64::INFINITY);
    }
    let state = a.step_state();
    let (sinks, star) = (state.record("sinks"), state.record("external forces"));
    assert!(sinks.is_some_and(|r| r.group == "PartType3") && star.is_some());
    // A scene without the planet cannot take the stored sinks; a stored state without the
    // sinks' record cannot restart a scene with them.
    let err = ring_with(true, false)
        .restore(a.particles.clone(), state.clone())
        .unwrap_err();
    assert!(
        err.contains("the stored state has sinks but the scene has none"),
        "{err}"
    );
    let mut bare = state.clone();
    bare.records.retain(|r| r.module != "sinks");
    let err = ring(true).restore(a.particles.clone(), bare).unwrap_err();
    assert!(
        err.contains("the scene has sinks, which the stored state lacks"),
        "{err}"
    );
    // With both, the restarted run goes on exactly as the original (added in the other order).
    let mut b = ring(false);
    b.restore(a.particles.clone(), state).unwrap();
    assert_eq!(b.sinks().unwrap(), a.sinks().unwrap());
    for _ in 0..5 {
        a.step(f64::INFINITY);
        b.step(f64::INFINITY);
    }
    assert_eq!(differing(&a, &b), 0);
    assert_eq!(a.sinks().unwrap().list, b.sinks().unwrap().list);
}
