//! The emulated node against the bridge's own SDO client and CiA 301's and CiA 402's rules: a
//! dictionary served expedited and segmented, every refusal with its abort code, NMT and the
//! heartbeat, TPDOs by their transmission types, synchronous RPDOs at the next SYNC, and a
//! drive's power states and axis.

use super::drive::{AxisDynamics, Drive, emcy};
use super::*;
use crate::canopen::cia402::PowerState;
use crate::canopen::config::{ConfigWrite, DriveConfig};
use crate::canopen::sdo::{SdoClient, SdoError, SdoStep};

const ID: u8 = 5;

fn config(drive: bool) -> NodeConfig {
    let drive = drive.then_some(DriveConfig {
        rpdo_message: 0,
        controlword_byte: 0,
        target_byte: 2,
        tpdo_message: 1,
        statusword_byte: 0,
        actual_byte: 2,
        rejoin_velocity_counts_per_s: 1e4,
        rejoin_acceleration_counts_per_s2: 1e5,
    });
    NodeConfig {
        name: "leg_1".into(),
        bus: 0,
        id: NodeId::new(ID).unwrap(),
        heartbeat_ms: 50,
        heartbeat_timeout_ms: 150,
        writes: vec![ConfigWrite::new(0x2000, 1, 7, 2)],
        drive,
    }
}

/// A node booted and pre-operational, and the frames it sent on the way.
fn booted(drive: bool) -> (EmulatedNode, Vec<Frame>) {
    let mut node =
        EmulatedNode::new(&config(drive), NodeOptions { boot_delay_ms: 20, ..NodeOptions::default() });
    node.power_on();
    let mut sent = Vec::new();
    node.tick(10, &mut |f| sent.push(f));
    assert!(sent.is_empty() && node.nmt().is_none(), "still booting");
    node.tick(10, &mut |f| sent.push(f));
    assert_eq!(node.nmt(), Some(NmtState::PreOperational));
    (node, sent)
}

fn frame(id: u16, data: &[u8]) -> Frame {
    Frame::classic(CanId::Standard(id), data).unwrap()
}

/// Runs a client's transfer against the node to its end.
fn transfer(node: &mut EmulatedNode, mut client: SdoClient, first: [u8; 8]) -> SdoStep {
    let mut request = first;
    for _ in 0..1000 {
        let mut answers = Vec::new();
        node.hear(&frame(0x600 + u16::from(ID), &request), &mut |f| answers.push(f));
        let [answer] = answers.as_slice() else { panic!("one answer to {request:02X?}: {answers:?}") };
        assert_eq!(answer.id(), CanId::Standard(0x580 + u16::from(ID)));
        match client.on_response(answer.data()) {
            SdoStep::Send(next) => request = next,
            done => return done,
        }
    }
    panic!("the transfer never ended")
}

fn upload(node: &mut EmulatedNode, index: u16, subindex: u8) -> SdoStep {
    let (client, first) = SdoClient::upload(Address { index, subindex });
    transfer(node, client, first)
}

fn download(node: &mut EmulatedNode, index: u16, subindex: u8, data: &[u8]) -> SdoStep {
    let (client, first) = SdoClient::download(Address { index, subindex }, data.to_vec());
    transfer(node, client, first)
}

fn aborted(step: SdoStep) -> u32 {
    match step {
        SdoStep::Failed(SdoError::Aborted(code), None) => code.0,
        other => panic!("not aborted: {other:?}"),
    }
}

