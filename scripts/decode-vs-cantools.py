#!/usr/bin/env python3
"""`hilbridge map decode` against `cantools decode --no-strict --single-line` on the same candump
log of a real DBC, output to a file, three runs; prints each run's times and the ratios.

The log: FRAMES seeded random frames (default 1,000,000) of every message of cantools' vehicle.dbc
(a Racelogic vehicle database: 217 messages, 8 bytes and less, extended ids). hilbridge decodes it
through the profile `map import-dbc` makes of the same DBC, in each of its output modes.
Run: python3 scripts/decode-vs-cantools.py target/release/hilbridge [FRAMES]
"""
import os
import random
import subprocess
import sys
import tempfile
import time

import cantools

here = os.path.dirname(os.path.abspath(__file__))
dbc = os.path.join(here, "..", "vcan-tests", "fixtures", "dbc", "cantools", "vehicle.dbc")
binary = sys.argv[1]
frames = int(sys.argv[2]) if len(sys.argv) > 2 else 1_000_000


def timed(command, log, out):
    with open(log) as stdin, open(out, "w") as stdout:
        started = time.perf_counter()
        subprocess.run(command, stdin=stdin, stdout=stdout, stderr=subprocess.DEVNULL, check=True)
        return time.perf_counter() - started


def main():
    database = cantools.database.load_file(dbc, strict=False, encoding="cp1252")
    rng = random.Random(1)
    with tempfile.TemporaryDirectory() as tmp:
        log, profile, out = (os.path.join(tmp, name) for name in ("frames.log", "vehicle.toml", "out.txt"))
        with open(log, "w") as f:
            for i in range(frames):
                message = rng.choice(database.messages)
                payload = bytes(rng.getrandbits(8) for _ in range(message.length))
                ident = f"{message.frame_id:08X}" if message.is_extended_frame else f"{message.frame_id:03X}"
                f.write(f"({1700000000 + i / 1000:.6f}) can0 {ident}#{payload.hex().upper()}\n")
        subprocess.run([binary, "map", "import-dbc", dbc, "-o", profile], check=True, capture_output=True)
        modes = {"lines": [], "--single-line": ["--single-line"], "--json": ["--json"]}
        print(f"{frames} frames of {os.path.basename(dbc)}, output to a file")
        ratios = {mode: [] for mode in modes}
        for run in (1, 2, 3):
            cantools_s = timed([sys.executable, "-m", "cantools", "decode", "--no-strict", "--single-line", dbc], log, out)
            line = [f"run {run}: cantools {cantools_s:.2f} s"]
            for mode, flags in modes.items():
                ours = timed([binary, "map", "decode", profile, *flags], log, out)
                ratios[mode].append(cantools_s / ours)
                line.append(f"hilbridge {mode} {ours:.3f} s ({cantools_s / ours:.1f}x)")
            print("; ".join(line), flush=True)
        for mode, values in ratios.items():
            print(f"{mode}: {min(values):.1f}x to {max(values):.1f}x cantools")


if __name__ == "__main__":
    main()
