#!/usr/bin/env python3
"""hilbridge's `udp` transport against python-can's own `udp_multicast` interface, both ways.

Run inside a network namespace of its own with only `lo` up and a multicast route on it
(scripts/test-python-can makes one), so no datagram can leave the machine:

    python3 scripts/python-can-interop.py target/debug/hilbridge

Checks, each against python-can 4.6 (PyPI `python-can`, with `msgpack`):
1. frames python-can sends (standard, extended, remote, CAN FD with BRS) are printed by
   `hilbridge bus dump udp` as the candump lines they are;
2. frames `hilbridge bus send udp` sends arrive in python-can with every field right;
3. `hilbridge run` on the UTNRS cab with its three buses on multicast groups: a python-can
   script is the cab's DAQ (frames from `hilbridge map encode`, sent every 20 ms), the bridge
   arms, and python-can receives the panel's rudder dial, decoded here by hand from its bytes,
   at the rudder it was given; SIGTERM then ends the bridge with exit 0.

Prints one line per check and a cargo-style "test result:" line.
"""

import select
import signal
import subprocess
import sys
import time

import can

import interop_checks

GROUP = "239.74.163.2"
TIMEOUT_S = 30.0


def bus(port=43113):
    return can.Bus(interface="udp_multicast", channel=GROUP, port=port)


def message_from_cansend(text):
    ident, data = text.split("#", 1)
    extended = len(ident) == 8
    if data.startswith("R"):
        return can.Message(arbitration_id=int(ident, 16), is_extended_id=extended, is_remote_frame=True,
                           dlc=int(data[1:] or "0"))
    return can.Message(arbitration_id=int(ident, 16), is_extended_id=extended, data=bytes.fromhex(data))


def python_can_to_bus_dump(hilbridge):
    sent = [
        can.Message(arbitration_id=0x123, is_extended_id=False, data=[0xDE, 0xAD, 0xBE, 0xEF]),
        can.Message(arbitration_id=0x1ABCDEF0, is_extended_id=True, data=[]),
        can.Message(arbitration_id=0x7FF, is_extended_id=False, is_remote_frame=True, dlc=3),
        can.Message(arbitration_id=0x42, is_extended_id=False, is_fd=True, bitrate_switch=True,
                    data=bytes(range(12))),
    ]
    expected = ["123#DEADBEEF", "1ABCDEF0#", "7FF#R3", "042##1000102030405060708090A0B"]
    dump = subprocess.Popen([hilbridge, "bus", "dump", "udp", "-n", "64"], stdout=subprocess.PIPE, text=True)
    sender = bus()
    try:
        probe = can.Message(arbitration_id=0x700, is_extended_id=False, data=[0])
        deadline = time.monotonic() + TIMEOUT_S
        first = None
        while first is None and time.monotonic() < deadline:
            sender.send(probe)
            ready, _, _ = select.select([dump.stdout], [], [], 0.05)
            if ready:
                first = dump.stdout.readline()
        assert first and first.split()[-1] == "700#00", f"the probe: {first!r}"
        for message in sent:
            sender.send(message)
        lines = []
        while len(lines) < len(expected):
            line = dump.stdout.readline().split()[-1]
            if line != "700#00":
                lines.append(line)
        assert lines == expected, f"{lines} != {expected}"
        return f"python-can -> bus dump: {len(sent)} frames, candump lines {lines}"
    finally:
        dump.kill()
        dump.wait()
        sender.shutdown()


