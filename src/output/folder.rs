//! An output folder, owned by one run at a time: a lock file naming the owner, the hidden
//! temporary files a killed run left behind, and the numbered outputs (frames, snapshots) an
//! earlier run left that this one would otherwise mix with its own.

use std::fs::File;
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The lock file's name inside an output folder.
pub const LOCK_NAME: &str = ".phasma.lock";

/// The regular files `dir/PREFIX_NNNNN.EXT` (five or more digits), with their numbers, in order.
pub fn numbered(dir: &Path, prefix: &str, ext: &str) -> Result<Vec<(usize, PathBuf)>, String> {
    let entries =
        std::fs::read_dir(dir).map_err(|e| format!("cannot list {}: {e}", dir.display()))?;
    let mut found: Vec<(usize, PathBuf)> = entries
        .filter_map(|e| e.ok())
        // Files only: a folder of that name is not a frame or snapshot to count or remove.
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let digits = name
                .strip_prefix(prefix)?
                .strip_prefix('_')?
                .strip_suffix(ext)?
                .strip_suffix('.')?;
            (digits.len() >= 5 && digits.bytes().all(|b| b.is_ascii_digit()))
                .then(|| Some((digits.parse().ok()?, e.path())))
                .flatten()
        })
        .collect();
    found.sort();
    Ok(found)
}

/// A folder held by this process: an advisory lock (`flock`) on `DIR/.phasma.lock`, which holds
/// the owner's PID and host. The kernel drops the lock when its process dies, so a lock file left
/// by a killed run is stale by construction (taken over, with a warning); one held by a live run
/// is refused. The file is removed when the lock is dropped (or the process exits at once).
pub struct FolderLock {
    path: PathBuf,
    _file: File,
    /// So that an immediate exit (a second Ctrl-C) removes the lock file too.
    _in_flight: phasma_render::output::InFlight,
}

impl FolderLock {
    /// Takes `dir` for this process, or says which process holds it.
    pub fn take(dir: &Path) -> Result<FolderLock, String> {
        let path = dir.join(LOCK_NAME);
        let fail = |e: std::io::Error| format!("cannot lock {}: {e}", path.display());
        // A few tries: another process may remove the file between our open and our lock.
        for _ in 0..8 {
            let mut file = File::options()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(fail)?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    let mut owner = String::new();
                    let _ = file.read_to_string(&mut owner);
                    return Err(format!(
                        "{} is in use by another phasma process ({}): two runs in one folder \
                         would mix their files; wait for it to finish, or write elsewhere with \
                         -o DIR",
                        dir.display(),
                        describe(owner.trim())
                    ));
                }
                Err(std::fs::TryLockError::Error(e))
                    if e.kind() == std::io::ErrorKind::Unsupported =>
                {
                    tracing::warn!(
                        "{}: this file system cannot lock files; nothing stops two runs from \
                         writing into {} at once",
                        path.display(),
                        dir.display()
                    );
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(fail(e)),
            }
            // Locked, but the file we hold must still be the one at the path (not one its
            // previous owner removed as we opened it).
            if !same_file(&file, &path) {
                continue;
            }
            let mut previous = String::new();
            let _ = file.read_to_string(&mut previous);
            if !previous.trim().is_empty() {
                tracing::warn!(
                    "{}: taking over the lock left by {}, which is no longer running",
                    dir.display(),
                    describe(previous.trim())
                );
            }
            file.set_len(0).map_err(fail)?;
            file.rewind().map_err(fail)?;
            writeln!(file, "{} {}", std::process::id(), host()).map_err(fail)?;
            file.flush().map_err(fail)?;
            let _in_flight = phasma_render::output::InFlight::new(&path);
            return Ok(FolderLock {
                path,
                _file: file,
                _in_flight,
            });
        }
        Err(format!(
            "cannot lock {}: it keeps being replaced by another process",
            path.display()
        ))
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Removed while still locked, so the next owner creates a fresh file.
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(unix)]
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_file: &File, path: &Path) -> bool {
    path.exists()
}

/// "PID 1234 on HOST" from a lock file's line "1234 HOST".
fn describe(owner: &str) -> String {
    let mut words = owner.split_whitespace();
    match (words.next(), words.next()) {
        (Some(pid), Some(host)) => format!("PID {pid} on {host}"),
        (Some(pid), None) => format!("PID {pid}"),
        _ => "PID unknown".into(),
    }
}

fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|h| h.trim().to_string())
        .ok()
        .filter(|h| !h.is_empty() && !h.contains(char::is_whitespace))
        .unwrap_or_else(|| "this host".into())
}

