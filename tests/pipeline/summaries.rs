//! summary.json says what each figure is: under `conservation` only what the scene's equations
//! conserve (the rest under `not_conserved` with the reason), Kelvin–Helmholtz's growth rate
//! measured from the run, and every key the scenes write listed in the README's table.

use std::collections::BTreeSet;

/// Every key path of `v`: objects' keys joined by dots, arrays' elements as `[]`; the keys that
/// carry a name (a render's L1, a broken law) stand for their kind.
fn key_paths(v: &serde_json::Value, prefix: &str, out: &mut BTreeSet<String>) {
    match v {
        serde_json::Value::Object(map) => {
            for (k, v) in map {
                let k = if k.starts_with("L1_frame_") {
                    "L1_frame_RENDER"
                } else if prefix == "not_conserved" {
                    "LAW"
                } else {
                    k.as_str()
                };
                let path = if prefix.is_empty() {
                    k.to_string()
                } else {
                    format!("{prefix}.{k}")
                };
                key_paths(v, &path, out);
            }
        }
        serde_json::Value::Array(items) if items.iter().any(|i| i.is_object()) => {
            for i in items {
                key_paths(i, &format!("{prefix}[]"), out);
            }
        }
        _ => {
            out.insert(prefix.to_string());
        }
    }
}

/// The keys of the README's table of summary keys (rows `| \`key\` | meaning | units |`).
fn readme_keys() -> BTreeSet<String> {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let table = readme
        .split("### summary.json keys")
        .nth(1)
        .expect("README has a 'summary.json keys' section");
    table
        .lines()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .map(str::to_string)
        .collect()
}

fn run(name: &str, sets: &[&str]) -> serde_json::Value {
    let dir = crate::common::fresh_dir(&format!("summary-{name}"));
    let mut all = sets.to_vec();
    all.push("output.movie=false");
    crate::common::run(name, &all, &dir).json
}

