//! Integration tests of phasma-render. Every check compares against independent truth: the
//! projected kernel by direct quadrature of W, ρ × depth, brute-force pixel integrals, analytic
//! fields. Run with `cargo test -p phasma-render --release`.

mod common;
mod dims;
mod errors;
mod fields;
#[cfg(feature = "gpu")]
mod gpu;
mod levels;
mod modes;
mod one_particle;
mod png;
mod rotation;
mod threads;
