//! Fuzz target: any bytes through `hilbridge::promises::vehicle` (what it promises is said there).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(broken) = hilbridge::promises::vehicle(data) {
        panic!("{broken}");
    }
});
