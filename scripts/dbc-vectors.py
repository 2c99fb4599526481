#!/usr/bin/env python3
"""Writes DBC decode vectors with cantools, the reference for DBC semantics.

For every DBC under vcan-tests/fixtures/dbc/ (300 seeded random payloads per message) and
vcan-tests/fixtures/dbc/cantools/ (public DBCs, 20 per message), payloads are
decoded by cantools (decode_choices=False, scaling on); each line is
    FILE MESSAGE_ID_HEX[x] PAYLOAD_HEX SIGNAL=VALUE ...   (x: a 29-bit id)
with exactly the signals cantools reports present (multiplexing applied), values in repr().
Payloads whose multiplexer value no signal is defined for are drawn again (cantools refuses them).
vcan-tests/dbc.rs decodes the same payloads through `map import-dbc` profiles and compares.
Run: python3 scripts/dbc-vectors.py > vcan-tests/fixtures/dbc/vectors.txt
"""
import glob
import os
import random
import sys

import cantools

root = os.path.join(os.path.dirname(__file__), "..", "vcan-tests", "fixtures", "dbc")
out = sys.stdout
out.write("# decoded by cantools %s\n" % cantools.__version__)
own = sorted(glob.glob(os.path.join(root, "*.dbc")))
public = sorted(glob.glob(os.path.join(root, "cantools", "*.dbc")))
for path, count in [(p, 300) for p in own] + [(p, 20) for p in public]:
    db = cantools.database.load_file(path, strict=False, encoding="cp1252")
    name = os.path.relpath(path, root)
    rng = random.Random(name)
    for message in db.messages:
        kept = 0
        for _ in range(count * 200):
            if kept == count:
                break
            payload = bytes(rng.getrandbits(8) for _ in range(message.length))
            try:
                decoded = message.decode(payload, decode_choices=False, scaling=True)
            except Exception:
                continue  # a multiplexer value no signal is defined for: cantools refuses it
            kept += 1
            fields = " ".join("%s=%r" % (k, float(v)) for k, v in decoded.items())
            kind = "x" if message.is_extended_frame else ""
            out.write("%s %X%s %s %s\n" % (name, message.frame_id, kind, payload.hex(), fields))
