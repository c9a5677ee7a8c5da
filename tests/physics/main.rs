//! Physics tests of the solver against analytic solutions, conservation laws and known failures.
//! One test binary with modules (links once). Run in release mode: `cargo test --release`.

mod common;
mod cooling;
mod density;
mod disc;
mod dust;
mod dusty_wave;
mod evrard;
mod gravity;
mod kelvin_helmholtz;
mod kernels;
mod orbits;
mod plugins;
mod sedov;
mod sinks;
mod sod;
mod threads;
mod timesteps;
mod waves;
