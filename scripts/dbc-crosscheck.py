#!/usr/bin/env python3
"""Cross-checks DBC import and export against cantools, for every DBC of the test set.

1. The committed vectors (vcan-tests/fixtures/dbc/vectors.txt, which vcan-tests/dbc.rs checks
   hilbridge against) are exactly what this machine's cantools decodes: regenerated and diffed.
2. Each DBC goes through `hilbridge map import-dbc` and `hilbridge map export-dbc`; cantools
   loads the exported DBC and decodes 200 seeded random payloads per message exactly as it
   decodes them with the original (the same signals, the same values).
Run: python3 scripts/dbc-crosscheck.py [path/to/hilbridge]   (scripts/test runs it)
"""
import glob
import os
import random
import subprocess
import sys
import tempfile

import cantools

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.join(here, "..", "vcan-tests", "fixtures", "dbc")
binary = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "..", "target", "debug", "hilbridge")

fresh = subprocess.run([sys.executable, os.path.join(here, "dbc-vectors.py")], check=True,
                       capture_output=True, text=True).stdout
committed = open(os.path.join(root, "vectors.txt")).read()
if fresh != committed:
    sys.exit("vectors.txt differs from what cantools %s decodes now; regenerate it" % cantools.__version__)
print("vectors.txt: %d lines, equal to cantools %s" % (committed.count("\n"), cantools.__version__))


def decode(message, payload):
    try:
        return message.decode(payload, decode_choices=False, scaling=True)
    except Exception:
        return None


failures = 0
paths = sorted(glob.glob(os.path.join(root, "*.dbc")) + glob.glob(os.path.join(root, "cantools", "*.dbc")))
with tempfile.TemporaryDirectory() as tmp:
    for path in paths:
        name = os.path.relpath(path, root)
        profile, exported = os.path.join(tmp, "p.toml"), os.path.join(tmp, "e.dbc")
        subprocess.run([binary, "map", "import-dbc", path, "-o", profile, "--force"], check=True, capture_output=True)
        subprocess.run([binary, "map", "export-dbc", profile, "-o", exported, "--force"], check=True)
        original = cantools.database.load_file(path, strict=False, encoding="cp1252")
        again = cantools.database.load_file(exported, strict=False)
        rng = random.Random(name)
        compared = 0
        for message in original.messages:
            other = again.get_message_by_name(message.name)
            if (other.frame_id, other.is_extended_frame) != (message.frame_id, message.is_extended_frame):
                failures += 1
                print("%s %s: id %x%s exported as %x%s" % (name, message.name, message.frame_id, "x" * message.is_extended_frame, other.frame_id, "x" * other.is_extended_frame))
            for _ in range(200):
                payload = bytes(rng.getrandbits(8) for _ in range(message.length))
                want, got = decode(message, payload), decode(other, payload)
                if repr(want) != repr(got):  # repr: NaN equals NaN
                    failures += 1
                    print("%s %s %s: original %r, exported %r" % (name, message.name, payload.hex(), want, got))
                compared += 1
        print("%s: %d messages, %d payloads decode the same after import and export" % (name, len(original.messages), compared))
sys.exit(1 if failures else 0)
