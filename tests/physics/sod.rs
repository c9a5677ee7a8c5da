//! The Sod shock tube against the exact Riemann solution, in 1D and in PHANTOM's 3D set-up; and
//! the failure the shock switch exists to prevent.

use phasma::dim::Vector;
use phasma::hydro::{DivvRate, ShockCapturing};
use phasma::integrate::Simulation;
use phasma::scenes::sod::{Sod, SodErrors, l1_errors};

fn run<V: Vector>(sod: &Sod, mut sim: Simulation<V>) -> (Simulation<V>, SodErrors) {
    sim.run_until(sod.t_end, |_, _| {});
    let e = l1_errors(&sim, &sod.exact());
    (sim, e)
}

fn sod_1d(nx_left: usize) -> (Simulation<phasma::dim::V1>, SodErrors) {
    let sod = Sod {
        nx_left,
        ..Sod::default()
    };
    run(&sod, sod.build_1d().unwrap())
}

/// 256 particles in x < 0: L1(ρ) ≤ 0.005; v and u bounded too; all three fall at 512 at close to
/// first order (the shock and contact are captured over a fixed number of h, so first order is
/// what SPH gives; measured ρ: 4.7e-3 → 2.5e-3, order 0.9).
#[test]
fn sod_1d_converges_to_the_exact_solution() {
    let (_, e256) = sod_1d(256);
    let (_, e512) = sod_1d(512);
    println!("1D Sod L1 at 256: {e256:?}\n1D Sod L1 at 512: {e512:?}");
    assert!(e256.rho <= 5e-3, "L1(ρ) at 256 = {}", e256.rho);
    assert!(e256.v <= 1.1e-2, "L1(v) at 256 = {}", e256.v);
    assert!(e256.u <= 8e-3, "L1(u) at 256 = {}", e256.u);
    for (name, a, b) in [
        ("ρ", e256.rho, e512.rho),
        ("v", e256.v, e512.v),
        ("u", e256.u, e512.u),
    ] {
        let order = (a / b).log2();
        println!("convergence order of L1({name}): {order:.2}");
        assert!(
            order > 0.7,
            "L1({name}) {a} → {b}: order {order:.2}, expected about 1"
        );
    }
}

/// PHANTOM's 3D tube: close-packed lattice, 24 × 24 rows and layers across, periodic in y and z,
/// fixed boundary particles at the ends, M6 quintic with hfact 1.0. PHANTOM reaches L1(ρ) of
/// 1.6e-2 with 32 particles across the left half and 7.5e-3 with 64 (its dump of this set-up at
/// nx = 32 in ../shared gives 1.561e-2). Measured here: 1.560e-2 and 7.467e-3 (with the switch's
/// compressive shear limiter, as PHANTOM's code has it; the symmetric |∇·v|² form gave 1.578e-2
/// and 7.506e-3).
#[test]
fn sod_3d_matches_phantom_accuracy() {
    for (nx, limit) in [(32, 1.6e-2), (64, 7.5e-3)] {
        let sod = Sod::phantom_3d(nx);
        let sim = sod.build_3d().unwrap();
        if nx == 32 {
            // The same particle count and mass as PHANTOM's dump of this set-up (../shared).
            assert_eq!(sim.particles.len(), 20736);
            let gas = (0..sim.particles.len())
                .filter(|&i| sim.particles.is_gas(i))
                .count();
            assert_eq!(gas, 16416);
            let mass: f64 = sim.particles.m.iter().sum();
            assert!(
                (mass - 0.055933251246201514).abs() < 1e-12,
                "total mass {mass}"
            );
        }
        let (_, e) = run(&sod, sim);
        println!("3D Sod nx = {nx}: {e:?}");
        assert!(e.rho <= limit, "nx = {nx}: L1(ρ) = {} > {limit}", e.rho);
    }
}

