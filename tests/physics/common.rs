//! Helpers shared by the physics tests.

/// Runs `f` on a rayon pool of `threads` threads.
pub fn with_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
        .install(f)
}

/// Simpson's rule on [a, b] with n (even) intervals.
pub fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    assert!(n.is_multiple_of(2));
    let h = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        s += w * f(a + i as f64 * h);
    }
    s * h / 3.0
}

/// One particle of negligible mass (alone, so no hydro force acts on it) at `x` moving at `v`,
/// in an open 3D domain with a cold isothermal gas: a test particle for the external forces and
/// sinks to act on.
pub fn test_particle(x: glam::DVec3, v: glam::DVec3) -> phasma::integrate::Simulation<glam::DVec3> {
    let mut p = phasma::particles::Particles::new(vec![x], vec![1e-12], vec![0.01]);
    p.v = vec![v];
    phasma::integrate::Simulation::new(
        p,
        phasma::boundary::Domain::open(),
        phasma::hydro::HydroOptions::new(phasma_render::Kernel::CubicM4),
        phasma::eos::Eos::Isothermal { cs: 1e-6 },
    )
    .unwrap()
}

/// The largest relative changes of total energy and angular momentum over a run's history.
pub fn drifts(sim: &phasma::integrate::Simulation<glam::DVec3>) -> (f64, f64) {
    let first = sim.history[0].clone();
    let (mut de, mut dl) = (0.0f64, 0.0f64);
    for d in &sim.history {
        de = de.max(((d.total_energy - first.total_energy) / first.total_energy).abs());
        dl = dl.max(
            (d.angular_momentum - first.angular_momentum).length()
                / first.angular_momentum.length(),
        );
    }
    (de, dl)
}
