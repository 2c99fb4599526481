#!/usr/bin/env python3
"""Decode rate of cantools on a DBC and the frames of vcan-tests/fixtures/dbc/vectors.txt for it:
db.decode_message(frame_id, data, decode_choices=False), repeated for at least 2 s. Prints
`SIGNALS_PER_SECOND FRAMES SIGNALS_PER_PASS`. The baseline of `cargo bench --bench dbc_vs_cantools`.
Run: python3 scripts/cantools-decode-rate.py cantools/vehicle.dbc
"""
import os
import sys
import time

import cantools

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "vcan-tests", "fixtures", "dbc")
name = sys.argv[1]
db = cantools.database.load_file(os.path.join(root, name), strict=False, encoding="cp1252")
frames = []
for line in open(os.path.join(root, "vectors.txt")):
    fields = line.split()
    if fields and fields[0] == name:
        frame_id = int(fields[1].rstrip("x"), 16)
        frames.append((frame_id, bytes.fromhex(fields[2]), len(fields) - 3))
per_pass = sum(count for _, _, count in frames)
passes, started = 0, time.perf_counter()
while True:
    for frame_id, data, _ in frames:
        db.decode_message(frame_id, data, decode_choices=False)
    passes += 1
    elapsed = time.perf_counter() - started
    if elapsed >= 2.0:
        break
print("%.1f %d %d" % (passes * per_pass / elapsed, len(frames), per_pass))
