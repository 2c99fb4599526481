//! The packets' bytes where they stand in CIGI 3.3's layout, and Start of Frame in both orders
//! (the dissector's reading of the same bytes is the Python tier's `scripts/cigi-interop.py`).

use super::*;

fn ig_control() -> Vec<u8> {
    let mut out = Vec::new();
    IgControl {
        database: 7,
        mode: IgMode::Operate,
        host_frame: 0x0102_0304,
        timestamp_10us: 500,
        last_ig_frame: 9,
    }
    .write(&mut out);
    out
}

#[test]
fn ig_control_opens_with_its_id_size_version_and_the_magic_in_network_order() {
    let bytes = ig_control();
    assert_eq!(bytes.len(), 24);
    assert_eq!(&bytes[..8], &[1, 24, 3, 7, 0x01 | 0x04 | 0x30, 0, 0x80, 0x00]);
    assert_eq!(&bytes[8..12], &[1, 2, 3, 4]);
    assert_eq!(&bytes[12..16], &500u32.to_be_bytes());
    assert_eq!(&bytes[16..20], &9u32.to_be_bytes());
    assert_eq!(&bytes[20..], &[0; 4]);
}

#[test]
fn entity_control_puts_the_pose_in_its_float_and_double_fields() {
    let mut out = Vec::new();
    let entity = EntityControl {
        entity_id: 3,
        entity_type: 44,
        active: true,
        roll_deg: 1.5,
        pitch_deg: -2.0,
        yaw_deg: 270.0,
        latitude_or_x: 12.25,
        longitude_or_y: -3.5,
        altitude_m: -48.0,
    };
    entity.write(&mut out);
    assert_eq!(out.len(), 48);
    assert_eq!(&out[..12], &[2, 48, 0, 3, 1, 0, 255, 0, 0, 44, 0, 0]);
    assert_eq!(&out[12..16], &1.5f32.to_be_bytes());
    assert_eq!(&out[16..20], &(-2.0f32).to_be_bytes());
    assert_eq!(&out[20..24], &270.0f32.to_be_bytes());
    assert_eq!(&out[24..32], &12.25f64.to_be_bytes());
    assert_eq!(&out[32..40], &(-3.5f64).to_be_bytes());
    assert_eq!(&out[40..48], &(-48.0f64).to_be_bytes());
}

#[test]
fn every_host_packet_is_a_multiple_of_eight_bytes_long() {
    let mut out = Vec::new();
    ViewControl {
        view_id: 0,
        group: 0,
        entity_id: 1,
        offset_m: [0.5, 0.0, 0.2],
        roll_deg: 0.0,
        pitch_deg: -10.0,
        yaw_deg: 30.0,
    }
    .write(&mut out);
    assert_eq!((out[0], out[1], out.len()), (16, 32, 32));
    ViewDefinition {
        view_id: 0,
        group: 0,
        near_m: 0.1,
        far_m: 4.0,
        half_angles_deg: [-40.0, 40.0, 25.0, -25.0],
    }
    .write(&mut out);
    assert_eq!((out[32], out[33], out.len()), (21, 32, 64));
    WeatherControl { enabled: true, visibility_m: 4.0, base_elevation_m: -60.0, thickness_m: 60.0 }
        .write(&mut out);
    assert_eq!((out[64], out[65], out.len()), (12, 56, 120));
    assert_eq!(&out[64 + 12..64 + 16], &4.0f32.to_be_bytes());
}

fn start_of_frame(little_endian: bool) -> Vec<u8> {
    let word = |v: u32| if little_endian { v.to_le_bytes() } else { v.to_be_bytes() };
    let magic = if little_endian { [0x00, 0x80] } else { [0x80, 0x00] };
    let mut bytes = vec![101, 24, 3, 2, 0, 0x01 | 0x30, magic[0], magic[1]];
    bytes.extend_from_slice(&word(77));
    bytes.extend_from_slice(&word(123_456));
    bytes.extend_from_slice(&word(70));
    bytes.extend_from_slice(&[0; 4]);
    bytes
}

#[test]
fn start_of_frame_reads_alike_in_either_byte_order() {
    for little_endian in [false, true] {
        let sof = StartOfFrame::read(&start_of_frame(little_endian)).unwrap();
        assert_eq!(
            sof,
            StartOfFrame {
                database: 2,
                status: 0,
                mode: IgMode::Operate,
                ig_frame: 77,
                timestamp_10us: 123_456,
                last_host_frame: 70,
                little_endian,
            }
        );
    }
}

#[test]
fn what_is_not_a_start_of_frame_is_named_not_read() {
    assert_eq!(StartOfFrame::read(&[101, 24, 3]), Err(ReadError::Short(3)));
    assert_eq!(
        StartOfFrame::read(&ig_control()),
        Err(ReadError::NotStartOfFrame { id: 1, size: 24, version: 3 })
    );
    let mut cigi4 = start_of_frame(false);
    cigi4[2] = 4;
    assert!(matches!(StartOfFrame::read(&cigi4), Err(ReadError::NotStartOfFrame { version: 4, .. })));
    let mut garbled = start_of_frame(false);
    garbled[6] = 0x12;
    assert_eq!(StartOfFrame::read(&garbled), Err(ReadError::BadMagic(0x1200)));
    assert_eq!(
        ReadError::BadMagic(0x1200).to_string(),
        "byte-swap magic 0x1200 is neither 0x8000 nor 0x0080"
    );
}
