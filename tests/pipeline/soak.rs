//! A soak test: a long run writing frames every few steps and snapshots often, for a bounded time
//! (`PHASMA_SOAK_SECONDS`, default 20), while its resident memory is sampled: it must stay flat
//! (memory that grows with the steps, as the diagnostics' history once did at 5.7 MB/s, fails
//! it). A rerun recording is left out: the rerun SDK's buffers take some 25 MB over the first
//! ~20 s before they level off, which this short a test cannot tell from a leak.

use crate::common::fresh_dir;
use std::process::Command;
use std::time::{Duration, Instant};

/// The resident memory of a process, in bytes (Linux: /proc/PID/status).
fn resident_bytes(pid: u32) -> Option<f64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let kb: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kb * 1024.0)
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn a_long_run_with_many_frames_and_snapshots_keeps_its_memory_flat() {
    if !std::path::Path::new("/proc/self/status").exists() {
        eprintln!("no /proc here: the soak test needs Linux's process status");
        return;
    }
    let seconds: f64 = std::env::var("PHASMA_SOAK_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20.0);
    let dir = fresh_dir("soak");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_phasma"));
    cmd.args(["--quiet", "run", "sod", "--threads", "1", "-o"])
        .arg(&dir);
    for set in [
        "setup.nx_left=64",
        "time.t_end=1e4",
        "time.max_steps=1000000000",
        "output.render_every=0",
        "output.render_every_steps=10",
        "output.dump_every=0.05",
        "output.max_files=100000000",
        "output.movie=false",
        "output.energy_plot=false",
    ] {
        cmd.args(["--set", set]);
    }
    let mut child = cmd.spawn().expect("start phasma");
    let pid = child.id();
    let t0 = Instant::now();
    let mut samples = Vec::new();
    while t0.elapsed().as_secs_f64() < seconds {
        std::thread::sleep(Duration::from_millis(100));
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        if let Some(r) = resident_bytes(pid) {
            samples.push(r);
        }
    }
    let status = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let exit = child.wait().unwrap();
    assert_eq!(exit.code(), Some(130));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let (frames, snapshots) = (
        summary["outputs"]["frames"].as_u64().unwrap(),
        summary["outputs"]["snapshots"].as_u64().unwrap(),
    );
    let steps = summary["steps"].as_u64().unwrap();
    // Enough work that a leak per step, frame or snapshot would show.
    assert!(
        steps > 1000 && frames > 100 && snapshots > 50,
        "{steps} steps, {frames} frames, {snapshots} snapshots"
    );
    // After a warm-up (the first quarter), the last quarter's median against the second's.
    let q = samples.len() / 4;
    let (early, late) = (median(&samples[q..2 * q]), median(&samples[3 * q..]));
    let growth = late - early;
    eprintln!(
        "soak: {steps} steps, {frames} frames, {snapshots} snapshots in {seconds} s; resident \
         {:.1} MB → {:.1} MB",
        early / 1e6,
        late / 1e6
    );
    assert!(
        growth < 4e6,
        "memory grew by {:.1} MB over the run ({:.1} MB → {:.1} MB)",
        growth / 1e6,
        early / 1e6,
        late / 1e6
    );
}
