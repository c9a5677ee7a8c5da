//! Everything a run writes: render specs and frames, HDF5 snapshots, the time series, movies and
//! the rerun log. The pipeline (`crate::pipeline`) decides when; these modules decide how.

pub mod energy;
pub mod ev_plot;
pub mod figures;
pub mod folder;
pub mod frames;
pub mod movie;
pub mod recording;
pub mod render_spec;
pub mod snapshot;
pub mod timeseries;

use std::path::Path;

/// Writes a text file atomically (a temporary file, then a rename).
pub fn write_text_atomic(path: &Path, text: &str) -> Result<(), String> {
    phasma_render::output::write_atomic(path, text.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}
