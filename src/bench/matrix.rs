//! `phasma bench matrix`: speed against accuracy, measured over a matrix of runs, written to
//! `results.csv` and drawn as charts with the renderer's own plotting code.
//!
//! Solver: Sod 1D and 3D (PHANTOM's tube), Sedov 3D and Kelvin–Helmholtz 2D, each at three
//! resolutions × every kernel × both timestepping modes. Every run is `phasma run` in a child
//! process (so its peak memory is its own), outputs off; its summary.json gives the wall time,
//! the particle updates, the steps and the error against the analytic solution: L1(ρ) for Sod, the
//! shock radius's relative error for Sedov, and for Kelvin–Helmholtz the growth-rate error
//! |ln(A/A_ref)| / t against the highest resolution with the same kernel and mode (every
//! resolution starts from the same seed amplitude, so the ratio of the final amplitudes is the
//! difference of the mean growth rates).
//!
//! Renderer: a Plummer sphere of 10⁵–10⁷ particles, column density at 512²–2048², fast and exact
//! sub-pixel modes, on each backend present; error against a converged reference (exact mode at
//! the largest image, averaged down): L1 over pixels relative to the reference's total, and the
//! relative mass error of the image against the reference's; time per frame.
//!
//! results.csv has one row per run (the references themselves are run but not listed: their
//! error is zero by definition); a column that does not apply to a row's kind is empty (peak
//! memory, updates and steps for renders; the mass error for solver runs).

use phasma_render::{Annotation, Backend, Chart, Grid, Mode, RenderOptions, Series, View, chart};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// One solver run of the matrix.
#[derive(Clone, Debug)]
struct SolverCase {
    scene: &'static str,
    /// Resolution: particles across (the scene's own measure).
    resolution: usize,
    kernel: &'static str,
    timestepping: &'static str,
    /// A method's setting beside kernel and timestepping (the gravity scene's opening angle),
    /// written in the `mode` column.
    variant: String,
    sets: Vec<String>,
}

/// One row of results.csv.
#[derive(Clone, Debug, Default)]
struct Row {
    kind: String,
    scene: String,
    resolution: usize,
    particles: u64,
    kernel: String,
    timestepping: String,
    mode: String,
    backend: String,
    image: usize,
    wall_seconds: f64,
    updates: f64,
    updates_per_second: f64,
    ns_per_update: f64,
    peak_bytes: f64,
    steps: f64,
    error_name: String,
    error: f64,
    mass_error: f64,
}

const HEADER: &str = "kind,scene,resolution,particles,kernel,timestepping,mode,backend,image,wall_seconds,updates,updates_per_second,ns_per_update,peak_bytes,steps,error_name,error,mass_error";

impl Row {
    /// The CSV line; quantities that do not apply to the row's kind are left empty.
    fn csv(&self) -> String {
        let v = |x: f64| {
            if x.is_nan() {
                String::new()
            } else {
                format!("{x:.6e}")
            }
        };
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            self.kind,
            self.scene,
            self.resolution,
            self.particles,
            self.kernel,
            self.timestepping,
            self.mode,
            self.backend,
            self.image,
            v(self.wall_seconds),
            v(self.updates),
            v(self.updates_per_second),
            v(self.ns_per_update),
            v(self.peak_bytes),
            v(self.steps),
            self.error_name,
            v(self.error),
            v(self.mass_error)
        )
    }
}

const KERNELS: [&str; 3] = ["cubic", "quintic", "wendland-c4"];
const MODES: [&str; 2] = ["global", "individual"];

