#!/usr/bin/env python3
"""DBC files from the wild against cantools: every file hilbridge can read imports to a profile
that `map check` accepts, and decodes every frame to the values cantools decodes.

The corpus: the quirk files of vcan-tests/fixtures/dbc/wild/ (one per quirk that real files
show), the test DBCs of this repository, and every DBC of cantools' own test suite (from its PyPI
sdist, downloaded here). For each file:
  1. `hilbridge map import-dbc FILE -o P.toml`, then `hilbridge map check P.toml` must pass;
  2. cantools loads the file (strict=False);
  3. 50 seeded random payloads of every message both read go through `hilbridge map decode
     --json` and cantools' decode; every value cantools decodes must be decoded equal
     (|a - b| <= 1e-9 * max(1, |b|)); a signal cantools decodes that hilbridge does not must be
     one import said it dropped; a message cantools refuses to decode but hilbridge decodes must
     be one import made decode-only (its signals overlap), and is listed.
Prints the figures (files, messages, values compared) and a cargo-style "test result:" line.
Run: python3 scripts/dbc-wild.py path/to/hilbridge
"""
import glob
import json
import math
import os
import random
import subprocess
import sys
import tarfile
import tempfile

import cantools

here = os.path.dirname(os.path.abspath(__file__))
fixtures = os.path.join(here, "..", "vcan-tests", "fixtures", "dbc")
binary = sys.argv[1]
PAYLOADS = 50


def cantools_suite(tmp):
    """The DBC files of cantools' test suite, from the sdist of the installed version."""
    subprocess.run([sys.executable, "-m", "pip", "download", "--quiet", "--no-deps", "--no-binary", ":all:",
                    f"cantools=={cantools.__version__}", "-d", tmp], check=True)
    sdist = glob.glob(os.path.join(tmp, "cantools-*.tar.gz"))[0]
    with tarfile.open(sdist) as archive:
        members = [m for m in archive.getmembers() if m.name.endswith(".dbc") and "/tests/files/dbc/" in m.name]
        archive.extractall(os.path.join(tmp, "suite"), members=members, filter="data")
    return sorted(glob.glob(os.path.join(tmp, "suite", "**", "*.dbc"), recursive=True))


def close(a, b):
    if a is None:  # JSON has no NaN or infinity: hilbridge writes null for them
        return not math.isfinite(b)
    return abs(a - b) <= 1e-9 * max(1.0, abs(b))


def main():
    failures, notes = [], []
    figures = {"files": 0, "unreadable": 0, "both_unreadable": 0, "messages": 0, "values": 0, "decode_only": 0}
    with tempfile.TemporaryDirectory() as tmp:
        corpus = sorted(glob.glob(os.path.join(fixtures, "wild", "*.dbc")) + glob.glob(os.path.join(fixtures, "*.dbc"))
                        + glob.glob(os.path.join(fixtures, "cantools", "*.dbc"))) + cantools_suite(tmp)
        for path in corpus:
            check_file(path, tmp, figures, failures, notes)
    for note in notes:
        print("note:", note)
    print("frames cantools refuses that hilbridge decodes, by message:")
    for (name, message, reason), count in sorted(refused.items()):
        print(f"  {name}: {message}: {count} of {PAYLOADS}: {reason}")
        if reason.startswith("UNJUSTIFIED"):
            failures.append(f"{name}: {message}: {reason}")
    for failure in failures:
        print("FAIL", failure)
    print("files %(files)d (hilbridge cannot read %(unreadable)d, cantools neither for %(both_unreadable)d), "
          "messages %(messages)d (decode-only %(decode_only)d), values compared %(values)d" % figures)
    passed = figures["files"] - len({f.split(":")[0] for f in failures})
    print(f"test result: {'ok' if not failures else 'FAILED'}. {passed} passed; {len(failures)} failed; 0 ignored")
    return 1 if failures else 0


