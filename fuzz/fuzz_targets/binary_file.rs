//! Fuzzes the whole-file readers `phasma render` detects by content (Gadget's binary formats 1 and
//! 2, tipsy, PHANTOM dumps, text tables, .npy): any bytes must give particles or an error.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let scratch = std::env::temp_dir().join(format!("phasma-fuzz-binary-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).expect("a scratch folder");
    phasma::fuzzing::binary_file(data, &scratch).expect("the scratch file is written");
});