fn solver_cases(quick: bool) -> Vec<SolverCase> {
    // (scene, resolutions, the key that sets the resolution, fixed settings)
    let mut scenes: Vec<(&str, [usize; 3], &str, &[&str])> = if quick {
        vec![
            (
                "sod-1d",
                [32, 48, 64],
                "setup.nx_left",
                &["time.t_end=0.05"],
            ),
            (
                "sod-3d",
                [12, 16, 20],
                "setup.nx_left",
                &["setup.dimension=3", "time.t_end=0.02"],
            ),
            ("sedov-3d", [10, 12, 14], "setup.nx", &["time.t_end=0.01"]),
            (
                "kelvin-helmholtz",
                [16, 24, 32],
                "setup.n",
                &["time.t_end=0.1"],
            ),
        ]
    } else {
        vec![
            ("sod-1d", [128, 256, 512], "setup.nx_left", &[]),
            (
                "sod-3d",
                [32, 48, 64],
                "setup.nx_left",
                &["setup.dimension=3"],
            ),
            ("sedov-3d", [16, 24, 32], "setup.nx", &[]),
            (
                "kelvin-helmholtz",
                [32, 64, 128],
                "setup.n",
                &["time.t_end=1.0"],
            ),
        ]
    };
    // The dusty wave in each method's own range (t_s = 5e-4 for one fluid, 0.5 for two fluid),
    // to t = 0.5; dust runs take the global step only.
    let dust_res = if quick { [64, 96, 128] } else { [64, 128, 256] };
    scenes.push((
        "dustywave-one-fluid",
        dust_res,
        "setup.nx",
        if quick {
            &["dust.k_drag=[1000]", "time.t_end=0.05"]
        } else {
            &["dust.k_drag=[1000]", "time.t_end=0.5"]
        },
    ));
    scenes.push((
        "dustywave-two-fluid",
        dust_res,
        "setup.nx",
        if quick {
            &[
                "dust.method=\"two-fluid\"",
                "dust.k_drag=[1]",
                "time.t_end=0.05",
            ]
        } else {
            &[
                "dust.method=\"two-fluid\"",
                "dust.k_drag=[1]",
                "time.t_end=0.5",
            ]
        },
    ));
    let mut out = Vec::new();
    for (scene, resolutions, key, fixed) in scenes {
        for kernel in KERNELS {
            for timestepping in MODES {
                if scene.starts_with("dusty") && timestepping != "global" {
                    continue;
                }
                for resolution in resolutions {
                    let mut sets: Vec<String> = fixed.iter().map(|s| s.to_string()).collect();
                    sets.push(format!("{key}={resolution}"));
                    sets.push(format!("hydro.kernel={kernel}"));
                    sets.push(format!("time.timestepping={timestepping}"));
                    sets.extend(
                        [
                            "output.render_every=0",
                            "output.render_every_steps=0",
                            "output.dump_every=0",
                            "output.movie=false",
                        ]
                        .iter()
                        .map(|s| s.to_string()),
                    );
                    out.push(SolverCase {
                        scene,
                        resolution,
                        kernel,
                        timestepping,
                        variant: String::new(),
                        sets,
                    });
                }
            }
        }
    }
    // Self-gravity: the polytrope's profile against Lane–Emden after two dynamical times, for
    // three opening angles at two resolutions (cubic kernel, global steps).
    let (resolutions, t_end) = if quick {
        ([10, 12], 0.2)
    } else {
        ([16, 24], 2.0)
    };
    for theta in [0.3, 0.5, 0.7] {
        for resolution in resolutions {
            out.push(SolverCase {
                scene: "polytrope",
                resolution,
                kernel: "cubic",
                timestepping: "global",
                variant: format!("θ = {theta}"),
                sets: vec![
                    format!("setup.n={resolution}"),
                    format!("gravity.opening_angle={theta}"),
                    format!("time.t_end={t_end}"),
                    "time.timestepping=global".into(),
                    "output.render_every=0".into(),
                    "output.dump_every=0".into(),
                    "output.movie=false".into(),
                    "output.energy_plot=false".into(),
                ],
            });
        }
    }
    out
}

/// The built-in scene a matrix scene runs.
fn base_scene(scene: &str) -> &str {
    match scene {
        "sod-1d" | "sod-3d" => "sod",
        "sedov-3d" => "sedov",
        "dustywave-one-fluid" | "dustywave-two-fluid" => "dustywave",
        other => other,
    }
}

