#!/usr/bin/env python3
"""What the CIGI host costs the cycle: `hilbridge demo --vehicle sub300` for SECONDS, three times
without `--cigi` and three times with it (against an IG this script plays on 127.0.0.1, which
answers every frame with a Start of Frame), alternating, in one run on one machine. Each run's
cycle time (p50 and p99 of `step`, from the station's /api/snapshot just before the end) is
printed, then the medians of each side and their ratio.

Usage: cigi-cost.py path/to/hilbridge [SECONDS]
"""

import json
import socket
import statistics
import struct
import subprocess
import sys
import threading
import time
import urllib.request

from interop_checks import free_port


def play_ig(sock, stop):
    frame = 0
    while not stop.is_set():
        try:
            data, sender = sock.recvfrom(4096)
        except socket.timeout:
            continue
        frame += 1
        host = struct.unpack(">I", data[8:12])[0]
        sock.sendto(struct.pack(">BBBbBBHIII4x", 101, 24, 3, 0, 0, 0x31, 0x8000, frame, 0, host), ("127.0.0.1", sock.getsockname()[1] + 1))


def run(hilbridge, seconds, cigi):
    station = free_port(socket.SOCK_STREAM)
    args = [hilbridge, "demo", "--vehicle", "sub300", "--duration-s", str(seconds), "--quiet", "--station", str(station)]
    stop, ig = threading.Event(), None
    if cigi:
        port = free_port()
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", port))
        sock.settimeout(0.1)
        ig = threading.Thread(target=play_ig, args=(sock, stop), daemon=True)
        ig.start()
        args += ["--cigi", f"127.0.0.1:{port}"]
    demo = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    for line in demo.stderr:
        if line.startswith("instructor station:"):
            break
    time.sleep(seconds - 1.5)
    with urllib.request.urlopen(f"http://127.0.0.1:{station}/api/snapshot", timeout=5) as reply:
        view = json.loads(reply.read())
    demo.communicate(timeout=60)
    stop.set()
    return view["cycle_p50_us"], view["cycle_p99_us"]


def main():
    hilbridge = sys.argv[1]
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 20.0
    runs = {False: [], True: []}
    for _ in range(3):
        for cigi in (False, True):
            p50, p99 = run(hilbridge, seconds, cigi)
            runs[cigi].append((p50, p99))
            print(f"{'with' if cigi else 'without'} --cigi: cycle p50 {p50} us, p99 {p99} us", flush=True)
    median = {side: [statistics.median(r[i] for r in runs[side]) for i in (0, 1)] for side in runs}
    print(f"median p50 {median[False][0]} us without, {median[True][0]} us with ({median[True][0] / max(median[False][0], 1):.2f}x); "
          f"p99 {median[False][1]} us without, {median[True][1]} us with ({median[True][1] / max(median[False][1], 1):.2f}x)")


if __name__ == "__main__":
    main()
