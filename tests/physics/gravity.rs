//! Self-gravity against independent truths: the cubic spline's softened force and potential in
//! closed form (Price & Monaghan 2007), direct O(N²) summation of the same softened equations
//! (with the grad-h term's ζ summed by brute force), and the conservation of energy and momentum.

use glam::DVec3;
use phasma::boundary::Domain;
use phasma::eos::Eos;
use phasma::gravity::softening::Softening;
use phasma::gravity::{FarField, GravityOptions, GravityRun};
use phasma::hydro::HydroOptions;
use phasma::integrate::Simulation;
use phasma::particles::Particles;
use phasma_render::{CubicM4, Kernel, QuinticM6, WendlandC4};

/// The cubic spline's mass fraction m(q) and potential shape ψ(q) = −h φ (closed form).
fn cubic_exact(q: f64) -> (f64, f64) {
    let (q2, q3) = (q * q, q * q * q);
    let (q4, q5, q6) = (q2 * q2, q2 * q3, q3 * q3);
    if q < 1.0 {
        (
            4.0 / 3.0 * q3 - 1.2 * q5 + 0.5 * q6,
            -(2.0 / 3.0 * q2 - 0.3 * q4 + 0.1 * q5 - 1.4),
        )
    } else if q < 2.0 {
        (
            -1.0 / 15.0 + 8.0 / 3.0 * q3 - 3.0 * q4 + 1.2 * q5 - q6 / 6.0,
            -(4.0 / 3.0 * q2 - q3 + 0.3 * q4 - q5 / 30.0 - 1.6 + 1.0 / (15.0 * q)),
        )
    } else {
        (1.0, 1.0 / q)
    }
}

#[test]
fn the_softened_kernel_matches_the_cubic_splines_closed_form_and_every_kernel_is_newtonian_at_its_edge()
 {
    let table = Softening::of::<CubicM4>();
    for k in 0..=2400 {
        let q = k as f64 * 1e-3 + 1e-7;
        let (m, psi) = table.mass_and_potential(q);
        let (m_exact, psi_exact) = cubic_exact(q);
        assert!((m - m_exact).abs() < 1e-10, "q = {q}: m {m} vs {m_exact}");
        assert!(
            (psi - psi_exact).abs() < 1e-10,
            "q = {q}: ψ {psi} vs {psi_exact}"
        );
    }
    for (name, t) in [
        ("cubic", Softening::of::<CubicM4>()),
        ("quintic", Softening::of::<QuinticM6>()),
        ("wendland-c4", Softening::of::<WendlandC4>()),
    ] {
        let r = t.radius();
        let (m, psi) = t.mass_and_potential(r * (1.0 - 1e-12));
        assert!((m - 1.0).abs() < 1e-11, "{name}: m(R) = {m}");
        assert!(
            (psi * r - 1.0).abs() < 1e-11,
            "{name}: R ψ(R) = {}",
            psi * r
        );
        // ψ' = −m/q² everywhere inside (a finite difference of the table).
        for k in 1..40 {
            let q = r * k as f64 / 40.0;
            let d = 1e-5;
            let slope = (t.mass_and_potential(q + d).1 - t.mass_and_potential(q - d).1) / (2.0 * d);
            let m = t.mass_and_potential(q).0;
            assert!((slope + m / (q * q)).abs() < 1e-7, "{name}: q = {q}");
        }
    }
}

use phasma::bench::gravity::{cube, plummer};

/// Cold gas at `x` (total mass 1) with self-gravity, evaluated once.
fn gravitating(x: Vec<DVec3>, options: GravityOptions) -> Simulation<DVec3> {
    let n = x.len();
    let p = Particles::new(x, vec![1.0 / n as f64; n], vec![0.1; n]);
    let mut sim = Simulation::new(
        p,
        Domain::open(),
        HydroOptions::new(Kernel::CubicM4),
        Eos::Isothermal { cs: 1e-3 },
    )
    .unwrap();
    sim.add_physics(Box::new(GravityRun::new(options))).unwrap();
    sim.initialise();
    sim
}