/// Runs one case as `phasma run` in a child process and reads its summary.json.
fn run_solver_case(
    c: &SolverCase,
    threads: usize,
    dir: &Path,
) -> Result<serde_json::Value, String> {
    let _ = std::fs::remove_dir_all(dir);
    let exe = std::env::current_exe().map_err(|e| format!("cannot find the phasma binary: {e}"))?;
    let mut cmd = Command::new(exe);
    cmd.arg("--quiet")
        .arg("run")
        .arg(base_scene(c.scene))
        .arg("-o")
        .arg(dir)
        .arg("--threads")
        .arg(threads.to_string());
    for s in &c.sets {
        cmd.arg("--set").arg(s);
    }
    let out = cmd
        .output()
        .map_err(|e| format!("cannot start a matrix run: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "{} {:?}: {}",
            c.scene,
            c.sets,
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let summary = find_summary(dir).ok_or_else(|| format!("{}: no summary.json", dir.display()))?;
    let text =
        std::fs::read_to_string(&summary).map_err(|e| format!("{}: {e}", summary.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", summary.display()))
}

fn find_summary(dir: &Path) -> Option<PathBuf> {
    let direct = dir.join("summary.json");
    if direct.exists() {
        return Some(direct);
    }
    std::fs::read_dir(dir)
        .ok()?
        .flatten()
        .map(|e| e.path().join("summary.json"))
        .find(|p| p.exists())
}

fn num(j: &serde_json::Value) -> f64 {
    j.as_f64().unwrap_or(f64::NAN)
}

/// The solver rows; KH errors are filled in once the reference (highest resolution) is known.
fn solver_rows(quick: bool, threads: usize, dir: &Path) -> Result<Vec<Row>, String> {
    let cases = solver_cases(quick);
    let mut rows = Vec::new();
    let mut amplitudes = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        eprintln!(
            "[{}/{}] {} {} {} {}",
            k + 1,
            cases.len(),
            c.scene,
            c.resolution,
            c.kernel,
            c.timestepping
        );
        let j = run_solver_case(c, threads, &dir.join("run"))?;
        let a = &j["against_analytic"];
        let (error_name, error) = match c.scene {
            "sod-1d" | "sod-3d" => ("L1_density", num(&a["L1_density"])),
            "sedov-3d" => (
                "shock_radius_relative_error",
                num(&a["shock_radius_relative_error"]).abs(),
            ),
            "dustywave-one-fluid" | "dustywave-two-fluid" => (
                "largest_L1_over_amplitude",
                ["rho_gas", "rho_dust", "v_gas", "v_dust"]
                    .iter()
                    .map(|q| num(&a[format!("L1_{q}_over_amplitude")]))
                    .fold(0.0, f64::max),
            ),
            "polytrope" => (
                "density_profile_error_over_rho_c",
                num(&a["density_profile_error_over_rho_c"]),
            ),
            _ => ("growth_rate_error", f64::NAN),
        };
        amplitudes.push((num(&a["mode_amplitude"]), num(&j["time"])));
        rows.push(Row {
            kind: "solver".into(),
            scene: c.scene.into(),
            resolution: c.resolution,
            particles: j["particles"].as_u64().unwrap_or(0),
            kernel: c.kernel.into(),
            timestepping: c.timestepping.into(),
            mode: c.variant.clone(),
            backend: "cpu".into(),
            image: 0,
            wall_seconds: num(&j["wall_seconds"]),
            updates: num(&j["particle_updates"]),
            updates_per_second: num(&j["particle_updates_per_second"]),
            ns_per_update: num(&j["ns_per_particle_update"]),
            peak_bytes: num(&j["peak_memory_bytes"]),
            steps: num(&j["steps"]),
            error_name: error_name.into(),
            error,
            mass_error: f64::NAN,
        });
    }
    // Kelvin–Helmholtz: against the highest resolution of the same kernel and mode.
    let reference: BTreeMap<(String, String), (usize, f64)> = rows
        .iter()
        .zip(&amplitudes)
        .filter(|(r, _)| r.scene == "kelvin-helmholtz")
        .fold(BTreeMap::new(), |mut m, (r, &(amp, _))| {
            let key = (r.kernel.clone(), r.timestepping.clone());
            let e = m.entry(key).or_insert((0, f64::NAN));
            if r.resolution > e.0 {
                *e = (r.resolution, amp);
            }
            m
        });
    for (r, &(amp, t)) in rows.iter_mut().zip(&amplitudes) {
        if r.scene == "kelvin-helmholtz" {
            let (res, amp_ref) = reference[&(r.kernel.clone(), r.timestepping.clone())];
            // The reference itself has no error: its row is dropped below.
            r.error = if r.resolution == res {
                f64::NAN
            } else {
                (amp / amp_ref).ln().abs() / t
            };
        }
    }
    rows.retain(|r| !(r.scene == "kelvin-helmholtz" && r.error.is_nan()));
    Ok(rows)
}

/// Averages `fine` (a multiple of `width` on a side) down to `width` pixels.
fn downsample(fine: &Grid, width: usize) -> Vec<f64> {
    let f = fine.width / width;
    let mut out = vec![0.0; width * width];
    for j in 0..fine.height {
        for i in 0..fine.width {
            out[(j / f) * width + i / f] += fine.data[j * fine.width + i] / (f * f) as f64;
        }
    }
    out
}

fn render_rows(quick: bool) -> Result<Vec<Row>, String> {
    let (counts, sizes): (&[usize], &[usize]) = if quick {
        (&[10_000, 30_000], &[128, 256])
    } else {
        (&[100_000, 1_000_000, 10_000_000], &[512, 1024, 2048])
    };
    let extent = [-3.0, 3.0];
    let largest = *sizes.last().expect("sizes");
    // The GPU where there is one; on a software adapter (lavapipe, a CPU Vulkan: tens of times
    // slower than the CPU renderer) only the smallest cases of the full matrix.
    #[cfg(feature = "gpu")]
    let gpu = phasma_render::gpu::shared(true)
        .ok()
        .map(|g| g.adapter().software);
    #[cfg(not(feature = "gpu"))]
    let gpu: Option<bool> = None;
    let mut rows = Vec::new();
    for &n in counts {
        let (x, y, z, h, mass) = phasma_render::plummer::plummer(n);
        let m = vec![mass; n];
        let p = phasma_render::Particles::new_3d(&x, &y, &z, &m, &h);
        let draw = |size: usize, mode: Mode, backend: Backend| -> Result<(Grid, f64), String> {
            let view = View::new(extent, extent, size, size);
            let opts = RenderOptions {
                mode,
                backend,
                ..RenderOptions::default()
            };
            let t0 = Instant::now();
            let g = phasma_render::column_density(&p, &view, &opts).map_err(|e| e.to_string())?;
            Ok((g, t0.elapsed().as_secs_f64()))
        };
        eprintln!("render reference: {n} particles, exact, {largest}²");
        let (reference, _) = draw(largest, Mode::Exact, Backend::Cpu)?;
        for &size in sizes {
            let ref_here = downsample(&reference, size);
            let ref_total: f64 = ref_here.iter().sum();
            let mut backends = vec![(Backend::Cpu, "cpu")];
            match gpu {
                Some(software) if !software || quick || (n <= 100_000 && size <= 1024) => {
                    backends.push((Backend::Gpu, "gpu"))
                }
                _ => {}
            }
            for (backend, bname) in backends {
                for (mode, name) in [(Mode::Fast, "fast"), (Mode::Exact, "exact")] {
                    if size == largest && mode == Mode::Exact && backend == Backend::Cpu {
                        continue; // the reference itself
                    }
                    eprintln!("render: {n} particles, {name}, {size}², {bname}");
                    if backend == Backend::Gpu {
                        draw(size, mode, backend)?; // the upload and pipelines, once
                    }
                    let (g, seconds) = draw(size, mode, backend)?;
                    let l1: f64 = g
                        .data
                        .iter()
                        .zip(&ref_here)
                        .map(|(a, b)| (a - b).abs())
                        .sum::<f64>()
                        / ref_total;
                    let total: f64 = g.data.iter().sum();
                    rows.push(Row {
                        kind: "render".into(),
                        scene: "plummer".into(),
                        resolution: size,
                        particles: n as u64,
                        mode: name.into(),
                        backend: bname.into(),
                        image: size,
                        wall_seconds: seconds,
                        updates: f64::NAN,
                        updates_per_second: n as f64 / seconds,
                        ns_per_update: seconds * 1e9 / n as f64,
                        peak_bytes: f64::NAN,
                        steps: f64::NAN,
                        error_name: "L1_over_pixels".into(),
                        error: l1,
                        // Against the converged image's (kernels spill over the image's edges, so
                        // the mass of the particles inside is not the reference).
                        mass_error: (total - ref_total).abs() / ref_total,
                        ..Row::default()
                    });
                }
            }
        }
    }
    Ok(rows)
}

/// PHANTOM's measured runs of the matrix's set-ups on this machine kind (copied unchanged from
/// the team's `shared/reference/phantom-runs.csv`; its README says how they were taken): drawn
/// as their own series beside ours.
const PHANTOM_RUNS: &str = include_str!("../../bench/phantom-runs.csv");

/// One PHANTOM run: scene, kernel, timestepping, particles, whole-process wall time, in-loop µs
/// per particle step (or update), the error's name and value (NaN where not measured).
struct PhantomRun {
    scene: String,
    kernel: String,
    timestepping: String,
    particles: f64,
    wall_seconds: f64,
    in_loop_us: f64,
    error_name: String,
    error: f64,
}

fn phantom_runs() -> Vec<PhantomRun> {
    let mut lines = PHANTOM_RUNS.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(scene), Some(kernel), Some(ts), Some(n), Some(wall), Some(us), Some(en), Some(e)) = (
        col("scene"),
        col("kernel"),
        col("timestepping"),
        col("particles"),
        col("wall_seconds"),
        col("in_loop_us_per_particle_step"),
        col("error_name"),
        col("error"),
    ) else {
        return Vec::new();
    };
    lines
        .filter_map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            let num = |k: usize| {
                f.get(k)
                    .and_then(|v| v.parse::<f64>().ok())
                    .unwrap_or(f64::NAN)
            };
            (f.len() >= header.len()).then(|| PhantomRun {
                scene: f[scene].into(),
                kernel: f[kernel].into(),
                timestepping: f[ts].into(),
                particles: num(n),
                wall_seconds: num(wall),
                in_loop_us: num(us),
                error_name: f[en].into(),
                error: num(e),
            })
        })
        .collect()
}