/// Removes the hidden temporary files (see `phasma_render::output::is_temporary`) a killed
/// process left in `dir`. Call it holding the folder's lock: then no live writer owns them.
pub fn remove_temporaries(dir: &Path) -> Result<usize, String> {
    let entries =
        std::fs::read_dir(dir).map_err(|e| format!("cannot list {}: {e}", dir.display()))?;
    let mut removed = 0;
    for e in entries.filter_map(|e| e.ok()) {
        let name = e.file_name().to_string_lossy().into_owned();
        if phasma_render::output::is_temporary(&name)
            && e.file_type().is_ok_and(|t| t.is_file())
            && std::fs::remove_file(e.path()).is_ok()
        {
            removed += 1;
        }
    }
    if removed > 0 {
        tracing::info!(
            "removed {removed} temporary file{} an interrupted process left in {}",
            plural(removed),
            dir.display()
        );
    }
    Ok(removed)
}

/// Removes an earlier run's frames that this run would mix with its own: those of its renders
/// numbered `first` or higher (`.png` and `.npy`). Returns how many, and logs them.
pub fn remove_later_frames(dir: &Path, renders: &[&str], first: usize) -> Result<usize, String> {
    let mut n = 0;
    for name in renders {
        for ext in ["png", "npy"] {
            n += remove(numbered(dir, name, ext)?, |k| k >= first)?;
        }
    }
    if n > 0 {
        tracing::info!(
            "removed {n} frame file{} of an earlier run from {} (numbered from {first}, where \
             this run's own go)",
            plural(n),
            dir.display()
        );
    }
    Ok(n)
}

/// Removes an earlier run's snapshots `RUN_NNNNN.h5` numbered above `last_kept` (all of them
/// with `None`): a restart continues the numbering after its snapshot. Returns how many, and
/// logs them.
pub fn remove_later_snapshots(
    dir: &Path,
    run_name: &str,
    last_kept: Option<usize>,
) -> Result<usize, String> {
    let n = remove(numbered(dir, run_name, "h5")?, |k| {
        last_kept.is_none_or(|last| k > last)
    })?;
    if n > 0 {
        tracing::info!(
            "removed {n} snapshot{} of an earlier run from {}{}",
            plural(n),
            dir.display(),
            last_kept.map_or(String::new(), |k| format!(" (numbered after {k})"))
        );
    }
    Ok(n)
}

fn remove(files: Vec<(usize, PathBuf)>, go: impl Fn(usize) -> bool) -> Result<usize, String> {
    let mut n = 0;
    for (k, path) in files {
        if go(k) {
            std::fs::remove_file(&path)
                .map_err(|e| format!("cannot remove {}: {e}", path.display()))?;
            n += 1;
        }
    }
    Ok(n)
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("phasma-folder-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_held_folder_is_refused_and_freed_when_dropped() {
        let dir = scratch("lock");
        let held = FolderLock::take(&dir).unwrap();
        let e = FolderLock::take(&dir).map(|_| ()).unwrap_err();
        assert!(
            e.contains(&format!("PID {}", std::process::id())) && e.contains("-o DIR"),
            "{e}"
        );
        drop(held);
        assert!(!dir.join(LOCK_NAME).exists());
        drop(FolderLock::take(&dir).unwrap());
    }

    #[test]
    fn a_stale_lock_file_is_taken_over() {
        let dir = scratch("stale");
        std::fs::write(dir.join(LOCK_NAME), "999999999 elsewhere\n").unwrap();
        let lock = FolderLock::take(&dir).unwrap();
        let text = std::fs::read_to_string(dir.join(LOCK_NAME)).unwrap();
        assert!(
            text.starts_with(&format!("{} ", std::process::id())),
            "{text}"
        );
        drop(lock);
    }

    #[test]
    fn only_later_numbered_outputs_and_temporaries_go() {
        let dir = scratch("outputs");
        for f in [
            "density_00000.png",
            "density_00003.png",
            "density_00003.npy",
            "run_00000.h5",
            "run_00002.h5",
            "other_00009.png",
            "density_notes.png",
            ".run_00002.h5.tmp",
            ".density_00001.png.tmp4242",
            ".density.tmp.mp4",
            ".density.frames.txt",
            ".density.apng.tmp",
            ".hidden_but_mine",
            ".editor.tmp",
            ".notes.txt.tmp123",
        ] {
            std::fs::write(dir.join(f), b"x").unwrap();
        }
        assert_eq!(remove_temporaries(&dir).unwrap(), 5);
        assert_eq!(remove_later_frames(&dir, &["density"], 1).unwrap(), 2);
        assert_eq!(remove_later_snapshots(&dir, "run", Some(1)).unwrap(), 1);
        let mut left: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(
            left,
            [
                ".editor.tmp",
                ".hidden_but_mine",
                ".notes.txt.tmp123",
                "density_00000.png",
                "density_notes.png",
                "other_00009.png",
                "run_00000.h5"
            ]
        );
    }
}
