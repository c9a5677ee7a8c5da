//! Reading particle data that Phasma did not write: PHANTOM's native dumps.

pub mod phantom;