/// Series from (label → points), in label order.
fn to_series(map: BTreeMap<String, Vec<(f64, f64)>>) -> Vec<Series> {
    map.into_iter()
        .map(|(label, points)| Series { label, points })
        .collect()
}

/// The charts: per solver scene, error against wall time with one line per kernel and mode
/// across resolutions (a Pareto chart); the same for the renderer (one line per particle count
/// and mode across image sizes); and the cost per particle update against N.
fn charts(rows: &[Row], dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut written = Vec::new();
    let phantom = phantom_runs();
    let mut save = |c: &Chart, name: &str| -> Result<(), String> {
        let img = chart(c, 1000).map_err(|e| format!("{name}: {e}"))?;
        let path = dir.join(name);
        phasma_render::output::write_png(&path, &img).map_err(|e| format!("{name}: {e}"))?;
        written.push(path);
        Ok(())
    };
    let scenes: Vec<String> = rows
        .iter()
        .filter(|r| r.kind == "solver")
        .map(|r| r.scene.clone())
        .fold(Vec::new(), |mut v, s| {
            if !v.contains(&s) {
                v.push(s);
            }
            v
        });
    for scene in &scenes {
        let mut series: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
        let mut error_name = String::new();
        for r in rows.iter().filter(|r| &r.scene == scene) {
            error_name = r.error_name.clone();
            let variant = if r.mode.is_empty() {
                String::new()
            } else {
                format!(", {}", r.mode)
            };
            series
                .entry(format!("{}, {}{variant}", r.kernel, r.timestepping))
                .or_default()
                .push((r.wall_seconds, r.error));
        }
        // PHANTOM's runs of the same set-up with the same error measure (whole process, its
        // dumps included, as ours are whole `phasma run` processes).
        for p in phantom
            .iter()
            .filter(|p| &p.scene == scene && p.error_name == error_name && p.error.is_finite())
        {
            series
                .entry(format!("PHANTOM: {}, {}", p.kernel, p.timestepping))
                .or_default()
                .push((p.wall_seconds, p.error));
        }
        save(
            &Chart {
                series: to_series(series),
                log_x: true,
                log_y: true,
                lines_only: false,
                annotation: Annotation {
                    title: format!("{scene}: error against wall time (each line: its resolutions)"),
                    ..Annotation::new("wall time [s]", &error_name, "")
                },
            },
            &format!("pareto_{scene}.png"),
        )?;
    }
    let mut cost: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for r in rows
        .iter()
        .filter(|r| r.kind == "solver" && r.kernel == "quintic")
    {
        cost.entry(format!("{}, {}", r.scene, r.timestepping))
            .or_default()
            .push((r.particles as f64, r.ns_per_update));
    }
    // PHANTOM's own step timer per particle step (per update with individual steps), where
    // measured, for the scenes the matrix runs.
    for p in phantom
        .iter()
        .filter(|p| p.in_loop_us.is_finite() && scenes.contains(&p.scene))
    {
        cost.entry(format!(
            "PHANTOM: {}, {} ({}, in-loop)",
            p.scene, p.timestepping, p.kernel
        ))
        .or_default()
        .push((p.particles, p.in_loop_us * 1e3));
    }
    save(
        &Chart {
            series: to_series(cost),
            log_x: true,
            log_y: true,
            lines_only: false,
            annotation: Annotation {
                title: "cost per particle update against N (ours: M6 quintic)".into(),
                ..Annotation::new("particles N", "ns per particle update", "")
            },
        },
        "cost_per_update.png",
    )?;
    let mut render: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.kind == "render") {
        render
            .entry(format!(
                "N = {:.0e}, {} ({})",
                r.particles as f64, r.mode, r.backend
            ))
            .or_default()
            .push((r.wall_seconds, r.error));
    }
    if !render.is_empty() {
        save(
            &Chart {
                series: to_series(render),
                log_x: true,
                log_y: true,
                lines_only: false,
                annotation: Annotation {
                    title: "renderer: L1 error against time per frame (each line: image sizes)"
                        .into(),
                    ..Annotation::new("time per frame [s]", "L1 over pixels", "")
                },
            },
            "pareto_renderer.png",
        )?;
    }
    Ok(written)
}

