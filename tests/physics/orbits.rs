//! Test particles in the field of a central point mass (`external`): circular and eccentric
//! Kepler orbits keep their energy and angular momentum over 100 orbits and do not precess;
//! with the mass spinning, a tilted orbit's node precesses at the Lense–Thirring rate 2|S|/R³.

use glam::DVec3;
use phasma::external::{ExternalForces, ExternalRun};
use phasma::integrate::Simulation;

/// A test particle at `x` moving at `v` around the central mass.
fn test_particle(x: DVec3, v: DVec3, external: ExternalForces) -> Simulation<DVec3> {
    let mut sim = crate::common::test_particle(x, v);
    sim.add_physics(Box::new(ExternalRun::new(external)))
        .unwrap();
    sim
}

/// The Runge–Lenz vector v × L − GM r̂ (points to pericentre, length e GM).
fn runge_lenz(x: DVec3, v: DVec3) -> DVec3 {
    v.cross(x.cross(v)) - x.normalize()
}

/// Runs `orbits` orbits of period `period`; the largest relative energy and angular momentum
/// changes, and the angle the pericentre turned by.
/// `fixed_dt`: a fixed step instead of the criterion C/Ω with C = 0.01.
fn kepler(x: DVec3, v: DVec3, period: f64, orbits: f64, fixed_dt: Option<f64>) -> (f64, f64, f64) {
    let ext = ExternalForces {
        timestep_factor: if fixed_dt.is_some() { 1.0 } else { 0.01 },
        ..ExternalForces::default()
    };
    let mut sim = test_particle(x, v, ext);
    if let Some(dt) = fixed_dt {
        sim.timestep.dt_max = dt;
    }
    sim.initialise();
    let a0 = runge_lenz(x, v);
    sim.run_until(orbits * period, |_, _| {});
    let (de, dl) = crate::common::drifts(&sim);
    let p = &sim.particles;
    let a1 = runge_lenz(p.x[0], p.v[0]);
    let turn = if a0.length() > 1e-6 {
        a0.angle_between(a1)
    } else {
        0.0
    };
    eprintln!(
        "{} steps for {orbits} orbits: energy {de:.2e}, angular momentum {dl:.2e}, \
         pericentre turned {turn:.2e} rad",
        sim.steps
    );
    (de, dl, turn)
}

#[test]
fn circular_and_eccentric_orbits_keep_energy_and_angular_momentum_over_100_orbits() {
    let two_pi = 2.0 * std::f64::consts::PI;
    // Circular at r = 1 (GM = 1): period 2π.
    let (de, dl, _) = kepler(DVec3::X, DVec3::Y, two_pi, 100.0, None);
    assert!(de < 1e-6 && dl < 1e-12, "circular: {de:e} {dl:e}");
    // e = 0.5, semi-major axis 1, starting at pericentre r = 0.5 with v = √((1 + e)/(1 − e)).
    // A step chosen from the particle's own state each time breaks the leapfrog's time symmetry
    // on an eccentric orbit (energy drifts by 5e-5 over 100 orbits at C = 0.01); with a fixed
    // step it is symplectic, and the energy error stays bounded.
    let x = DVec3::new(0.5, 0.0, 0.0);
    let v = DVec3::new(0.0, 3f64.sqrt(), 0.0);
    let (de, dl, turn) = kepler(x, v, two_pi, 100.0, Some(5e-4));
    assert!(de < 1e-6 && dl < 1e-12, "eccentric: {de:e} {dl:e}");
    // No spurious apsidal precession (a mis-integrated orbit turns by ~(Ω dt)² per orbit).
    assert!(turn < 1e-3, "the pericentre turned by {turn} rad");
}

