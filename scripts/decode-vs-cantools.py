#!/usr/bin/env python3
"""`hilbridge map decode` against `cantools decode --no-strict` on the same candump log of real
DBC files, output to a file, three runs; prints each run's times and ratios, then the lowest and
highest ratio of every DBC and output style.

The DBCs: cantools' vehicle.dbc (a Racelogic vehicle database, 217 messages, extended ids) and
the largest classical-CAN files of opendbc (comma.ai's car databases, from its PyPI wheel, fetched
once into target/opendbc-VERSION): vw_mqb, toyota_prius_2010_pt, gm_global_a_lowspeed_1818125,
cadillac_ct6_object. For each, FRAMES seeded random frames (default 200,000) of every message.
hilbridge decodes the log through the profile `map import-dbc` makes of the same DBC.

Each hilbridge style is held against the cantools style it matches: the default (a line per
signal) against cantools' default, which also prints a line per signal; `--single-line`,
`--single-line --physical` and `--json` against cantools' `--single-line`, its fastest.

Run: python3 scripts/decode-vs-cantools.py target/release/hilbridge [FRAMES] [--dbc NAME ...]
"""
import argparse
import os
import random
import subprocess
import sys
import tempfile
import time
import zipfile

import cantools

OPENDBC = "0.3.1"
OPENDBC_FILES = ["vw_mqb", "toyota_prius_2010_pt", "gm_global_a_lowspeed_1818125", "cadillac_ct6_object"]
here = os.path.dirname(os.path.abspath(__file__))
root = os.path.join(here, "..")
STYLES = {
    "default": ([], []),
    "--single-line": (["--single-line"], ["--single-line"]),
    "--single-line --physical": (["--single-line", "--physical"], ["--single-line"]),
    "--json": (["--json"], ["--single-line"]),
}


def opendbc_dir():
    """opendbc's DBC folder, from its wheel on PyPI (downloaded once)."""
    target = os.path.join(root, "target", f"opendbc-{OPENDBC}")
    folder = os.path.join(target, "opendbc", "dbc")
    if os.path.isdir(folder):
        return folder
    os.makedirs(target, exist_ok=True)
    subprocess.run(
        [sys.executable, "-m", "pip", "download", "--quiet", "--no-deps", f"opendbc=={OPENDBC}", "-d", target],
        check=True,
    )
    wheel = next(name for name in os.listdir(target) if name.endswith(".whl"))
    with zipfile.ZipFile(os.path.join(target, wheel)) as archive:
        for member in archive.namelist():
            if member.startswith("opendbc/dbc/") and member.endswith(".dbc"):
                archive.extract(member, target)
    return folder


def timed(command, log, out):
    with open(log) as stdin, open(out, "w") as stdout:
        started = time.perf_counter()
        subprocess.run(command, stdin=stdin, stdout=stdout, stderr=subprocess.DEVNULL, check=True)
        return time.perf_counter() - started


def write_log(database, frames, log):
    rng = random.Random(1)
    with open(log, "w") as f:
        for i in range(frames):
            message = rng.choice(database.messages)
            payload = bytes(rng.getrandbits(8) for _ in range(message.length))
            ident = f"{message.frame_id:08X}" if message.is_extended_frame else f"{message.frame_id:03X}"
            f.write(f"({1700000000 + i / 1000:.6f}) can0 {ident}#{payload.hex().upper()}\n")


def bench(binary, dbc, frames, tmp):
    name = os.path.basename(dbc)
    encoding = "cp1252" if name == "vehicle.dbc" else "utf-8"
    database = cantools.database.load_file(dbc, strict=False, encoding=encoding)
    log, profile, out = (os.path.join(tmp, f"{name}.{kind}") for kind in ("log", "toml", "out"))
    write_log(database, frames, log)
    subprocess.run([binary, "map", "import-dbc", dbc, "-o", profile, "--force"], check=True, capture_output=True)
    print(f"{frames} frames of {name} ({len(database.messages)} messages), output to a file", flush=True)
    ratios = {style: [] for style in STYLES}
    for run in (1, 2, 3):
        theirs = {}
        for flags in {tuple(c) for _, c in STYLES.values()}:
            command = [sys.executable, "-m", "cantools", "decode", "--no-strict", *flags, dbc]
            theirs[flags] = timed(command, log, out)
        line = [f"  run {run}: cantools default {theirs[()]:.2f} s, --single-line {theirs[('--single-line',)]:.2f} s"]
        for style, (ours_flags, their_flags) in STYLES.items():
            ours = timed([binary, "map", "decode", profile, *ours_flags], log, out)
            ratio = theirs[tuple(their_flags)] / ours
            ratios[style].append(ratio)
            line.append(f"{style} {ours:.3f} s ({ratio:.1f}x)")
        print("; ".join(line), flush=True)
    for style, values in ratios.items():
        print(f"  {style}: {min(values):.1f}x to {max(values):.1f}x cantools", flush=True)
    return {style: min(values) for style, values in ratios.items()}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("binary")
    parser.add_argument("frames", nargs="?", type=int, default=200_000)
    parser.add_argument("--dbc", action="append", help="only these (vehicle, or an opendbc file name)")
    args = parser.parse_args()
    dbcs = {"vehicle": os.path.join(root, "vcan-tests", "fixtures", "dbc", "cantools", "vehicle.dbc")}
    folder = opendbc_dir()
    dbcs.update({name: os.path.join(folder, f"{name}.dbc") for name in OPENDBC_FILES})
    chosen = args.dbc or list(dbcs)
    lowest = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in chosen:
            for style, ratio in bench(args.binary, dbcs[name], args.frames, tmp).items():
                lowest[(name, style)] = ratio
    worst = min(lowest, key=lowest.get)
    print(f"lowest of every run: {lowest[worst]:.1f}x ({worst[0]}, {worst[1]})")


if __name__ == "__main__":
    main()
