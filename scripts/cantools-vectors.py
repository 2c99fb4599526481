#!/usr/bin/env python3
"""Writes codec test vectors decoded by cantools, the reference for DBC signal semantics.

Each line: dlc start_bit length order(intel|motorola) type(unsigned|signed|float) payload_hex value
where value is what cantools decodes (raw, scaling off). vcan-tests/codec.rs checks hilbridge
against every line. Run: python3 scripts/cantools-vectors.py > vcan-tests/fixtures/cantools-vectors.txt
"""
import random
import sys

import cantools
from cantools.database.can import Message, Signal
from cantools.database.conversion import BaseConversion

rng = random.Random(20261213)


def layouts():
    for length in range(1, 65):
        for order in ("little_endian", "big_endian"):
            for _ in range(3):
                yield 8, length, order
    for _ in range(60):
        yield rng.choice([12, 16, 20, 24, 32, 48, 64]), rng.randint(1, 64), rng.choice(["little_endian", "big_endian"])


def start_for(dlc, length, order):
    first = rng.randint(0, dlc * 8 - length)
    if order == "little_endian":
        return first
    return 8 * (first // 8) + 7 - first % 8


def main():
    out = sys.stdout
    out.write("# dlc start length order type payload value  (decoded by cantools %s)\n" % cantools.__version__)
    for dlc, length, order in layouts():
        start = start_for(dlc, length, order)
        kinds = ["unsigned", "signed"] + (["float"] if length in (32, 64) else [])
        kind = rng.choice(kinds)
        conversion = BaseConversion.factory(scale=1, offset=0, is_float=(kind == "float"))
        signal = Signal("s", start, length, byte_order=order, is_signed=(kind == "signed"),
                        conversion=conversion)
        message = Message(1, "m", dlc, [signal], strict=True)
        payload = bytes(rng.getrandbits(8) for _ in range(dlc))
        value = message.decode(payload, decode_choices=False, scaling=False)["s"]
        if kind == "float" and value != value:
            continue
        name = "intel" if order == "little_endian" else "motorola"
        out.write(f"{dlc} {start} {length} {name} {kind} {payload.hex().upper()} {value!r}\n")


main()