def check_file(path, tmp, figures, failures, notes):
    name = os.path.relpath(path, os.path.join(here, ".."))
    figures["files"] += 1
    profile = os.path.join(tmp, "p.toml")
    if os.path.exists(profile):
        os.remove(profile)
    imported = subprocess.run([binary, "map", "import-dbc", path, "-o", profile], capture_output=True, text=True)
    try:
        database = cantools.database.load_file(path, strict=False, encoding="cp1252")
    except Exception as error:  # noqa: BLE001 - any refusal is a refusal
        database, refusal = None, error
    if imported.returncode != 0:
        figures["unreadable"] += 1
        if database is None:
            figures["both_unreadable"] += 1
            notes.append(f"{name}: neither tool reads it ({imported.stderr.strip().splitlines()[-1][:120]})")
        else:
            failures.append(f"{name}: cantools reads it, hilbridge does not: {imported.stderr.strip()[-300:]}")
        return
    check = subprocess.run([binary, "map", "check", profile], capture_output=True, text=True)
    if check.returncode != 0:
        failures.append(f"{name}: the imported profile fails map check:\n{check.stdout[-800:]}")
        return
    if database is None:
        notes.append(f"{name}: hilbridge reads it, cantools refuses ({str(refusal)[:120]})")
        return
    warnings = imported.stderr
    with open(profile) as f:
        text = f.read()
    compare(name, database, profile, text, warnings, tmp, figures, failures, notes)


def justify(error, message, warnings):
    """Why hilbridge may decode a frame cantools refuses."""
    if "unpacking failed" in str(error) and f"message {message}: signal" in warnings and "does not fit" in warnings:
        return "a signal runs past the dlc (dropped by import, with a warning): cantools cannot unpack the frame at all"
    if "expected multiplexer id" in str(error):
        return "its multiplexer value selects no signal: cantools refuses the frame, hilbridge decodes the signals present (the multiplexer and the unmultiplexed)"
    return f"UNJUSTIFIED ({str(error)[:80]})"


refused = {}


def compare(name, database, profile, text, warnings, tmp, figures, failures, notes):
    rng = random.Random(os.path.basename(name))  # the same payloads whatever folder the file is in
    log_lines, expected = [], []
    for message in database.messages:
        if f'name = "{message.name}"' not in text:
            if message.name not in warnings:
                failures.append(f"{name}: message {message.name} neither imported nor warned about")
            continue
        figures["messages"] += 1
        decode_only = "\n".join(text.split(f'name = "{message.name}"', 1)[1].split("[[message]]", 1)[0:1])
        decode_only = 'overlapping_signals = "decode_only"' in decode_only
        figures["decode_only"] += decode_only
        for _ in range(PAYLOADS):
            payload = bytes(rng.getrandbits(8) for _ in range(message.length))
            try:
                want = message.decode(payload, decode_choices=False, scaling=True)
            except Exception as error:  # noqa: BLE001
                want = error
            frame_id = message.frame_id
            ident = f"{frame_id:08X}" if message.is_extended_frame else f"{frame_id:03X}"
            separator = "##0" if message.length > 8 else "#"  # longer than 8 bytes: a CAN FD frame
            log_lines.append(f"(0.0) can0 {ident}{separator}{payload.hex().upper()}")
            expected.append((message, want, decode_only))
    if not log_lines:
        return
    decoded = subprocess.run([binary, "map", "decode", profile, "--json"], input="\n".join(log_lines) + "\n",
                             capture_output=True, text=True, check=True).stdout.splitlines()
    for (message, want, decode_only), line in zip(expected, decoded):
        got = json.loads(line).get("signals", {})
        if isinstance(want, Exception):
            if got:
                reason = "decode-only (overlapping signals)" if decode_only else justify(want, message.name, warnings)
                refused[(name, message.name, reason)] = refused.get((name, message.name, reason), 0) + 1
            continue
        for signal, value in want.items():
            if signal not in got:
                if f"signal {signal}" not in warnings:
                    failures.append(f"{name}: {message.name}.{signal}: cantools decodes {value}, hilbridge gives nothing")
                continue
            figures["values"] += 1
            if not close(got[signal]["value"], float(value)):
                failures.append(f"{name}: {message.name}.{signal}: hilbridge {got[signal]['value']}, cantools {value}")


if __name__ == "__main__":
    sys.exit(main())
