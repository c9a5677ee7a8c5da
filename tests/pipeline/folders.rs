//! An output folder belongs to one run at a time: a second run (or render, or movie) is refused
//! while the first holds it, a killed run's temporary files and an earlier run's later frames
//! and snapshots are removed, and a movie is never made over a damaged frame.

use crate::common::{SMALL_SOD, fresh_dir, run, try_run};
use phasma::output::folder::{FolderLock, LOCK_NAME};
use phasma::output::movie;

fn names(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_folder_in_use_is_refused_naming_its_owner_and_free_again_after() {
    let dir = fresh_dir("folder-in-use");
    let held = FolderLock::take(&dir).unwrap();
    let e = try_run("sod", SMALL_SOD, &dir).map(|_| ()).unwrap_err();
    assert!(
        e.contains("in use by another phasma process")
            && e.contains(&format!("PID {}", std::process::id())),
        "{e}"
    );
    // Nothing was written into the folder by the refused run.
    assert_eq!(names(&dir), [LOCK_NAME]);
    let render = phasma::render_files::run(&phasma::render_files::RenderRequest {
        files: vec![dir.join("none.h5")],
        out: dir.clone(),
        ..Default::default()
    })
    .map(|_| ())
    .unwrap_err();
    assert!(
        render.contains("in use by another phasma process"),
        "{render}"
    );
    drop(held);
    run("sod", SMALL_SOD, &dir);
    assert!(
        !dir.join(LOCK_NAME).exists(),
        "the run removes its lock file when it ends"
    );
}

#[test]
fn a_stale_lock_and_a_killed_runs_temporary_files_are_cleared() {
    let dir = fresh_dir("folder-stale");
    // What kill -9 leaves: the lock file (no process holds its lock any more) and hidden
    // temporary files of a snapshot, a frame, a text file and a movie.
    std::fs::write(dir.join(LOCK_NAME), "4000000 gone-host\n").unwrap();
    let temporaries = [
        ".sod_00001.h5.tmp",
        ".density_00003.png.tmp4000000",
        ".summary.json.tmp4000000",
        ".density.tmp.mp4",
        ".density.frames.txt",
    ];
    for t in temporaries {
        std::fs::write(dir.join(t), b"partial").unwrap();
    }
    std::fs::write(dir.join(".notes"), b"the user's own hidden file").unwrap();
    std::fs::write(dir.join(".draft.tmp"), b"another program's temporary file").unwrap();
    run("sod", SMALL_SOD, &dir);
    let left = names(&dir);
    for t in temporaries {
        assert!(!left.iter().any(|n| n == t), "{t} is still there: {left:?}");
    }
    assert!(left.iter().any(|n| n == ".notes"), "{left:?}");
    assert!(left.iter().any(|n| n == ".draft.tmp"), "{left:?}");
    assert!(!left.iter().any(|n| n == LOCK_NAME), "{left:?}");
}

#[test]
fn a_reused_folder_keeps_no_frames_or_snapshots_of_a_longer_earlier_run() {
    let dir = fresh_dir("folder-reused");
    let long = run("sod", SMALL_SOD, &dir);
    assert_eq!(long.frames, 6);
    let short: Vec<&str> = SMALL_SOD
        .iter()
        .copied()
        .filter(|s| !s.starts_with("time.t_end"))
        .chain(["time.t_end=0.02"])
        .collect();
    let summary = run("sod", &short, &dir);
    assert_eq!(summary.frames, 3);
    for name in ["density", "velocity", "pressure"] {
        assert_eq!(movie::frames(&dir, name).unwrap().len(), 3, "{name}");
    }
    let snapshots: Vec<String> = names(&dir)
        .into_iter()
        .filter(|n| n.ends_with(".h5"))
        .collect();
    assert_eq!(snapshots.len(), summary.snapshots.len(), "{snapshots:?}");
    // `phasma movie` afterwards sees this run's frames only.
    let m = movie::make(&dir, "density", 10, false, usize::MAX).unwrap();
    assert_eq!(m.frames, 3);
}

#[test]
fn a_movie_over_a_damaged_frame_is_refused_naming_it() {
    let dir = fresh_dir("folder-damaged-frame");
    let sets: Vec<&str> = SMALL_SOD
        .iter()
        .copied()
        .chain(["output.movie=false"])
        .collect();
    run("sod", &sets, &dir);
    let frames = movie::frames(&dir, "density").unwrap();
    let bytes = std::fs::read(&frames[2]).unwrap();
    std::fs::write(&frames[2], &bytes[..bytes.len() / 2]).unwrap();
    for ffmpeg in [true, false] {
        let e = movie::make(&dir, "density", 10, ffmpeg, usize::MAX)
            .map(|_| ())
            .unwrap_err();
        assert!(
            e.contains("cannot read frame") && e.contains("density_00002.png"),
            "{e}"
        );
    }
    assert!(!dir.join("density.mp4").exists() && !dir.join("density.apng").exists());
}
