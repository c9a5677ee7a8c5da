//! Fuzzes the scene-file reader: `--set` lines, a NUL, then the file. Any input must give a scene
//! or an error, never a panic; what it accepts must read back from the file it writes.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(bug) = phasma::fuzzing::scene_file(data) {
        panic!("{bug}");
    }
});