/// The softened acceleration and potential of every particle by direct summation, with the
/// cubic spline in closed form and ζ summed over all pairs (G = 1).
fn direct(p: &Particles<DVec3>) -> (Vec<DVec3>, Vec<f64>) {
    let n = p.len();
    let kernel_gradient = |r: f64, h: f64| {
        let q = r / h;
        let df = if q < 1.0 {
            -3.0 * q + 2.25 * q * q
        } else if q < 2.0 {
            -0.75 * (2.0 - q) * (2.0 - q)
        } else {
            0.0
        };
        df / (std::f64::consts::PI * h.powi(4))
    };
    // ζ/Ω with ζ = −(1/(3ρh)) Σ m (ψ − m(q)/q).
    let zeta: Vec<f64> = (0..n)
        .map(|a| {
            let mut sum = 0.0;
            for b in 0..n {
                let q = (p.x[a] - p.x[b]).length() / p.h[a];
                if q < 2.0 {
                    let (m, psi) = cubic_exact(q);
                    sum += p.m[b] * if q > 0.0 { psi - m / q } else { psi };
                }
            }
            -sum / (3.0 * p.rho[a] * p.h[a]) / p.omega[a]
        })
        .collect();
    let mut acc = vec![DVec3::ZERO; n];
    let mut phi = vec![0.0; n];
    for a in 0..n {
        for b in 0..n {
            let d = p.x[a] - p.x[b];
            let r = d.length();
            let (ha, hb) = (p.h[a], p.h[b]);
            let (ma, pa) = cubic_exact(r / ha);
            let (mb, pb) = cubic_exact(r / hb);
            phi[a] -= 0.5 * p.m[b] * (pa / ha + pb / hb);
            if r > 0.0 {
                let radial = 0.5 * (ma + mb) / (r * r)
                    + 0.5 * (zeta[a] * kernel_gradient(r, ha) + zeta[b] * kernel_gradient(r, hb));
                acc[a] -= d * (p.m[b] * radial / r);
            }
        }
    }
    (acc, phi)
}

/// RMS and largest relative error of the tree's acceleration, and the RMS relative error of its
/// potential, against direct summation.
fn tree_errors(sim: &Simulation<DVec3>) -> (f64, f64, f64) {
    let p = &sim.particles;
    let id = p.arrays.find("GravitationalAcceleration").unwrap();
    let phi_id = p.arrays.find("Potential").unwrap();
    let (want, want_phi) = direct(p);
    let n = p.len();
    let (mut sum, mut worst, mut sum_phi) = (0.0, 0.0_f64, 0.0);
    for i in 0..n {
        let g = p.arrays.row(id, i);
        let e = (DVec3::new(g[0], g[1], g[2]) - want[i]).length() / want[i].length();
        sum += e * e;
        worst = worst.max(e);
        let ep = (p.arrays.get(phi_id)[i] - want_phi[i]) / want_phi[i];
        sum_phi += ep * ep;
    }
    ((sum / n as f64).sqrt(), worst, (sum_phi / n as f64).sqrt())
}

#[test]
fn the_tree_matches_direct_summation_on_a_plummer_sphere_and_a_uniform_cube() {
    for (shape, x) in [("plummer", plummer(3000, 7)), ("cube", cube(3000, 11))] {
        // Every node opened: the near field alone, which must be the direct sum exactly.
        let all_near = GravityOptions {
            opening_angle: 1e-6,
            ..GravityOptions::default()
        };
        let (rms, worst, rms_phi) = tree_errors(&gravitating(x.clone(), all_near));
        assert!(
            worst < 1e-9 && rms_phi < 1e-9,
            "{shape}: near field {worst:e}, {rms_phi:e}"
        );
        for (theta, far_field, want) in [
            (0.5, FarField::NodeNode, 1e-3),
            (0.3, FarField::NodeNode, 3e-4),
            (0.5, FarField::Expansion, 1e-3),
            (0.5, FarField::PerParticle, 1e-3),
            (0.3, FarField::Expansion, 3e-4),
        ] {
            let options = GravityOptions {
                opening_angle: theta,
                far_field,
                ..GravityOptions::default()
            };
            let (rms, worst, rms_phi) = tree_errors(&gravitating(x.clone(), options));
            eprintln!(
                "{shape} θ = {theta} {far_field:?}: force RMS {rms:.2e}, max {worst:.2e}; \
                 potential RMS {rms_phi:.2e}"
            );
            assert!(rms < want, "{shape} θ = {theta} {far_field:?}: RMS {rms:e}");
            assert!(
                rms_phi < want,
                "{shape} θ = {theta}: potential RMS {rms_phi:e}"
            );
        }
        let _ = rms;
    }
}

