#!/usr/bin/env python3
"""`hilbridge canopen` against python-canopen's own nodes, on python-can's udp_multicast bus.

Run inside a network namespace of its own with only `lo` up and a multicast route on it
(scripts/test-python-can makes one), so no datagram can leave the machine:

    python3 scripts/python-canopen-interop.py target/debug/hilbridge

Two python-canopen 2.4 `LocalNode`s serve their object dictionaries (SDO server, NMT slave):
node 5 a CiA 401 I/O module, node 6 a CiA 402 drive. Checks:
1. `canopen scan` lists both, with device type (0x1000) and identity (0x1018) as served;
2. `canopen sdo read` of an object of every basic type gives the value python-canopen holds;
3. `canopen sdo write` of every basic type stores, in python-canopen, the bytes of the value;
4. segmented transfers: the 29-byte device name read, a 40-byte string written and read back;
5. aborts decoded: an object that does not exist, a read-only object written, a wrong length;
6. `canopen nmt` start, stop and preop of one node and of all change python-canopen's states;
7. `bus dump --canopen` names the SDO requests, python-canopen's answers and aborts, and NMT;
8. `map import-eds` of the EDS files python-canopen writes (`export_od`) for a CiA 401 module and
   a CiA 402 drive with default PDO mappings: profiles that `map check` passes, with the PDOs,
   signals, kinds and the drive's rejoin limits from its profile velocity and acceleration.

Prints one line per check and a cargo-style "test result:" line.
"""

import subprocess
import sys
import time

import canopen
from canopen.objectdictionary import ODRecord, ObjectDictionary
from canopen.objectdictionary import datatypes as t

import interop_checks

GROUP = "239.74.163.2"
PORT = 43120
TRANSPORT = f"udp:{GROUP}:{PORT}"

# (index, data type, hilbridge's type name, value held, its text, value written, its text)
TYPED = [
    (0x2001, t.BOOLEAN, "bool", True, "true", False, "false"),
    (0x2002, t.INTEGER8, "i8", -100, "-100", 77, "77"),
    (0x2003, t.INTEGER16, "i16", -30000, "-30000", 12345, "12345"),
    (0x2004, t.INTEGER32, "i32", -2000000000, "-2000000000", 0x12345678, "0x12345678"),
    (0x2005, t.INTEGER64, "i64", -(2**62), str(-(2**62)), 2**40, str(2**40)),
    (0x2006, t.UNSIGNED8, "u8", 200, "200", 255, "255"),
    (0x2007, t.UNSIGNED16, "u16", 60000, "60000", 1000, "1000"),
    (0x2008, t.UNSIGNED32, "u32", 4000000000, "4000000000", 0xDEADBEEF, "0xDEADBEEF"),
    (0x2009, t.UNSIGNED64, "u64", 2**64 - 1, str(2**64 - 1), 7, "7"),
    (0x200A, t.REAL32, "f32", 1.5, "1.5", -0.25, "-0.25"),
    (0x200B, t.REAL64, "f64", 3.0e-5, "0.00003", 2.5e10, "25000000000"),
]
DEVICE_NAME = "hilbridge test I/O module 401"


variable = interop_checks.od_variable


def dictionary(device_type, product):
    od = ObjectDictionary()
    od.add_object(variable("Device type", 0x1000, t.UNSIGNED32, device_type, access="ro"))
    od.add_object(variable("Error register", 0x1001, t.UNSIGNED8, 0, access="ro"))
    od.add_object(variable("Device name", 0x1008, t.VISIBLE_STRING, DEVICE_NAME, access="const"))
    od.add_object(variable("Producer heartbeat time", 0x1017, t.UNSIGNED16, 0))
    identity = ODRecord("Identity", 0x1018)
    for subindex, (name, value) in enumerate(
        [("Vendor-ID", 0x000004D2), ("Product code", product), ("Revision", 0x00010002), ("Serial", 0x0BADF00D)],
        start=1,
    ):
        identity.add_member(variable(name, 0x1018, t.UNSIGNED32, value, subindex=subindex, access="ro"))
    identity.add_member(variable("Highest sub-index", 0x1018, t.UNSIGNED8, 4, access="const"))
    od.add_object(identity)
    for index, data_type, _, held, *_ in TYPED:
        od.add_object(variable(f"typed {index:04X}", index, data_type, held))
    od.add_object(variable("Long text", 0x2100, t.VISIBLE_STRING, "x"))
    od.add_object(variable("Raw bytes", 0x2101, t.OCTET_STRING, b"\x01\x02"))
    od.add_object(variable("Read only", 0x2200, t.UNSIGNED8, 9, access="ro"))
    return od