/// The markdown tables of the results (for BENCHMARKS.md).
fn tables(rows: &[Row]) -> String {
    let mut md = String::new();
    md.push_str("| scene | N | kernel | timestepping | wall [s] | steps | ns / update | peak bytes / particle | error |\n|---|---|---|---|---|---|---|---|---|\n");
    for r in rows.iter().filter(|r| r.kind == "solver") {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.3} | {:.0} | {:.0} | {:.0} | {} = {:.3e} |",
            r.scene,
            r.particles,
            r.kernel,
            r.timestepping,
            r.wall_seconds,
            r.steps,
            r.ns_per_update,
            r.peak_bytes / r.particles.max(1) as f64,
            r.error_name,
            r.error
        );
    }
    md.push_str("\n| particles | image | mode | backend | time per frame [s] | L1 over pixels | mass error |\n|---|---|---|---|---|---|---|\n");
    for r in rows.iter().filter(|r| r.kind == "render") {
        let _ = writeln!(
            md,
            "| {} | {}² | {} | {} | {:.4} | {:.3e} | {:.2e} |",
            r.particles, r.image, r.mode, r.backend, r.wall_seconds, r.error, r.mass_error
        );
    }
    md
}

/// Reads a results.csv written by [`run`] back into rows (empty cells are NaN).
fn read_csv(path: &Path) -> Result<Vec<Row>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    if lines.next() != Some(HEADER) {
        return Err(format!(
            "{}: not a results.csv of this version (the header differs)",
            path.display()
        ));
    }
    lines
        .enumerate()
        .map(|(k, line)| {
            let f: Vec<&str> = line.split(',').collect();
            let bad = |what: &str| format!("{} line {}: {what}", path.display(), k + 2);
            if f.len() != 18 {
                return Err(bad("expected 18 fields"));
            }
            let real = |i: usize| -> Result<f64, String> {
                if f[i].is_empty() {
                    Ok(f64::NAN)
                } else {
                    f[i].parse()
                        .map_err(|_| bad(&format!("'{}' is not a number", f[i])))
                }
            };
            let int = |i: usize| -> Result<u64, String> {
                f[i].parse()
                    .map_err(|_| bad(&format!("'{}' is not a count", f[i])))
            };
            Ok(Row {
                kind: f[0].into(),
                scene: f[1].into(),
                resolution: int(2)? as usize,
                particles: int(3)?,
                kernel: f[4].into(),
                timestepping: f[5].into(),
                mode: f[6].into(),
                backend: f[7].into(),
                image: int(8)? as usize,
                wall_seconds: real(9)?,
                updates: real(10)?,
                updates_per_second: real(11)?,
                ns_per_update: real(12)?,
                peak_bytes: real(13)?,
                steps: real(14)?,
                error_name: f[15].into(),
                error: real(16)?,
                mass_error: real(17)?,
            })
        })
        .collect()
}

