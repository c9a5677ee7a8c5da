//! Reading particle data that Phasma did not write: PHANTOM's native dumps, Gadget-style HDF5
//! snapshots (Gadget, SWIFT, GIZMO, AREPO), and smoothing lengths for data that has none.

pub mod columns;
pub mod gadget_binary;
pub mod gadget_hdf5;
pub mod phantom;
pub mod phantom_hdf5;
pub mod records;
pub mod smoothing;
pub mod tipsy;

use std::path::{Path, PathBuf};

/// The files of a snapshot split over `count` files whose part `path` is: `NAME.k.EXT` (HDF5) or
/// `NAME.k` (Gadget's binary), k from 0; `path` alone where `count` is 1. Every part must exist.
pub fn multi_file_parts(path: &Path, count: usize) -> Result<Vec<PathBuf>, String> {
    if count <= 1 {
        return Ok(vec![path.to_path_buf()]);
    }
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let is_index = |k: &str| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit());
    let pieces: Vec<&str> = name.split('.').collect();
    let (stem, ext) = match pieces.as_slice() {
        [.., k] if pieces.len() >= 2 && is_index(k) => (pieces[..pieces.len() - 1].join("."), None),
        [.., k, ext] if pieces.len() >= 3 && is_index(k) => {
            (pieces[..pieces.len() - 2].join("."), Some(ext.to_string()))
        }
        _ => {
            return Err(format!(
                "{}: the header says the snapshot is in {count} files, but the name is not \
                 NAME.k or NAME.k.EXT (its parts NAME.0 … NAME.{})",
                path.display(),
                count - 1
            ));
        }
    };
    let dir = path.parent().unwrap_or(Path::new(""));
    let files: Vec<PathBuf> = (0..count)
        .map(|k| match &ext {
            Some(ext) => dir.join(format!("{stem}.{k}.{ext}")),
            None => dir.join(format!("{stem}.{k}")),
        })
        .collect();
    if let Some(missing) = files.iter().find(|f| !f.exists()) {
        return Err(format!(
            "{}: part of a snapshot in {count} files, but {} is missing",
            path.display(),
            missing.display()
        ));
    }
    Ok(files)
}