def hilbridge(binary, *args):
    return subprocess.run([binary, "canopen", *args], capture_output=True, text=True, timeout=30)


def check_scan(binary, nodes):
    run = hilbridge(binary, "scan", TRANSPORT, "--timeout-ms", "800")
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[0].startswith("node  device type"), run.stdout
    assert lines[1].split() == ["5", "000F0191", "(CiA", "401)", "000004D2", "00000401", "00010002", "0BADF00D"], lines
    assert lines[2].split() == ["6", "00020192", "(CiA", "402)", "000004D2", "00000402", "00010002", "0BADF00D"], lines
    assert len(lines) == 3, run.stdout
    return f"scan: nodes 5 (CiA 401) and 6 (CiA 402), identities as served"


def check_reads(binary, nodes):
    for index, _, name, _, text, *_ in TYPED:
        run = hilbridge(binary, "sdo", TRANSPORT, "5", "read", f"{index:04X}:00", "--type", name)
        assert run.returncode == 0, (index, run.stderr)
        got = run.stdout.strip()
        if name in ("f32", "f64"):
            assert abs(float(got) - float(text)) <= 1e-12 * max(1.0, abs(float(text))), (name, got, text)
        else:
            assert got == text, (name, got, text)
    untyped = hilbridge(binary, "sdo", TRANSPORT, "5", "read", "2007:00")
    assert untyped.stdout.strip() == "60EA (2 bytes) = 60000 as u16", untyped.stdout
    return f"sdo read: {len(TYPED)} basic types, each the value python-canopen holds"


def check_writes(binary, nodes):
    node = nodes[5]
    for index, data_type, name, _, _, written, text in TYPED:
        run = hilbridge(binary, "sdo", TRANSPORT, "5", "write", f"{index:04X}:0", text, "--type", name)
        assert run.returncode == 0, (index, run.stderr)
        stored = node.data_store[index][0]
        expected = node.object_dictionary[index].encode_raw(written)
        assert stored == expected, (name, stored.hex(), expected.hex())
    return f"sdo write: {len(TYPED)} basic types, each stored as python-canopen encodes the value"


def check_segmented(binary, nodes):
    name = hilbridge(binary, "sdo", TRANSPORT, "5", "read", "1008:00", "--type", "string")
    assert name.returncode == 0, name.stderr
    assert name.stdout.strip() == DEVICE_NAME, name.stdout
    text = "bow planes rigged, stern planes at 20 deg"
    write = hilbridge(binary, "sdo", TRANSPORT, "5", "write", "2100:00", text, "--type", "string")
    assert write.returncode == 0, write.stderr
    assert nodes[5].data_store[0x2100][0] == text.encode(), nodes[5].data_store[0x2100]
    back = hilbridge(binary, "sdo", TRANSPORT, "5", "read", "2100:00", "-t", "vs")
    assert back.stdout.strip() == text, back.stdout
    octets = hilbridge(binary, "sdo", TRANSPORT, "5", "write", "2101:00", "00112233445566778899", "-t", "octets")
    assert octets.returncode == 0 and nodes[5].data_store[0x2101][0] == bytes.fromhex("00112233445566778899")
    return f"segmented: {len(DEVICE_NAME)}-byte name read, {len(text)}-byte string and 10 octets written"


