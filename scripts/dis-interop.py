#!/usr/bin/env python3
"""DIS interoperability with Open-DIS (PyPI opendis), an independent IEEE 1278.1 implementation,
on 127.0.0.1 only.

Runs `hilbridge demo --vehicle npsauv --dis ... --record DIR --station ...` while this script
  * listens on loopback and decodes every PDU the bridge sends with Open-DIS;
  * plays a surface ship with Open-DIS (dead reckoned FPW, heartbeat 1 s), a PDU of another
    exercise and a datagram that is not DIS, into the bridge's listening port;
  * freezes the vehicle through the station for three seconds.
Then checks, against the recording's cycle rows (the simulation's own NED state) and an
independent WGS-84 conversion (pymap3d):
  ids, type, marking; the geocentric position of every PDU to 1 mm; the DIS Euler angles, the
  velocities and the body rates; the heartbeat; that reckoning from the last PDU never strays
  past the thresholds; the freeze as the frozen bit with static dead reckoning; the last PDU
  deactivated; and that the bridge's own board (the station's /api/snapshot) holds the ship where
  it truly is, reckoned between its PDUs, with the foreign and malformed datagrams counted.

Last, if this machine can make a network namespace (root, iproute2), the same PDUs multicast to
239.1.2.3 inside one with only lo up: never onto a real interface.

Usage: dis-interop.py path/to/hilbridge
Prints one line per check and a cargo-style "test result:" line.
"""

import json
import math
import os
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from io import BytesIO

import numpy as np
import pymap3d
from opendis.DataOutputStream import DataOutputStream
from opendis.PduFactory import createPdu
from opendis.dis7 import EntityStatePdu

from interop_checks import read_cycles_file

# The shipped utnrs-cab.toml's [dis] section: the simulation's origin and the vehicle's ids.
ORIGIN = (32.65, -117.30, 0.0)
OWN = (1, 1, 1)
EXERCISE = 1
RATE_HZ = 100.0
HEARTBEAT_S = 5.0
POSITION_THRESHOLD_M = 1.0
ORIENTATION_THRESHOLD_DEG = 3.0
# The gateway looks at the rig 50 times a second: reckoning may stray for one look past a threshold.
LOOK_S = 0.02

SHIP_ID = (2, 3, 4)
SHIP_START_NED = np.array([800.0, -200.0, 0.0])
SHIP_VELOCITY_NED = np.array([0.0, 5.0, 0.0])

results = []


def check(name, ok, detail=""):
    results.append(ok)
    print(f"{'ok  ' if ok else 'FAIL'} {name}{': ' + detail if detail else ''}", flush=True)


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def free_tcp_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def ned_to_ecef_rotation(lat_deg, lon_deg):
    """Columns: the north, east and down unit vectors in ECEF (written here, from the definition)."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    north = [-math.sin(lat) * math.cos(lon), -math.sin(lat) * math.sin(lon), math.cos(lat)]
    east = [-math.sin(lon), math.cos(lon), 0.0]
    down = [-math.cos(lat) * math.cos(lon), -math.cos(lat) * math.sin(lon), -math.sin(lat)]
    return np.array([north, east, down]).T


def zyx(psi, theta, phi):
    """Body-to-frame rotation for heading psi, pitch theta, roll phi (z-y-x)."""
    cz, sz = math.cos(psi), math.sin(psi)
    cy, sy = math.cos(theta), math.sin(theta)
    cx, sx = math.cos(phi), math.sin(phi)
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    return rz @ ry @ rx


def rotation_angle(a, b):
    return math.acos(max(-1.0, min(1.0, (np.trace(a.T @ b) - 1.0) / 2.0)))


def ship_pdu(t, exercise=EXERCISE):
    """The ship at t seconds of this script's clock, as Open-DIS writes it."""
    ned = SHIP_START_NED + SHIP_VELOCITY_NED * t
    pdu = EntityStatePdu()
    # Open-DIS 1.0's constructor leaves the header's type, family and status unset: set them.
    pdu.protocolVersion, pdu.pduType, pdu.protocolFamily, pdu.pduStatus = 7, 1, 1, 0
    pdu.exerciseID = exercise
    pdu.entityID.siteID, pdu.entityID.applicationID, pdu.entityID.entityID = SHIP_ID
    pdu.forceId = 2
    et = pdu.entityType
    et.entityKind, et.domain, et.country, et.category, et.subcategory, et.specific, et.extra = 1, 3, 225, 6, 0, 0, 0
    x, y, z = pymap3d.ned2ecef(*ned, *ORIGIN)
    pdu.entityLocation.x, pdu.entityLocation.y, pdu.entityLocation.z = x, y, z
    vx, vy, vz = pymap3d.enu2uvw(SHIP_VELOCITY_NED[1], SHIP_VELOCITY_NED[0], -SHIP_VELOCITY_NED[2], ORIGIN[0], ORIGIN[1])
    pdu.entityLinearVelocity.x, pdu.entityLinearVelocity.y, pdu.entityLinearVelocity.z = vx, vy, vz
    body = ned_to_ecef_rotation(ORIGIN[0], ORIGIN[1]) @ zyx(math.pi / 2, 0.0, 0.0)
    pdu.entityOrientation.psi = math.atan2(body[1, 0], body[0, 0])
    pdu.entityOrientation.theta = -math.asin(body[2, 0])
    pdu.entityOrientation.phi = math.atan2(body[2, 1], body[2, 2])
    pdu.entityAppearance = 0
    pdu.capabilities = 0
    pdu.deadReckoningParameters.deadReckoningAlgorithm = 2
    pdu.marking.setString("SHIP")
    pdu.timestamp = (int((t % 3600.0) / 3600.0 * 2**31) & 0x7FFFFFFF) << 1
    pdu.length = 144
    stream = BytesIO()
    pdu.serialize(DataOutputStream(stream))
    return stream.getvalue()


