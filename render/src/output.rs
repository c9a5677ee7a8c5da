//! Files: PNG images and the raw grid as .npy, each written atomically (a temporary file in the
//! same folder, then a rename), so a reader never sees half a file.

use crate::error::{RenderError, Result};
use crate::grid::Grid;
use image::RgbImage;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Temporary files being written right now, so that a process that must exit at once (a second
/// Ctrl-C) can remove them first instead of leaving hidden files behind.
static IN_FLIGHT: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// A temporary file registered as in flight for as long as the guard lives (create it before
/// the file, drop it after the rename or the removal).
pub struct InFlight(PathBuf);

impl InFlight {
    pub fn new(path: &Path) -> InFlight {
        IN_FLIGHT
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(path.to_path_buf());
        InFlight(path.to_path_buf())
    }
}

impl Drop for InFlight {
    fn drop(&mut self) {
        let mut list = IN_FLIGHT.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(k) = list.iter().position(|p| *p == self.0) {
            list.swap_remove(k);
        }
    }
}

/// Removes every temporary file still being written (for an immediate exit); returns how many.
pub fn remove_in_flight() -> usize {
    let list = std::mem::take(&mut *IN_FLIGHT.lock().unwrap_or_else(|e| e.into_inner()));
    list.iter()
        .filter(|p| std::fs::remove_file(p).is_ok())
        .count()
}

/// True for the names of the hidden temporary files Phasma writes before a rename, and only
/// those (a later run holding the folder removes what a killed process left, so another
/// program's hidden files must not match): `.NAME.tmpPID` (this module's) and `.NAME.tmp` (a
/// snapshot's, an animated PNG's) where NAME is one of Phasma's outputs (`.png`, `.npy`,
/// `.json`, `.toml`, `.h5`, `.apng`, `.ev`), and a movie's `.NAME.tmp.mp4` and
/// `.NAME.frames.txt`.
pub fn is_temporary(name: &str) -> bool {
    const OURS: [&str; 7] = [".png", ".npy", ".json", ".toml", ".h5", ".apng", ".ev"];
    let Some(rest) = name.strip_prefix('.').filter(|r| r.len() > 1) else {
        return false;
    };
    let ours = |stem: &str| {
        OURS.iter()
            .any(|e| stem.len() > e.len() && stem.ends_with(e))
    };
    let with_pid = rest.rsplit_once(".tmp").is_some_and(|(stem, pid)| {
        !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()) && ours(stem)
    });
    let plain = rest.strip_suffix(".tmp").is_some_and(ours);
    with_pid || plain || rest.ends_with(".tmp.mp4") || rest.ends_with(".frames.txt")
}

/// Write `bytes` to `path` through a temporary sibling and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |source| RenderError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .ok_or_else(|| io(std::io::Error::other("the path has no file name")))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp{}", std::process::id()));
    let tmp: PathBuf = dir.join(tmp_name);
    let _in_flight = InFlight::new(&tmp);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

/// Encode an RGB image as PNG bytes.
pub fn png_bytes(img: &RgbImage) -> std::result::Result<Vec<u8>, String> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut out = Vec::new();
    // Frames are written during runs: fast deflate (fdeflate), adaptive filters.
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| e.to_string())?;
    Ok(out)
}

/// Write an RGB image as a PNG file (atomically).
pub fn write_png(path: impl AsRef<Path>, img: &RgbImage) -> Result<()> {
    let path = path.as_ref();
    let bytes = png_bytes(img).map_err(|message| RenderError::Encode {
        path: path.to_path_buf(),
        message,
    })?;
    write_atomic(path, &bytes)
}

/// The grid as .npy bytes (format 1.0, little-endian f64, shape (height, width), C order, row 0
/// at y = `y_range[0]`: show it with `imshow(a, origin="lower")`).
pub fn npy_bytes(grid: &Grid) -> Vec<u8> {
    let mut header = format!(
        "{{'descr': '<f8', 'fortran_order': False, 'shape': ({}, {}), }}",
        grid.height, grid.width
    );
    // Magic (6) + version (2) + length (2) + header + '\n' must be a multiple of 64.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 8 * grid.data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in &grid.data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Write the grid as a .npy file (atomically).
pub fn write_npy(path: impl AsRef<Path>, grid: &Grid) -> Result<()> {
    write_atomic(path.as_ref(), &npy_bytes(grid))
}

/// Read back a .npy file written by [`write_npy`] (f64, 2D): (shape, values).
pub fn read_npy(path: impl AsRef<Path>) -> Result<((usize, usize), Vec<f64>)> {
    let path = path.as_ref();
    let bad = |m: &str| RenderError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, m.to_string()),
    };
    let bytes = std::fs::read(path).map_err(|source| RenderError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" || bytes[6] != 1 {
        return Err(bad("not a version 1 .npy file"));
    }
    let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(
        bytes
            .get(10..10 + hlen)
            .ok_or_else(|| bad("short header"))?,
    )
    .map_err(|_| bad("header is not text"))?;
    if !header.contains("'<f8'") || header.contains("'fortran_order': True") {
        return Err(bad("expected little-endian f64 in C order"));
    }
    let shape = header
        .split("'shape': (")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| bad("no shape"))?;
    let dims: Vec<usize> = shape
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse().map_err(|_| bad("bad shape")))
        .collect::<Result<_>>()?;
    if dims.len() != 2 {
        return Err(bad("expected a 2D array"));
    }
    let data: Vec<f64> = bytes[10 + hlen..]
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect();
    if data.len() != dims[0] * dims[1] {
        return Err(bad("data length does not match the shape"));
    }
    Ok(((dims[0], dims[1]), data))
}

#[cfg(test)]
mod in_flight_tests {
    use super::*;

    #[test]
    fn files_in_flight_are_removed_for_an_immediate_exit_and_forgotten_when_done() {
        let dir = std::env::temp_dir().join(format!("phasma-in-flight-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (busy, done) = (dir.join(".busy.tmp"), dir.join(".done.tmp"));
        std::fs::write(&busy, b"half").unwrap();
        std::fs::write(&done, b"whole").unwrap();
        let _busy = InFlight::new(&busy);
        drop(InFlight::new(&done));
        // Only the write still in progress goes.
        assert_eq!(remove_in_flight(), 1);
        assert!(!busy.exists() && done.exists());
        // And a finished atomic write leaves nothing registered.
        write_atomic(&dir.join("out.txt"), b"x").unwrap();
        assert_eq!(remove_in_flight(), 0);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
