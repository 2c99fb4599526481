//! Fuzz target: any bytes as a DBC file. Reading never panics or hangs; whatever it reads,
//! `map import-dbc` turns into a profile that `map check` accepts, which decodes a frame of each
//! of its messages (`hilbridge::dbc::import_keeps_its_promise`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(broken) = hilbridge::dbc::import_keeps_its_promise(data) {
        panic!("{broken}");
    }
});
