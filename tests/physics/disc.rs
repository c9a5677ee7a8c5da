//! The disc set-up (`scenes::disc`): the requested surface density and vertical profile, orbits
//! in radial balance with gravity and pressure, a disc that keeps its profile over ten orbits,
//! and a planet above the thermal mass that opens a gap.

use glam::DVec3;
use phasma::integrate::Simulation;
use phasma::scenes::disc::{DiscScene, Planet};

/// Individual timesteps, as the disc scenes run by default.
fn individual() -> phasma::integrate::TimestepOptions {
    phasma::integrate::TimestepOptions {
        timestepping: phasma::integrate::Timestepping::Individual,
        ..Default::default()
    }
}

fn small(n: usize) -> DiscScene {
    DiscScene {
        n,
        ..DiscScene::default()
    }
}

#[test]
fn the_disc_setup_has_the_requested_profiles_and_is_in_radial_balance() {
    let d = small(20_000);
    let mut sim = d.build_3d().unwrap();
    // Σ in annuli against the profile asked for: the quiet placement puts each annulus's
    // share of mass to within a particle or two.
    let dev = d.sigma_deviation(&sim);
    assert!(dev < 0.01, "Σ deviates by {dev:.3e} on average");
    // Vertical: the mass-weighted rms of z/H is 1.
    let p = &sim.particles;
    let (mut sum, mut m) = (0.0, 0.0);
    for i in 0..p.len() {
        let x = p.x[i];
        let r = (x.x * x.x + x.y * x.y).sqrt();
        if r > 0.5 && r < 2.0 {
            let zh = x.z / d.scale_height(r);
            sum += p.m[i] * zh * zh;
            m += p.m[i];
        }
    }
    let rms = (sum / m).sqrt();
    assert!((rms - 1.0).abs() < 0.01, "rms z/H = {rms}");
    // Radial balance at the first evaluation: a_R against −v_φ²/R, relative to the star's pull,
    // over the bulk of the disc (the SPH pressure gradient of 20 000 particles is noisy at the
    // particle level; its mean in annuli is what the orbits feel).
    sim.initialise();
    let p = &sim.particles;
    let bins = 10;
    let mut num = vec![0.0; bins];
    let mut den = vec![0.0; bins];
    for i in 0..p.len() {
        let x = p.x[i];
        let r = (x.x * x.x + x.y * x.y).sqrt();
        if !(0.6..2.0).contains(&r) {
            continue;
        }
        let k = ((r - 0.6) / 1.4 * bins as f64) as usize;
        let rhat = DVec3::new(x.x / r, x.y / r, 0.0);
        let a_r = p.a[i].dot(rhat);
        let v = p.v[i];
        let vphi2 = (v.x * x.y - v.y * x.x).powi(2) / (r * r);
        num[k] += p.m[i] * (a_r + vphi2 / r);
        den[k] += p.m[i] * d.gm / (r * r);
    }
    let worst = (0..bins)
        .map(|k| (num[k] / den[k]).abs())
        .fold(0.0, f64::max);
    eprintln!("disc set-up: Σ {dev:.2e}, rms z/H {rms:.4}, radial imbalance {worst:.2e}");
    assert!(
        worst < 5e-3,
        "annulus-mean radial imbalance {worst:e} of GM/R²"
    );
}

#[test]
fn a_disc_keeps_its_surface_density_over_ten_orbits() {
    // From 0.5 to 3 (the inner orbits, which set the global step, 2.8 times longer than with
    // r_in = 0.25; with individual timesteps the deviation after ten orbits is 4.7e-2). The viscous time at R_0 is R²/ν = 1/(α_SS (H/R)²) = 8·10⁴: over ten orbits
    // (t = 63) viscosity changes Σ by ~1e-3, so what the measure sees is the method's noise and
    // any spurious spreading.
    let d = DiscScene {
        r_in: 0.5,
        r_out: 3.0,
        accretion_radius: 0.45,
        ..small(10_000)
    };
    let mut sim: Simulation<DVec3> = d.build_3d().unwrap();
    let mut after_one = f64::NAN;
    sim.run_until(10.0 * d.period(), |s, _| {
        if after_one.is_nan() && s.time >= d.period() {
            after_one = d.sigma_deviation(s);
        }
    });
    let dev = d.sigma_deviation(&sim);
    let accreted = sim.accreted().count;
    eprintln!(
        "disc of 10 000 over ten orbits at R_0: Σ deviates by {after_one:.3e} after one, \
         {dev:.3e} after ten; {accreted} accreted, {} steps",
        sim.steps
    );
    // Inside 2.5 R_in the tapered inner edge, a few particles across, drains towards the
    // accretion radius: the measure keeps to 2.5 R_in ... 0.8 R_out.
    assert!(dev < 0.05, "Σ deviates by {dev:.3e}");
    // Mass is gas plus accreted.
    let (first, last) = (sim.history[0].clone(), sim.history.last().unwrap().clone());
    let dm = (last.mass - first.mass).abs() / first.mass;
    assert!(dm < 1e-13, "mass changed by {dm:e}");
}