#[test]
fn conservation_lists_only_what_each_scene_conserves_and_the_readme_lists_every_key() {
    let small: &[(&str, &[&str])] = &[
        ("sod", &["time.t_end=0.02"]),
        ("sedov", &["setup.nx=16", "time.t_end=0.002"]),
        ("kelvin-helmholtz", &["setup.n=32", "time.t_end=0.01"]),
        ("disc", &["setup.n=1000", "time.t_end=0.05"]),
        ("planet-disc", &["setup.n=1000", "time.t_end=0.05"]),
        ("dustyshock", &["time.t_end=0.002"]),
        ("dustybox", &["time.t_end=0.01"]),
        ("freefall", &["setup.n=10", "time.t_end=0.1"]),
        ("evrard", &["setup.n=10", "time.t_end=0.05"]),
        ("plummer", &["setup.particles=200", "time.t_end=0.1"]),
        ("cooling-box", &["setup.nx=12", "time.t_end=1.0"]),
        ("cloud-collapse", &["setup.n=10", "time.t_end=0.1"]),
        ("dustywave", &["time.t_end=0.01"]),
        ("dusty-disc", &["setup.n=1000", "time.t_end=0.05"]),
        ("warp", &["setup.n=1000", "time.t_end=2.0"]),
        (
            "polytrope",
            &["setup.n=8", "setup.relax_time=0.5", "time.t_end=0.05"],
        ),
    ];
    for (name, _) in phasma::scenes::BUILT_IN {
        assert!(
            small.iter().any(|(n, _)| n == name),
            "{name} is not run here"
        );
    }
    let mut keys = BTreeSet::new();
    for (name, sets) in small {
        let j = run(name, sets);
        key_paths(&j, "", &mut keys);
        let kept = j["conservation"].as_object().unwrap();
        let broken = j["not_conserved"].as_object().unwrap();
        let has = |k: &str| kept.contains_key(k);
        // Mass is kept by every scene (what is accreted still counts).
        assert!(has("mass_change_over_initial"), "{name}: {kept:?}");
        // Every law is in exactly one of the two, and each broken one says why.
        assert_eq!(kept.len() + broken.len(), 4, "{name}: {kept:?} {broken:?}");
        for (law, v) in broken {
            assert!(
                v["reason"].as_str().is_some_and(|r| r.len() > 10),
                "{name}: {law}"
            );
        }
        let energy = has("energy_change_over_abs_initial");
        let momentum = has("momentum_change_over_sum_m_abs_v");
        let spin = has("angular_momentum_change_over_sum_m_abs_r_cross_v");
        match *name {
            // The locally isothermal discs: no energy figure; the star is a fixed point mass
            // in `disc` (momentum not kept), a sink in `planet-disc` (kept).
            "disc" => {
                assert!(!energy && !momentum && spin, "{name}: {kept:?}");
                assert!(
                    broken["energy"]["reason"]
                        .as_str()
                        .unwrap()
                        .contains("isothermal")
                );
            }
            "planet-disc" => assert!(!energy, "{name}: {kept:?}"),
            // The tube's walls push the gas: momentum is reported as what it is.
            "sod" | "dustyshock" => {
                assert!(!momentum && !spin, "{name}: {kept:?}");
                let p = &broken["momentum"];
                assert!(p["reason"].as_str().unwrap().contains("wall"));
                assert!(*name != "sod" || energy, "the adiabatic tube keeps energy");
            }
            // Periodic boxes keep momentum, not angular momentum.
            "sedov" | "kelvin-helmholtz" | "dustybox" => {
                assert!(momentum && !spin, "{name}: {kept:?}");
                assert!(*name == "dustybox" || energy, "{name}: {kept:?}");
            }
            // Isolated self-gravitating spheres keep momentum and angular momentum; energy where
            // the gas is adiabatic (the freefall's and Plummer's gas is isothermal).
            "evrard" | "polytrope" => assert!(energy && momentum && spin, "{name}: {kept:?}"),
            // The warp's central mass spins: Lense–Thirring precession torques the disc.
            "warp" => {
                assert!(!energy && !momentum && !spin, "{name}: {kept:?}");
                let l = broken["angular_momentum"]["reason"].as_str().unwrap();
                assert!(l.contains("Lense"), "{l}");
            }
            "freefall" | "plummer" => assert!(!energy && momentum && spin, "{name}: {kept:?}"),
            // Cooling radiates the thermal energy away: no energy figure, and the reason says so.
            "cooling-box" => {
                assert!(!energy && momentum && !spin, "{name}: {kept:?}");
                let e = broken["energy"]["reason"].as_str().unwrap();
                assert!(e.contains("cooling"), "{e}");
            }
            _ => {}
        }
        if *name == "sod" {
            // The walls' push against (P_L − P_R) A t before any wave reaches them.
            let a = &j["against_analytic"];
            let (got, want) = (
                a["wall_impulse"].as_f64().unwrap(),
                a["wall_impulse_exact"].as_f64().unwrap(),
            );
            assert!(
                want > 0.0 && (got / want - 1.0).abs() < 0.05,
                "{got} vs {want}"
            );
        }
    }
    let documented = readme_keys();
    // A null or empty value (no dust, no movies) stands for the keys documented under it.
    let under =
        |k: &str, of: &str| of.starts_with(&format!("{k}.")) || of.starts_with(&format!("{k}[]"));
    let missing: Vec<_> = keys
        .iter()
        .filter(|k| !documented.contains(*k) && !documented.iter().any(|d| under(k, d)))
        .collect();
    let stale: Vec<_> = documented
        .iter()
        .filter(|d| !keys.contains(*d) && !keys.iter().any(|k| under(k, d)))
        .collect();
    assert!(
        missing.is_empty() && stale.is_empty(),
        "README's summary keys table: missing {missing:?}, not written by any scene {stale:?}"
    );
}