def read_cycles(path):
    _, columns, data = read_cycles_file(path)
    width = len(columns)
    count = len(data) // (8 * width)
    rows = np.frombuffer(data[: count * 8 * width], dtype="<f8").reshape(count, width)
    return {name: rows[:, i] for i, name in enumerate(columns)}


def listen(sock, received, stop):
    while not stop.is_set():
        try:
            data, _ = sock.recvfrom(8192)
        except socket.timeout:
            continue
        received.append(data)


def play_ship(port, started, stop):
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.sendto(b"definitely not a DIS PDU", ("127.0.0.1", port))
    sender.sendto(ship_pdu(0.0, exercise=9), ("127.0.0.1", port))
    while not stop.is_set():
        sender.sendto(ship_pdu(time.monotonic() - started), ("127.0.0.1", port))
        stop.wait(1.0)


def station(port, path, body=None):
    data = json.dumps(body).encode() if body is not None else None
    request = urllib.request.Request(f"http://127.0.0.1:{port}{path}", data=data, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(request, timeout=5) as reply:
        return json.loads(reply.read() or b"null")


def main():
    hilbridge = sys.argv[1]
    ours_to, ours_from, station_port = free_port(), free_port(), free_tcp_port()
    inbox = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    inbox.bind(("127.0.0.1", ours_to))
    inbox.settimeout(0.1)
    received, stop = [], threading.Event()
    threading.Thread(target=listen, args=(inbox, received, stop), daemon=True).start()
    record = os.path.join(tempfile.mkdtemp(), "session")
    demo = subprocess.Popen(
        [hilbridge, "demo", "--vehicle", "npsauv", "--duration-s", "16", "--dis", f"127.0.0.1:{ours_to}",
         "--dis-listen", f"127.0.0.1:{ours_from}", "--station", str(station_port), "--record", record],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines = []
    # The gateway says where it sends ("dis: ..."), then the station where it serves: both up.
    for line in demo.stderr:
        lines.append(line)
        if line.startswith("instructor station:"):
            break
    started = time.monotonic()
    threading.Thread(target=play_ship, args=(ours_from, started, stop), daemon=True).start()
    time.sleep(5.5)
    board = station(station_port, "/api/snapshot")["exercise"]
    seen_at = time.monotonic() - started
    station(station_port, "/api/command", {"command": "freeze"})
    time.sleep(3.0)
    station(station_port, "/api/command", {"command": "normal"})
    rest, _ = demo.communicate(timeout=60)
    lines.append(rest)
    stop.set()
    time.sleep(0.3)
    check("the demo ran with --dis and exited 0", demo.returncode == 0, "".join(lines)[-300:] if demo.returncode else "")
    check_board(board, seen_at)
    check_pdus(received, read_cycles(os.path.join(record, "cycles.bin")))
    check_sigterm(hilbridge)
    check_multicast(hilbridge)
    failed = results.count(False)
    print(f"test result: {'ok' if failed == 0 else 'FAILED'}. {len(results) - failed} passed; {failed} failed; 0 ignored")
    return 1 if failed else 0


GROUP = "239.1.2.3"


def multicast_listener(seconds):
    """Inside the test's network namespace: Open-DIS decodes what arrives on the group."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind(("0.0.0.0", 3000))
    membership = struct.pack("4s4s", socket.inet_aton(GROUP), socket.inet_aton("0.0.0.0"))
    sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
    sock.settimeout(seconds)
    markings = []
    try:
        while True:
            pdu = createPdu(sock.recvfrom(8192)[0])
            markings.append(pdu.marking.charactersString().strip())
    except socket.timeout:
        pass
    print(json.dumps(markings), flush=True)


def check_multicast(hilbridge):
    """Multicast, in a network namespace of its own with only lo up (never a real interface)."""
    namespace = f"hilbridge-dis-{os.getpid()}"
    setup = [["ip", "netns", "add", namespace], ["ip", "-n", namespace, "link", "set", "lo", "up"],
             ["ip", "-n", namespace, "link", "set", "lo", "multicast", "on"],
             ["ip", "-n", namespace, "route", "add", "224.0.0.0/4", "dev", "lo"]]
    try:
        for command in setup:
            subprocess.run(command, check=True, capture_output=True)
    except (OSError, subprocess.CalledProcessError) as error:
        print(f"skip multicast: cannot make a network namespace here ({error})")
        subprocess.run(["ip", "netns", "del", namespace], capture_output=True)
        return
    try:
        inside = ["ip", "netns", "exec", namespace]
        listener = subprocess.Popen(inside + [sys.executable, __file__, "--multicast-listener", "6"], stdout=subprocess.PIPE, text=True)
        time.sleep(0.5)
        demo = subprocess.run(inside + [hilbridge, "demo", "--vehicle", "sub300", "--duration-s", "3", "--dis", f"{GROUP}:3000"],
                              capture_output=True, text=True, timeout=60)
        markings = json.loads(listener.communicate(timeout=30)[0])
        own = [line for line in demo.stderr.splitlines() if line.startswith("dis: sent")]
        check("multicast to 239.1.2.3 in a namespace with only lo: Open-DIS decodes every PDU, the bridge ignores its own",
              demo.returncode == 0 and len(markings) >= 2 and set(markings) == {"SUB300"} and own and " 0 entity reports" in own[0],
              f"{len(markings)} PDUs; {own[0] if own else demo.stderr[-200:]}")
    finally:
        subprocess.run(["ip", "netns", "del", namespace], capture_output=True)


def check_sigterm(hilbridge):
    """SIGTERM: the bridge parks, and the vehicle leaves the exercise with a deactivated PDU."""
    port = free_port()
    inbox = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    inbox.bind(("127.0.0.1", port))
    inbox.settimeout(20)
    demo = subprocess.Popen([hilbridge, "demo", "--vehicle", "sub300", "--duration-s", "600", "--dis", f"127.0.0.1:{port}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    first = createPdu(inbox.recvfrom(8192)[0])
    demo.send_signal(signal.SIGTERM)
    _, stderr = demo.communicate(timeout=60)
    pdus = [first]
    inbox.settimeout(0.5)
    try:
        while True:
            pdus.append(createPdu(inbox.recvfrom(8192)[0]))
    except socket.timeout:
        pass
    last = pdus[-1]
    check("SIGTERM: exit 0 and a last PDU marking the SUB 300 deactivated",
          demo.returncode == 0 and bool(last.entityAppearance & (1 << 23)) and last.marking.charactersString().strip() == "SUB300",
          f"exit {demo.returncode}, {len(pdus)} PDUs, last appearance {hex(last.entityAppearance)}")


def check_board(board, seen_at):
    ships = [c for c in board["contacts"] if c["id"] == "2:3:4"]
    check("the bridge holds Open-DIS's ship, and only it", len(board["contacts"]) == 1 and len(ships) == 1, str(board["contacts"]))
    if not ships:
        return
    ship = ships[0]
    truth = SHIP_START_NED + SHIP_VELOCITY_NED * seen_at
    error = float(np.linalg.norm(np.array(ship["ned_m"]) - truth))
    # The ship reckoned on from a PDU up to 1 s old, read within a few ms of the truth.
    # The board is refreshed ten times a second: at 5 m/s it may be up to 0.5 m behind the truth.
    check("the ship is reckoned where it truly is (FPW between its PDUs)", error < POSITION_THRESHOLD_M, f"{error:.3f} m off")
    check("its marking, type and force", (ship["marking"], ship["entity_type"], ship["force"]) == ("SHIP", "1.3.225.6.0.0.0", 2), str(ship))
    check("its heading and speed", abs(ship["heading_deg"] - 90.0) < 1e-3 and abs(ship["speed_m_s"] - 5.0) < 1e-4, f"{ship['heading_deg']} {ship['speed_m_s']}")
    lat, lon, _ = pymap3d.ned2geodetic(*truth, *ORIGIN)
    check("its geodetic position", abs(ship["position"]["latitude_deg"] - lat) < 1e-5 and abs(ship["position"]["longitude_deg"] - lon) < 1e-5)
    stats = board["stats"]
    check("the other exercise's PDU ignored and the non-DIS datagram counted", stats["ignored"] >= 1 and stats["malformed"] >= 1, str(stats))
    nearest = board["nearest"]
    check("the nearest contact is the ship", nearest is not None and nearest["contacts"] == 1 and abs(nearest["range_m"] - ship["range_m"]) < 1e-9)


def check_pdus(received, rows):
    pdus = [createPdu(data) for data in received]
    check("Open-DIS decodes every datagram as an entity state PDU", len(pdus) >= 4 and all(p is not None and p.pduType == 1 for p in pdus), f"{len(pdus)} PDUs")
    check("DIS 7, exercise 1, entity 1:1:1, platform/subsurface/USA/UUV, marking NPSAUV", all(
        p.protocolVersion == 7 and p.exerciseID == EXERCISE
        and (p.entityID.siteID, p.entityID.applicationID, p.entityID.entityID) == OWN
        and (p.entityType.entityKind, p.entityType.domain, p.entityType.country, p.entityType.category) == (1, 4, 225, 8)
        and p.marking.charactersString().strip() == "NPSAUV" for p in pdus))
    ticks = rows["tick"].astype(np.int64)
    index = {int(t): i for i, t in enumerate(ticks)}
    rotation = ned_to_ecef_rotation(ORIGIN[0], ORIGIN[1])
    worst = {"position": 0.0, "angle": 0.0, "velocity": 0.0, "rate": 0.0}
    moving, frozen, unmatched = [], [], []
    for p in pdus[:-1]:
        tick = round((p.timestamp >> 1) / 2**31 * 3600.0 * RATE_HZ)
        i = index.get(tick)
        if i is None:
            unmatched.append(tick)
            continue
        north, east, down = rows["state.north_m"][i], rows["state.east_m"][i], rows["state.down_m"][i]
        expected = np.array(pymap3d.ned2ecef(north, east, down, *ORIGIN))
        got = np.array([p.entityLocation.x, p.entityLocation.y, p.entityLocation.z])
        worst["position"] = max(worst["position"], float(np.linalg.norm(got - expected)))
        roll, pitch, yaw = rows["state.roll_rad"][i], rows["state.pitch_rad"][i], rows["state.yaw_rad"][i]
        body = rotation @ zyx(yaw, pitch, roll)
        o = p.entityOrientation
        worst["angle"] = max(worst["angle"], rotation_angle(body, zyx(o.psi, o.theta, o.phi)))
        is_frozen = bool(p.entityAppearance & (1 << 21))
        velocity = np.array([p.entityLinearVelocity.x, p.entityLinearVelocity.y, p.entityLinearVelocity.z])
        if is_frozen:
            frozen.append((i, p))
            ok = p.deadReckoningParameters.deadReckoningAlgorithm == 1 and not velocity.any()
            worst["velocity"] = max(worst["velocity"], 0.0 if ok else 1e9)
            continue
        moving.append((i, p))
        body_velocity = [rows[f"state.{c}_m_s"][i] for c in "uvw"]
        ned_velocity = zyx(yaw, pitch, roll) @ body_velocity
        expected_velocity = np.array(pymap3d.enu2uvw(ned_velocity[1], ned_velocity[0], -ned_velocity[2], ORIGIN[0], ORIGIN[1]))
        worst["velocity"] = max(worst["velocity"], float(np.linalg.norm(velocity - expected_velocity)))
        w = p.deadReckoningParameters.entityAngularVelocity
        rates = np.array([rows[f"state.{c}_rad_s"][i] for c in "pqr"])
        worst["rate"] = max(worst["rate"], float(np.linalg.norm(np.array([w.x, w.y, w.z]) - rates)))
    check("every PDU's timestamp is a recorded cycle", not unmatched, f"unmatched ticks {unmatched} of {ticks[0]}..{ticks[-1]}")
    check("geocentric position to 1 mm (pymap3d's ned2ecef of the recorded NED)", worst["position"] < 1e-3, f"worst {worst['position'] * 1000:.4f} mm")
    check("DIS Euler angles to 1e-5 rad (f32 on the wire)", worst["angle"] < 1e-5, f"worst {worst['angle']:.2e} rad")
    check("linear velocity (ECEF) to 1e-4 m/s; frozen PDUs at rest, DR static", worst["velocity"] < 1e-4, f"worst {worst['velocity']:.2e}")
    check("angular velocity (body) to 1e-6 rad/s", worst["rate"] < 1e-6, f"worst {worst['rate']:.2e}")
    check("moving PDUs use DR algorithm 4 (RVW)", all(p.deadReckoningParameters.deadReckoningAlgorithm == 4 for _, p in moving))
    check_freeze(frozen, moving, rows)
    check_issuance(pdus, moving, rows)
    last = pdus[-1]
    check("the last PDU marks the vehicle deactivated (bit 23) and frozen", bool(last.entityAppearance & (1 << 23)) and bool(last.entityAppearance & (1 << 21)), hex(last.entityAppearance))


def check_freeze(frozen, moving, rows):
    mode = rows["mode"]
    held = [i for i, _ in frozen if mode[i] == 1]
    check("the instructor's freeze goes out as frozen, and normal again after", len(held) >= 1 and any(i > held[-1] for i, _ in moving), f"{len(held)} frozen-mode PDUs")


def check_issuance(pdus, moving, rows):
    times = [(p.timestamp >> 1) / 2**31 * 3600.0 for p in pdus]
    gaps = np.diff(times)
    check("the heartbeat: never more than 5 s between PDUs", gaps.max() <= HEARTBEAT_S + LOOK_S + 1e-6, f"longest {gaps.max():.3f} s")
    speed = np.sqrt(rows["state.u_m_s"] ** 2 + rows["state.v_m_s"] ** 2 + rows["state.w_m_s"] ** 2).max()
    rotation = ned_to_ecef_rotation(ORIGIN[0], ORIGIN[1])
    worst_position, worst_angle = 0.0, 0.0
    ticks = rows["tick"]
    for k, (i, p) in enumerate(moving):
        end = moving[k + 1][0] if k + 1 < len(moving) else len(ticks)
        end = min(end, next((j for j in range(i + 1, len(ticks)) if rows["mode"][j] != 0 or rows["lifecycle"][j] not in (1, 2)), end))
        a = p.deadReckoningParameters.entityLinearAcceleration
        v = np.array([p.entityLinearVelocity.x, p.entityLinearVelocity.y, p.entityLinearVelocity.z])
        acc = np.array([a.x, a.y, a.z])
        start = np.array([p.entityLocation.x, p.entityLocation.y, p.entityLocation.z])
        o = p.entityOrientation
        w = p.deadReckoningParameters.entityAngularVelocity
        omega = np.array([w.x, w.y, w.z])
        for j in range(i + 1, end):
            dt = (ticks[j] - ticks[i]) / RATE_HZ
            reckoned = start + v * dt + 0.5 * acc * dt * dt
            truth = np.array(pymap3d.ned2ecef(rows["state.north_m"][j], rows["state.east_m"][j], rows["state.down_m"][j], *ORIGIN))
            worst_position = max(worst_position, float(np.linalg.norm(reckoned - truth)))
            turned = zyx(o.psi, o.theta, o.phi) @ axis_angle(omega * dt)
            body = rotation @ zyx(rows["state.yaw_rad"][j], rows["state.pitch_rad"][j], rows["state.roll_rad"][j])
            worst_angle = max(worst_angle, rotation_angle(turned, body))
    margin = speed * LOOK_S
    check("reckoning from the last PDU (RVW) never strays past 1 m", worst_position <= POSITION_THRESHOLD_M + margin, f"worst {worst_position:.3f} m")
    check("nor past 3°", math.degrees(worst_angle) <= ORIENTATION_THRESHOLD_DEG + 0.1, f"worst {math.degrees(worst_angle):.3f}°")


def axis_angle(vector):
    angle = float(np.linalg.norm(vector))
    if angle < 1e-15:
        return np.eye(3)
    k = vector / angle
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


if __name__ == "__main__":
    if sys.argv[1:2] == ["--multicast-listener"]:
        multicast_listener(float(sys.argv[2]))
        sys.exit(0)
    sys.exit(main())