#[test]
fn a_tilted_disc_is_the_same_disc_in_its_own_plane() {
    let flat = small(5_000);
    let tilted = DiscScene {
        tilt: 60.0,
        ..small(5_000)
    };
    let mut a = flat.build_3d().unwrap();
    let mut b = tilted.build_3d().unwrap();
    a.initialise();
    b.initialise();
    // The sound speeds (a locally isothermal gas measures its distance from the star) and the
    // densities are those of the flat disc, particle for particle (ids match: same placement).
    let by_id = |s: &Simulation<DVec3>| {
        let mut v: Vec<(u32, f64, f64)> = (0..s.particles.len())
            .map(|i| (s.particles.id[i], s.particles.cs[i], s.particles.rho[i]))
            .collect();
        v.sort_by_key(|x| x.0);
        v
    };
    let (pa, pb) = (by_id(&a), by_id(&b));
    let worst = pa
        .iter()
        .zip(&pb)
        .map(|(x, y)| ((x.1 - y.1) / x.1).abs().max(((x.2 - y.2) / x.2).abs()))
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "tilted disc differs by {worst:e}");
    assert!(tilted.sigma_deviation(&b) < 0.02);
    // Its angular momentum points 60° from z.
    let l = b.diagnostics().angular_momentum;
    let angle = l.angle_between(DVec3::Z).to_degrees();
    assert!((angle - 60.0).abs() < 1e-2, "L is {angle}° from z");
}

/// Σ at the planet's orbit over its initial value after four orbits, for a planet of `mass`
/// (in star masses) at R = 1 in a disc from 0.5 to 1.8 of 10 000 particles, the star a sink,
/// individual timesteps.
fn gap_after_four_orbits(mass: f64) -> f64 {
    let d = DiscScene {
        r_in: 0.5,
        r_out: 1.8,
        accretion_radius: 0.4,
        planets: vec![Planet {
            mass,
            ..Planet::default()
        }],
        ..DiscScene::planet_disc()
    };
    let d = DiscScene { n: 10_000, ..d };
    let mut sim = d.build_3d().unwrap();
    sim.set_timestep(individual()).unwrap();
    sim.run_until(4.0 * d.period(), |_, _| {});
    let planet = &sim.sinks().unwrap().list[1];
    let gap = d.gap_depth(&sim).unwrap();
    eprintln!(
        "planet of {mass:e} M_*: Σ at its orbit {gap:.3} of the initial after four orbits ({} \
         steps; the planet accreted {} particles, now at R = {:.4})",
        sim.steps,
        planet.accreted_count,
        (planet.x - sim.sinks().unwrap().list[0].x).length()
    );
    gap
}

#[test]
fn a_planet_above_the_thermal_mass_opens_a_gap() {
    // The thermal mass (H/R)³ M_* = 1.25e-4 at H/R = 0.05. A planet of 5e-3 M_* (40 thermal
    // masses) clears its co-orbital region within a few orbits; a planet of 1e-7 (far below it)
    // leaves Σ where it was, so the measure is the planet's doing. (At 10 000 particles h ~ H,
    // and the gap stays shallower than the Kanagawa et al. (2015) steady depth, 1/(1 + 0.04 K)
    // = 0.0016 with K = q² (H/R)⁻⁵ α⁻¹, reached after hundreds of orbits.)
    let with_planet = gap_after_four_orbits(5e-3);
    let without = gap_after_four_orbits(1e-7);
    assert!(
        with_planet < 0.7,
        "Σ(R_p)/Σ_0 = {with_planet:.3} after four orbits"
    );
    assert!(without > 0.9, "no planet: Σ(R_p)/Σ_0 = {without:.3}");
}

