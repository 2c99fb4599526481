//! Every fuzz target's seeds and regressions (`fuzz/seeds/TARGET`, `fuzz/regressions/TARGET`)
//! replayed through the same promise on stable, in every test run.

use crate::repo_path;

type Promise = fn(&[u8]) -> Result<(), String>;

const TARGETS: &[(&str, Promise)] = &[
    ("channel_map", hilbridge::promises::channel_map),
    ("vehicle", hilbridge::promises::vehicle),
    ("scenario", hilbridge::promises::scenario),
    ("candump_lines", hilbridge::promises::candump_lines),
    ("decode_frame", hilbridge::promises::decode_frame),
    ("recording", hilbridge::promises::recording),
    ("udp_datagram", hilbridge::promises::udp_datagram),
    ("eds_import", hilbridge::promises::eds_import),
];

#[test]
fn every_targets_seeds_and_regressions_keep_their_promise() {
    for (target, promise) in TARGETS {
        let mut replayed = 0;
        for folder in ["seeds", "regressions"] {
            let Ok(entries) = std::fs::read_dir(repo_path(&format!("fuzz/{folder}/{target}"))) else {
                continue;
            };
            for path in entries.map(|e| e.unwrap().path()).filter(|p| p.is_file()) {
                if path.file_name().is_some_and(|n| n == ".keep") {
                    continue;
                }
                let bytes = std::fs::read(&path).unwrap();
                promise(&bytes).unwrap_or_else(|broken| panic!("{}: {broken}", path.display()));
                replayed += 1;
            }
        }
        assert!(replayed >= 1, "{target}: no seed");
    }
}

#[test]
fn the_promises_hold_for_hostile_inputs_written_by_hand() {
    let hostile: &[&[u8]] = &[
        b"",
        b"\xff\xfe\x00",
        b"[profile]\nrate_hz = nan\n",
        b"kind = \"utnrs\"\n[hull]\nmass_lb = 1e400\n",
        b"[scenario]\nvehicle = \"/dev/zero\"\n",
        b"(1.0) can0 123#\n(nan) x 7FF#R15\n123##F\n",
        b"\x10\x01\x00\x00\xff\xff\xff\xff\xff\xff\xff\xff\xff",
        b"hilbridge cycles 1\n{}\n",
        b"\x81\xa4data\xc6\xff\xff\xff\xff",
    ];
    for input in hostile {
        for (target, promise) in TARGETS {
            promise(input).unwrap_or_else(|broken| panic!("{target} on {input:?}: {broken}"));
        }
    }
}
