//! Fuzz target: any bytes through `hilbridge::promises::udp_datagram` (what it promises is said there).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(broken) = hilbridge::promises::udp_datagram(data) {
        panic!("{broken}");
    }
});