#[test]
fn a_node_boots_up_and_serves_its_dictionary_expedited_and_segmented() {
    let (mut node, sent) = booted(true);
    assert_eq!(sent, [frame(0x705, &[0x00])], "its boot-up");
    assert_eq!(upload(&mut node, 0x1000, 0), SdoStep::Uploaded(0x0002_0192u32.to_le_bytes().to_vec()));
    assert_eq!(upload(&mut node, 0x1018, 4), SdoStep::Uploaded(vec![ID, 0, 0, 0]));
    assert_eq!(
        upload(&mut node, 0x1008, 0),
        SdoStep::Uploaded(b"leg_1".to_vec()),
        "the device name: segmented"
    );
    assert_eq!(download(&mut node, 0x2000, 1, &[0x34, 0x12]), SdoStep::Downloaded);
    assert_eq!(node.dictionary().number(0x2000, 1), 0x1234, "a profile's object, at its size");
    assert_eq!(download(&mut node, 0x1017, 0, &[0x32, 0x00]), SdoStep::Downloaded);
    assert_eq!(upload(&mut node, 0x1017, 0), SdoStep::Uploaded(vec![0x32, 0x00]));
}

#[test]
fn a_write_against_cia_301s_rules_is_refused_with_its_abort_code() {
    let (mut node, _) = booted(true);
    assert_eq!(aborted(upload(&mut node, 0x3000, 0)), 0x0602_0000, "no such object");
    assert_eq!(aborted(upload(&mut node, 0x1018, 9)), 0x0609_0011, "no such sub-index");
    assert_eq!(aborted(download(&mut node, 0x1000, 0, &[0; 4])), 0x0601_0002, "read only");
    assert_eq!(aborted(download(&mut node, 0x1008, 0, b"a new name")), 0x0601_0002, "a constant");
    assert_eq!(aborted(download(&mut node, 0x1017, 0, &[1, 2, 3, 4])), 0x0607_0012, "too long");
    assert_eq!(aborted(download(&mut node, 0x1017, 0, &[1])), 0x0607_0013, "too short");
}

fn entry(index: u16, sub: u8, bits: u8) -> [u8; 4] {
    ((u32::from(index) << 16) | (u32::from(sub) << 8) | u32::from(bits)).to_le_bytes()
}

#[test]
fn a_pdo_is_remapped_only_in_cia_301s_order_and_only_with_objects_that_fit() {
    let (mut node, _) = booted(true);
    assert_eq!(download(&mut node, 0x1600, 1, &entry(0x6040, 0, 16)), SdoStep::Downloaded);
    assert_eq!(download(&mut node, 0x1600, 2, &entry(0x607A, 0, 32)), SdoStep::Downloaded);
    assert_eq!(download(&mut node, 0x1600, 0, &[2]), SdoStep::Downloaded);
    assert_eq!(
        aborted(download(&mut node, 0x1600, 1, &entry(0x6040, 0, 16))),
        0x0800_0022,
        "mapping enabled"
    );
    assert_eq!(download(&mut node, 0x1400, 1, &0x205u32.to_le_bytes()), SdoStep::Downloaded, "made valid");
    assert_eq!(aborted(download(&mut node, 0x1600, 0, &[0])), 0x0800_0022, "the PDO is valid");
    assert_eq!(
        aborted(download(&mut node, 0x1400, 1, &0x206u32.to_le_bytes())),
        0x0609_0030,
        "a valid PDO's id"
    );
    assert_eq!(download(&mut node, 0x1400, 1, &0x8000_0205u32.to_le_bytes()), SdoStep::Downloaded);
    assert_eq!(download(&mut node, 0x1600, 0, &[0]), SdoStep::Downloaded, "invalid again: the mapping opens");
    let refused = |node: &mut EmulatedNode, entries: &[[u8; 4]], count: u8| {
        for (sub, e) in entries.iter().enumerate() {
            assert_eq!(download(node, 0x1600, sub as u8 + 1, e), SdoStep::Downloaded);
        }
        aborted(download(node, 0x1600, 0, &[count]))
    };
    assert_eq!(refused(&mut node, &[entry(0x3000, 0, 16)], 1), 0x0602_0000, "no such object");
    assert_eq!(refused(&mut node, &[entry(0x1017, 0, 16)], 1), 0x0604_0041, "not mappable");
    assert_eq!(refused(&mut node, &[entry(0x6040, 0, 32)], 1), 0x0604_0041, "not its size");
    let eighty_bits = [entry(0x607A, 0, 32), entry(0x6064, 0, 32), entry(0x6040, 0, 16)];
    assert_eq!(refused(&mut node, &eighty_bits, 3), 0x0604_0042, "more than a frame");
    assert_eq!(aborted(download(&mut node, 0x1600, 0, &[9])), 0x0604_0042, "more entries than it has");
    assert_eq!(node.dictionary().number(0x1600, 0), 0, "nothing refused was kept");
}

