#!/usr/bin/env python3
"""`hilbridge run` as the CANopen master of python-canopen's nodes, on python-can's udp_multicast
buses, end to end: the UTNRS cab on CANopen (hw-profiles/utnrs-canopen.toml).

Run inside a network namespace of its own with only `lo` up and a multicast route on it
(scripts/test-python-can makes one), so no datagram can leave the machine:

    python3 scripts/python-canopen-rig.py target/debug/hilbridge
    python3 scripts/python-canopen-rig.py target/debug/hilbridge --socketcan vcan0,vcan1,vcan2 --rate-hz 50

With `--socketcan CAB,PANEL,MOTION` the buses are kernel CAN interfaces instead (the vcan tier
runs it so in the VM, python-can's socketcan interface beside hilbridge's), and `--rate-hz`
runs the cycle slower and `--patience N` waits N times longer (the VM's emulated CPUs run python
ten times slower).

Seven python-canopen 2.4 `LocalNode`s serve their object dictionaries (SDO server, NMT slave,
heartbeat producer): node 1 a CiA 401 I/O module on the `cab` bus, nodes 11 to 16 CiA 402 drives
on the `motion` bus. Small fixtures of ours add what `LocalNode` leaves to the application: the
boot-up after a reset (CiA 301: then pre-operational), TPDOs built on each SYNC from the mapping
the master wrote into the node's own dictionary, RPDOs applied by theirs, and a drive's power
state machine with its position following the target with a first-order lag. Checks:
1. START configures every node: what python-canopen's dictionaries hold is what the profile says;
2. no drive is enabled before the arm switch (an input of the I/O module) is pressed (the bridge
   sends quick stop until it has heard a drive's statusword, then disable voltage);
3. with the arm switch, every drive walks to operation enabled;
4. the targets follow the cueing of a throttle step, within the legs' speed, frame by frame;
5. a drive whose heartbeat stops faults the bridge, and every other drive is quick-stopped;
6. SIGTERM: the bridge exits, every drive disabled, every node stopped by NMT;
7. the recording of the session replays bit for bit.

The profile is the shipped one with its timeouts (inputs, heartbeats, SDO answers, a drive's
state changes) made
four times longer (and `--patience` times more): python's threads on a loaded two-core machine
cannot promise a TPDO every 100 ms. Prints one line per check and a
cargo-style "test result:" line.
"""

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

import can
import canopen
from canopen.objectdictionary import ODRecord, ObjectDictionary
from canopen.objectdictionary import datatypes as t

import interop_checks
from canopen_fixtures import Fixture

GROUP = "239.74.163.3"
PORTS = {"cab": 43131, "panel": 43132, "motion": 43133}
IO_NODE = 1
DRIVES = [11, 12, 13, 14, 15, 16]
HOME_COUNTS = 873998
ARMED_BUTTONS = 0x0E  # digital inputs 9..16: start, freeze, zero released, arm pressed (active low)
RESTING_BUTTONS = 0x1E


variable = interop_checks.od_variable


def record(od, name, index, members):
    rec = ODRecord(name, index)
    for subindex, (data_type, value) in members.items():
        rec.add_member(variable(f"{name} {subindex}", index, data_type, value, subindex=subindex))
    od.add_object(rec)


def dictionary(node_id, drive):
    od = ObjectDictionary()
    od.add_object(variable("Device type", 0x1000, t.UNSIGNED32, 0x00020192 if drive else 0x000F0191, access="ro"))
    od.add_object(variable("Producer heartbeat time", 0x1017, t.UNSIGNED16, 0))
    for n in range(4):
        record(od, f"RPDO{n + 1} communication", 0x1400 + n,
               {1: (t.UNSIGNED32, 0x80000000 | (0x200 + 0x100 * n + node_id)), 2: (t.UNSIGNED8, 255)})
        record(od, f"TPDO{n + 1} communication", 0x1800 + n,
               {1: (t.UNSIGNED32, 0x80000000 | (0x180 + 0x100 * n + node_id)), 2: (t.UNSIGNED8, 255)})
        for base in (0x1600, 0x1A00):
            record(od, f"PDO mapping {base + n:04X}", base + n,
                   {0: (t.UNSIGNED8, 0), **{sub: (t.UNSIGNED32, 0) for sub in range(1, 9)}})
    if drive:
        od.add_object(variable("Controlword", 0x6040, t.UNSIGNED16, 0))
        od.add_object(variable("Statusword", 0x6041, t.UNSIGNED16, 0x0040))
        od.add_object(variable("Modes of operation", 0x6060, t.INTEGER8, 0))
        od.add_object(variable("Position actual value", 0x6064, t.INTEGER32, HOME_COUNTS))
        od.add_object(variable("Target position", 0x607A, t.INTEGER32, HOME_COUNTS))
        record(od, "Interpolation time period", 0x60C2, {1: (t.UNSIGNED8, 1), 2: (t.INTEGER8, -3)})
    else:
        record(od, "Digital inputs", 0x6000, {1: (t.UNSIGNED8, 0), 2: (t.UNSIGNED8, RESTING_BUTTONS)})
        record(od, "Analog inputs", 0x6401, {sub: (t.INTEGER16, 0) for sub in range(1, 9)})
        od.add_object(variable("Analog input global interrupt enable", 0x6423, t.BOOLEAN, True))
    return od


