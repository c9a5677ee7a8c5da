//! Fuzzes the snapshot readers (header, particles, render and restart paths) with edits of valid
//! snapshots chosen by the input: any edit must give a state or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let scratch = std::env::temp_dir().join(format!("phasma-fuzz-edit-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).expect("a scratch folder");
    phasma::fuzzing::snapshot_edits(data, &scratch).expect("the template copies");
});