/// The node–node walk's forces are antisymmetric pair by pair and node by node: Σ m a vanishes
/// to rounding (the leaf walk's multipoles are one-sided and leave ~1e-5). And its sums are the
/// same bits on one thread and on several.
#[test]
fn the_node_node_walk_conserves_momentum_to_rounding_on_any_number_of_threads() {
    for (shape, x) in [("plummer", plummer(6000, 5)), ("cube", cube(6000, 9))] {
        let total = |sim: &Simulation<DVec3>| {
            let p = &sim.particles;
            let id = p.arrays.find("GravitationalAcceleration").unwrap();
            let (mut sum, mut scale) = (DVec3::ZERO, 0.0);
            for i in 0..p.len() {
                let g = p.arrays.row(id, i);
                let a = DVec3::new(g[0], g[1], g[2]) * p.m[i];
                sum += a;
                scale += a.length();
            }
            sum.length() / scale
        };
        let run = |far_field, threads| {
            let options = GravityOptions {
                far_field,
                ..GravityOptions::default()
            };
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| gravitating(x.clone(), options))
        };
        let (one, two) = (run(FarField::NodeNode, 1), run(FarField::NodeNode, 3));
        let leafwise = total(&run(FarField::Expansion, 2));
        let dual = total(&one);
        eprintln!("{shape}: |Σ m a| / Σ m |a| = {dual:.2e} node-node, {leafwise:.2e} leaf walk");
        assert!(dual < 1e-13, "{shape}: {dual:e}");
        assert!(
            leafwise > 100.0 * dual,
            "{shape}: the leaf walk's {leafwise:e}"
        );
        let id = one
            .particles
            .arrays
            .find("GravitationalAcceleration")
            .unwrap();
        assert_eq!(
            one.particles.arrays.get(id),
            two.particles.arrays.get(id),
            "{shape}: 1 and 3 threads"
        );
    }
}

#[test]
fn gravity_refuses_periodic_boxes_other_dimensions_and_bad_options_naming_them() {
    let bad = |options: GravityOptions| {
        let p = Particles::new(cube(64, 3), vec![1.0 / 64.0; 64], vec![0.3; 64]);
        let mut sim = Simulation::new(
            p,
            Domain::open(),
            HydroOptions::new(Kernel::CubicM4),
            Eos::Isothermal { cs: 1.0 },
        )
        .unwrap();
        sim.add_physics(Box::new(GravityRun::new(options)))
            .unwrap_err()
    };
    let err = bad(GravityOptions {
        g: -1.0,
        ..GravityOptions::default()
    });
    assert!(err.contains("gravity.G must be > 0, got -1"), "{err}");
    let err = bad(GravityOptions {
        opening_angle: 1.5,
        ..GravityOptions::default()
    });
    assert!(
        err.contains("gravity.opening_angle must be in (0, 1]"),
        "{err}"
    );
    let p = Particles::new(cube(64, 3), vec![1.0 / 64.0; 64], vec![0.1; 64]);
    let mut sim = Simulation::new(
        p,
        Domain::periodic(DVec3::splat(-1.0), DVec3::splat(1.0)),
        HydroOptions::new(Kernel::CubicM4),
        Eos::Isothermal { cs: 1.0 },
    )
    .unwrap();
    let err = sim
        .add_physics(Box::new(GravityRun::new(GravityOptions::default())))
        .unwrap_err();
    assert!(
        err.contains("needs an open domain: the scene's box is periodic along x"),
        "{err}"
    );
    let x: Vec<glam::DVec2> = (0..16).map(|i| glam::DVec2::new(i as f64, 0.0)).collect();
    let mut flat = Simulation::new(
        Particles::new(x, vec![1.0; 16], vec![1.0; 16]),
        Domain::open(),
        HydroOptions::new(Kernel::CubicM4),
        Eos::Isothermal { cs: 1.0 },
    )
    .unwrap();
    let err = flat
        .add_physics(Box::new(GravityRun::new(GravityOptions::default())))
        .unwrap_err();
    assert!(err.contains("needs 3D; the scene is 2D"), "{err}");
}