#[test]
fn a_segmented_download_checks_its_toggle_and_size_and_a_stray_segment_is_refused() {
    let (mut node, _) = booted(false);
    let mut answers = Vec::new();
    let mut ask = |node: &mut EmulatedNode, request: &[u8]| {
        answers.clear();
        node.hear(&frame(0x605, request), &mut |f| answers.push(f));
        answers.first().map(|f| f.data().to_vec())
    };
    let abort_code = |answer: Option<Vec<u8>>| {
        let answer = answer.expect("an answer");
        assert_eq!(answer[0], 0x80, "{answer:02X?}");
        u32::from_le_bytes([answer[4], answer[5], answer[6], answer[7]])
    };
    assert_eq!(abort_code(ask(&mut node, &[0x60, 0, 0, 0, 0, 0, 0, 0])), 0x0504_0001, "no upload under way");
    assert_eq!(
        abort_code(ask(&mut node, &[0x00, 1, 2, 3, 4, 5, 6, 7])),
        0x0504_0001,
        "no download under way"
    );
    assert_eq!(ask(&mut node, &[0x21, 0x00, 0x20, 0x01, 2, 0, 0, 0]).unwrap()[0], 0x60);
    assert_eq!(
        abort_code(ask(&mut node, &[0x1B, 1, 2, 0, 0, 0, 0, 0])),
        0x0503_0000,
        "the first toggle is 0"
    );
    assert_eq!(ask(&mut node, &[0x21, 0x00, 0x20, 0x01, 2, 0, 0, 0]).unwrap()[0], 0x60);
    assert_eq!(
        abort_code(ask(&mut node, &[0x09, 1, 2, 3, 0, 0, 0, 0])),
        0x0607_0010,
        "three of the two announced"
    );
    assert_eq!(ask(&mut node, &[0x21, 0x00, 0x20, 0x01, 2, 0, 0, 0]).unwrap()[0], 0x60);
    assert_eq!(ask(&mut node, &[0x0B, 0x78, 0x56, 0, 0, 0, 0, 0]).unwrap(), [0x20, 0, 0, 0, 0, 0, 0, 0]);
    assert_eq!(node.dictionary().number(0x2000, 1), 0x5678);
    assert_eq!(
        ask(&mut node, &[0x80, 0x00, 0x20, 0x01, 0, 0, 0, 0]),
        None,
        "a client's abort needs no answer"
    );
    assert_eq!(
        abort_code(ask(&mut node, &[0xA0, 0x00, 0x20, 0x01, 0, 0, 0, 0])),
        0x0504_0001,
        "no block transfer"
    );
    assert_eq!(ask(&mut node, &[0x40, 0x00, 0x20]), None, "a short request is not answered");
}

