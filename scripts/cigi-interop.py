#!/usr/bin/env python3
"""CIGI 3.3 against Wireshark's dissector (Debian's tshark), an independent reading of the
standard, on 127.0.0.1 only.

Runs `hilbridge demo --vehicle sub300 --cigi ... --record DIR --station ...` while this script
plays an image generator: it keeps every host datagram, answers each with a Start of Frame in
little-endian order (the host writes big-endian: both orders are met) and sends one datagram
that is not CIGI. Through the station it narrows the field of view, sets a 12.5 m visibility,
then an infinite one. Then every kept datagram is wrapped into a capture (text2pcap) and decoded
by tshark, and checked:
  the cigi layer is there with IG Control, Entity Control, View Control, View Definition and
  Weather Control in that order, in CIGI 3 with minor version 3 and the big-endian magic; the
  host frame is the rig's cycle and its timestamp the cycle's time in 10 us ticks; the IG mode
  is operate exactly while the rig simulates; the Entity Control's pose equals the recording's
  state at that cycle (north, east and up in metres to 1e-9, roll, pitch and yaw to the six
  significant digits tshark prints of the packet's f32); the View Control rides on the vehicle
  at the profile's camera mount, its pitch following the demo's camera joystick 20 degrees
  down; the View
  Definition's half-angles are the field of view's and its far plane the visibility; the Weather
  Control's visibility follows the instructor, switched off when infinite. Last, the host's own
  report and the station's: the Start of Frame heard, the IG's frame counter and lag, the junk
  counted and never fatal.

Usage: cigi-interop.py path/to/hilbridge
Prints one line per check and a cargo-style "test result:" line.
"""

import json
import math
import os
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

from interop_checks import free_port, read_cycles_file

results = []

# The shipped SUB 300 console's [view] section (hw-profiles/sub300-console.toml).
MOUNT_M = (0.9, 0.0, 0.2)
ASPECT = 16.0 / 9.0
ENTITY_ID, ENTITY_TYPE = 1, 300
FLOOR_DEPTH_M = 60.0


def check(name, ok, detail=""):
    results.append(bool(ok))
    print(f"{'ok  ' if ok else 'FAIL'} {name}{'' if ok else ': ' + str(detail)}", flush=True)


def read_cycles(path):
    header, columns, data = read_cycles_file(path)
    width = len(columns)
    rows = {}
    for start in range(0, len(data) - 8 * width + 1, 8 * width):
        row = dict(zip(columns, struct.unpack_from(f"<{width}d", data, start)))
        rows[int(row["tick"])] = row
    return rows, header


def play_ig(sock, host_port, kept, stop):
    """Keeps every host datagram and answers it with a little-endian Start of Frame."""
    ig_frame = 0
    while not stop.is_set():
        try:
            data, _ = sock.recvfrom(4096)
        except socket.timeout:
            continue
        kept.append((time.monotonic(), data))
        ig_frame += 1
        host_frame = struct.unpack(">I", data[8:12])[0] if len(data) >= 12 else 0
        sof = struct.pack("<BBBbBBHIII4x", 101, 24, 3, 0, 0, 0x31, 0x8000, ig_frame, ig_frame * 1667, host_frame)
        sock.sendto(sof, ("127.0.0.1", host_port))
        if ig_frame == 50:
            sock.sendto(b"this is not a start of frame", ("127.0.0.1", host_port))