/// A cold uniform sphere (radius 1, mass 1) that starts to collapse: the energy the softened
/// equations conserve, kinetic + thermal + ½ Σ m Φ, stays fixed as the potential deepens, to
/// the leapfrog's second order in dt; the momentum stays zero to the tree's error.
#[test]
fn a_collapsing_cold_sphere_conserves_energy_and_momentum() {
    let x: Vec<DVec3> = phasma::lattice::close_packed(DVec3::splat(-1.0), [24, 24, 24], 1.0 / 12.0)
        .into_iter()
        .filter(|x| x.length() < 1.0)
        .collect();
    let n = x.len();
    let collapse = |dt_max: f64| {
        let mut p = Particles::new(x.clone(), vec![1.0 / n as f64; n], vec![0.1; n]);
        // Adiabatic and cold (thermal energy 0.5% of the potential's): the work of the pressure
        // stays in the gas, so the total energy is conserved.
        p.u = Some(vec![0.005; n]);
        let mut sim = Simulation::new(
            p,
            Domain::open(),
            HydroOptions::new(Kernel::CubicM4),
            Eos::Adiabatic { gamma: 5.0 / 3.0 },
        )
        .unwrap();
        sim.timestep.dt_max = dt_max;
        sim.add_physics(Box::new(GravityRun::new(GravityOptions::default())))
            .unwrap();
        // Free fall takes t_ff = (π/2) √(R³/2GM) = 1.11: to half of it.
        sim.run_until(0.55, |_, _| {});
        sim
    };
    let (coarse, fine) = (collapse(0.04), collapse(0.01));
    let drift = |sim: &Simulation<DVec3>| {
        let (first, last) = (&sim.history[0], sim.history.last().unwrap());
        (last.total_energy - first.total_energy).abs() / first.potential.abs()
    };
    let (first, last) = (&fine.history[0], fine.history.last().unwrap());
    // A uniform sphere's energy is −(3/5) G M²/R, with R from the particles' ⟨r²⟩ = (3/5) R²
    // (the lattice's edge sits half a spacing inside the cut); at t = t_ff/2 free fall has
    // taken R to 0.82 of it, so |E_pot| has grown by a fifth.
    let r2: f64 = x.iter().map(|x| x.length_squared()).sum::<f64>() / n as f64;
    let uniform = -0.6 / (5.0 / 3.0 * r2).sqrt();
    assert!(
        (first.potential / uniform - 1.0).abs() < 0.02,
        "E_pot(0) = {} against {uniform}",
        first.potential
    );
    assert!(last.potential < 1.15 * first.potential, "no collapse");
    let (dc, df) = (drift(&coarse), drift(&fine));
    let momentum = last.momentum.length() / last.momentum_scale;
    eprintln!(
        "{n} particles: |ΔE|/|E_pot| = {dc:.2e} ({} steps), {df:.2e} ({} steps); \
         |P|/Σm|v| = {momentum:.2e}",
        coarse.steps, fine.steps
    );
    // The leapfrog's error falls as dt² (2.5e-4 → 1.5e-5 for a step 4 times shorter) down to
    // the floor the tree's force error sets.
    assert!(df < 1e-4, "energy drift {df:e}");
    assert!(df < dc / 4.0, "not converging with dt: {dc:e} → {df:e}");
    assert!(momentum < 1e-4, "momentum {momentum:e}");
}