#[test]
fn nmt_commands_move_the_node_and_the_heartbeat_reports_its_state() {
    let (mut node, _) = booted(false);
    let mut sent = Vec::new();
    node.hear(&frame(0x605, &[0x2B, 0x17, 0x10, 0x00, 50, 0, 0, 0]), &mut |f| sent.push(f));
    sent.clear();
    for _ in 0..10 {
        node.tick(10, &mut |f| sent.push(f));
    }
    assert_eq!(sent, [frame(0x705, &[0x7F]), frame(0x705, &[0x7F])], "every 50 ms, pre-operational");
    for (command, state) in [
        ([0x01, ID], NmtState::Operational),
        ([0x02, 0], NmtState::Stopped),
        ([0x01, 6], NmtState::Stopped),
        ([0x80, ID], NmtState::PreOperational),
        ([0x01, 0], NmtState::Operational),
    ] {
        node.hear(&frame(0x000, &command), &mut |_| {});
        assert_eq!(node.nmt(), Some(state), "after {command:02X?}");
    }
    sent.clear();
    node.hear(&frame(0x000, &[0x02, ID]), &mut |_| {});
    node.hear(&frame(0x605, &[0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0]), &mut |f| sent.push(f));
    assert!(sent.is_empty(), "a stopped node serves no SDO");
    node.hear(&frame(0x000, &[0x82, ID]), &mut |_| {});
    assert_eq!(node.nmt(), None, "reset communication: it boots again");
    assert_eq!(node.dictionary().number(0x1017, 0), 0, "the heartbeat time back to its default");
    assert_eq!(node.dictionary().number(0x2000, 1), 0, "not written yet");
    node.set_silent(true);
    for _ in 0..10 {
        node.tick(10, &mut |f| sent.push(f));
    }
    assert!(sent.is_empty() && node.nmt() == Some(NmtState::PreOperational), "booted, silently");
}

#[test]
fn a_reset_communication_keeps_the_application_and_a_reset_node_does_not() {
    let (mut node, _) = booted(false);
    node.hear(&frame(0x605, &[0x2B, 0x00, 0x20, 0x01, 9, 0, 0, 0]), &mut |_| {});
    node.hear(&frame(0x605, &[0x2B, 0x17, 0x10, 0x00, 50, 0, 0, 0]), &mut |_| {});
    node.hear(&frame(0x000, &[0x82, 0]), &mut |_| {});
    assert_eq!((node.dictionary().number(0x2000, 1), node.dictionary().number(0x1017, 0)), (9, 0));
    node.tick(20, &mut |_| {});
    node.hear(&frame(0x000, &[0x81, 0]), &mut |_| {});
    assert_eq!(node.dictionary().number(0x2000, 1), 0);
}

/// Maps TPDO 1 to 0x2000:01 (16 bits) and RPDO 1 to 0x2000:02 with these transmission types,
/// as a profile's START does (the profile's mapping makes the objects mappable), and starts
/// the node.
fn mapped(tpdo_type: u8, rpdo_type: u8) -> EmulatedNode {
    mapped_pdo(0, tpdo_type, rpdo_type)
}

/// A node operational with TPDO `n + 1` mapping 0x2000:01 and RPDO `n + 1` mapping 0x2000:02
/// (16 bits each), on CiA 301's default COB-IDs (0x180 + 0x100 n + id, 0x200 + 0x100 n + id).
fn mapped_pdo(n: u16, tpdo_type: u8, rpdo_type: u8) -> EmulatedNode {
    let mut config = config(false);
    let [tpdo_entry, rpdo_entry] = [entry(0x2000, 1, 16), entry(0x2000, 2, 16)].map(u32::from_le_bytes);
    config.writes.push(ConfigWrite::new(0x1A00 + n, 1, tpdo_entry, 4));
    config.writes.push(ConfigWrite::new(0x1600 + n, 1, rpdo_entry, 4));
    let mut node = EmulatedNode::new(&config, NodeOptions { boot_delay_ms: 0, ..NodeOptions::default() });
    node.power_on();
    node.tick(0, &mut |_| {});
    let [tpdo_cob, rpdo_cob] = [0x180, 0x200].map(|base| base + 0x100 * u32::from(n) + u32::from(ID));
    for (index, sub, value) in [
        (0x1A00 + n, 1, u32::from_le_bytes(entry(0x2000, 1, 16))),
        (0x1600 + n, 1, u32::from_le_bytes(entry(0x2000, 2, 16))),
        (0x1A00 + n, 0, 1),
        (0x1600 + n, 0, 1),
        (0x1800 + n, 2, u32::from(tpdo_type)),
        (0x1400 + n, 2, u32::from(rpdo_type)),
        (0x1800 + n, 1, tpdo_cob),
        (0x1400 + n, 1, rpdo_cob),
    ] {
        let len = node.dictionary().entry(Address { index, subindex: sub }).unwrap().value.len();
        let step = download(&mut node, index, sub, &value.to_le_bytes()[..len]);
        assert_eq!(step, SdoStep::Downloaded, "{index:04X}:{sub:02X}");
    }
    node.hear(&frame(0x000, &[0x01, 0]), &mut |_| {});
    node
}

