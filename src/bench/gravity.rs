//! `phasma bench gravity`: the tree's force error against direct summation, and its cost.
//!
//! Accuracy: a Plummer sphere and a uniform random cube of `n` particles (cold gas, h from the
//! density pass); for each opening angle θ and far-field evaluation, the RMS and 99th-percentile
//! relative error of the gravitational acceleration against the O(N²) sum of the same softened
//! equations (the kernel-softened pair force and its grad-h term, at every pair), and the time of
//! one gravity pass per particle. Cost: the gravity pass per particle on Plummer spheres from 10³
//! to 10⁶ particles at θ = 0.5, beside the direct sum's (to 3 × 10⁴, where it is already far
//! behind) and the whole step's. Writes `gravity_error.png`, `gravity_cost.png` and their CSV.

use super::median;
use crate::boundary::Domain;
use crate::eos::Eos;
use crate::gravity::softening::Softening;
use crate::gravity::{FarField, GravityOptions, GravityRun};
use crate::hydro::HydroOptions;
use crate::integrate::Simulation;
use crate::particles::Particles;
use crate::scenes::plummer::{Uniform, plummer_positions};
use glam::DVec3;
use phasma_render::{Annotation, Chart, CubicM4, Kernel, KernelShape, Series, chart};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// A Plummer sphere of unit mass and scale radius, cut at 10 scale radii.
pub fn plummer(n: usize, seed: u64) -> Vec<DVec3> {
    plummer_positions(n, &mut Uniform(seed))
}

/// A uniform random cube [−1, 1]³.
pub fn cube(n: usize, seed: u64) -> Vec<DVec3> {
    let mut u = Uniform(seed);
    (0..n)
        .map(|_| DVec3::new(u.sample(), u.sample(), u.sample()) * 2.0 - DVec3::ONE)
        .collect()
}

/// Cold gas at `x` (mass 1) with self-gravity, evaluated once.
fn gravitating(x: Vec<DVec3>, options: GravityOptions) -> Result<Simulation<DVec3>, String> {
    let n = x.len();
    let p = Particles::new(x, vec![1.0 / n as f64; n], vec![0.1; n]);
    let hydro = HydroOptions::new(Kernel::CubicM4);
    let mut sim = Simulation::new(p, Domain::open(), hydro, Eos::Isothermal { cs: 1e-3 })?;
    sim.add_physics(Box::new(GravityRun::new(options)))?;
    sim.initialise();
    Ok(sim)
}

/// The same softened equations summed over every pair (G = 1): the reference acceleration.
fn direct(p: &Particles<DVec3>, softening: &Softening, zeta: &[f64]) -> Vec<DVec3> {
    let radius = CubicM4::RADIUS;
    let norm = CubicM4::NORM[2];
    (0..p.len())
        .into_par_iter()
        .map(|a| {
            let (xa, ha) = (p.x[a], p.h[a]);
            let mut acc = DVec3::ZERO;
            for b in 0..p.len() {
                let d = xa - p.x[b];
                let r2 = d.length_squared();
                if r2 == 0.0 {
                    continue;
                }
                let r = r2.sqrt();
                let hb = p.h[b];
                let (qa, qb) = (r / ha, r / hb);
                let radial = if qa >= radius && qb >= radius {
                    1.0 / r2
                } else {
                    let (ma, _) = softening.mass_and_potential(qa);
                    let (mb, _) = softening.mass_and_potential(qb);
                    let fa = norm * CubicM4::df(qa) / ha.powi(4);
                    let fb = norm * CubicM4::df(qb) / hb.powi(4);
                    0.5 * (ma + mb) / r2 + 0.5 * (zeta[a] * fa + zeta[b] * fb)
                };
                acc -= d * (p.m[b] * radial / r);
            }
            acc
        })
        .collect()
}

/// RMS and 99th-percentile relative error of the tree's gravitational acceleration, against
/// `want` per particle id (the walks' leaf sizes differ, and so do their trees' orders).
fn errors(sim: &Simulation<DVec3>, want: &[DVec3]) -> (f64, f64) {
    let p = &sim.particles;
    let id = p.arrays.find("GravitationalAcceleration").expect("gravity");
    let mut e: Vec<f64> = (0..p.len())
        .map(|i| {
            let g = p.arrays.row(id, i);
            let want = want[p.id[i] as usize];
            (DVec3::new(g[0], g[1], g[2]) - want).length() / want.length()
        })
        .collect();
    let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
    e.sort_by(f64::total_cmp);
    (rms, e[(0.99 * e.len() as f64) as usize])
}

