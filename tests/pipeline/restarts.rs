//! A property of the restart path: a run stopped at a random moment (as Ctrl-C or SIGTERM stop
//! it) and restarted from its final snapshot ends in the same state, bit for bit, as the run
//! that was never stopped, and writes the same `.ev` files byte for byte (the sinks' too).

use crate::common::{fresh_dir, run};
use phasma::output::snapshot;
use phasma::pipeline::{Ending, RunRequest, RunSummary};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Every `.ev` file in `dir`, by name.
fn ev_files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".ev"))
        .map(|n| (n.clone(), std::fs::read(dir.join(&n)).unwrap()))
        .collect()
}

fn request(scene: &str, sets: &[&str], out: &Path) -> RunRequest {
    RunRequest {
        scene: scene.into(),
        sets: sets.iter().map(|s| s.to_string()).collect(),
        out: Some(out.to_path_buf()),
        threads: Some(2),
        ..RunRequest::default()
    }
}

/// The same final state: the step state and every particle array.
fn same_final(a: &RunSummary, b: &RunSummary, label: &str) {
    let (pa, pb) = (
        a.last_snapshot.clone().unwrap(),
        b.last_snapshot.clone().unwrap(),
    );
    let (ha, hb) = (
        snapshot::read_header(&pa).unwrap(),
        snapshot::read_header(&pb).unwrap(),
    );
    assert_eq!(ha.state, hb.state, "{label}: step state");
    assert_eq!(ha.run_start, hb.run_start, "{label}: the run's start");
    macro_rules! particles {
        ($v:ty) => {{
            let (x, y) = (
                snapshot::read_particles::<$v>(&pa).unwrap(),
                snapshot::read_particles::<$v>(&pb).unwrap(),
            );
            assert_eq!(x.x, y.x, "{label}: positions");
            assert_eq!(x.v, y.v, "{label}: velocities");
            assert_eq!(x.h, y.h, "{label}: h");
            assert_eq!(x.u, y.u, "{label}: u");
            assert_eq!(x.alpha, y.alpha, "{label}: α");
            assert_eq!(x.dt_next, y.dt_next, "{label}: the particles' next steps");
        }};
    }
    match ha.dimension {
        1 => particles!(phasma::dim::V1),
        2 => particles!(glam::DVec2),
        _ => particles!(glam::DVec3),
    }
}

/// Stops `scene` after each of `trials` random delays within the uninterrupted run's wall time,
/// restarts it in its own folder, and compares. Returns how many trials were really stopped.
fn stopped_and_restarted(label: &str, scene: &str, sets: &[&str], trials: usize) -> usize {
    let full_dir = fresh_dir(&format!("{label}-whole"));
    let full = run(scene, sets, &full_dir);
    let wall = full.json["wall_seconds"].as_f64().unwrap();
    let full_ev = ev_files(&full_dir);
    assert!(!full_ev.is_empty());
    // Delays spread over the run (a fixed sequence: xorshift from a fixed seed).
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut stopped = 0;
    for trial in 0..trials {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let fraction = 0.05 + 0.9 * (state % 1000) as f64 / 1000.0;
        let delay = Duration::from_secs_f64(wall * fraction);
        let dir = fresh_dir(&format!("{label}-{trial}"));
        let stop = AtomicBool::new(false);
        let done = AtomicBool::new(false);
        let first = std::thread::scope(|s| {
            s.spawn(|| {
                let t0 = Instant::now();
                while t0.elapsed() < delay && !done.load(Ordering::SeqCst) {
                    std::thread::sleep(Duration::from_millis(1));
                }
                stop.store(true, Ordering::SeqCst);
            });
            let r = phasma::pipeline::run(&request(scene, sets, &dir), &stop);
            done.store(true, Ordering::SeqCst);
            r
        })
        .unwrap_or_else(|e| panic!("{label} {trial}: {e}"));
        let last = if first.ending == Ending::Interrupted {
            stopped += 1;
            // As a user restarts: from the final snapshot, into its own folder (the .ev goes on).
            let again = phasma::pipeline::run(
                &RunRequest {
                    restart: first.last_snapshot.clone(),
                    threads: Some(2),
                    ..RunRequest::default()
                },
                &AtomicBool::new(false),
            )
            .unwrap_or_else(|e| panic!("{label} {trial}: restart: {e}"));
            assert_eq!(again.ending, Ending::Finished);
            again
        } else {
            first
        };
        let what = format!("{label}, stopped after {:.0} ms", delay.as_secs_f64() * 1e3);
        same_final(&full, &last, &what);
        let ev = ev_files(&dir);
        assert_eq!(
            ev.keys().collect::<Vec<_>>(),
            full_ev.keys().collect::<Vec<_>>(),
            "{what}: the .ev files"
        );
        for (name, bytes) in &full_ev {
            if ev[name] != *bytes {
                let (a, b) = (
                    String::from_utf8_lossy(bytes),
                    String::from_utf8_lossy(&ev[name]),
                );
                let row = a.lines().zip(b.lines()).position(|(x, y)| x != y);
                panic!(
                    "{what}: {name} differs from the uninterrupted run's (first at line {row:?}; \
                     {} against {} lines)",
                    a.lines().count(),
                    b.lines().count()
                );
            }
        }
    }
    stopped
}

#[test]
fn a_run_stopped_at_random_and_restarted_matches_the_whole_run_bit_for_bit() {
    // Global steps: a 1D shock tube with walls.
    let sod = [
        "setup.nx_left=200",
        "time.t_end=0.2",
        "output.dump_every=0.05",
        "output.render_every=0.05",
        "output.movie=false",
        "output.energy_plot=false",
    ];
    let stopped = stopped_and_restarted("stop-sod", "sod", &sod, 6);
    assert!(
        stopped >= 3,
        "only {stopped} of 6 runs were stopped before their end"
    );
    // Individual steps, sinks (each with its .ev) and accretion: a planet in a disc.
    let disc = [
        "setup.n=1500",
        "setup.accretion_radius=0.39",
        "time.t_end=0.8",
        "output.dump_every=0.2",
        // Blocks end at render times: short ones, so that stops land at many of them.
        "output.render_every=0.04",
        "render=[]",
        "output.energy_plot=false",
    ];
    let stopped = stopped_and_restarted("stop-planet-disc", "planet-disc", &disc, 5);
    assert!(
        stopped >= 2,
        "only {stopped} of 5 runs were stopped before their end"
    );
}