/// Where and when the matrix was measured (kept beside results.csv as run.json).
fn provenance(quick: bool, threads: usize) -> serde_json::Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let commit = Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    let date = Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    serde_json::json!({
        "cpu": cpu,
        "cores": cores,
        "commit": commit,
        "finished": date,
        "threads": threads,
        "command": format!("phasma bench matrix{} --threads {threads}", if quick { " --quick" } else { "" }),
    })
}

/// The markdown summary: provenance, the charts (linked relative to `links`) and the tables.
fn summary(run: &serde_json::Value, rows: &[Row], links: &str) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "Measured with `{}` on {} ({} cores), commit {}, finished {}; every solver run is `phasma run` in its own process, outputs off; renders in one process.\n",
        run["command"].as_str().unwrap_or("?"),
        run["cpu"].as_str().unwrap_or("?"),
        run["cores"],
        run["commit"].as_str().unwrap_or("?"),
        run["finished"].as_str().unwrap_or("?"),
    );
    for chart in [
        "pareto_sod-1d",
        "pareto_sod-3d",
        "pareto_sedov-3d",
        "pareto_kelvin-helmholtz",
        "pareto_renderer",
        "cost_per_update",
    ] {
        let _ = writeln!(md, "![{chart}]({links}{chart}.png)");
    }
    md.push('\n');
    md.push_str(&tables(rows));
    md
}