/// The `freefall` scene against its exact solution: the shells holding 10%, 50% and 90% of the
/// mass at 0.9 t_ff, at two resolutions (the outermost shell, whose particles' kernels reach
/// past the surface, converges last).
#[test]
fn the_freefall_collapse_follows_the_exact_shells_and_converges_at_the_edge() {
    use phasma::scenes::Scene;
    let run = |n: usize| {
        let scene = phasma::scenes::freefall::Freefall {
            n,
            ..Default::default()
        };
        let mut sim = scene.build_3d().unwrap();
        sim.run_until(scene.t_end, |_, _| {});
        let any = phasma::scenes::AnySimulation::Three(sim);
        let errors = scene.errors(&any);
        let get = |name: &str| errors.iter().find(|e| e.0 == name).unwrap().1;
        let t = get("t_over_t_ff");
        assert!((t - 0.9).abs() < 1e-9, "t/t_ff = {t}");
        [10, 50, 90].map(|pct| get(&format!("shell_radius_{pct}pct_relative_error")))
    };
    let (coarse, fine) = (run(14), run(24));
    eprintln!("freefall shells at 0.9 t_ff: n = 14 {coarse:?}, n = 24 {fine:?}");
    for e in &fine[..2] {
        assert!(e.abs() < 0.01, "inner shells {fine:?}");
    }
    assert!(fine[2].abs() < 0.03, "outer shell {fine:?}");
    assert!(
        fine[2].abs() < 0.5 * coarse[2].abs(),
        "no convergence: {coarse:?} → {fine:?}"
    );
}

/// The `polytrope` scene, n = 1 and 3/2: after the damped relaxation the star holds the
/// Lane–Emden profile (sin ξ/ξ; the integrated one) for 10 dynamical times, and its centre of
/// mass stays put.
#[test]
fn a_relaxed_polytrope_keeps_its_lane_emden_profile_for_ten_dynamical_times() {
    let scene = phasma::scenes::polytrope::PolytropeScene {
        n: 14,
        ..Default::default()
    };
    let exact = scene.exact().unwrap();
    // The exact solution itself: n = 1 is sin ξ/ξ with ρ_c = πM/(4R³).
    let rho_c = std::f64::consts::PI / 4.0;
    assert!(
        (exact.rho_c / rho_c - 1.0).abs() < 1e-6,
        "ρ_c = {}",
        exact.rho_c
    );
    for r in [0.1, 0.5, 0.9] {
        let xi = std::f64::consts::PI * r;
        let want = rho_c * xi.sin() / xi;
        assert!((exact.density(r) / want - 1.0).abs() < 1e-6, "ρ({r})");
    }
    polytrope_keeps_its_profile(&scene);
    // n = 3/2, from the numerically integrated Lane–Emden equation: its central condensation
    // ρ_c/ρ̄ = 5.99071 (Chandrasekhar 1939, table 4).
    let scene = phasma::scenes::polytrope::PolytropeScene {
        index: 1.5,
        gamma: 5.0 / 3.0,
        ..scene
    };
    let exact = scene.exact().unwrap();
    let mean = 1.0 / (4.0 / 3.0 * std::f64::consts::PI);
    assert!(
        (exact.rho_c / mean / 5.99071 - 1.0).abs() < 1e-4,
        "ρ_c = {}",
        exact.rho_c
    );
    polytrope_keeps_its_profile(&scene);
}

/// The relaxed star's profile against Lane–Emden at t = 0 and after 10 dynamical times, and its
/// centre of mass.
fn polytrope_keeps_its_profile(scene: &phasma::scenes::polytrope::PolytropeScene) {
    use phasma::scenes::Scene;
    let exact = scene.exact().unwrap();
    let mut sim = scene.build_3d().unwrap();
    sim.initialise();
    let start = scene.profile_error(&sim.particles, &exact);
    sim.run_until(scene.t_end, |_, _| {});
    let any = phasma::scenes::AnySimulation::Three(sim);
    let errors = scene.errors(&any);
    let get = |name: &str| errors.iter().find(|e| e.0 == name).unwrap().1;
    let (end, offset) = (
        get("density_profile_error_over_rho_c"),
        get("centre_of_mass_offset_over_r"),
    );
    eprintln!(
        "polytrope n = {}: profile error {start:.3e} at t = 0, {end:.3e} at 10 t_dyn; centre of mass {offset:.2e} R",
        scene.index
    );
    assert!((get("t_over_t_dyn") - 10.0).abs() < 1e-9);
    assert!(start < 0.03 && end < 0.05, "profile error {start} → {end}");
    // Measured 9.2e-4 R (n = 1) and 1.03e-3 R (n = 3/2) at 14 across; 3e-4 R at 24 across.
    assert!(offset < 2e-3, "centre of mass moved {offset} R");
}

