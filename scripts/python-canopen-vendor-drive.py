#!/usr/bin/env python3
"""A vendor's servo drive brought up by the bridge from nothing but its EDS, against
python-canopen reading the same EDS.

    python3 scripts/python-canopen-vendor-drive.py target/debug/hilbridge
    python3 scripts/python-canopen-vendor-drive.py target/debug/hilbridge --socketcan vcan2 --patience 4

On python-can's udp_multicast (in the network namespace scripts/test-python-can makes), or with
`--socketcan IFACE` on a kernel CAN interface (the vcan tier runs it so in the VM). Checks:
1. python-canopen 2.4 reads each vendor-style EDS of vcan-tests/fixtures/canopen/vendor (opened
   as Latin-1, which the Latin-1 one needs: python-canopen reads a file in the locale's encoding),
   and every object `hilbridge map import-eds` maps into a PDO is one python-canopen's dictionary
   calls PDO-mappable, with the signal type of its data type, at the COB-ID python-canopen
   evaluates; the drives that cannot do CSP are refused;
2. the drive whose default PDOs carry only profile velocity (servo-velocity.eds), imported and
   given a motion axis, is brought up by `hilbridge run` against a python-canopen `LocalNode`
   serving that EDS's dictionary: START writes the CSP mapping, mode 8, the interpolation period
   and the heartbeat into it, the node goes operational, and armed the drive walks to operation
   enabled and follows the targets;
3. SIGTERM: the drive is disabled and the node stopped by NMT.
Prints one line per check and a cargo-style "test result:" line.
"""

import argparse
import glob
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

import canopen
from canopen.objectdictionary import datatypes as t

import interop_checks
from canopen_fixtures import Fixture

VENDOR = "vcan-tests/fixtures/canopen/vendor"
NODE = 21
GROUP = "239.74.163.4"
PORT = 43141
PATIENCE = 1
SIGNED = {t.INTEGER8, t.INTEGER16, t.INTEGER32, t.INTEGER64}
FLOATS = {t.REAL32, t.REAL64}
BITS = {t.INTEGER8: 8, t.UNSIGNED8: 8, t.INTEGER16: 16, t.UNSIGNED16: 16, t.INTEGER32: 32, t.UNSIGNED32: 32,
        t.REAL32: 32, t.INTEGER64: 64, t.UNSIGNED64: 64, t.REAL64: 64}


def wait_for(what, condition, seconds, state=lambda: ""):
    deadline = time.monotonic() + seconds * PATIENCE
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.01)
    raise AssertionError(f"{what} within {seconds * PATIENCE} s {state()}")


def read_od(path):
    with open(path, encoding="latin-1") as eds:
        return canopen.import_od(eds, NODE)


def imported(binary, path):
    run = subprocess.run([binary, "map", "import-eds", path, "--node-id", str(NODE), "--assign-bus", "motion",
                          "--name", "axis"], capture_output=True, text=True)
    return run.returncode, run.stdout, run.stderr


def profile_pdos(text):
    """Each PDO table of the profile: (rpdo?, number, message, objects)."""
    pdos, current = [], None
    for line in text.splitlines():
        line = line.strip()
        if line in ("[[canopen_node.rpdo]]", "[[canopen_node.tpdo]]"):
            current = {"rpdo": line.endswith("rpdo]]")}
            pdos.append(current)
        elif current is not None and "=" in line:
            key, value = (part.strip() for part in line.split("=", 1))
            current[key] = value
    return pdos


def message_ids(text):
    ids, name = {}, None
    for line in text.splitlines():
        if line.startswith("name = ") and name is None:
            name = line.split('"')[1]
        elif line.startswith("id = ") and name:
            ids[name] = int(line.split("=")[1], 16)
            name = None
        elif line.startswith("[["):
            name = None
    return ids


