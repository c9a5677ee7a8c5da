//! Fuzzes the Gadget-family HDF5 reader (Gadget, SWIFT, GIZMO, AREPO) with edits of a valid
//! two-file snapshot chosen by the input: any edit must give particles or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let scratch = std::env::temp_dir().join(format!("phasma-fuzz-gadget-edit-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).expect("a scratch folder");
    phasma::fuzzing::gadget_edits(data, &scratch).expect("the template copies");
});
