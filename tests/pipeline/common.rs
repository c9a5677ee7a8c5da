//! Helpers shared by the pipeline tests.

use phasma::pipeline::{RunRequest, RunSummary};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

/// A fresh, empty folder for one test's outputs.
pub fn fresh_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("pipeline")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create the test folder");
    dir
}

/// Runs `scene` with the overrides into `out`, on 2 threads, without a progress bar.
pub fn run(scene: &str, sets: &[&str], out: &std::path::Path) -> RunSummary {
    try_run(scene, sets, out).unwrap_or_else(|e| panic!("run {scene} failed: {e}"))
}

pub fn try_run(scene: &str, sets: &[&str], out: &std::path::Path) -> Result<RunSummary, String> {
    let stop = AtomicBool::new(false);
    phasma::pipeline::run(
        &RunRequest {
            scene: scene.into(),
            sets: sets.iter().map(|s| s.to_string()).collect(),
            out: Some(out.to_path_buf()),
            threads: Some(2),
            ..RunRequest::default()
        },
        &stop,
    )
}

/// A small 1D Sod tube to t = 0.05: snapshots every 0.025, frames every 0.01.
pub const SMALL_SOD: &[&str] = &[
    "setup.nx_left=256",
    "time.t_end=0.05",
    "output.dump_every=0.025",
    "output.render_every=0.01",
];