def check_python_reads_the_same_eds(binary):
    results = []
    for path in sorted(glob.glob(f"{VENDOR}/*.eds")):
        od = read_od(path)
        code, text, said = imported(binary, path)
        name = os.path.basename(path)
        if code != 0:
            modes = od[0x6502].default if 0x6502 in od else None
            mappable = 0x607A in od and od[0x607A].pdo_mappable
            assert "cannot be imported as a drive the bridge drives" in said, said
            assert (modes is not None and not modes & 0x80) or not mappable or "no RPDO" in said, (name, said)
            results.append(f"{name} refused")
            continue
        ids = message_ids(text)
        for pdo in profile_pdos(text):
            comm = (0x1400 if pdo["rpdo"] else 0x1800) + int(pdo["number"]) - 1
            cob = od[comm][1].default & 0x7FF
            assert ids[pdo["message"].strip('"')] == cob, (name, pdo, hex(cob))
            for entry in pdo["objects"].strip("[]").split(","):
                address, bits = entry.strip().strip('"').split("/")
                index, sub = (int(part, 16) for part in address.split(":"))
                var = od[index] if sub == 0 and not hasattr(od[index], "subindices") else od[index][sub]
                assert var.pdo_mappable, (name, address)
                assert int(bits) == BITS.get(var.data_type, int(bits)), (name, address, var.data_type)
        for signal_name, data_type in [("position_actual_value", t.INTEGER32), ("bus_voltage", t.REAL64)]:
            if f'name = "{signal_name}"' in text:
                block = text.split(f'name = "{signal_name}"', 1)[1].split("[[", 1)[0]
                kind = "float" if data_type in FLOATS else "signed" if data_type in SIGNED else "unsigned"
                assert (f'value_type = "{kind}"' in block) == (kind != "unsigned"), (name, signal_name, block)
        results.append(f"{name} {len(profile_pdos(text))} PDOs agree")
    return "python-canopen reads every vendor EDS as the import does: " + "; ".join(results)


