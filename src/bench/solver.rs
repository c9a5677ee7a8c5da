//! `phasma bench solver`: the cost of a particle step on the standard problems.
//!
//! Each (case, thread count) runs in its own child process so that its peak memory is its own.
//! A child builds the scene, computes the initial state, then times a number of steps one by
//! one; it reports the median step time per particle, the share of the step in tree build,
//! density and force, the mean neighbour count and h iterations, and the peak resident memory
//! per particle.

use crate::hydro::{DivvRate, ShockCapturing};
use crate::integrate::{Simulation, Timings};
use crate::scenes::AnySimulation;
use crate::scenes::cooling_box::CoolingBox;
use crate::scenes::evrard::Evrard;
use crate::scenes::polytrope::PolytropeScene;
use crate::scenes::sedov::Sedov;
use crate::scenes::sod::Sod;
use crate::with_simulation;
use std::process::Command;
use std::time::Instant;

/// A benchmark problem.
struct Case {
    name: &'static str,
    what: &'static str,
    steps: usize,
    build: fn() -> Result<AnySimulation, String>,
}

fn cases(quick: bool) -> Vec<Case> {
    if quick {
        return vec![
            Case {
                name: "sod3d-32",
                what: "Sod 3D, PHANTOM set-up, 32 across the left half, M6",
                steps: 3,
                build: || Sod::phantom_3d(32).build(),
            },
            Case {
                name: "sedov3d-16",
                what: "Sedov 3D, M4 hfact 1.2, 16 across",
                steps: 3,
                build: || {
                    Sedov {
                        nx: 16,
                        ..Sedov::default()
                    }
                    .build()
                },
            },
            Case {
                name: "evrard-12",
                what: "Evrard collapse, self-gravity θ = 0.5, 12 across",
                steps: 3,
                build: || {
                    Evrard {
                        n: 12,
                        ..Evrard::default()
                    }
                    .build()
                },
            },
        ];
    }
    vec![
        Case {
            name: "sod3d-256",
            what: "Sod 3D, PHANTOM set-up, 256 across the left half, M6 hfact 1.0",
            steps: 10,
            build: || Sod::phantom_3d(256).build(),
        },
        Case {
            name: "sod3d-256-divva",
            what: "the same tube with the switch's d(∇·v)/dt from the accelerations",
            steps: 10,
            build: || {
                Sod {
                    shock: ShockCapturing {
                        divv_rate: DivvRate::FromAcceleration,
                        ..ShockCapturing::default()
                    },
                    ..Sod::phantom_3d(256)
                }
                .build()
            },
        },
        Case {
            name: "sedov3d-1e5",
            what: "Sedov 3D, M4 hfact 1.2, close-packed, 42 across",
            steps: 10,
            build: || {
                Sedov {
                    nx: 42,
                    ..Sedov::default()
                }
                .build()
            },
        },
        Case {
            name: "evrard-1e4",
            what: "Evrard collapse at t = 0, self-gravity θ = 0.5, M4 hfact 1.2, 24 across",
            steps: 10,
            build: || {
                Evrard {
                    n: 24,
                    ..Evrard::default()
                }
                .build()
            },
        },
        Case {
            name: "evrard-1e5",
            what: "the same, 52 across",
            steps: 4,
            build: || {
                Evrard {
                    n: 52,
                    ..Evrard::default()
                }
                .build()
            },
        },
        Case {
            name: "evrard-1e6",
            what: "the same, 112 across (the speed goal's size)",
            steps: 2,
            build: || {
                Evrard {
                    n: 112,
                    ..Evrard::default()
                }
                .build()
            },
        },
        Case {
            name: "evrard-1e5-leaf-walk",
            what: "the same with one walk per leaf (far_field = expansion)",
            steps: 4,
            build: || {
                Evrard {
                    n: 52,
                    gravity: crate::gravity::GravityOptions {
                        far_field: crate::gravity::FarField::Expansion,
                        ..Default::default()
                    },
                    ..Evrard::default()
                }
                .build()
            },
        },
        Case {
            name: "polytrope-1e5",
            what: "n = 1 polytrope (unrelaxed), self-gravity θ = 0.5, M4 hfact 1.2, 52 across",
            steps: 4,
            build: || {
                PolytropeScene {
                    n: 52,
                    relax_time: 0.0,
                    ..PolytropeScene::default()
                }
                .build()
            },
        },
        Case {
            name: "cooling-box-1e5",
            what: "a uniform box at rest with β-cooling (β = 10, Ω = 1), M4 hfact 1.2, 42 across",
            steps: 10,
            build: || {
                CoolingBox {
                    nx: 42,
                    ..CoolingBox::default()
                }
                .build()
            },
        },
        Case {
            name: "cooling-box-1e5-off",
            what: "the same box, not cooling (for the cooling's cost)",
            steps: 10,
            build: || {
                CoolingBox {
                    nx: 42,
                    ..CoolingBox::default()
                }
                .build_3d_without_cooling()
                .map(AnySimulation::Three)
            },
        },
        Case {
            name: "sedov3d-1e6",
            what: "Sedov 3D, M4 hfact 1.2, close-packed, 89 across",
            steps: 4,
            build: || {
                Sedov {
                    nx: 89,
                    ..Sedov::default()
                }
                .build()
            },
        },
    ]
}

