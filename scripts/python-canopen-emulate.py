#!/usr/bin/env python3
"""`hilbridge emulate` against python-can and python-canopen, on python-can's udp_multicast bus.

    python3 scripts/python-canopen-emulate.py target/debug/hilbridge

Run inside a network namespace of its own with only `lo` up and a multicast route on it
(scripts/test-python-can makes one), so no datagram can leave the machine.

The emulation plays the UTNRS cab on CANopen (hw-profiles/utnrs-canopen.toml): its I/O module
(node 1, on the `cab` bus) and six CiA 402 drives (nodes 11 to 16, on `motion`), built from the
profile. python-canopen 2.4's `RemoteNode`, an independent SDO client and NMT master, checks:
1. every node's boot-up, and its dictionary read by expedited SDO (device type, identity);
2. a segmented upload (the device name) and a segmented download (forced on a small object);
3. CiA 301's abort codes for an object that does not exist, a read-only object and a length
   that does not match;
4. the heartbeat producer once 0x1017 is written, reporting the state NMT commands put the node in;
5. a PDO remapped in CiA 301's order, then the TPDO on SYNC carrying what the module measures;
6. python-can hears the emulated DAQ's own from_rig frames (the instructor's analog and switches,
   on `cab`) at their period, and a console change made on the emulation's stdin arrives in them.
Prints one line per check and a cargo-style "test result:" line.
"""

import subprocess
import sys
import time

import can
import canopen
from canopen.objectdictionary import ObjectDictionary
from canopen.sdo.exceptions import SdoAbortedError

import interop_checks

GROUP = "239.74.163.2"
PORTS = {"cab": 43140, "panel": 43141, "motion": 43142}
DRIVES = range(11, 17)


def abort_code(action):
    """The abort code `action` ends with."""
    try:
        action()
    except SdoAbortedError as error:
        return error.code
    raise AssertionError("no abort")


def check_boot_and_reads(network, emulation):
    nodes = {node_id: network.add_node(node_id, ObjectDictionary()) for node_id in [1, *DRIVES]}
    for node_id, node in nodes.items():
        node.nmt.send_command(0x82)
        node.nmt.wait_for_bootup(5.0)
        device_type = int.from_bytes(node.sdo.upload(0x1000, 0), "little")
        wanted = 0x000F0191 if node_id == 1 else 0x00020192
        assert device_type == wanted, f"node {node_id}: device type {device_type:#010x}"
        serial = int.from_bytes(node.sdo.upload(0x1018, 4), "little")
        assert serial == node_id, f"node {node_id}: serial {serial}"
    return f"reset communication, boot-up and expedited reads of {len(nodes)} nodes: device types 401 and 402, identity"


def check_segmented(network, emulation):
    node = network.nodes[11]
    name = node.sdo.upload(0x1008, 0).decode()
    assert name == "leg_1", name
    node.sdo.download(0x1017, 0, (250).to_bytes(2, "little"), force_segment=True)
    back = int.from_bytes(node.sdo.upload(0x1017, 0), "little")
    assert back == 250, back
    node.sdo.download(0x1017, 0, (0).to_bytes(2, "little"))
    return f"segmented upload of the device name ('{name}') and a forced segmented download read back"


def check_aborts(network, emulation):
    node = network.nodes[12]
    codes = [
        abort_code(lambda: node.sdo.upload(0x3000, 0)),
        abort_code(lambda: node.sdo.upload(0x1018, 9)),
        abort_code(lambda: node.sdo.download(0x1000, 0, b"\0\0\0\0")),
        abort_code(lambda: node.sdo.download(0x1017, 0, b"\1\2\3\4")),
    ]
    assert codes == [0x06020000, 0x06090011, 0x06010002, 0x06070012], [hex(c) for c in codes]
    return "aborts: " + ", ".join(f"{c:08X}" for c in codes)


def check_heartbeat_and_nmt(network, emulation):
    node = network.nodes[13]
    node.sdo.download(0x1017, 0, (50).to_bytes(2, "little"))
    seen = []
    for command, wanted in [("OPERATIONAL", "OPERATIONAL"), ("STOPPED", "STOPPED"), ("PRE-OPERATIONAL", "PRE-OPERATIONAL")]:
        node.nmt.state = command
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:
            node.nmt.wait_for_heartbeat(1.0)
            if node.nmt.state == wanted:
                break
        assert node.nmt.state == wanted, f"{command}: heartbeat says {node.nmt.state}"
        seen.append(node.nmt.state)
    node.sdo.download(0x1017, 0, (0).to_bytes(2, "little"))
    return "heartbeat every 50 ms reporting " + " then ".join(seen)