def relaxed_profile(folder, patience):
    """The shipped profile with its timeouts made longer, four times and `patience` times more
    (see the module's note); not the boot timeout, after which a node whose boot-up was lost is
    reset again."""
    text = open("hw-profiles/utnrs-canopen.toml").read()
    slower = 4 * patience
    for key, value in [("timeout_ms", 100), ("heartbeat_timeout_ms", 150), ("heartbeat_timeout_ms", 300),
                       ("sdo_timeout_ms", 100), ("state_timeout_ms", 500)]:
        text = text.replace(f"\n{key} = {value}\n", f"\n{key} = {value * slower}\n")
    path = os.path.join(folder, "utnrs-canopen.toml")
    open(path, "w").write(text)
    return path


PATIENCE = 1
STARTED = time.monotonic()


def wait_for(what, condition, seconds, state=lambda: ""):
    seconds *= PATIENCE
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.01)
    raise AssertionError(f"{what} within {seconds} s {state()}")


def udp_buses():
    """Each bus's python-can arguments and hilbridge transport: python-can's udp_multicast."""
    return {bus: ({"interface": "udp_multicast", "channel": GROUP, "port": port}, f"udp:{GROUP}:{port}")
            for bus, port in PORTS.items()}


def socketcan_buses(interfaces):
    """The same on kernel CAN interfaces, CAB,PANEL,MOTION."""
    names = interfaces.split(",")
    assert len(names) == 3, "--socketcan takes three interfaces: CAB,PANEL,MOTION"
    return {bus: ({"interface": "socketcan", "channel": name}, f"socketcan:{name}")
            for bus, name in zip(("cab", "panel", "motion"), names)}