#[test]
fn a_tpdo_goes_on_every_nth_sync_or_on_a_change_and_its_event_timer() {
    let mut node = mapped(3, 1);
    node.dictionary_mut().set_number(0x2000, 1, 0xBEEF);
    let mut sent = Vec::new();
    for _ in 0..7 {
        node.hear(&frame(0x080, &[]), &mut |f| sent.push(f));
    }
    assert_eq!(sent, [frame(0x185, &[0xEF, 0xBE]), frame(0x185, &[0xEF, 0xBE])], "the 3rd and the 6th SYNC");
    let mut node = mapped(255, 1);
    download(&mut node, 0x1800, 5, &100u16.to_le_bytes());
    let mut sent = Vec::new();
    node.tick(10, &mut |f| sent.push(f));
    node.tick(10, &mut |f| sent.push(f));
    node.dictionary_mut().set_number(0x2000, 1, 0x0102);
    node.tick(10, &mut |f| sent.push(f));
    for _ in 0..10 {
        node.tick(10, &mut |f| sent.push(f));
    }
    node.hear(&frame(0x080, &[]), &mut |f| sent.push(f));
    assert_eq!(
        sent,
        [frame(0x185, &[0, 0]), frame(0x185, &[0x02, 0x01]), frame(0x185, &[0x02, 0x01])],
        "at once, on the change, on the 100 ms timer; never on SYNC"
    );
}

#[test]
fn a_synchronous_rpdo_takes_effect_at_the_next_sync_an_asynchronous_one_at_once() {
    let mut node = mapped(1, 1);
    node.hear(&frame(0x205, &[0x34, 0x12]), &mut |_| {});
    assert_eq!(node.dictionary().number(0x2000, 2), 0, "held for the SYNC");
    node.hear(&frame(0x080, &[]), &mut |_| {});
    assert_eq!(node.dictionary().number(0x2000, 2), 0x1234);
    let mut node = mapped(1, 255);
    node.hear(&frame(0x205, &[0x78, 0x56]), &mut |_| {});
    assert_eq!(node.dictionary().number(0x2000, 2), 0x5678);
    node.hear(&frame(0x000, &[0x80, 0]), &mut |_| {});
    node.hear(&frame(0x205, &[0x11, 0x11]), &mut |_| {});
    assert_eq!(node.dictionary().number(0x2000, 2), 0x5678, "pre-operational: no PDO");
}

#[test]
fn an_emergency_goes_out_with_its_code_and_sets_the_error_register() {
    let (mut node, _) = booted(true);
    let mut sent = Vec::new();
    node.raise_emergency(0x3120, &mut |f| sent.push(f));
    assert_eq!(sent, [frame(0x085, &[0x20, 0x31, 0x01, 0, 0, 0, 0, 0])]);
    assert_eq!((node.dictionary().number(0x1001, 0), node.emergencies()), (1, 1));
    sent.clear();
    node.fault_drive(emcy::OVERCURRENT, &mut |f| sent.push(f));
    assert_eq!(sent, [frame(0x085, &[0x10, 0x23, 0x01, 0, 0, 0, 0, 0])]);
    assert_eq!(node.drive().unwrap().state(), PowerState::Fault);
    assert_eq!(node.dictionary().number(0x6041, 0) & 0x4F, 0x08);
    assert_eq!(node.emergencies(), 2, "each emergency counted");
    assert_eq!(booted(false).0.emergencies(), 0, "none at power-on");
}

