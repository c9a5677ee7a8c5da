//! The `phasma bench` commands (figures in BENCHMARKS.md):
//!
//! - [`solver`]: the cost of a particle step on the standard problems (`bench solver`);
//! - [`runs`]: whole runs timed — the outputs' overhead (`bench pipeline`) and global against
//!   individual timesteps (`bench timesteps`);
//! - [`matrix`]: speed against accuracy over scenes × resolutions × kernels × timestepping and
//!   renderer sizes × modes × backends (`bench matrix`);
//! - [`render`]: time per frame of the CPU and GPU renderers on the same data (`bench render`);
//! - [`files`]: `phasma render` on a large multi-file Gadget HDF5 snapshot: reading, h from the
//!   neighbours, drawing (`bench files`);
//! - [`dust`]: the dusty wave's error against stopping time for both dust methods (`bench dust`);
//! - [`gravity`]: the tree's force error against direct summation and its cost (`bench gravity`).

pub mod dust;
pub mod files;
pub mod gravity;
pub mod matrix;
pub mod render;
pub mod runs;
pub mod solver;

/// The median of timings (the upper middle one of an even count).
pub(crate) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