class Bringup:
    def __init__(self, binary, folder, bus, transport, rate_hz):
        self.binary = binary
        path = f"{VENDOR}/servo-velocity.eds"
        code, text, said = imported(binary, path)
        assert code == 0, said
        text += AXIS
        self.profile = os.path.join(folder, "vendor-drive.toml")
        open(self.profile, "w").write(relaxed(text))
        check = subprocess.run([binary, "map", "check", self.profile], capture_output=True, text=True)
        assert check.returncode == 0, check.stdout
        self.network = canopen.Network()
        self.network.connect(**bus)
        self.period_s = 1.0 / rate_hz
        self.drive = Fixture(self.network, NODE, read_od(path), True, self.period_s)
        self.rig = subprocess.Popen([binary, "run", "--profile", self.profile, "--vehicle", "utnrs",
                                     f"--bus=motion={transport}", "--arm", "--duration-s", "60",
                                     "--rate-hz", str(rate_hz)],
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.started = time.monotonic()
        self.output = []
        self.reader = threading.Thread(target=lambda: self.output.extend(self.rig.stdout), daemon=True)
        self.reader.start()

    def close(self):
        self.drive.node.nmt.stop_heartbeat()
        if self.rig.poll() is None:
            self.rig.kill()
        self.network.disconnect()


# The heave axis on the drive's target position (µm), cued by the washout.
AXIS = """
[[motion_axis]]
quantity = "motion.heave"
signal = "axis_rpdo1.target_position"
eng = [-0.17, 0.17]
raw = [-170000, 170000]
neutral = 0.0
velocity_limit_per_s = 0.25
acceleration_limit_per_s2 = 4.0
jerk_limit_per_s3 = 80.0

[motion]
washout = true
"""


def relaxed(text):
    """Timeouts `4 × PATIENCE` times longer: python's threads on a loaded machine."""
    slower = 4 * PATIENCE
    for key, value in [("timeout_ms", 100)]:
        text = text.replace(f"\n{key} = {value}\n", f"\n{key} = {value * slower}\n")
    return text.replace("heartbeat_ms = 100\n", f"heartbeat_ms = 100\nheartbeat_timeout_ms = {300 * slower}\n") \
        + f"\n[canopen]\nsdo_timeout_ms = {100 * slower}\nstate_timeout_ms = {500 * slower}\n"


def check_start(session):
    drive = session.drive
    state = lambda: f"{drive.node.nmt.state} {drive.nmt_seen[-3:]} {''.join(session.output[-5:])}"
    wait_for("the node operational", lambda: drive.node.nmt.state == "OPERATIONAL", 10, state)
    assert drive.mapped(0x1600) == [(0x6040, 0, 16), (0x607A, 0, 32)], drive.mapped(0x1600)
    assert drive.mapped(0x1A00) == [(0x6041, 0, 16), (0x6064, 0, 32)], drive.mapped(0x1A00)
    assert drive.get(0x1400, 1, "<I") == 0x200 + NODE
    assert drive.get(0x1800, 1, "<I") == 0x180 + NODE
    assert drive.get(0x1800, 2, "<B") == 1, "TPDO 1 on every SYNC"
    assert drive.get(0x6060, 0, "<b") == 8
    assert (drive.get(0x60C2, 1, "<B"), drive.get(0x60C2, 2, "<b")) == (10, -3)
    assert drive.get(0x1017, 0, "<H") == 100
    return (f"START: the velocity drive remapped for CSP (1600, 1A00), mode 8, interpolation 10 ms, heartbeat, "
            f"operational {time.monotonic() - session.started:.1f} s after start")


def check_enabled_and_following(session):
    drive = session.drive
    state = lambda: f"{drive.history[-6:]} {''.join(session.output[-5:])}"
    wait_for("the drive enabled", drive.enabled, 5, state)
    mark = len(drive.received)
    time.sleep(1.0 * PATIENCE)
    with drive.lock:
        targets = [target for (_, cw, target) in drive.received[mark:] if cw == 0x0F]
        position = drive.position
    assert targets, drive.received[-5:]
    steps = [abs(b - a) for a, b in zip(targets, targets[1:])]
    assert max(steps, default=0) <= 250_000 * session.period_s + 1, max(steps)
    assert abs(position - targets[-1]) < 2000, (position, targets[-1])
    return f"armed: operation enabled, {len(targets)} targets followed within the axis's speed"


def check_sigterm(session):
    session.rig.send_signal(signal.SIGTERM)
    session.rig.wait(timeout=20 * PATIENCE)
    drive = session.drive
    wait_for("the node stopped", lambda: drive.node.nmt.state == "STOPPED", 3)
    assert not drive.enabled(), hex(drive.get(0x6041, 0, "<H"))
    return f"SIGTERM: exit {session.rig.returncode}, the drive disabled, the node stopped by NMT"


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("binary")
    parser.add_argument("--socketcan", help="a kernel CAN interface instead of udp_multicast")
    parser.add_argument("--rate-hz", type=int, default=100)
    parser.add_argument("--patience", type=int, default=1)
    args = parser.parse_args()
    global PATIENCE
    PATIENCE = args.patience
    binary = os.path.realpath(args.binary)
    if args.socketcan:
        bus, transport = {"interface": "socketcan", "channel": args.socketcan}, f"socketcan:{args.socketcan}"
    else:
        bus, transport = {"interface": "udp_multicast", "channel": GROUP, "port": PORT}, f"udp:{GROUP}:{PORT}"
    failed = interop_checks.run([check_python_reads_the_same_eds], binary)
    with tempfile.TemporaryDirectory() as folder:
        session = Bringup(binary, folder, bus, transport, args.rate_hz)
        try:
            failed |= interop_checks.run([check_start, check_enabled_and_following, check_sigterm], session)
        finally:
            session.close()
    return failed


if __name__ == "__main__":
    sys.exit(main())