#[test]
fn a_tilted_orbit_precesses_at_the_lense_thirring_rate() {
    // R = 100 around a maximally spinning mass, S = ẑ (G = c = M = 1), tilted by 30°: the node
    // turns at 2|S|/R³ = 2e-6 rad per unit time about the spin. (Closer in, the spin term's
    // radial part — 2.7% of gravity at R = 10 with S = 0.5 — makes the orbit eccentric and
    // wider on average, and the node slower: by 6% there.) The node also nods within each orbit
    // (the torque depends on the orbital phase), so the rate is the least-squares slope of the
    // node's longitude over ten orbits, and the tilt is compared orbit-averaged.
    let r = 100.0;
    let s = 1.0;
    let tilt = 30f64.to_radians();
    let x = DVec3::new(r, 0.0, 0.0);
    let v = DVec3::new(0.0, tilt.cos(), tilt.sin()) * r.powf(-0.5);
    let ext = ExternalForces {
        spin: Some(DVec3::new(0.0, 0.0, s)),
        timestep_factor: 0.01,
        ..ExternalForces::default()
    };
    let mut sim = test_particle(x, v, ext);
    let period = 2.0 * std::f64::consts::PI * r.powf(1.5);
    let angles = |sim: &Simulation<DVec3>| {
        let l = sim.particles.x[0].cross(sim.particles.v[0]);
        (l.y.atan2(l.x), l.angle_between(DVec3::Z))
    };
    sim.initialise();
    let (e0, l0) = (
        sim.diagnostics().total_energy,
        sim.diagnostics().angular_momentum,
    );
    let mut samples: Vec<(f64, f64, f64)> = Vec::new();
    let mut last = angles(&sim).0;
    let mut unwrapped = last;
    samples.push((0.0, unwrapped, angles(&sim).1));
    while sim.time < 10.0 * period {
        sim.step(10.0 * period);
        let (node, inc) = angles(&sim);
        let mut d = node - last;
        d -= (d / (2.0 * std::f64::consts::PI)).round() * 2.0 * std::f64::consts::PI;
        unwrapped += d;
        last = node;
        samples.push((sim.time, unwrapped, inc));
    }
    let n = samples.len() as f64;
    let (mt, mp) = (
        samples.iter().map(|s| s.0).sum::<f64>() / n,
        samples.iter().map(|s| s.1).sum::<f64>() / n,
    );
    let rate = samples.iter().map(|s| (s.0 - mt) * (s.1 - mp)).sum::<f64>()
        / samples.iter().map(|s| (s.0 - mt).powi(2)).sum::<f64>();
    let want = 2.0 * s / (r * r * r);
    let mean_tilt = |from: f64, to: f64| {
        let sel: Vec<f64> = samples
            .iter()
            .filter(|s| s.0 >= from && s.0 < to)
            .map(|s| s.2)
            .collect();
        sel.iter().sum::<f64>() / sel.len() as f64
    };
    let (tilt_first, tilt_last) = (
        mean_tilt(0.0, period),
        mean_tilt(9.0 * period, 10.0 * period),
    );
    let d = sim.diagnostics();
    // The spin term does no work, and keeps |L| (to the nodding) and the mean tilt.
    let de = ((d.total_energy - e0) / e0).abs();
    let dl = (d.angular_momentum.length() - l0.length()).abs() / l0.length();
    eprintln!(
        "Lense–Thirring: node rate {rate:.5e} against {want:.5e} ({:+.2}%), energy {de:.1e}, |L| \
         {dl:.1e}, mean tilt {:.4}° then {:.4}° ({} steps)",
        100.0 * (rate / want - 1.0),
        tilt_first.to_degrees(),
        tilt_last.to_degrees(),
        sim.steps
    );
    assert!((rate / want - 1.0).abs() < 0.02, "{rate} against {want}");
    assert!(de < 1e-6, "energy {de:e}");
    assert!(
        (tilt_last - tilt_first).abs() < 1e-3,
        "tilt {tilt_first} → {tilt_last}"
    );
    // And without the spin the node stays put.
    let mut still = test_particle(x, v, ExternalForces::default());
    still.initialise();
    let phi0 = angles(&still).0;
    still.run_until(period, |_, _| {});
    assert!((angles(&still).0 - phi0).abs() < 1e-10);
}

#[test]
fn with_individual_timesteps_orbits_keep_their_energy_and_precess_at_the_lense_thirring_rate() {
    use phasma::integrate::{TimestepOptions, Timestepping};
    let individual = TimestepOptions {
        timestepping: Timestepping::Individual,
        ..TimestepOptions::default()
    };
    // Circular at r = 1, 100 orbits: the particle's step is its own C √(r/|a|).
    let ext = ExternalForces {
        timestep_factor: 0.01,
        ..ExternalForces::default()
    };
    let mut sim = test_particle(DVec3::X, DVec3::Y, ext);
    sim.set_timestep(individual).unwrap();
    sim.run_until(200.0 * std::f64::consts::PI, |_, _| {});
    let (first, last) = (sim.history[0].clone(), sim.history.last().unwrap().clone());
    let de = ((last.total_energy - first.total_energy) / first.total_energy).abs();
    let r = sim.particles.x[0].length();
    eprintln!(
        "individual, circular: {} blocks, energy {de:.2e}, r − 1 = {:.1e}",
        sim.steps,
        r - 1.0
    );
    assert!(de < 1e-6 && (r - 1.0).abs() < 1e-4, "{de:e} {r}");
    // Lense–Thirring at R = 100, S = 1, tilted by 30°: the node turns at 2S/R³ (within 2%,
    // measured over 20 orbits against the analytic turn; closer in the spin term's radial part
    // slows the node, see above).
    let r = 100.0;
    let tilt = 30f64.to_radians();
    let ext = ExternalForces {
        spin: Some(DVec3::Z),
        timestep_factor: 0.01,
        ..ExternalForces::default()
    };
    let x = DVec3::new(r, 0.0, 0.0);
    let v = DVec3::new(0.0, tilt.cos(), tilt.sin()) * r.powf(-0.5);
    let mut sim = test_particle(x, v, ext);
    sim.set_timestep(individual).unwrap();
    let period = 2.0 * std::f64::consts::PI * r.powf(1.5);
    // Sampled once per orbit, at the same phase: the nodding within an orbit cancels.
    let node = |s: &Simulation<DVec3>| {
        let l = s.particles.x[0].cross(s.particles.v[0]);
        l.y.atan2(l.x)
    };
    let start = node(&sim);
    sim.run_until(20.0 * period, |_, _| {});
    let turned = node(&sim) - start;
    let want = 2.0 / (r * r * r) * 20.0 * period;
    eprintln!(
        "individual, Lense–Thirring at R = {r}: node turned {turned:.5} rad, 2S/R³ t = {want:.5}"
    );
    assert!(
        (turned / want - 1.0).abs() < 0.02,
        "{turned} against {want}"
    );
}