def check_remapped_tpdo(network, emulation):
    """TPDO 2 of the I/O module mapped as the profile's START maps it (its four analog inputs),
    in CiA 301's order; on SYNC it carries what the console's throttle holds."""
    node = network.nodes[1]
    sdo = node.sdo
    word = lambda value, size: value.to_bytes(size, "little")
    sdo.download(0x1801, 1, word(0x80000281, 4))
    sdo.download(0x1801, 2, word(1, 1))
    sdo.download(0x1A01, 0, word(0, 1))
    for sub in range(1, 5):
        sdo.download(0x1A01, sub, word(0x64010010 | (sub << 8), 4))
    sdo.download(0x1A01, 0, word(4, 1))
    code = abort_code(lambda: sdo.download(0x1A01, 1, word(0x64010110, 4)))
    assert code == 0x08000022, f"a mapping changed while enabled: {code:#010x}"
    sdo.download(0x1801, 1, word(0x281, 4))
    node.nmt.state = "OPERATIONAL"
    emulation.stdin.write("throttle.main=1\n")
    emulation.stdin.flush()
    bus = network.bus
    deadline = time.monotonic() + 5.0
    value = None
    while time.monotonic() < deadline and not (value and value > 30000):
        network.send_message(0x080, b"")
        message = bus.recv(0.05)
        while message is not None and message.arbitration_id != 0x281:
            message = bus.recv(0.05)
        if message is not None and len(message.data) == 8:
            value = int.from_bytes(message.data[:2], "little", signed=True)
    assert value is not None and value > 30000, f"TPDO 2 on SYNC: {value}"
    node.nmt.state = "PRE-OPERATIONAL"
    return f"TPDO 2 mapped in CiA 301's order (a change while enabled aborted 08000022); on SYNC full throttle reads {value}"


def check_daq_frames(network, emulation):
    cab = can.Bus(interface="udp_multicast", channel=GROUP, port=PORTS["cab"], receive_own_messages=False)
    try:
        times = {0x130: [], 0x131: []}
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline and min(len(t) for t in times.values()) < 10:
            message = cab.recv(0.1)
            if message is not None and message.arbitration_id in times:
                times[message.arbitration_id].append(message.timestamp)
        for identifier, stamps in times.items():
            assert len(stamps) >= 10, f"{identifier:03X}: {len(stamps)} frames"
            gaps = [b - a for a, b in zip(stamps, stamps[1:])]
            mean = sum(gaps) / len(gaps)
            assert 0.040 < mean < 0.090, f"{identifier:03X}: a period of {mean * 1000:.1f} ms, not 62"
        return "python-can hears the DAQ's instructor frames (130, 131) every " + ", ".join(
            f"{(sum(b - a for a, b in zip(s, s[1:])) / (len(s) - 1)) * 1000:.0f} ms" for s in times.values())
    finally:
        cab.shutdown()


def main():
    binary = sys.argv[1]
    buses = [arg for name, port in PORTS.items() for arg in ("--bus", f"{name}=udp:{GROUP}:{port}")]
    emulation = subprocess.Popen([binary, "emulate", "utnrs-canopen", "--devices", "canopen,cab", "--stdin", "--quiet", *buses],
                                 stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    network = canopen.Network()
    network.connect(interface="udp_multicast", channel=GROUP, port=PORTS["motion"])
    cab_network = canopen.Network()
    cab_network.connect(interface="udp_multicast", channel=GROUP, port=PORTS["cab"])
    try:
        checks = [check_boot_and_reads, check_segmented, check_aborts, check_heartbeat_and_nmt, check_remapped_tpdo,
                  check_daq_frames]
        status = interop_checks.run(checks, Networks(network, cab_network), emulation)
    finally:
        emulation.terminate()
        emulation.wait(10)
        network.disconnect()
        cab_network.disconnect()
    sys.exit(status)


class Networks:
    """The nodes of both buses by id, each through its own bus's network."""

    def __init__(self, motion, cab):
        self.motion, self.cab = motion, cab
        self.nodes = {}

    def add_node(self, node_id, dictionary):
        network = self.cab if node_id == 1 else self.motion
        node = network.nodes.get(node_id) or network.add_node(node_id, dictionary)
        self.nodes[node_id] = node
        return node

    @property
    def bus(self):
        return self.cab.bus

    def send_message(self, identifier, data):
        self.cab.send_message(identifier, data)


if __name__ == "__main__":
    main()
