//! Fuzzes the PHANTOM dump reader: any bytes must give a dump or an error, never a panic, a hang
//! or an allocation beyond the input's size.
#![no_main]

use libfuzzer_sys::fuzz_target;
use phasma::input::phantom::Dump;

fuzz_target!(|data: &[u8]| {
    if let Ok(d) = Dump::parse(std::path::Path::new("fuzz"), data) {
        let _ = d.masses();
        let _ = d.densities();
        let _ = d.npartoftype();
        let _ = d.time();
    }
});