#[test]
fn a_tube_warns_when_a_wave_will_reach_a_wall_before_t_end() {
    use phasma::scenes::Scene;
    use phasma::scenes::sod::Sod;
    // PHANTOM's 3D tube at 32 across: the shock (γ = 5/3: p* = 0.2935, so by Rankine–Hugoniot
    // W = c_R √(0.8 p*/p_R + 0.2) = 1.8432) reaches the right wall (x = 0.3125) at t = 0.1695,
    // before t = 0.2.
    let sod = Sod::phantom_3d(32);
    let (xl, xr) = sod.gas_ends();
    assert!((xr - 0.3125).abs() < 1e-12 && (xl + 0.40625).abs() < 1e-12);
    let (tl, tr) = sod.wave_arrivals();
    assert!((tr / (0.3125 / 1.8432) - 1.0).abs() < 1e-3, "{tr}");
    // The rarefaction's head moves left at the left sound speed √γ = 1.291.
    assert!((tl - 0.40625 / (5.0f64 / 3.0).sqrt()).abs() < 1e-9, "{tl}");
    let w = sod.warnings();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("right fixed wall") && w[0].contains("t = 0.169"),
        "{}",
        w[0]
    );
    // At 64 across the walls are nearer the ends: nothing reaches them by t = 0.2.
    assert!(Sod::phantom_3d(64).warnings().is_empty());
    // The dusty shock: the waves' fronts found in the exact solution's own profile at t = 0.1
    // (where the state first departs from each side's), against the arrival times.
    use phasma::scenes::dusty::DustyShockScene;
    let shock = DustyShockScene::default();
    let exact = shock.exact();
    let t = 0.1;
    let front = |from: f64, to: f64| {
        let undisturbed = exact.state(from, t).rho_gas;
        let (mut a, mut b) = (from, to);
        for _ in 0..60 {
            let m = 0.5 * (a + b);
            if (exact.state(m, t).rho_gas - undisturbed).abs() < 1e-12 {
                a = m;
            } else {
                b = m;
            }
        }
        0.5 * (a + b)
    };
    let (xl, xr) = shock.gas_ends();
    let (tl, tr) = shock.wave_arrivals();
    let (left_speed, right_speed) = (front(-0.45, 0.0) / t, front(0.45, 0.0) / t);
    assert!(
        (tl / (xl / left_speed) - 1.0).abs() < 1e-6,
        "{tl} vs {}",
        xl / left_speed
    );
    assert!(
        (tr / (xr / right_speed) - 1.0).abs() < 1e-6,
        "{tr} vs {}",
        xr / right_speed
    );
    // Its default run (t_end = 0.2) stays clear of the walls.
    assert!(tl > 0.2 && tr > 0.2, "{tl} {tr}");
    assert!(shock.warnings().is_empty());
    // Run long enough, it warns.
    let mut long = DustyShockScene::default();
    long.gas.t_end = 2.0;
    assert!(!long.warnings().is_empty());
}

#[test]
fn the_kelvin_helmholtz_growth_rate_is_measured_from_the_run() {
    let rate = |n: &str| {
        let j = run("kelvin-helmholtz", &[n, "time.t_end=1.3"]);
        let a = &j["against_analytic"];
        let theory = a["growth_rate_linear_theory"].as_f64().unwrap();
        let measured = a["growth_rate_measured"].as_f64().unwrap();
        assert!(
            (a["growth_rate_measured_over_theory"].as_f64().unwrap() - measured / theory).abs()
                < 1e-12
        );
        (measured, theory)
    };
    // At 32 across the seeded mode does not grow by t = 1.3 (the rate is null then); from 48
    // on it does (BENCHMARKS.md: 0.77, 0.94, 1.01 and 1.04 of the theory at 48, 64, 80, 96).
    let (coarse, theory) = rate("setup.n=64");
    let (fine, theory_again) = rate("setup.n=80");
    assert_eq!(
        theory, theory_again,
        "the theory does not depend on the resolution"
    );
    assert!(
        coarse != fine,
        "a measurement changes with resolution: {coarse} {fine}"
    );
    // Both grow, below or near the inviscid linear rate.
    for r in [coarse, fine] {
        assert!(r > 0.3 * theory && r < 1.2 * theory, "{r} vs {theory}");
    }
}