#[test]
fn a_node_keeps_its_profile_name_and_the_options_it_was_built_with() {
    let options = NodeOptions { boot_delay_ms: 70, home_counts: -1234, ..NodeOptions::default() };
    let node = EmulatedNode::new(&config(true), options);
    assert_eq!((node.name(), node.id().get()), ("leg_1", ID));
    assert_eq!(node.options(), options);
}

#[test]
fn the_boot_up_comes_after_exactly_the_boot_delay_in_any_ticks() {
    let mut node =
        EmulatedNode::new(&config(false), NodeOptions { boot_delay_ms: 100, ..NodeOptions::default() });
    node.power_on();
    let mut sent = Vec::new();
    for _ in 0..9 {
        node.tick(10, &mut |f| sent.push(f));
    }
    assert!(sent.is_empty() && node.nmt().is_none(), "still booting at 90 ms");
    node.tick(10, &mut |f| sent.push(f));
    assert_eq!(sent, [frame(0x700 + u16::from(ID), &[0x00])], "the boot-up at 100 ms");
    assert_eq!(node.nmt(), Some(NmtState::PreOperational));
}

#[test]
fn the_third_pdo_goes_by_its_own_objects_at_sync_on_a_change_and_on_its_timer() {
    let mut node = mapped_pdo(2, 1, 1);
    node.dictionary_mut().set_number(0x2000, 1, 0xBEEF);
    node.hear(&frame(0x405, &[0x34, 0x12]), &mut |_| {});
    let mut sent = Vec::new();
    node.hear(&frame(0x080, &[]), &mut |f| sent.push(f));
    assert_eq!(node.dictionary().number(0x2000, 2), 0x1234, "RPDO3 by 0x1602 at the SYNC");
    assert_eq!(sent, [frame(0x385, &[0xEF, 0xBE])], "TPDO3 by 0x1802 and 0x1A02");
    let mut node = mapped_pdo(2, 255, 255);
    download(&mut node, 0x1802, 5, &30u16.to_le_bytes());
    let mut sent = Vec::new();
    for _ in 0..4 {
        node.tick(10, &mut |f| sent.push(f));
    }
    assert_eq!(sent, [frame(0x385, &[0, 0]), frame(0x385, &[0, 0])], "at once, then on 0x1802:05's 30 ms");
}

#[test]
fn a_disabled_pdo_is_never_sent_a_synchronous_one_never_on_a_change_and_type_254_on_one() {
    let mut node = mapped(1, 1);
    node.dictionary_mut().set_number(0x2000, 1, 0xBEEF);
    let mut sent = Vec::new();
    node.tick(10, &mut |f| sent.push(f));
    assert!(sent.is_empty(), "a synchronous TPDO waits for its SYNC {sent:?}");
    download(&mut node, 0x1800, 1, &(0x8000_0185u32).to_le_bytes());
    node.hear(&frame(0x080, &[]), &mut |f| sent.push(f));
    node.tick(10, &mut |f| sent.push(f));
    assert!(sent.is_empty(), "COB-ID bit 31: disabled {sent:?}");
    let mut node = mapped(254, 1);
    let mut sent = Vec::new();
    node.tick(10, &mut |f| sent.push(f));
    node.dictionary_mut().set_number(0x2000, 1, 7);
    node.tick(10, &mut |f| sent.push(f));
    node.tick(10, &mut |f| sent.push(f));
    assert_eq!(
        sent,
        [frame(0x185, &[0, 0]), frame(0x185, &[7, 0])],
        "type 254 is event-driven too; no timer, no repeat"
    );
}

#[test]
fn only_an_operational_node_answers_a_sync() {
    let mut node = mapped(1, 1);
    node.dictionary_mut().set_number(0x2000, 1, 0xBEEF);
    node.hear(&frame(0x000, &[0x80, 0]), &mut |_| {});
    let mut sent = Vec::new();
    node.hear(&frame(0x080, &[]), &mut |f| sent.push(f));
    assert!(sent.is_empty(), "pre-operational: no synchronous TPDO {sent:?}");
    node.hear(&frame(0x000, &[0x01, 0]), &mut |_| {});
    node.hear(&frame(0x080, &[]), &mut |f| sent.push(f));
    assert_eq!(sent, [frame(0x185, &[0xEF, 0xBE])]);
}