def check_aborts(binary, nodes):
    missing = hilbridge(binary, "sdo", TRANSPORT, "5", "read", "3000:00", "-t", "u8")
    assert missing.returncode != 0, missing.stdout
    assert "node 5, object 3000:00: aborted by the node: 06020000 (object does not exist in the object dictionary)" in missing.stderr, missing.stderr
    read_only = hilbridge(binary, "sdo", TRANSPORT, "5", "write", "2200:00", "1", "-t", "u8")
    assert "06010002 (attempt to write a read only object)" in read_only.stderr, read_only.stderr
    wrong = hilbridge(binary, "sdo", TRANSPORT, "5", "write", "2007:00", "1", "-t", "u32")
    assert "06070010 (data type does not match, length of service parameter does not match)" in wrong.stderr, wrong.stderr
    silent = hilbridge(binary, "sdo", TRANSPORT, "9", "read", "1000:00", "--timeout-ms", "200")
    assert "node 9, object 1000:00: no answer" in silent.stderr, silent.stderr
    return "aborts: 06020000, 06010002 and 06070010 named; a silent node times out"


def check_nmt(binary, nodes):
    def states():
        return nodes[5].nmt.state, nodes[6].nmt.state

    def after(*args):
        run = hilbridge(binary, "nmt", TRANSPORT, *args)
        assert run.returncode == 0, run.stderr
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            time.sleep(0.02)
            if expected(states()):
                return
        raise AssertionError((args, states()))

    expected = lambda s: s == ("OPERATIONAL", "PRE-OPERATIONAL")
    after("5", "start")
    expected = lambda s: s == ("STOPPED", "PRE-OPERATIONAL")
    after("5", "stop")
    expected = lambda s: s == ("OPERATIONAL", "OPERATIONAL")
    after("all", "start")
    expected = lambda s: s == ("PRE-OPERATIONAL", "PRE-OPERATIONAL")
    after("all", "preop")
    return "nmt: start and stop of node 5, start and preop of all, as python-canopen's states"