/// What one child measured.
#[derive(Clone, Debug, Default)]
struct Measurement {
    particles: usize,
    ns_per_particle_step: f64,
    tree: f64,
    density: f64,
    force: f64,
    /// The part of `force` in the modules' forces (self-gravity).
    module_forces: f64,
    neighbours: f64,
    h_iterations: f64,
    peak_bytes_per_particle: f64,
}

impl Measurement {
    fn to_line(&self) -> String {
        format!(
            "RESULT {} {:.3} {:.4} {:.4} {:.4} {:.3} {:.4} {:.1} {:.4}",
            self.particles,
            self.ns_per_particle_step,
            self.tree,
            self.density,
            self.force,
            self.neighbours,
            self.h_iterations,
            self.peak_bytes_per_particle,
            self.module_forces
        )
    }

    fn from_line(line: &str) -> Option<Measurement> {
        let f: Vec<&str> = line.strip_prefix("RESULT ")?.split_whitespace().collect();
        let num = |i: usize| f.get(i).and_then(|s| s.parse::<f64>().ok());
        Some(Measurement {
            particles: f.first()?.parse().ok()?,
            ns_per_particle_step: num(1)?,
            tree: num(2)?,
            density: num(3)?,
            force: num(4)?,
            neighbours: num(5)?,
            h_iterations: num(6)?,
            peak_bytes_per_particle: num(7)?,
            module_forces: num(8)?,
        })
    }
}

fn measure<V: crate::dim::Vector>(sim: &mut Simulation<V>, steps: usize) -> Measurement {
    sim.initialise();
    let n = sim.particles.len();
    let before: Timings = sim.timings;
    let mut step_times = Vec::with_capacity(steps);
    let (mut neighbours, mut iterations, mut counted) = (0u64, 0u64, 0u64);
    for _ in 0..steps {
        let t0 = Instant::now();
        let report = sim.step(f64::INFINITY);
        step_times.push(t0.elapsed().as_secs_f64());
        neighbours += report.density.neighbours;
        iterations += report.density.iterations;
        counted += report.density.particles;
    }
    step_times.sort_by(f64::total_cmp);

    let median = step_times[step_times.len() / 2];
    let t = sim.timings;
    let total = (t.total() - before.total()).as_secs_f64();
    let share =
        |now: std::time::Duration, then: std::time::Duration| (now - then).as_secs_f64() / total;
    Measurement {
        particles: n,
        ns_per_particle_step: median * 1e9 / n as f64,
        tree: share(t.tree, before.tree),
        density: share(t.density, before.density),
        force: share(t.force, before.force),
        module_forces: share(t.module_forces, before.module_forces),
        neighbours: neighbours as f64 / counted.max(1) as f64,
        h_iterations: iterations as f64 / counted.max(1) as f64,
        peak_bytes_per_particle: crate::memory::peak_rss_bytes().unwrap_or(f64::NAN) / n as f64,
    }
}

/// Child mode: runs one case on `threads` threads and prints its RESULT line.
pub fn run_case(name: &str, threads: usize, quick: bool) -> Result<(), String> {
    let all = cases(quick);
    let case = all
        .iter()
        .find(|c| c.name == name)
        .ok_or_else(|| format!("unknown benchmark case '{name}'"))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("thread pool: {e}"))?;
    let m = pool.install(|| -> Result<Measurement, String> {
        let mut sim = (case.build)()?;

        Ok(with_simulation!(&mut sim, s => measure(s, case.steps)))
    })?;
    println!("{}", m.to_line());
    Ok(())
}

/// Parent mode: runs every case at 1 and 2 threads in child processes and prints a table.
pub fn run_all(quick: bool) -> Result<(), String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
    println!(
        "| case | N | threads | ns / particle / step | tree | density | force | of it gravity | neighbours | h iterations | peak bytes / particle |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for case in cases(quick) {
        for threads in [1usize, 2] {
            let mut cmd = Command::new(&exe);
            cmd.args(["bench", "solver", "--case", case.name, "--threads"])
                .arg(threads.to_string());
            if quick {
                cmd.arg("--quick");
            }
            let out = cmd
                .output()
                .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
            let stdout = String::from_utf8_lossy(&out.stdout);
            let m = stdout
                .lines()
                .find_map(Measurement::from_line)
                .ok_or_else(|| {
                    format!(
                        "case {} failed: {}",
                        case.name,
                        String::from_utf8_lossy(&out.stderr)
                    )
                })?;
            println!(
                "| {} ({}) | {} | {} | {:.0} | {:.1}% | {:.1}% | {:.1}% | {:.1}% | {:.1} | {:.2} | {:.0} |",
                case.name,
                case.what,
                m.particles,
                threads,
                m.ns_per_particle_step,
                100.0 * m.tree,
                100.0 * m.density,
                100.0 * m.force,
                100.0 * m.module_forces,
                m.neighbours,
                m.h_iterations,
                m.peak_bytes_per_particle
            );
        }
    }
    Ok(())
}
