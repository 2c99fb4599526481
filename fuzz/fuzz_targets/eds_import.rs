//! Fuzz target: any bytes through `hilbridge::promises::eds_import` (what it promises is said there).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(broken) = hilbridge::promises::eds_import(data) {
        panic!("{broken}");
    }
});
