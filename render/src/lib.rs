//! phasma-render: SPH-aware rendering of any particle data (column density, cross sections, plots).
//!
//! It knows nothing of the solver: it takes plain arrays ([`Particles`]) and a [`View`], and
//! returns a [`Grid`] ([`column_density`], [`project()`], [`slice_density`], [`slice()`]), which
//! [`ColourScale`], [`figure`] and [`save`] turn into PNGs (with the raw grid as .npy). The kernels
//! live here so that the solver and the renderer share one definition. See README.md.
//!
//! Modules, one concern each: `kernel` (W), `tables` (profiles in q²), `view` (geometry),
//! `particles` (input), `project` and `slice` (the sums), `splat` (one particle's footprint,
//! exact pixel integration), `rows` (vectorised row spans), `tiles` (parallel deposit), `levels`
//! (fast mode's coarse grids for large particles), `colour` (scaling and maps), `text`, `plot`, `panels`
//! and `streamlines` (figures), `output` (files), `backend` (CPU or GPU) and `gpu` (the wgpu compute backend).

pub mod backend;
pub mod colour;
pub mod error;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod grid;
mod job;
pub mod kernel;
mod levels;
pub mod output;
pub mod panels;
pub mod particles;
pub mod plot;
pub mod plummer;
pub mod project;
mod rows;
pub mod slice;
mod splat;
pub mod streamlines;
pub mod tables;
pub mod text;
mod tiles;
pub mod view;

pub use backend::{Backend, Resolved, resolve};
pub use colour::{ColourScale, Limits, Scale};
pub use error::{RenderError, Result};
pub use grid::Grid;
pub use kernel::{CubicM4, Kernel, KernelShape, QuinticM6, WendlandC4};
pub use levels::{H_MIN, default_h_min};
pub use particles::{Particles, RenderOptions};
pub use plot::{
    Annotation, Chart, Layout, LinePlot, Series, Style1D, chart, figure, line_plot, save,
};
pub use project::{Weighting, column_density, project};
pub use slice::{slice, slice_density};
pub use splat::Mode;
pub use view::{Axis, View};
