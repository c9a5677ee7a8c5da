//! Phasma: smoothed particle hydrodynamics for astrophysics that renders its own pictures.
//!
//! Data walks one way: a [`scenes`] entry builds [`particles::Particles`] and the options, the
//! [`integrate::Simulation`] steps them (tree → density and h → switch → forces → kick/drift), and
//! [`diagnostics`] and the [`pipeline`] read the state: renders, snapshots, time series. See ARCHITECTURE.md.

pub mod bench;
pub mod boundary;
pub mod commands;
pub mod cooling;
pub mod diagnostics;
pub mod dim;
pub mod dust;
pub mod eos;
pub mod exact;
pub mod external;
pub mod fuzzing;
pub mod gravity;
pub mod hydro;
pub mod input;
pub mod integrate;
pub mod lattice;
pub mod memory;
pub mod options;
pub mod output;
pub mod parallel;
pub mod particles;
pub mod physics;
pub mod pipeline;
pub mod render_files;
pub mod scene_file;
pub mod scenes;
pub mod sinks;
pub mod timestep;
pub mod tree;

pub use phasma_render::kernel::{self, Kernel};