def bus_send_to_python_can(hilbridge):
    frames = ["321#AABB", "1F334455#R2", "00000010#0102030405060708", "055##3" + "11" * 64, "7FF#"]
    receiver = bus()
    try:
        subprocess.run([hilbridge, "bus", "send", "udp", *frames], check=True)
        got = []
        while len(got) < len(frames):
            message = receiver.recv(TIMEOUT_S)
            assert message is not None, f"only {len(got)} of {len(frames)} frames arrived"
            got.append(message)
        fields = [(m.arbitration_id, m.is_extended_id, m.is_remote_frame, m.dlc, bytes(m.data), m.is_fd,
                   m.bitrate_switch, m.error_state_indicator) for m in got]
        assert fields == [
            (0x321, False, False, 2, b"\xaa\xbb", False, False, False),
            (0x1F334455, True, True, 2, b"", False, False, False),
            (0x10, True, False, 8, bytes(range(1, 9)), False, False, False),
            (0x55, False, False, 64, b"\x11" * 64, True, True, True),
            (0x7FF, False, False, 0, b"", False, False, False),
        ], fields
        return f"bus send -> python-can: {len(got)} frames, every field equal"
    finally:
        receiver.shutdown()


def the_bridge_with_a_python_can_daq(hilbridge):
    encode = subprocess.run(
        [hilbridge, "map", "encode", "utnrs-cab", "helm.rudder=20", "helm.stern_angle=0",
         "console.freeze=0", "instructor.altitude=3000", "instructor.fail_main_thruster=0"],
        check=True, capture_output=True, text=True)
    daq_frames = [message_from_cansend(line.split()[0]) for line in encode.stdout.split("\n") if "#" in line]
    assert len(daq_frames) == 5, encode.stdout
    cab, panel = bus(43113), bus(43114)
    run = subprocess.Popen([hilbridge, "run", "--profile", "utnrs-cab", "--vehicle", "utnrs", "--arm",
                            "--bus", "cab=udp", "--bus", f"panel=udp:{GROUP}:43114",
                            "--bus", f"motion=udp:{GROUP}:43115"], stderr=subprocess.PIPE, text=True)
    try:
        deadline, next_send, rudder, dials = time.monotonic() + TIMEOUT_S, 0.0, None, 0
        while time.monotonic() < deadline and not (rudder is not None and abs(rudder - 20.0) < 0.05):
            if time.monotonic() >= next_send:
                for frame in daq_frames:
                    cab.send(frame)
                next_send = time.monotonic() + 0.02
            message = panel.recv(0.005)
            if message is not None and message.arbitration_id == 0x202 and not message.is_extended_id:
                raw = int.from_bytes(message.data[2:4], "little")
                rudder = raw / 65535 * 180 - 90
                dials += 1
        assert rudder is not None and abs(rudder - 20.0) < 0.05, f"the rudder dial reads {rudder}"
        run.send_signal(signal.SIGTERM)
        code = run.wait(10)
        assert code == 0, f"run exited {code}: {run.stderr.read()}"
        return f"python-can DAQ -> hilbridge run -> python-can panel: rudder dial {rudder:.3f} deg after {dials} dial frames, SIGTERM exit 0"
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
        cab.shutdown()
        panel.shutdown()


def a_demo_watched_from_another_process(hilbridge):
    panel = bus(43116)
    demo = subprocess.Popen([hilbridge, "demo", "--duration-s", "3", "--bus", f"panel=udp:{GROUP}:43116"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ids, deadline = {}, time.monotonic() + TIMEOUT_S
        while time.monotonic() < deadline and demo.poll() is None:
            message = panel.recv(0.1)
            if message is not None:
                ids[message.arbitration_id] = ids.get(message.arbitration_id, 0) + 1
        out, err = demo.communicate(10)
        assert demo.returncode == 0, f"demo exited {demo.returncode}: {err}"
        assert set(ids) == {0x200, 0x201, 0x202, 0x203, 0x210, 0x220}, f"ids heard: {sorted(map(hex, ids))}"
        assert ids[0x220] >= 20, f"bridge_status frames: {ids[0x220]}"
        return f"demo --bus panel=udp -> python-can: the six panel messages, {sum(ids.values())} frames"
    finally:
        if demo.poll() is None:
            demo.kill()
        panel.shutdown()


def main():
    checks = [python_can_to_bus_dump, bus_send_to_python_can, the_bridge_with_a_python_can_daq,
              a_demo_watched_from_another_process]
    sys.exit(interop_checks.run(checks, sys.argv[1]))


if __name__ == "__main__":
    main()
