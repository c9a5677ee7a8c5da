//! `phasma bench pipeline` and `phasma bench timesteps`: whole `phasma run`s timed, with and
//! without outputs, with global and individual timesteps.

use std::time::Instant;

/// The settings that turn every output off.
const NO_OUTPUTS: [&str; 4] = [
    "output.render_every=0",
    "output.render_every_steps=0",
    "output.dump_every=0",
    "output.movie=false",
];

/// Runs `scene` with `sets` then `extra` into a fresh `dir`; returns the wall time and the
/// run's summary.json.
fn timed_run(
    scene: &str,
    sets: &[String],
    extra: &[String],
    dir: &std::path::Path,
    threads: usize,
) -> Result<(f64, serde_json::Value), String> {
    use crate::pipeline::{RunRequest, run};
    let stop = std::sync::atomic::AtomicBool::new(false);
    let _ = std::fs::remove_dir_all(dir);
    let mut all = sets.to_vec();
    all.extend_from_slice(extra);
    let t0 = Instant::now();
    let summary = run(
        &RunRequest {
            scene: scene.into(),
            sets: all,
            out: Some(dir.to_path_buf()),
            threads: Some(threads),
            ..RunRequest::default()
        },
        &stop,
    )?;
    Ok((t0.elapsed().as_secs_f64(), summary.json))
}

/// `phasma bench pipeline`: the wall time of a scene run with its default outputs (renders,
/// snapshots, movies) against the same run with none, medians of `runs` alternating runs in this
/// process. Prints both and the overhead ratio.
pub fn pipeline_overhead(
    scene: &str,
    sets: &[String],
    runs: usize,
    threads: usize,
) -> Result<(), String> {
    let dir = std::env::temp_dir().join("phasma-bench-pipeline");
    let quiet: Vec<String> = NO_OUTPUTS.iter().map(|s| s.to_string()).collect();
    let timed = |extra: &[String]| timed_run(scene, sets, extra, &dir, threads);
    let (mut with, mut without) = (Vec::new(), Vec::new());
    let mut last = serde_json::Value::Null;
    for _ in 0..runs.max(1) {
        let (t, json) = timed(&[])?;
        with.push(t);
        last = json;
        without.push(timed(&quiet)?.0);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (w, wo) = (median(&mut with), median(&mut without));
    let _ = std::fs::remove_dir_all(&dir);
    println!(
        "{scene}: {} particles, {} steps, {} frames, {} snapshots, {threads} threads",
        last["particles"], last["steps"], last["outputs"]["frames"], last["outputs"]["snapshots"]
    );
    println!(
        "wall with the default outputs {w:.3} s, without {wo:.3} s (medians of {}): overhead {:+.1}%",
        with.len(),
        100.0 * (w / wo - 1.0)
    );
    println!(
        "output thread busy {:.3} s; solver waiting on or copying for it {:.3} s",
        last["output_overhead"]["output_thread_busy_seconds"]
            .as_f64()
            .unwrap_or(f64::NAN),
        last["output_overhead"]["solver_handoff_seconds"]
            .as_f64()
            .unwrap_or(f64::NAN)
    );
    Ok(())
}

/// `phasma bench timesteps`: a scene run with the global step and with individual timesteps (no
/// outputs), alternating `runs` times; prints the median wall times, the speed-up, the particle
/// updates, each run's errors against the analytic solution and energy conservation, and the
/// individual run's particles per bin.
pub fn timesteps(scene: &str, sets: &[String], runs: usize, threads: usize) -> Result<(), String> {
    let dir = std::env::temp_dir().join("phasma-bench-timesteps");
    let timed = |mode: &str| {
        let mut extra: Vec<String> = NO_OUTPUTS.iter().map(|s| s.to_string()).collect();
        extra.push(format!("time.timestepping={mode}"));
        timed_run(scene, sets, &extra, &dir, threads)
    };
    let (mut global, mut individual) = (Vec::new(), Vec::new());
    let (mut jg, mut ji) = (serde_json::Value::Null, serde_json::Value::Null);
    for _ in 0..runs.max(1) {
        let (t, j) = timed("global")?;
        global.push(t);
        jg = j;
        let (t, j) = timed("individual")?;
        individual.push(t);
        ji = j;
    }
    let _ = std::fs::remove_dir_all(&dir);
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (tg, ti) = (median(&mut global), median(&mut individual));
    println!(
        "{scene}: {} particles, {threads} threads, medians of {} alternating runs",
        jg["particles"],
        global.len()
    );
    for (name, t, j) in [("global", tg, &jg), ("individual", ti, &ji)] {
        println!(
            "{name:>10}: wall {t:.3} s, {} steps, {} substeps, {} particle updates ({:.0} ns each), energy error {:.3e}, momentum {:.3e}",
            j["steps"],
            j["timestepping"]["substeps"],
            j["particle_updates"],
            j["ns_per_particle_update"].as_f64().unwrap_or(f64::NAN),
            j["conservation"]["energy_change_over_abs_initial"]
                .as_f64()
                .unwrap_or(f64::NAN),
            j["conservation"]["momentum_change_over_sum_m_abs_v"]
                .as_f64()
                .unwrap_or(f64::NAN),
        );
        println!("{:>10}  against analytic: {}", "", j["against_analytic"]);
    }
    println!(
        "individual / global wall time {:.3} (speed-up {:.2}×); updates {:.3} of the global run's; limiter woke {} particles",
        ti / tg,
        tg / ti,
        ji["particle_updates"].as_f64().unwrap_or(f64::NAN)
            / jg["particle_updates"].as_f64().unwrap_or(f64::NAN),
        ji["timestepping"]["woken_by_limiter"]
    );
    println!(
        "particles per bin at the start of each block (bin b: step = block / 2^b): {}",
        ji["timestepping"]["particles_per_bin_each_block"]
    );
    Ok(())
}
