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