const START: &str = "<!-- bench-matrix:start (written by phasma bench matrix --benchmarks) -->";
const END: &str = "<!-- bench-matrix:end -->";

/// Replaces the text between the markers in `file` (appending them if absent).
fn update_benchmarks(file: &Path, section: &str) -> Result<(), String> {
    let text = std::fs::read_to_string(file).map_err(|e| format!("{}: {e}", file.display()))?;
    let new = match (text.find(START), text.find(END)) {
        (Some(a), Some(b)) if b > a => {
            format!("{}{START}\n{section}{}", &text[..a], &text[b..])
        }
        _ => format!("{text}\n{START}\n{section}{END}\n"),
    };
    crate::output::write_text_atomic(file, &new)
}

/// Runs the matrix (or, with `from`, reads an earlier results.csv) and writes `results.csv`,
/// `run.json`, the charts, `tables.md` and `SUMMARY.md` into `dir`; with `benchmarks`, also the
/// summary into that file between its bench-matrix markers.
pub fn run(
    quick: bool,
    threads: usize,
    dir: &Path,
    from: Option<&Path>,
    benchmarks: Option<&Path>,
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let run_json = dir.join("run.json");
    let rows = match from {
        Some(csv) => read_csv(csv)?,
        None => {
            let work =
                std::env::temp_dir().join(format!("phasma-bench-matrix-{}", std::process::id()));
            let mut rows = solver_rows(quick, threads, &work)?;
            let _ = std::fs::remove_dir_all(&work);
            rows.extend(render_rows(quick)?);
            let mut csv = String::from(HEADER);
            csv.push('\n');
            for r in &rows {
                csv.push_str(&r.csv());
                csv.push('\n');
            }
            crate::output::write_text_atomic(&dir.join("results.csv"), &csv)?;
            let prov = serde_json::to_string_pretty(&provenance(quick, threads))
                .map_err(|e| e.to_string())?;
            crate::output::write_text_atomic(&run_json, &prov)?;
            rows
        }
    };
    // The provenance of the measurement: run.json beside the CSV it came from.
    let prov_path = from
        .and_then(|csv| csv.parent())
        .map_or(run_json.clone(), |d| d.join("run.json"));
    let prov: serde_json::Value = std::fs::read_to_string(&prov_path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_else(|| provenance(quick, threads));
    let charts = charts(&rows, dir)?;
    crate::output::write_text_atomic(&dir.join("tables.md"), &tables(&rows))?;
    crate::output::write_text_atomic(&dir.join("SUMMARY.md"), &summary(&prov, &rows, ""))?;
    if let Some(file) = benchmarks {
        // Links from the file's folder to the charts.
        let base = file.parent().unwrap_or(Path::new("."));
        let rel = dir
            .strip_prefix(base)
            .map(|p| format!("{}/", p.display()))
            .unwrap_or_else(|_| format!("{}/", dir.display()));
        update_benchmarks(file, &summary(&prov, &rows, &rel))?;
    }
    println!(
        "{} runs: {}, {} charts, tables.md and SUMMARY.md in {}",
        rows.len(),
        dir.join("results.csv").display(),
        charts.len(),
        dir.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::phantom_runs;

    #[test]
    fn phantom_runs_are_read_with_their_errors_and_timers() {
        let runs = phantom_runs();
        assert_eq!(runs.len(), 7, "one per data row of bench/phantom-runs.csv");
        let tubes: Vec<(f64, f64, f64)> = runs
            .iter()
            .filter(|r| r.scene == "sod-3d" && r.error.is_finite())
            .map(|r| (r.particles, r.wall_seconds, r.error))
            .collect();
        assert_eq!(
            tubes,
            vec![(20736.0, 16.7, 1.5613e-2), (41472.0, 68.46, 7.46e-3)]
        );
        let timed: Vec<f64> = runs
            .iter()
            .filter(|r| r.in_loop_us.is_finite())
            .map(|r| r.in_loop_us)
            .collect();
        assert_eq!(timed, vec![9.57, 7.42, 10.84]);
        assert!(
            runs.iter()
                .all(|r| r.error_name.is_empty() || r.error.is_finite())
        );
    }
}