#[test]
fn a_viscous_ring_spreads_as_lynden_bell_and_pringle_predict_for_the_set_alpha() {
    // q = 3/4 makes ν = α_SS c_s H constant: ν = 0.1 × 0.05² = 2.5e-4 at every radius. The ring
    // starts as the exact solution at τ₀ = 0.018 (width σ ≈ √(τ/2) = 0.095) and is run until τ
    // has doubled: t = τ₀/(12 ν) = 6, one orbit.
    let d = DiscScene {
        ring: 0.018,
        r_in: 0.5,
        r_out: 1.5,
        q: 0.75,
        alpha_ss: 0.1,
        accretion_radius: 0.3,
        ..small(20_000)
    };
    let nu = d.viscosity(1.0);
    assert!((d.viscosity(0.7) / nu - 1.0).abs() < 1e-12);
    let mut sim = d.build_3d().unwrap();
    let t = d.ring / (12.0 * nu);
    sim.run_until(t, |_, _| {});
    let bins = 40;
    let profile = d.surface_density(&sim, bins);
    // The L1 distance from the ring spread by ν f, relative to the peak, over the bins holding
    // the ring (Σ above 2% of its peak).
    let l1 = |f: f64| {
        let tau = d.ring + 12.0 * nu * f * t;
        let exact = |r: f64| d.disc_mass * phasma::exact::ring::ring_sigma(r, tau);
        let peak = exact(1.0);
        let (mut sum, mut count) = (0.0, 0);
        for &(r, s) in &profile {
            if exact(r) > 0.02 * peak {
                sum += (s - exact(r)).abs() / peak;
                count += 1;
            }
        }
        sum / count as f64
    };
    // The viscosity the ring shows: the best of factors 2^(k/8) of the set ν.
    let (best, err) = (-24..=24)
        .map(|k| 2f64.powf(k as f64 / 8.0))
        .map(|f| (f, l1(f)))
        .fold((0.0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    eprintln!(
        "ring after t = {t:.2} ({} steps, α_AV = {:.3}): L1 {:.3e} with the set ν, {:.3e} \
         without spreading; best fit ν × {best:.3} (L1 {err:.3e})",
        sim.steps,
        sim.hydro.shock.alpha_max,
        l1(1.0),
        l1(0.0)
    );
    assert!(
        l1(1.0) < 0.5 * l1(0.0),
        "the ring did not spread as predicted"
    );
    assert!(
        (0.7..1.43).contains(&best),
        "the ring spreads with ν × {best:.3}"
    );
}

#[test]
fn individual_timesteps_give_the_planet_disc_of_the_global_step_for_fewer_updates() {
    use phasma::integrate::{TimestepOptions, Timestepping};
    let d = DiscScene {
        n: 8_000,
        ..DiscScene::planet_disc()
    };
    let run = |timestepping| {
        let mut sim = d.build_3d().unwrap();
        sim.set_timestep(TimestepOptions {
            timestepping,
            ..TimestepOptions::default()
        })
        .unwrap();
        let mut updates = 0u64;
        sim.run_until(d.period(), |_, r| updates += r.updates);
        (sim, updates)
    };
    let (global, global_updates) = run(Timestepping::Global);
    let (individual, individual_updates) = run(Timestepping::Individual);
    let planet = |s: &Simulation<DVec3>| s.sinks().unwrap().list[1].x;
    let (gap_g, gap_i) = (
        d.gap_depth(&global).unwrap(),
        d.gap_depth(&individual).unwrap(),
    );
    let (dev_g, dev_i) = (d.sigma_deviation(&global), d.sigma_deviation(&individual));
    let apart = (planet(&global) - planet(&individual)).length();
    let (first, last) = (
        individual.history[0].clone(),
        individual.history.last().unwrap().clone(),
    );
    let dm = (last.mass - first.mass).abs() / first.mass;
    eprintln!(
        "planet-disc, one orbit, 8000 particles: global {global_updates} updates (gap {gap_g:.3}, \
         Σ {dev_g:.3e}), individual {individual_updates} (gap {gap_i:.3}, Σ {dev_i:.3e}); the \
         planets {apart:.1e} apart; mass {dm:.1e}"
    );
    assert!(individual_updates * 3 < global_updates);
    assert!((gap_g - gap_i).abs() < 0.03 && (dev_g - dev_i).abs() < 0.01);
    // (Accretion onto the planet happens every step with the global step and at the ends of
    // blocks with individual ones; each accreted particle, 1e-3 of the planet's mass, nudges it.)
    assert!(apart < 1e-2, "the planets are {apart} apart");
    // Gas and sinks together keep their mass through accretion.
    assert!(dm < 1e-13, "{dm:e}");
}