def station(port, path, body=None):
    data = json.dumps(body).encode() if body is not None else None
    request = urllib.request.Request(f"http://127.0.0.1:{port}{path}", data=data, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(request, timeout=5) as reply:
        return json.loads(reply.read() or b"null")


def decode(datagrams, ig_port):
    """tshark's reading of the datagrams, one list of (packet name, fields) per datagram."""
    directory = tempfile.mkdtemp()
    text, capture = os.path.join(directory, "host.txt"), os.path.join(directory, "host.pcap")
    with open(text, "w") as f:
        for _, data in datagrams:
            for offset in range(0, len(data), 16):
                f.write(f"{offset:06x} " + " ".join(f"{b:02x}" for b in data[offset:offset + 16]) + "\n")
    subprocess.run(["text2pcap", "-q", "-u", f"50000,{ig_port}", text, capture], check=True, capture_output=True)
    out = subprocess.run(["tshark", "-r", capture, "-d", f"udp.port=={ig_port},cigi", "-T", "json"],
                         check=True, capture_output=True, text=True).stdout
    frames = []
    for packet in json.loads(out):
        layer = packet["_source"]["layers"].get("cigi")
        frames.append([] if layer is None else [(name, fields) for name, fields in layer.items() if isinstance(fields, dict)])
    return frames


def number(fields, key):
    return float(fields[key])


def check_frames(frames, datagrams, rows, rate_hz):
    check("tshark found the cigi layer in every host datagram", frames and all(frames), sum(1 for f in frames if not f))
    names = [name for name, _ in frames[0]] if frames else []
    order = ["cigi.ig_control", "cigi.entity_control", "cigi.view_control", "cigi.view_def", "cigi.weather_control"]
    check("each frame is IG Control, Entity Control, View Control, View Definition, Weather Control", all([n for n, _ in f] == order for f in frames), names)
    worst = {"position": 0.0, "angle": 0.0, "timestamp": 0}
    problems = []
    fov_seen, far_seen, visibility_seen, enabled_seen, tilts, pans = set(), set(), set(), set(), [], []
    for index, frame in enumerate(frames):
        parts = dict(frame)
        ig, entity, view, definition, weather = (parts.get(n, {}) for n in order)
        tick = int(ig.get("cigi.ig_control.host_frame_number", -1))
        row = rows.get(tick)
        if row is None:
            problems.append(f"frame {index}: host frame {tick} is no recorded cycle")
            continue
        if ig.get("cigi.version") != "3" or ig.get("cigi.ig_control.minor_version") != "3" or ig.get("cigi.byte_swap") != "0x8000":
            problems.append(f"frame {index}: not CIGI 3.3 big-endian: {ig}")
        worst["timestamp"] = max(worst["timestamp"], abs(int(ig["cigi.ig_control.timestamp"]) - int(tick / rate_hz * 1e5)))
        simulating = int(row["lifecycle"]) in (1, 2)
        if (ig.get("cigi.ig_control.ig_mode") == "1") != simulating:
            problems.append(f"frame {index}: IG mode {ig.get('cigi.ig_control.ig_mode')} at lifecycle {row['lifecycle']}")
        expected = {"lat_xoff": row["state.north_m"], "lon_yoff": row["state.east_m"], "alt_zoff": -row["state.down_m"]}
        for key, value in expected.items():
            worst["position"] = max(worst["position"], abs(number(entity, f"cigi.entity_control.{key}") - value))
        angles = {"roll": row["state.roll_rad"], "pitch": row["state.pitch_rad"], "yaw": row["state.yaw_rad"]}
        for key, radians in angles.items():
            degrees = math.degrees(radians) % 360.0 if key == "yaw" else math.degrees(radians)
            got = number(entity, f"cigi.entity_control.{key}")
            worst["angle"] = max(worst["angle"], abs(got - degrees) / max(1.0, abs(degrees)))
        if (entity.get("cigi.entity_control.entity_id"), entity.get("cigi.entity_control.entity_type")) != (str(ENTITY_ID), str(ENTITY_TYPE)):
            problems.append(f"frame {index}: entity {entity.get('cigi.entity_control.entity_id')} type {entity.get('cigi.entity_control.entity_type')}")
        offsets = tuple(number(view, f"cigi.view_control.{axis}off") for axis in "xyz")
        if view.get("cigi.view_control.entity_id") != str(ENTITY_ID) or any(abs(a - b) > 1e-6 for a, b in zip(offsets, MOUNT_M)):
            problems.append(f"frame {index}: view on entity {view.get('cigi.view_control.entity_id')} at {offsets}")
        pans.append(number(view, "cigi.view_control.yaw"))
        tilts.append(number(view, "cigi.view_control.pitch"))
        top, right = number(definition, "cigi.view_def.top"), number(definition, "cigi.view_def.right")
        fov_seen.add(round(2 * top, 3))
        expected_right = math.degrees(math.atan(math.tan(math.radians(top)) * ASPECT))
        if abs(number(definition, "cigi.view_def.bottom") + top) > 1e-6 or abs(right - expected_right) > 1e-3:
            problems.append(f"frame {index}: frustum top {top} right {right} (expected {expected_right})")
        far_seen.add(number(definition, "cigi.view_def.far"))
        visibility_seen.add(number(weather, "cigi.weather_control.visibility_range"))
        enabled_seen.add(weather.get("cigi.weather_control.weather_enable"))
        if abs(number(weather, "cigi.weather_control.base_elevation") + FLOOR_DEPTH_M) > 1e-6:
            problems.append(f"frame {index}: fog base {weather.get('cigi.weather_control.base_elevation')}")
    check("every frame's fields agree with the recording's cycle and the profile's [view]", not problems, problems[:5])
    steady = all(b <= a + 1e-6 for a, b in zip(tilts, tilts[1:]))
    check("the view's pitch follows the demo's camera joystick down to 20 degrees (half deflection for 2 s at 20 deg/s) and holds",
          tilts and steady and abs(tilts[-1] + 20.0) < 0.5, (tilts[:1], tilts[-1:] if tilts else None))
    rising = all(b >= a - 1e-6 for a, b in zip(pans, pans[1:]))
    check("the view's yaw follows the demo's camera joystick right to 30 degrees (half deflection for 2 s at 30 deg/s) and holds",
          pans and rising and abs(pans[-1] - 30.0) < 0.7, (pans[:1], pans[-1:] if pans else None))
    check("the timestamp is the cycle's time in 10 us ticks", worst["timestamp"] <= 1, worst)
    check("the entity's position is the recorded NED state to 1e-9 m (north, east, up)", worst["position"] <= 1e-9, worst)
    check("roll, pitch and yaw are the recorded attitude to the six digits tshark prints of an f32", worst["angle"] <= 1e-5, worst)
    check("the field of view went from the profile's 50 to the instructor's 30 degrees", fov_seen >= {50.0, 30.0}, sorted(fov_seen))
    check("the far plane and the fog followed the visibility: 4 m, 12.5 m, then infinite (10 km, fog off)",
          {4.0, 12.5, 10000.0} <= far_seen and {4.0, 12.5, 10000.0} <= visibility_seen and {"1", "0"} <= enabled_seen,
          (sorted(far_seen), sorted(visibility_seen), enabled_seen))



def main():
    hilbridge = sys.argv[1]
    ig_port, station_port = free_port(), free_port(socket.SOCK_STREAM)
    host_port = ig_port + 1
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", ig_port))
    sock.settimeout(0.1)
    kept, stop = [], threading.Event()
    record = os.path.join(tempfile.mkdtemp(), "session")
    demo = subprocess.Popen(
        [hilbridge, "demo", "--vehicle", "sub300", "--duration-s", "9", "--quiet", "--cigi", f"127.0.0.1:{ig_port}",
         "--station", str(station_port), "--record", record],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in demo.stderr:
        lines.append(line)
        if line.startswith("instructor station:"):
            break
    threading.Thread(target=play_ig, args=(sock, host_port, kept, stop), daemon=True).start()
    time.sleep(2.0)
    station(station_port, "/api/command", {"command": "set_field_of_view", "field_of_view_deg": 30.0})
    time.sleep(1.5)
    station(station_port, "/api/command", {"command": "set_visibility", "visibility_m": 12.5})
    time.sleep(1.5)
    station(station_port, "/api/command", {"command": "set_visibility"})
    time.sleep(1.0)
    board = station(station_port, "/api/snapshot")["image_generator"]
    _, rest = demo.communicate(timeout=60)
    lines.append(rest)
    stop.set()
    text = "".join(lines)
    check("the demo ran with --cigi and exited 0", demo.returncode == 0, text[-400:])
    rows, header = read_cycles(os.path.join(record, "cycles.bin"))
    rate_hz = float(header.get("rate_hz", 50.0))
    check_frames(decode(kept, ig_port), kept, rows, rate_hz)
    report = next((line for line in text.splitlines() if line.startswith("cigi: sent")), "")
    heard = int(report.split("heard ")[1].split(" ")[0]) if "heard " in report else -1
    check("the host heard the IG's starts of frame (little-endian) and counted the junk once",
          heard >= len(kept) - 5 and "1 datagrams not understood" in report, report)
    check("the host says which IG frame it last heard", "last IG frame" in report, report)
    start = (board or {}).get("last_start") or {}
    check("the station shows the IG's frame counter, its lag and the junk counted",
          board is not None and board["frames_sent"] > 100 and start.get("ig_frame", 0) > 100 and start.get("little_endian") is True
          and board["lag_frames"] is not None and board["lag_frames"] <= 5 and board["not_understood"] == 1, board)
    failed = results.count(False)
    print(f"test result: {'ok' if failed == 0 else 'FAILED'}. {len(results) - failed} passed; {failed} failed; 0 ignored")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