def check_bus_dump(binary, nodes):
    dump = subprocess.Popen([binary, "bus", "dump", TRANSPORT, "--canopen", "-T", "1500"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    time.sleep(0.5)
    hilbridge(binary, "sdo", TRANSPORT, "5", "read", "1008:00", "-t", "string")
    hilbridge(binary, "sdo", TRANSPORT, "6", "read", "3000:00", "-t", "u8")
    hilbridge(binary, "nmt", TRANSPORT, "5", "start")
    out, _ = dump.communicate(timeout=30)
    for meaning in [
        "SDO request to node 5: initiate upload 1008:00",
        "SDO response from node 5: upload segment",
        "SDO response from node 5: upload segment (last)",
        "SDO response from node 6: abort 3000:00: 06020000 (object does not exist in the object dictionary)",
        "000#0105  NMT start node 5",
    ]:
        assert meaning in out, (meaning, out)
    return "bus dump --canopen: python-canopen's SDO answers and aborts, and NMT, named"


def pdo_dictionary(device_type, pdos, extra):
    """A dictionary with default PDO mappings: pdos is [(communication index, COB-ID, [(index,
    subindex, bits, data type, name)])]; extra is [(index, data type, value, name)]."""
    od = ObjectDictionary()
    od.add_object(variable("Device type", 0x1000, t.UNSIGNED32, device_type, access="ro"))
    od.add_object(variable("Producer heartbeat time", 0x1017, t.UNSIGNED16, 50))
    described = set()
    for comm, cob, mapped in pdos:
        record = ODRecord(f"PDO communication {comm:04X}", comm)
        record.add_member(variable("COB-ID", comm, t.UNSIGNED32, cob, subindex=1))
        record.add_member(variable("Transmission type", comm, t.UNSIGNED8, 1, subindex=2))
        od.add_object(record)
        mapping = ODRecord(f"PDO mapping {comm + 0x200:04X}", comm + 0x200)
        mapping.add_member(variable("Number of mapped objects", comm + 0x200, t.UNSIGNED8, len(mapped)))
        for sub, (index, subindex, bits, data_type, name) in enumerate(mapped, start=1):
            entry = (index << 16) | (subindex << 8) | bits
            mapping.add_member(variable(f"Mapped object {sub}", comm + 0x200, t.UNSIGNED32, entry, subindex=sub))
            if (index, subindex) not in described:
                described.add((index, subindex))
                od.add_object(variable(name, index, data_type, 0, subindex=subindex))
        od.add_object(mapping)
    for index, data_type, value, name in extra:
        od.add_object(variable(name, index, data_type, value))
    return od


def check_import_eds(binary, nodes):
    import tempfile, os
    module = pdo_dictionary(0x000F0191, [(0x1800, 0x185, [(0x6401, 0, 16, t.INTEGER16, "Analog input 1")])], [])
    drive = pdo_dictionary(0x00020192, [
        (0x1400, 0x206, [(0x6040, 0, 16, t.UNSIGNED16, "Controlword"), (0x607A, 0, 32, t.INTEGER32, "Target position")]),
        (0x1800, 0x186, [(0x6041, 0, 16, t.UNSIGNED16, "Statusword"), (0x6064, 0, 32, t.INTEGER32, "Position actual value")]),
    ], [(0x6081, t.UNSIGNED32, 250000, "Profile velocity"), (0x6083, t.UNSIGNED32, 2000000, "Profile acceleration")])
    results = []
    with tempfile.TemporaryDirectory() as folder:
        for name, node_id, od, expected in [
            ("io", 5, module, ["id = 0x185", "name = \"analog_input_1\"", "value_type = \"signed\"", "kind = \"io\"",
                               "heartbeat_ms = 50", "objects = [\"0x6401:00/16\"]"]),
            ("drive", 6, drive, ["id = 0x206", "id = 0x186", "name = \"target_position\"", "kind = \"drive\"",
                                  "rejoin_velocity_counts_per_s = 250000.0", "rejoin_acceleration_counts_per_s2 = 2000000.0",
                                  "objects = [\"0x6040:00/16\", \"0x607A:00/32\"]"]),
        ]:
            eds = os.path.join(folder, f"{name}.eds")
            with open(eds, "w") as out:
                canopen.export_od(od, out, doc_type="eds")
            profile = os.path.join(folder, f"{name}.toml")
            imported = subprocess.run([binary, "map", "import-eds", eds, "--node-id", str(node_id), "--name", name,
                                       "-o", profile], capture_output=True, text=True, timeout=30)
            assert imported.returncode == 0, imported.stderr
            text = open(profile).read()
            for line in expected:
                assert line in text, (line, text)
            check = subprocess.run([binary, "map", "check", profile], capture_output=True, text=True, timeout=30)
            assert check.returncode == 0, check.stdout + check.stderr
            results.append(check.stdout.strip().split("(")[1].rstrip(")"))
    return f"map import-eds: python-canopen's EDS of a CiA 401 module and a CiA 402 drive, each profile checked ({'; '.join(results)})"


def main():
    binary = sys.argv[1]
    network = canopen.Network()
    network.connect(interface="udp_multicast", channel=GROUP, port=PORT)
    nodes = {
        5: network.create_node(5, dictionary(0x000F0191, 0x401)),
        6: network.create_node(6, dictionary(0x00020192, 0x402)),
    }
    for node in nodes.values():
        node.nmt.state = "PRE-OPERATIONAL"
    checks = [check_scan, check_reads, check_writes, check_segmented, check_aborts, check_nmt, check_bus_dump,
              check_import_eds]
    try:
        status = interop_checks.run(checks, binary, nodes)
    finally:
        network.disconnect()
    sys.exit(status)


if __name__ == "__main__":
    main()
