//! Fuzz target: any bytes through `hilbridge::promises::decode_frame` (what it promises is said there).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(broken) = hilbridge::promises::decode_frame(data) {
        panic!("{broken}");
    }
});
