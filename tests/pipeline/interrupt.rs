//! Ctrl-C (SIGINT) ends a run cleanly with a final snapshot that reads back.

use crate::common::fresh_dir;
use phasma::output::snapshot;
use std::process::Command;
use std::time::{Duration, Instant};

#[test]
fn sigint_leaves_a_readable_final_snapshot() {
    let dir = fresh_dir("sigint");
    // A run far too long to finish: 3D Sedov to t = 10.
    let mut child = Command::new(env!("CARGO_BIN_EXE_phasma"))
        .args([
            "--quiet",
            "run",
            "sedov",
            "--set",
            "setup.nx=16",
            "--set",
            "time.t_end=10",
            "--set",
            "output.render_every=0",
            "--threads",
            "1",
            "-o",
        ])
        .arg(&dir)
        .spawn()
        .expect("start phasma");
    // Wait for the first snapshot (t = 0), then some steps.
    let t0 = Instant::now();
    while !dir.join("sedov_00000.h5").exists() {
        assert!(t0.elapsed() < Duration::from_secs(60), "no first snapshot");
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(500));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let exit = child.wait().unwrap();
    assert_eq!(exit.code(), Some(130), "interrupted runs exit with 130");
    let last = dir.join("sedov_00001.h5");
    let header = snapshot::read_header(&last).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        header.time > 0.0 && header.time < 10.0,
        "t = {}",
        header.time
    );
    let p = snapshot::read_particles::<glam::DVec3>(&last).unwrap();
    let first = snapshot::read_particles::<glam::DVec3>(&dir.join("sedov_00000.h5")).unwrap();
    assert_eq!(p.len(), first.len());
    assert!(p.x.iter().all(|x| x.is_finite()));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["ending"], "interrupted");
}