class Session:
    def __init__(self, binary, folder, buses, rate_hz):
        self.binary = binary
        self.folder = folder
        self.networks = {}
        for bus in ("cab", "motion"):
            network = canopen.Network()
            network.connect(**buses[bus][0])
            self.networks[bus] = network
        self.period_s = 1.0 / rate_hz
        self.io = Fixture(self.networks["cab"], IO_NODE, dictionary(IO_NODE, False), False, self.period_s)
        self.drives = [Fixture(self.networks["motion"], node, dictionary(node, True), True, self.period_s, HOME_COUNTS)
                       for node in DRIVES]
        self.station = can.Bus(**buses["cab"][0])
        profile = relaxed_profile(folder, PATIENCE)
        frames = subprocess.run([binary, "map", "encode", profile, "instructor.altitude=3000",
                                 "instructor_switches.fail_main_thruster=0"],
                                capture_output=True, text=True, check=True).stdout.split()
        self.instructor = []
        for frame in frames:
            id_, data = frame.split("#")
            message = can.Message(arbitration_id=int(id_, 16), data=bytes.fromhex(data), is_extended_id=False)
            self.instructor.append(self.station.send_periodic(message, 0.05))
        self.record = os.path.join(folder, "session")
        transports = [f"--bus={bus}={transport}" for bus, (_, transport) in buses.items()]
        self.rig = subprocess.Popen([binary, "run", "--profile", profile, "--vehicle", "utnrs", *transports,
                                     "--record", self.record, "--duration-s", "60", "--rate-hz", str(rate_hz)],
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.started = time.monotonic()
        self.output = []
        self.reader = threading.Thread(target=lambda: self.output.extend(self.rig.stdout), daemon=True)
        self.reader.start()

    def log_tail(self):
        return "".join(self.output[-6:])

    def close(self):
        for fixture in [self.io, *self.drives]:
            fixture.node.nmt.stop_heartbeat()
        for task in self.instructor:
            task.stop()
        self.station.shutdown()
        if self.rig.poll() is None:
            self.rig.kill()
        for network in self.networks.values():
            network.disconnect()


def check_start(session):
    nodes = [session.io, *session.drives]
    states = lambda: [(n.id, n.node.nmt.state, n.nmt_seen[-3:]) for n in nodes]
    wait_for("every node operational", lambda: all(n.node.nmt.state == "OPERATIONAL" for n in nodes), 8, states)
    io = session.io
    assert io.get(0x1017, 0, "<H") == 100
    assert io.get(0x6423, 0, "<B") == 0
    assert [io.get(0x1800 + n, 1, "<I") for n in range(3)] == [0x181, 0x281, 0x381]
    assert io.mapped(0x1A00) == [(0x6000, 1, 8), (0x6000, 2, 8)], io.mapped(0x1A00)
    assert io.mapped(0x1A01) == [(0x6401, s, 16) for s in range(1, 5)], io.mapped(0x1A01)
    assert io.mapped(0x1A02) == [(0x6401, s, 16) for s in range(5, 9)], io.mapped(0x1A02)
    for drive in session.drives:
        assert drive.get(0x1017, 0, "<H") == 50
        assert drive.get(0x6060, 0, "<b") == 8
        assert (drive.get(0x60C2, 1, "<B"), drive.get(0x60C2, 2, "<b")) == (10, -3)
        assert drive.get(0x1400, 1, "<I") == 0x200 + drive.id
        assert drive.mapped(0x1600) == [(0x6040, 0, 16), (0x607A, 0, 32)], drive.mapped(0x1600)
        assert drive.mapped(0x1A00) == [(0x6041, 0, 16), (0x6064, 0, 32)], drive.mapped(0x1A00)
    return f"START: 7 nodes operational {time.monotonic() - session.started:.1f} s after start, each dictionary as the profile says"


def check_not_enabled_before_arm(session):
    time.sleep(1.0 * PATIENCE)
    assert not any(d.enabled() for d in session.drives)
    words = {cw for d in session.drives for (_, cw, _) in d.received}
    assert words and words <= {0x00, 0x02, 0x06, 0x07}, words
    return f"not armed: no drive enabled, controlwords {sorted(words)}"


def check_enable_on_arm(session):
    session.io.put(0x6000, 2, "<B", RESTING_BUTTONS)
    time.sleep(0.3 * PATIENCE)
    session.io.put(0x6000, 2, "<B", ARMED_BUTTONS)
    armed = time.monotonic()
    state = lambda: f"{session.log_tail()} {[(d.id, d.history[-6:]) for d in session.drives]}"
    wait_for("every drive enabled", lambda: all(d.enabled() for d in session.drives), 3, state)
    return f"armed: every drive operation enabled {time.monotonic() - armed:.2f} s after the switch"


def check_follow(session):
    start = [len(d.received) for d in session.drives]
    session.io.put(0x6401, 1, "<h", 32767)
    time.sleep(4.0 * PATIENCE)
    moved = []
    for drive, first in zip(session.drives, start):
        with drive.lock:
            targets = [target for (_, cw, target) in drive.received[first:] if cw == 0x0F]
            position = drive.position
        steps = [abs(b - a) for a, b in zip(targets, targets[1:])]
        assert max(steps) <= 1_000_000 * session.period_s, (drive.id, max(steps))
        moved.append(max(targets) - min(targets))
        assert abs(position - targets[-1]) < 2000, (drive.id, position, targets[-1])
    assert min(moved) > 1000, moved
    return f"following: legs moved {min(moved)}..{max(moved)} µm, at most 1 m/s per frame, positions tracking"


def check_heartbeat_fault(session):
    silent = session.drives[2]
    marks = [len(d.received) for d in session.drives]
    silent.node.nmt.stop_heartbeat()
    stopped = time.monotonic()

    def quick_stopped():
        return all(any(cw == 0x02 for (_, cw, _) in d.received[m:])
                   for d, m in zip(session.drives, marks) if d is not silent)

    wait_for("every other drive quick-stopped", quick_stopped, 2, session.log_tail)
    return f"node 13 silent: the others quick-stopped {time.monotonic() - stopped:.2f} s after its last heartbeat"


def check_sigterm(session):
    time.sleep(1.0 * PATIENCE)
    session.rig.send_signal(signal.SIGTERM)
    session.rig.wait(timeout=20 * PATIENCE)
    session.reader.join(timeout=5)
    output = "".join(session.output)
    nodes = [session.io, *session.drives]
    wait_for("every node stopped", lambda: all(n.node.nmt.state == "STOPPED" for n in nodes), 2)
    assert not any(d.enabled() for d in session.drives), [hex(d.get(0x6041, 0, "<H")) for d in session.drives]
    assert all(0x02 in n.nmt_seen for n in nodes), [n.nmt_seen for n in nodes]
    assert "leg_3 (node 13) heartbeat stopped" in output, output[-3000:]
    return f"SIGTERM: exit {session.rig.returncode}, every drive disabled, every node stopped by NMT"


def check_replay(session):
    replay = subprocess.run([session.binary, "replay", session.record], capture_output=True, text=True, timeout=120)
    assert replay.returncode == 0, replay.stdout + replay.stderr
    return f"replay: {replay.stdout.strip().splitlines()[-1]}"


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("binary")
    parser.add_argument("--socketcan", help="CAB,PANEL,MOTION kernel CAN interfaces instead of udp_multicast")
    parser.add_argument("--rate-hz", type=int, default=100)
    parser.add_argument("--patience", type=int, default=1, help="waits and the profile's timeouts this many times longer")
    args = parser.parse_args()
    global PATIENCE
    PATIENCE = args.patience
    binary = os.path.realpath(args.binary)
    buses = socketcan_buses(args.socketcan) if args.socketcan else udp_buses()
    with tempfile.TemporaryDirectory() as folder:
        session = Session(binary, folder, buses, args.rate_hz)
        try:
            checks = [check_start, check_not_enabled_before_arm, check_enable_on_arm, check_follow,
                      check_heartbeat_fault, check_sigterm, check_replay]
            return interop_checks.run(checks, session)
        finally:
            session.close()


if __name__ == "__main__":
    sys.exit(main())
