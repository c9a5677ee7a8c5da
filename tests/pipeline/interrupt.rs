//! Ctrl-C (SIGINT) and SIGTERM (what a scheduler sends before it kills a job) end a run cleanly
//! with a final snapshot that reads back.

use crate::common::fresh_dir;
use phasma::output::snapshot;
use std::process::Command;
use std::time::{Duration, Instant};

#[test]
fn sigint_leaves_a_readable_final_snapshot() {
    interrupted_by("INT", 130);
}

#[test]
fn sigterm_leaves_a_readable_final_snapshot_and_exits_143() {
    interrupted_by("TERM", 143);
}

/// Sends `signal` to a long run after its first steps: it must exit with `code` after a final
/// snapshot that reads back, its summary saying it was interrupted.
fn interrupted_by(signal: &str, code: i32) {
    let dir = fresh_dir(&format!("sig{}", signal.to_lowercase()));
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
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let exit = child.wait().unwrap();
    assert_eq!(
        exit.code(),
        Some(code),
        "SIG{signal}: interrupted runs exit with {code}"
    );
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

/// A file past the size limit (`ulimit -f`) is an error that names it: SIGXFSZ used to kill the
/// run without a word and leave its temporary file.
#[test]
fn a_file_past_the_size_limit_is_an_error_naming_it() {
    let dir = fresh_dir("sigxfsz");
    let o = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "ulimit -f 200; exec '{}' --quiet run sedov --set setup.nx=16 --set time.t_end=0.01 -o '{}'",
            env!("CARGO_BIN_EXE_phasma"),
            dir.display()
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("File too large") && err.contains("sedov_00000.h5"),
        "{err}"
    );
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

/// A second Ctrl-C exits at once; the files being written then are removed rather than left as
/// hidden temporary files. The second comes while the movies are made after the first (the
/// case that used to leave `.NAME.tmp.mp4` behind).
#[test]
fn a_second_ctrl_c_leaves_no_temporary_files() {
    second_signal_leaves_no_temporary_files("INT", 130);
}

/// The same for SIGTERM (a scheduler's second notice), which used to exit from inside the signal
/// handler and leave them.
#[test]
fn a_second_sigterm_leaves_no_temporary_files() {
    second_signal_leaves_no_temporary_files("TERM", 143);
}

fn second_signal_leaves_no_temporary_files(signal: &str, code: i32) {
    let dir = fresh_dir(&format!("sig{signal}-twice"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_phasma"))
        .args([
            "--quiet",
            "run",
            "sedov",
            "--set",
            "setup.nx=16",
            "--set",
            "time.t_end=1",
            "--set",
            "output.render_every=0.0002",
            "--set",
            "output.dump_every=0.002",
            "--threads",
            "1",
            "-o",
        ])
        .arg(&dir)
        .spawn()
        .expect("start phasma");
    let hidden = || -> Vec<String> {
        std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect()
    };
    let pid = child.id().to_string();
    let interrupt = || {
        let status = Command::new("kill")
            .args([&format!("-{signal}"), &pid])
            .status()
            .unwrap();
        assert!(status.success());
    };
    let t0 = Instant::now();
    while !dir.join("sedov_00002.h5").exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(60) && child.try_wait().unwrap().is_none(),
            "no third snapshot"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    interrupt();
    // The first movie's temporary file.
    let t1 = Instant::now();
    while !hidden()
        .iter()
        .any(|n| n.contains(".tmp.mp4") || n.contains(".apng.tmp"))
    {
        assert!(
            t1.elapsed() < Duration::from_secs(60),
            "no movie being made"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    interrupt();
    let exit = child.wait().unwrap();
    assert_eq!(exit.code(), Some(code));
    assert!(hidden().is_empty(), "left behind: {:?}", hidden());
}