const AXIS: AxisDynamics =
    AxisDynamics { max_velocity: 1000.0, max_acceleration: 10_000.0, quick_stop_deceleration: 20_000.0 };

/// Steps `drive` with `controlword` towards `target` for `steps` ms; its positions.
fn run(drive: &mut Drive, controlword: u16, target: i32, steps: usize) -> Vec<f64> {
    (0..steps)
        .map(|_| {
            drive.step(controlword, target, 100_000, 0.01, 0.001);
            f64::from(drive.position())
        })
        .collect()
}

#[test]
fn a_drive_walks_cia_402s_states_on_its_controlword() {
    let mut drive = Drive::new(0, AXIS);
    let walk = [
        (0x0F, PowerState::SwitchOnDisabled, 0x0240),
        (0x06, PowerState::ReadyToSwitchOn, 0x0231),
        (0x07, PowerState::SwitchedOn, 0x0233),
        (0x0F, PowerState::OperationEnabled, 0x0237),
        (0x07, PowerState::SwitchedOn, 0x0233),
        (0x0F, PowerState::OperationEnabled, 0x0237),
        (0x02, PowerState::QuickStopActive, 0x0617),
        (0x02, PowerState::QuickStopActive, 0x0617),
        (0x00, PowerState::SwitchOnDisabled, 0x0240),
        (0x06, PowerState::ReadyToSwitchOn, 0x0231),
        (0x02, PowerState::SwitchOnDisabled, 0x0240),
    ];
    for (controlword, state, statusword) in walk {
        drive.step(controlword, 0, 100, 0.01, 0.001);
        assert_eq!((drive.state(), drive.statusword()), (state, statusword), "after {controlword:04X}");
    }
    drive.fault(emcy::OVERCURRENT);
    run(&mut drive, 0x06, 0, 3);
    assert_eq!(drive.state(), PowerState::Fault, "a fault holds until its reset");
    run(&mut drive, 0x80, 0, 1);
    assert_eq!(drive.state(), PowerState::SwitchOnDisabled, "reset on bit 7's rising edge");
    drive.fault(emcy::OVERCURRENT);
    run(&mut drive, 0x80, 0, 2);
    assert_eq!(drive.state(), PowerState::Fault, "bit 7 held high resets nothing");
    drive.faults.unpowered = true;
    run(&mut drive, 0x00, 0, 1);
    run(&mut drive, 0x80, 0, 1);
    run(&mut drive, 0x06, 0, 1);
    run(&mut drive, 0x07, 0, 1);
    assert_eq!(drive.state(), PowerState::ReadyToSwitchOn, "no voltage: it cannot be switched on");
    assert_eq!(drive.statusword() & 0x10, 0, "voltage enabled clear");
}

#[test]
fn an_enabled_drive_follows_its_target_within_its_limits_and_a_quick_stop_brakes_it() {
    let mut drive = Drive::new(0, AXIS);
    for controlword in [0x06, 0x07, 0x0F] {
        drive.step(controlword, 0, 100_000, 0.01, 0.001);
    }
    let positions = run(&mut drive, 0x0F, 500, 2000);
    assert_eq!(drive.position(), 500, "it arrives");
    for w in positions.windows(3) {
        let (v, a) = ((w[2] - w[1]) / 0.001, (w[2] - 2.0 * w[1] + w[0]) / 1e-6);
        assert!(v.abs() <= 1000.0 + 1e3 * 1.0 && a.abs() <= 10_000.0 + 2e6, "{v} {a}");
    }
    let peak = positions.windows(2).map(|w| (w[1] - w[0]) / 0.001).fold(0.0, f64::max);
    assert!(peak > 900.0 && peak <= 1001.0, "at its top speed ({peak} counts/s)");
    assert!(positions.iter().all(|p| *p <= 500.0), "no overshoot");
    run(&mut drive, 0x0F, -5000, 1000);
    let moving = drive.position();
    let braking = run(&mut drive, 0x02, -5000, 200);
    assert_eq!(drive.state(), PowerState::QuickStopActive);
    assert!(drive.statusword() & 0x0400 != 0, "halted: target reached set in quick stop");
    let travelled = (braking.last().unwrap() - f64::from(moving)).abs();
    assert!(travelled <= 1000.0 * 1000.0 / (2.0 * 20_000.0) + 2.0, "braked within {travelled} counts");
}