/// With the switch's d(∇·v)/dt taken from the accelerations (Cullen & Dehnen's own form, and
/// PHANTOM's) the 64-across tube also reaches PHANTOM's 7.5e-3 (measured 7.464e-3).
#[test]
fn sod_3d_with_the_acceleration_rate_reaches_phantom_at_64() {
    let sod = Sod {
        shock: ShockCapturing {
            divv_rate: DivvRate::FromAcceleration,
            ..ShockCapturing::default()
        },
        ..Sod::phantom_3d(64)
    };
    let sim = sod.build_3d().unwrap();
    assert!(sim.particles.divv_rate.is_some() && sim.particles.divv_prev.is_none());
    let (_, e) = run(&sod, sim);
    println!("3D Sod nx = 64, d(∇·v)/dt from ∇·a: {e:?}");
    assert!(e.rho <= 7.5e-3, "L1(ρ) = {}", e.rho);
}

/// Mean |v − v*| / v* over the post-shock plateau (between the contact and the shock, a few
/// smoothing lengths from each): where an unviscous shock rings.
fn plateau_velocity_noise(sim: &Simulation<phasma::dim::V1>, sod: &Sod) -> f64 {
    let exact = sod.exact();
    let t = sim.time;
    let (xc, xs) = (
        exact.contact_position(t).unwrap(),
        exact.shock_position(t).unwrap(),
    );
    let v_star = exact.v_star();
    let p = &sim.particles;
    let (mut sum, mut n) = (0.0, 0);
    for i in 0..p.len() {
        let x = p.x[i].0;
        if p.is_gas(i) && x > xc + 0.03 && x < xs - 0.03 {
            sum += (p.v[i].0 - v_star).abs() / v_star;
            n += 1;
        }
    }
    assert!(n > 5, "plateau has {n} particles");
    sum / n as f64
}

/// With α fixed at zero the shock rings: the post-shock velocity is noisy by an order of
/// magnitude more than with the switch (measured: 3.1e-2 against 2.7e-3). With the switch, α is
/// raised at the shock (above 0.5), stays below 0.05 in gas the shock never crossed, and decays
/// behind it on the time h/(0.1 c).
#[test]
fn no_viscosity_rings_and_the_switch_stays_off_away_from_the_shock() {
    let sod = Sod::default();
    let (with_switch, _) = run(&sod, sod.build_1d().unwrap());
    let inviscid = Sod {
        shock: ShockCapturing {
            alpha_max: 0.0,
            switch: false,
            ..ShockCapturing::default()
        },
        ..Sod::default()
    };
    let (without, _) = run(&inviscid, inviscid.build_1d().unwrap());
    let noise_switch = plateau_velocity_noise(&with_switch, &sod);
    let noise_inviscid = plateau_velocity_noise(&without, &sod);
    println!("post-shock velocity noise: switch {noise_switch:.2e}, α = 0 {noise_inviscid:.2e}");
    assert!(noise_switch < 5e-3, "switch: plateau noise {noise_switch}");
    assert!(
        noise_inviscid > 5.0 * noise_switch,
        "α = 0 should ring: noise {noise_inviscid} vs {noise_switch} with the switch"
    );

    let p = &with_switch.particles;
    let alpha = p.alpha.as_ref().unwrap();
    let xs = sod.exact().shock_position(sod.t_end).unwrap();
    let xc = sod.exact().contact_position(sod.t_end).unwrap();
    let mut max_near = 0.0f64;
    for (i, &alpha_i) in alpha.iter().enumerate() {
        if !p.is_gas(i) {
            continue;
        }
        let x = p.x[i].0;
        let d = (x - xs).abs();
        if d > 0.1 && x < xc {
            // Gas the shock never crossed (the rarefaction, the left state, the contact).
            assert!(
                alpha_i < 0.05,
                "α = {} at x = {x}, away from the shock",
                alpha_i
            );
        } else if d > 0.1 {
            // Shocked gas: α decays on τ = h/(0.1 c) ≈ 0.06 here, and the gas 0.1 behind the
            // shock was shocked about 2τ ago, so α ≲ e^-2 ≈ 0.14 there.
            assert!(
                alpha_i < 0.2,
                "α = {} at x = {x}, 0.1 or more behind the shock",
                alpha_i
            );
        } else if d < 0.02 {
            max_near = max_near.max(alpha_i);
        }
        if p.x[i].0 > xs + 0.05 {
            assert_eq!(
                alpha_i, 0.0,
                "undisturbed gas ahead of the shock has α = {}",
                alpha_i
            );
        }
    }
    assert!(max_near > 0.5, "α at the shock only reaches {max_near}");
}
