//! DBC interoperability: each DBC of the test set (ours and cantools' public ones) imported as a
//! profile decodes every payload of `fixtures/dbc/vectors.txt` exactly as cantools did (the same signals present, multiplexing
//! applied; integers exactly, scaled values within a relative 1e-12); the exported DBC reads
//! back to the same messages and signals; quirks warn by line; a malformed DBC names its line.

use hilbridge::dbc::{self, ImportOptions};
use hilbridge::frame::CanId;
use hilbridge::profile::{ChannelMap, Lookup};

use crate::{payload_from_hex, repo_path};

fn imported(name: &str) -> (dbc::DbcFile, ChannelMap) {
    let path = repo_path(&format!("vcan-tests/fixtures/dbc/{name}"));
    let file = dbc::read_bytes(name, &std::fs::read(&path).unwrap()).unwrap();
    let options =
        ImportOptions { bus: "cab", source: name, bridge_node: Some("HILBRIDGE"), ..Default::default() };
    let profile = dbc::to_profile(&file, &options).unwrap();
    let map =
        hilbridge::profile::parse("imported.toml", &profile).unwrap_or_else(|e| panic!("{e}\n{profile}"));
    (file, map)
}

#[test]
fn imported_dbcs_decode_every_cantools_vector_identically() {
    let vectors = std::fs::read_to_string(repo_path("vcan-tests/fixtures/dbc/vectors.txt")).unwrap();
    let mut checked = std::collections::BTreeMap::new();
    let mut maps = std::collections::HashMap::new();
    for line in vectors.lines().filter(|l| !l.starts_with('#')) {
        let mut fields = line.split(' ');
        let (file, id, data) = (fields.next().unwrap(), fields.next().unwrap(), fields.next().unwrap());
        let map = maps.entry(file).or_insert_with(|| imported(file).1);
        let can_id = match id.strip_suffix('x') {
            Some(extended) => CanId::Extended(u32::from_str_radix(extended, 16).unwrap()),
            None => CanId::Standard(u16::from_str_radix(id, 16).unwrap()),
        };
        let Lookup::Found(message) = map.find(None, can_id) else { panic!("{file}: no message {id}") };
        let bytes = payload_from_hex(data);
        let signals = &map.signals[map.messages[message].signals.clone()];
        let ours: std::collections::BTreeMap<String, f64> = signals
            .iter()
            .enumerate()
            .filter(|(i, _)| map.is_present(message, *i, &bytes))
            .map(|(_, s)| (s.name.clone(), s.codec.decode(&bytes)))
            .collect();
        let theirs: std::collections::BTreeMap<String, f64> = fields
            .filter(|f| !f.is_empty())
            .map(|f| {
                let (name, value) = f.split_once('=').unwrap();
                (name.to_owned(), value.parse().unwrap())
            })
            .collect();
        let names = |v: &std::collections::BTreeMap<String, f64>| v.keys().cloned().collect::<Vec<_>>();
        assert_eq!(names(&ours), names(&theirs), "{line}: the same signals present");
        for ((name, a), (_, b)) in ours.iter().zip(&theirs) {
            let integral = |v: f64| v.fract() == 0.0;
            if integral(*a) && integral(*b) {
                assert_eq!(a, b, "{line}: {name}, integers exactly");
            } else {
                assert!(
                    a.to_bits() == b.to_bits() || (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                    "{line}: {name} = {a}, cantools {b}"
                );
            }
        }
        assert_round_trip(map, message, &bytes, line);
        *checked.entry(file).or_insert(0) += 1;
    }
    assert!(checked.len() >= 12, "every DBC of the set has vectors: {checked:?}");
    assert!(checked.values().sum::<usize>() > 6000, "{checked:?}");
}

/// Every present signal encoded from its decoded value into an empty payload decodes to the
/// same raw bits (NaN floats left out: their payload bits need not survive). Physical values are f64, so an
/// integer signal wider than 53 bits is exact only in raw form (`layout.extract`); those are
/// left out here.
fn assert_round_trip(map: &ChannelMap, message: usize, bytes: &[u8; 64], line: &str) {
    let signals = &map.signals[map.messages[message].signals.clone()];
    for (index, signal) in signals.iter().enumerate().filter(|(i, _)| map.is_present(message, *i, bytes)) {
        let layout = &signal.codec.layout;
        let mut encoded = [0u8; 64];
        if layout.length() > 53 && layout.value_type() != hilbridge::codec::ValueType::Float {
            continue;
        }
        let value = signal.codec.decode(bytes);
        if value.is_nan() {
            continue;
        }
        signal.codec.encode(&mut encoded, value);
        assert_eq!(
            layout.extract(&encoded),
            layout.extract(bytes),
            "{line}: {} (signal {index}) round trip",
            signal.name
        );
    }
}

#[test]
fn an_exported_dbc_reads_back_to_the_same_messages_and_signals() {
    let (original, map) = imported("rig-daq.dbc");
    let exported = hilbridge::profile::dbc_export::write(&map);
    let back = dbc::read("exported.dbc", &exported).unwrap_or_else(|e| panic!("{e}\n{exported}"));
    assert!(back.warnings.is_empty(), "{:?}", back.warnings);
    for (a, b) in original.messages.iter().zip(&back.messages) {
        assert_eq!((&a.name, a.id, a.extended, a.dlc), (&b.name, b.id, b.extended, b.dlc));
        for (x, y) in a.signals.iter().zip(&b.signals) {
            let layout = |s: &dbc::DbcSignal| {
                (s.name.clone(), s.start_bit, s.length, s.motorola, s.kind, s.is_multiplexer)
            };
            assert_eq!(layout(x), layout(y), "{}", a.name);
            assert_eq!(
                (x.factor, x.offset, &x.values, &x.multiplexed),
                (y.factor, y.offset, &y.values, &y.multiplexed)
            );
        }
    }
    let dials = back.messages.iter().find(|m| m.name == "panel_dials").unwrap();
    assert_eq!(dials.cycle_time_ms, Some(100), "GenMsgCycleTime kept");
}

#[test]
fn quirks_of_dbc_files_in_the_wild_are_warnings_naming_their_line() {
    let text = std::fs::read_to_string(repo_path("vcan-tests/fixtures/dbc/quirks.dbc.in")).unwrap();
    let file = dbc::read("quirks.dbc", &text).unwrap();
    let lines: Vec<usize> = file.warnings.iter().map(|w| w.line).collect();
    assert_eq!(lines, [9, 12, 13, 15, 16], "{:?}", file.warnings);
    let big = file.messages.iter().find(|m| m.name == "big_standard_id").unwrap();
    assert_eq!((big.id, big.extended), (0x1234, true), "read as the 29-bit id, not truncated");
    assert!(file.warnings[0].message.contains("bit 31 is not set"));
}

#[test]
fn a_malformed_dbc_is_an_error_naming_its_line() {
    let text = "VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: DAQ\n\nBO_ 100 broken: 8 DAQ\n SG_ x : 0|8@1+ (1,0 [0|1] \"\" DAQ\n";
    let error = dbc::read("broken.dbc", text).unwrap_err();
    assert_eq!(error.line, 10, "{error}");
    assert!(error.to_string().starts_with("broken.dbc:10:"), "{error}");
    assert!(error.to_string().contains("SG_ x : 0|8@1+ (1,0 [0|1]"), "{error}");
}

#[test]
fn a_profile_takes_its_messages_from_a_dbc_and_maps_roles_onto_its_signals() {
    use hilbridge::cycle::inputs::InputImage;
    use hilbridge::frame::Frame;
    use hilbridge::profile::Direction;
    let map = ChannelMap::load(&repo_path("vcan-tests/fixtures/dbc/daq-profile.toml")).unwrap();
    assert!(map.warnings.is_empty(), "{:?}", map.warnings);
    let message = |name: &str| map.messages.iter().find(|m| m.name == name).unwrap();
    let dials = message("panel_dials");
    assert_eq!(
        (dials.direction, dials.period_ms),
        (Direction::ToRig, Some(100)),
        "the bridge node's message"
    );
    let analog = message("daq_analog");
    assert_eq!(
        (analog.direction, analog.timeout_ms),
        (Direction::FromRig, Some(60)),
        "3 × GenMsgCycleTime 20"
    );
    assert_eq!(message("daq_status_ext").id, CanId::Extended(0x2A0));

    let mut image = InputImage::new(&map, 0.01);
    let stern = map.analogs.iter().position(|a| a.role.spec().name == "helm.stern_angle").unwrap();
    let page = |bytes: [u8; 8]| Frame::data_frame(CanId::Standard(0x120), &bytes).unwrap();
    image.ingest(&map, 0, &page([1, 0xB8, 0x0B, 0, 0, 0, 0, 0]), 1);
    image.condition(&map, 1);
    assert!((image.analog(stern) - 30.0).abs() < 1e-9, "trim page: 3000 × 0.01 deg");
    image.ingest(&map, 0, &page([0, 0x10, 0x00, 0, 0, 0, 0, 0]), 2);
    image.condition(&map, 2);
    assert!((image.analog(stern) - 30.0).abs() < 1e-9, "the ballast page does not carry trim_pitch: held");
    image.ingest(&map, 0, &page([1, 0xE8, 0x03, 0, 0, 0, 0, 0]), 3);
    image.condition(&map, 3);
    assert!((image.analog(stern) - 10.0).abs() < 1e-9, "trim page again: 1000 × 0.01 deg");
}

#[test]
fn a_missing_dbc_is_an_error_at_the_bus_dbc_key() {
    let text = "[profile]\nname = \"x\"\n\n[[bus]]\nname = \"cab\"\ndbc = \"absent.dbc\"\n";
    let errors = hilbridge::profile::parse("vcan-tests/fixtures/dbc/x.toml", text).unwrap_err().to_string();
    assert!(errors.contains("x.toml:6:7: bus[cab].dbc = \"absent.dbc\": cannot read"), "{errors}");
    assert!(errors.contains("(hint: the path is relative to the profile's folder)"), "{errors}");
}

/// A DBC was read whole, however large: `dbc = "/dev/zero"` read until memory ran out. It is
/// read to the config files' bound, and a model file likewise.
#[test]
fn a_dbc_or_a_scene_model_that_never_ends_is_refused_at_its_bound() {
    let text = "[profile]\nname = \"x\"\n\n[[bus]]\nname = \"cab\"\ndbc = \"/dev/zero\"\n\n[[view.model]]\nfile = \"/dev/zero\"\n";
    let errors = hilbridge::profile::parse("x.toml", text).unwrap_err().to_string();
    assert!(
        errors.contains(
            "bus[cab].dbc = \"/dev/zero\": cannot read /dev/zero: it is larger than 16 MiB: not a config file"
        ),
        "{errors}"
    );
    assert!(
        errors.contains("view.model[0].file = \"/dev/zero\": cannot read it: it is larger than 16 MiB"),
        "{errors}"
    );
}

/// Lines a DBC file in the wild might hold, whole or cut short, in any order.
const DBC_PIECES: &[&str] = &[
    "VERSION \"\"",
    "NS_ :",
    "BS_:",
    "BU_: DAQ HILBRIDGE",
    "BO_ 272 daq: 8 DAQ",
    "BO_ 4660 big: 2 DAQ",
    "BO_ 2147484320 ext: 64 DAQ",
    "BO_ 99999999999 huge: 8 DAQ",
    " SG_ a : 0|12@1+ (1,0) [0|4095] \"\" HILBRIDGE",
    " SG_ m M : 0|8@1+ (1,0) [0|0] \"\" HILBRIDGE",
    " SG_ b m1 : 8|16@0- (0.5,-3) [0|0] \"deg\" HILBRIDGE",
    " SG_ w : 60|80@1+ (1,0) [0|0] \"\" X",
    " SG_ z : 0|0@1+ (0,0) [0|0] \"\" X",
    "CM_ BO_ 272 \"text\";",
    "BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 65535;",
    "BA_DEF_DEF_ \"GenMsgCycleTime\" 50;",
    "BA_ \"GenMsgCycleTime\" BO_ 272 -20;",
    "VAL_ 272 a 0 \"x\" 1 \"y\" ;",
    "VAL_",
    "SIG_VALTYPE_ 272 a : 2;",
    "SG_MUL_VAL_ 272 b m 0-3, 9-1;",
    "BO_",
    "\u{feff}",
];

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2000))]

    /// Whatever a DBC file holds, reading, importing, compiling and exporting it never panics:
    /// it is read, or refused with an error naming a line.
    #[test]
    fn no_dbc_text_makes_the_reader_panic(
        pieces in proptest::collection::vec((0..DBC_PIECES.len(), 0usize..60), 0..30)
    ) {
        let text: String = pieces
            .iter()
            .map(|&(i, cut)| {
                let piece = DBC_PIECES[i];
                let end = (0..=cut.min(piece.len())).rev().find(|&e| piece.is_char_boundary(e)).unwrap_or(0);
                format!("{}\n", if cut < 50 { piece } else { &piece[..end] })
            })
            .collect();
        match dbc::read("fuzz.dbc", &text) {
            Ok(file) => {
                let options = ImportOptions { bus: "cab", source: "fuzz.dbc", ..Default::default() };
                if let Ok(profile) = dbc::to_profile(&file, &options)
                    && let Ok(map) = hilbridge::profile::parse("fuzz.toml", &profile)
                {
                    let _ = hilbridge::profile::dbc_export::write(&map);
                }
            }
            Err(error) => proptest::prop_assert!(error.line >= 1),
        }
    }
}