#[test]
fn a_stalled_drive_reports_a_following_error_then_faults() {
    let mut drive = Drive::new(0, AXIS);
    for controlword in [0x06, 0x07, 0x0F] {
        drive.step(controlword, 0, 100, 0.01, 0.001);
    }
    drive.faults.stalled = true;
    let mut raised = None;
    let mut reported_at = None;
    for ms in 0..1000 {
        if let Some(code) = drive.step(0x0F, 1000, 100, 0.01, 0.001) {
            raised = Some((ms, code));
            break;
        }
        if reported_at.is_none() && drive.statusword() & 0x2000 != 0 {
            reported_at = Some(ms);
        }
    }
    let reported_at = reported_at.expect("a following error");
    assert!((9..=12).contains(&reported_at), "after the window time: {reported_at} ms");
    let (faulted_at, code) = raised.expect("the drive's own fault reaction");
    assert_eq!(code, emcy::FOLLOWING_ERROR);
    assert!((505..=515).contains(&faulted_at), "half a second later: {faulted_at} ms");
    assert_eq!(drive.state(), PowerState::Fault);
}

#[test]
fn a_lagging_drive_moves_at_its_fraction_of_top_speed() {
    let mut drive = Drive::new(0, AXIS);
    for controlword in [0x06, 0x07, 0x0F] {
        drive.step(controlword, 0, 100_000, 0.01, 0.001);
    }
    drive.faults.lag = Some(0.25);
    let positions = run(&mut drive, 0x0F, 100_000, 1000);
    let speed = (positions[999] - positions[899]) / 0.1;
    assert!((speed - 250.0).abs() < 1.0, "{speed} counts/s");
}

#[test]
fn an_expedited_download_without_its_size_bit_takes_all_four_bytes_whatever_its_n() {
    let (mut node, _) = booted(false);
    let mut answers = Vec::new();
    // e = 1, s = 0, n = 3: n means nothing without s, so all four bytes are written, which a
    // 16-bit object refuses as too long (read as sized, one byte would be too short).
    node.hear(&frame(0x605, &[0x2E, 0x17, 0x10, 0x00, 0x32, 0, 0, 0]), &mut |f| answers.push(f));
    let answer = answers[0].data();
    assert_eq!(answer[0], 0x80, "{answer:02X?}");
    assert_eq!(u32::from_le_bytes([answer[4], answer[5], answer[6], answer[7]]), 0x0607_0012);
}

#[test]
fn a_segmented_download_may_announce_up_to_its_bound_and_not_a_byte_more() {
    let (mut node, _) = booted(false);
    let mut answer = |size: usize| {
        let mut answers = Vec::new();
        let [a, b, c, d] = (size as u32).to_le_bytes();
        node.hear(&frame(0x605, &[0x21, 0x00, 0x20, 0x01, a, b, c, d]), &mut |f| answers.push(f));
        let data = answers[0].data().to_vec();
        (data[0], u32::from_le_bytes([data[4], data[5], data[6], data[7]]))
    };
    let bound = sdo_server::MAX_DOWNLOAD_BYTES;
    assert_eq!(answer(bound), (0x60, 0), "{bound} bytes announced: under way");
    assert_eq!(answer(bound + 1), (0x80, 0x0504_0005), "one more: out of memory");
}