/// Seconds per gravity pass over the current state (median of `runs`).
fn pass_seconds(sim: &mut Simulation<DVec3>, runs: usize) -> f64 {
    median(
        (0..runs)
            .map(|_| {
                let t0 = Instant::now();
                sim.add_module_forces();
                t0.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

pub fn run(quick: bool, threads: usize, max_n: usize, out: &Path) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    pool.install(|| accuracy_and_cost(quick, threads, max_n, out))
}

fn accuracy_and_cost(quick: bool, threads: usize, max_n: usize, out: &Path) -> Result<(), String> {
    let (n, thetas, sizes, direct_max): (usize, &[f64], &[usize], usize) = if quick {
        (2000, &[0.5, 1.0], &[1000, 4000], 4000)
    } else {
        (
            20_000,
            &[0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0],
            &[1000, 3000, 10_000, 30_000, 100_000, 300_000, 1_000_000],
            30_000,
        )
    };
    let softening = Softening::of::<CubicM4>();
    println!("gravity: {threads} threads; cubic kernel, hfact 1.2, G = 1\n");
    println!("Force error against direct summation, {n} particles:\n");
    println!(
        "| shape | θ | far field | RMS relative error | 99th percentile | ns per particle per pass |"
    );
    println!("|---|---|---|---|---|---|---|");
    let mut csv = String::from("shape,theta,far_field,rms,p99,ns_per_particle\n");
    let mut series = Vec::new();
    for (shape, x) in [("Plummer", plummer(n, 7)), ("uniform cube", cube(n, 11))] {
        for far_field in [
            FarField::NodeNode,
            FarField::Expansion,
            FarField::PerParticle,
        ] {
            // The reference at the state this walk's tree sees (h, ρ, ζ/Ω of its density pass:
            // the walks' leaf sizes differ, and h converges to within its tolerance of each).
            let base = gravitating(
                x.clone(),
                GravityOptions {
                    far_field,
                    ..GravityOptions::default()
                },
            )?;
            let p = &base.particles;
            let zeta = p
                .arrays
                .get(p.arrays.find("GravityGradHTerm").expect("gravity"));
            let mut want = vec![DVec3::ZERO; p.len()];
            for (i, a) in direct(p, &softening, zeta).into_iter().enumerate() {
                want[p.id[i] as usize] = a;
            }
            let mut points = Vec::new();
            for &theta in thetas {
                let options = GravityOptions {
                    opening_angle: theta,
                    far_field,
                    ..GravityOptions::default()
                };
                let mut sim = gravitating(x.clone(), options)?;
                let (rms, p99) = errors(&sim, &want);
                let ns = 1e9 * pass_seconds(&mut sim, 3) / n as f64;
                let name = match far_field {
                    FarField::NodeNode => "node-node",
                    FarField::Expansion => "expansion",
                    FarField::PerParticle => "per-particle",
                };
                println!("| {shape} | {theta} | {name} | {rms:.2e} | {p99:.2e} | {ns:.0} |");
                let _ = writeln!(csv, "{shape},{theta},{name},{rms:e},{p99:e},{ns:.1}");
                points.push((theta, rms));
            }
            series.push(Series {
                label: format!(
                    "{shape}, {}",
                    match far_field {
                        FarField::NodeNode => "node-node (dual walk)",
                        FarField::Expansion => "expansion per leaf",
                        FarField::PerParticle => "per particle",
                    }
                ),
                points,
            });
        }
    }
    std::fs::write(out.join("gravity_error.csv"), &csv)
        .map_err(|e| format!("{}: {e}", out.display()))?;
    let c = Chart {
        series,
        log_x: false,
        log_y: true,
        lines_only: false,
        annotation: Annotation {
            title: format!("tree gravity against direct summation, {n} particles"),
            ..Annotation::new("opening angle θ", "RMS relative force error", "")
        },
    };
    let img = chart(&c, 1100).map_err(|e| e.to_string())?;
    phasma_render::output::write_png(out.join("gravity_error.png"), &img)
        .map_err(|e| e.to_string())?;

    println!(
        "\nCost on Plummer spheres, θ = 0.5 (medians of 3 passes; the step is one global step):\n"
    );
    println!(
        "| N | tree gravity, node-node (ns per particle) | leaf walk with expansion | direct sum | whole step | near pairs per particle | of them softened | far nodes per particle |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut csv = String::from("n,tree_ns,leaf_walk_ns,direct_ns,step_ns\n");
    let (mut tree, mut leaves, mut brute, mut whole) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for &size in sizes.iter().filter(|&&s| s <= max_n) {
        let mut sim = gravitating(plummer(size, 3), GravityOptions::default())?;
        let leaf_walk = GravityOptions {
            far_field: FarField::Expansion,
            ..GravityOptions::default()
        };
        let mut leafwise = gravitating(plummer(size, 3), leaf_walk)?;
        // The two walks' passes alternated (this machine's speed drifts).
        let (mut dual, mut leaf) = (Vec::new(), Vec::new());
        for _ in 0..3 {
            dual.push(pass_seconds(&mut sim, 1));
            leaf.push(pass_seconds(&mut leafwise, 1));
        }
        drop(leafwise);
        let ns_tree = 1e9 * median(dual) / size as f64;
        let ns_leaf = 1e9 * median(leaf) / size as f64;
        let work = sim.module::<GravityRun>().expect("gravity").last;
        let per = |k: u64| k as f64 / work.particles.max(1) as f64;
        let ns_direct = (size <= direct_max).then(|| {
            let p = &sim.particles;
            let zeta = p
                .arrays
                .get(p.arrays.find("GravityGradHTerm").expect("gravity"));
            median(
                (0..3)
                    .map(|_| {
                        let t0 = Instant::now();
                        std::hint::black_box(direct(p, &softening, zeta));
                        t0.elapsed().as_secs_f64()
                    })
                    .collect(),
            ) * 1e9
                / size as f64
        });
        let t0 = Instant::now();
        sim.step(f64::INFINITY);
        let ns_step = 1e9 * t0.elapsed().as_secs_f64() / size as f64;
        let shown = ns_direct.map_or("—".to_string(), |d| format!("{d:.0}"));
        println!(
            "| {size} | {ns_tree:.0} | {ns_leaf:.0} | {shown} | {ns_step:.0} | {:.0} | {:.0} | {:.0} |",
            per(work.near_pairs),
            per(work.softened_pairs),
            per(work.far_nodes)
        );
        let _ = writeln!(
            csv,
            "{size},{ns_tree:.1},{ns_leaf:.1},{},{ns_step:.1}",
            ns_direct.map_or(String::new(), |d| format!("{d:.1}"))
        );
        tree.push((size as f64, ns_tree));
        leaves.push((size as f64, ns_leaf));
        whole.push((size as f64, ns_step));
        if let Some(d) = ns_direct {
            brute.push((size as f64, d));
        }
    }
    std::fs::write(out.join("gravity_cost.csv"), &csv)
        .map_err(|e| format!("{}: {e}", out.display()))?;
    let c = Chart {
        series: vec![
            Series {
                label: "tree gravity, θ = 0.5, node-node (the default)".into(),
                points: tree,
            },
            Series {
                label: "tree gravity, θ = 0.5, one walk per leaf".into(),
                points: leaves,
            },
            Series {
                label: "direct summation".into(),
                points: brute,
            },
            Series {
                label: "whole step (hydro + gravity)".into(),
                points: whole,
            },
        ],
        log_x: true,
        log_y: true,
        lines_only: false,
        annotation: Annotation {
            title: format!("cost of self-gravity per particle, Plummer sphere, {threads} threads"),
            ..Annotation::new("particles N", "ns per particle", "")
        },
    };
    let img = chart(&c, 1100).map_err(|e| e.to_string())?;
    phasma_render::output::write_png(out.join("gravity_cost.png"), &img)
        .map_err(|e| e.to_string())?;
    println!(
        "\nwrote {}/gravity_error.png, gravity_cost.png and their CSV",
        out.display()
    );
    Ok(())
}