/// Each quirk of real DBC files, in a small file of its own, read with its exact warnings, and
/// imported to a profile that `map check` accepts (`scripts/dbc-wild.py` decodes them all
/// against cantools).
#[test]
fn every_quirk_of_the_wild_imports_to_a_valid_profile_with_its_warning_by_line() {
    let expected: &[(&str, &[&str])] = &[
        ("bare_m.dbc", &[]),
        (
            "fd_lengths.dbc",
            &[
                "9: message ten_bytes: 10 bytes is no CAN FD frame length; imported as 12, the frame that carries it",
                "13: message too_long: 100 bytes is longer than any CAN frame (64); skipped",
            ],
        ),
        (
            "ids.dbc",
            &[
                "9: message thirty_bit_id: id 1075054137 (0x40140639) has bits above the 29 of an extended CAN id; no frame carries it, so the message is skipped (never imported with a changed id)",
                "12: message VECTOR__INDEPENDENT_SIG_MSG (id 0xC0000000) is Vector's holder for signals placed in no frame, not a frame; skipped",
                "18: message big_standard_id: id 4660 (0x1234) is above 0x7FF but bit 31 is not set; read as the 29-bit extended id 0x1234",
            ],
        ),
        (
            "inverted_range.dbc",
            &["10: message sensors: signal pressure has [1|0], max below min; read as unset"],
        ),
        (
            "names.dbc",
            &[
                "9: message name 2nd_gen_status starts with a digit; kept, but C code generators reject it",
                "10: signal name 4wd_engaged starts with a digit; kept, but C code generators reject it",
                "13: CM_ statement without its ';'; read as ended here",
                "15: VAL_ statement without its ';'; read as ended here",
            ],
        ),
        (
            "overlap.dbc",
            &[
                "9: message group_status: signals status_group and status_a share bit 0 and no multiplexer keeps them apart; imported as decode-only (overlapping_signals = \"decode_only\"): each signal decodes its own bits, the message is never encoded or sent",
            ],
        ),
        (
            "past_dlc.dbc",
            &[
                "11: message short_frame: signal past_the_end does not fit: the signal needs byte 4, past the dlc of 4 bytes; dropped",
                "12: message short_frame: signal starts_past does not fit: start bit 40 is past the 4-byte payload (bits 0..=31); dropped",
            ],
        ),
        (
            "value_keys.dbc",
            &[
                "13: message gear: VAL_ keys 4 of signal selector are outside the 0..3 its 2 bits hold; dropped",
                "14: message gear: VAL_ keys -1 of signal mode are outside the 0..15 its 4 bits hold; dropped",
                "15: VAL_ for missing_signal is unused: message gear has no signal missing_signal; skipped",
            ],
        ),
    ];
    let files: Vec<String> = std::fs::read_dir(repo_path("vcan-tests/fixtures/dbc/wild"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(files.len(), expected.len(), "every quirk file has its expectation: {files:?}");
    for (file, warnings) in expected {
        let text =
            std::fs::read_to_string(repo_path(&format!("vcan-tests/fixtures/dbc/wild/{file}"))).unwrap();
        let dbc = dbc::read(file, &text).unwrap();
        let got: Vec<String> = dbc.warnings.iter().map(|w| format!("{}: {}", w.line, w.message)).collect();
        assert_eq!(got, *warnings, "{file}");
        let options = dbc::ImportOptions { bus: "cab", source: file, ..Default::default() };
        let profile = dbc::to_profile(&dbc, &options).unwrap();
        let map =
            hilbridge::profile::parse(file, &profile).unwrap_or_else(|e| panic!("{file}: {e}\n{profile}"));
        if *file == "overlap.dbc" {
            let group = map.messages.iter().find(|m| m.name == "group_status").unwrap();
            assert!(
                group.decode_only && !map.messages.iter().find(|m| m.name == "plain").unwrap().decode_only
            );
        }
        if *file == "bare_m.dbc" {
            let detail = map.signals.iter().find(|s| s.name == "detail").unwrap();
            let multiplexer = detail.multiplexed.as_ref().expect("a bare m read by its SG_MUL_VAL_ line");
            assert_eq!(map.signals[multiplexer.switch].name, "page");
        }
    }
}

#[test]
fn a_decode_only_message_cannot_be_sent_and_a_bad_value_is_named() {
    let profile = "[profile]\nname = \"x\"\n\n[[bus]]\nname = \"cab\"\n\n[[message]]\nname = \"group\"\nbus = \"cab\"\nid = 0x100\ndlc = 2\ndirection = \"to_rig\"\nperiod_ms = 100\noverlapping_signals = \"decode_only\"\n\n  [[message.signal]]\n  name = \"all\"\n  start_bit = 0\n  length = 16\n\n  [[message.signal]]\n  name = \"low\"\n  start_bit = 0\n  length = 8\n";
    let errors = hilbridge::profile::parse("group.toml", profile).unwrap_err().to_string();
    assert!(errors.contains("group.toml:12:13: message[group].direction = \"to_rig\": a decode-only message (overlapping_signals) cannot be sent to the rig"), "{errors}");
    let unknown = profile
        .replace("\"decode_only\"", "\"sometimes\"")
        .replace("to_rig\"\nperiod_ms = 100", "from_rig\"");
    let errors = hilbridge::profile::parse("group.toml", &unknown).unwrap_err().to_string();
    assert!(
        errors.contains("message[group].overlapping_signals = \"sometimes\": 'sometimes' is not known"),
        "{errors}"
    );
    assert!(
        errors.contains("signal 'low' overlaps signal 'all' at bit 0"),
        "without decode_only the overlap is an error: {errors}"
    );
    let reading = profile.replace("to_rig\"\nperiod_ms = 100", "from_rig\"");
    assert!(hilbridge::profile::parse("group.toml", &reading).is_ok());
}

/// The fuzz target's seeds and every input it ever crashed on (`fuzz/regressions/`) replay
/// through the same promise on stable, in every CI run.
#[test]
fn the_fuzz_seeds_and_regressions_keep_the_import_promise() {
    let mut replayed = 0;
    for folder in ["fuzz/seeds/dbc_import", "fuzz/regressions/dbc_import"] {
        let Ok(entries) = std::fs::read_dir(repo_path(folder)) else { continue };
        for entry in entries {
            let path = entry.unwrap().path();
            let bytes = std::fs::read(&path).unwrap();
            dbc::import_keeps_its_promise(&bytes)
                .unwrap_or_else(|broken| panic!("{}: {broken}", path.display()));
            replayed += 1;
        }
    }
    assert!(replayed >= 10, "{replayed} inputs replayed");
}

#[test]
fn a_megabyte_on_one_line_is_an_error_that_quotes_a_short_stretch_of_it() {
    let text = format!("BO_ {}", "9".repeat(1 << 20));
    let error = dbc::read("one-line.dbc", &text).unwrap_err().to_string();
    assert!(error.starts_with("one-line.dbc:1:"), "{}", &error[..80]);
    assert!(
        error.len() < 600 && error.contains("9999…`"),
        "{} bytes: {}",
        error.len(),
        &error[..200.min(error.len())]
    );
}