/// The N-body part alone (no pressure, no viscosity): a Plummer sphere in virial equilibrium
/// keeps its Lagrangian radii (a stationary solution) and its energy over several crossing
/// times, with global and with individual timesteps.
#[test]
fn a_collisionless_plummer_sphere_keeps_its_lagrangian_radii() {
    use phasma::integrate::Timestepping;
    // Measured: 4.6e-4 with global steps, 6.4e-3 with individual ones (bins of a factor 2
    // each: the outskirts' long steps see the core's pull change within a step).
    for (timestepping, allowed) in [
        (Timestepping::Global, 1e-3),
        (Timestepping::Individual, 1e-2),
    ] {
        let de = plummer_run(timestepping);
        assert!(
            de < allowed,
            "{timestepping:?}: energy changed by {de:.2e} of |W(0)|"
        );
    }
}

/// The largest change of the energy over |W(0)| of a 2000-particle Plummer sphere run to t = 20,
/// its Lagrangian radii and virial ratio checked on the way.
fn plummer_run(timestepping: phasma::integrate::Timestepping) -> f64 {
    use phasma::scenes::plummer::Plummer;
    let scene = Plummer {
        particles: 2000,
        ..Plummer::default()
    };
    let mut sim = scene.build_3d().unwrap();
    sim.set_timestep(phasma::integrate::TimestepOptions {
        timestepping,
        ..Default::default()
    })
    .unwrap();
    sim.initialise();
    let start = Plummer::lagrangian_radii(&sim.particles);
    let first = sim.diagnostics();
    // The sample's radii are the exact ones to within its noise (√N ≈ 45).
    for (f, r) in plummer_fractions().iter().zip(start) {
        let exact = scene.lagrangian_radius_exact(*f);
        assert!((r / exact - 1.0).abs() < 0.06, "{f}: {r} against {exact}");
    }
    assert!((2.0 * first.kinetic / first.potential.abs() - 1.0).abs() < 1e-3);
    let mut largest = 0.0f64;
    for t in [5.0, 10.0, 15.0, 20.0] {
        while sim.time < t {
            sim.step(t);
            let d = sim.diagnostics();
            largest = largest.max((d.total_energy - first.total_energy).abs());
        }
        let now = Plummer::lagrangian_radii(&sim.particles);
        let d = sim.diagnostics();
        let q = 2.0 * d.kinetic / d.potential.abs();
        println!(
            "t = {t}: Lagrangian radii {:?} (start {:?}), 2K/|W| = {q:.3}",
            now, start
        );
        // Sampling noise of a radius holding a fraction f of N particles:
        // σ = √(f(1 − f)/N) / (f dlnM/dlnr), dlnM/dlnr = 3/(1 + r²/a²); two samples differ by
        // √2 σ, and are allowed 3 of that.
        let n = sim.particles.len() as f64;
        for ((r, r0), f) in now.iter().zip(start).zip(plummer_fractions()) {
            let slope = 3.0 / (1.0 + r0 * r0);
            let sigma = (f * (1.0 - f) / n).sqrt() / (f * slope);
            let allowed = 3.0 * 2f64.sqrt() * sigma;
            assert!(
                (r / r0 - 1.0).abs() < allowed,
                "t = {t}: the {f} radius moved from {r0} to {r} (noise allows {allowed:.3})"
            );
        }
        assert!((q - 1.0).abs() < 0.05, "t = {t}: virial ratio {q}");
    }
    let de = largest / first.potential.abs();
    println!("{timestepping:?} steps: largest energy change {de:.2e} of |W(0)|");
    de
}

fn plummer_fractions() -> [f64; 3] {
    phasma::scenes::plummer::FRACTIONS
}
