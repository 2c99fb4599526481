#!/usr/bin/env python3
"""Writes hw-profiles/scenes/jacket.gltf: the shipped example scene for seed 002's "navigation
inside an offshore jacket", a four-legged steel jacket in 60 m of water, as a glTF 2.0 file
with its one buffer in a data: URI (so the file is text and ships inside the binary).

The jacket stands on the bottom: its origin is the middle of its base, its legs batter from a
20 m square at the bottom to a 12 m square at the surface, 60 m up; horizontal braces frame
each face at four levels and X braces cross each of the three bays between them. Legs are
octagonal tubes 1.2 m across, braces hexagonal tubes 0.5 m across (no end caps: their ends
sit inside the legs). Two materials: the legs red, the braces light grey.

glTF's axes: +Y up, +Z the model's front (north when placed at heading 0), -X its right
(east). The script works in north, east, up and writes (-east, up, north).

Usage: scripts/make-jacket.py [OUTPUT]  (default hw-profiles/scenes/jacket.gltf)
"""
import base64
import json
import math
import struct
import sys
from pathlib import Path

HEIGHT_M = 60.0
BASE_HALF_M = 10.0
TOP_HALF_M = 6.0
LEVELS_M = [2.0, 20.0, 40.0, 58.0]
LEG_RADIUS_M, LEG_SIDES = 0.6, 8
BRACE_RADIUS_M, BRACE_SIDES = 0.25, 6
LEG_COLOUR = [0.70, 0.18, 0.12, 1.0]
BRACE_COLOUR = [0.72, 0.72, 0.68, 1.0]
CORNERS = [(1, 1), (1, -1), (-1, -1), (-1, 1)]  # north, east signs, going round


def leg_at(corner, height):
    """A leg's centre at a height: north, east, up."""
    half = BASE_HALF_M + (TOP_HALF_M - BASE_HALF_M) * height / HEIGHT_M
    return (corner[0] * half, corner[1] * half, height)


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def unit(v):
    n = math.sqrt(sum(x * x for x in v))
    return tuple(x / n for x in v)


def tube(a, b, radius, sides, positions, indices):
    """An open tube from a to b: two rings of vertices and two triangles a side."""
    axis = unit(sub(b, a))
    helper = (0.0, 0.0, 1.0) if abs(axis[2]) < 0.9 else (1.0, 0.0, 0.0)
    u = unit(cross(axis, helper))
    v = cross(axis, u)
    start = len(positions)
    for centre in (a, b):
        for k in range(sides):
            angle = 2 * math.pi * k / sides
            c, s = math.cos(angle) * radius, math.sin(angle) * radius
            positions.append(tuple(centre[i] + c * u[i] + s * v[i] for i in range(3)))
    for k in range(sides):
        k1 = (k + 1) % sides
        p, q, r, t = start + k, start + k1, start + sides + k1, start + sides + k
        indices.extend([p, q, r, p, r, t])


def jacket():
    legs, braces = ([], []), ([], [])
    for corner in CORNERS:
        tube(leg_at(corner, 0.0), leg_at(corner, HEIGHT_M), LEG_RADIUS_M, LEG_SIDES, *legs)
    for face in range(4):
        a, b = CORNERS[face], CORNERS[(face + 1) % 4]
        for level in LEVELS_M:
            tube(leg_at(a, level), leg_at(b, level), BRACE_RADIUS_M, BRACE_SIDES, *braces)
        for low, high in zip(LEVELS_M, LEVELS_M[1:]):
            tube(leg_at(a, low), leg_at(b, high), BRACE_RADIUS_M, BRACE_SIDES, *braces)
            tube(leg_at(b, low), leg_at(a, high), BRACE_RADIUS_M, BRACE_SIDES, *braces)
    return legs, braces


def to_gltf(north_east_up):
    n, e, up = north_east_up
    return (-e, up, n)


def write(path):
    parts = jacket()
    blob = bytearray()
    views, accessors, primitives = [], [], []
    for material, (positions, indices) in enumerate(parts):
        points = [to_gltf(p) for p in positions]
        while len(blob) % 4:
            blob.append(0)
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": 12 * len(points), "target": 34962})
        for p in points:
            blob += struct.pack("<3f", *p)
        accessors.append({"bufferView": len(views) - 1, "componentType": 5126, "count": len(points), "type": "VEC3",
                          "min": [min(p[i] for p in points) for i in range(3)],
                          "max": [max(p[i] for p in points) for i in range(3)]})
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": 2 * len(indices), "target": 34963})
        blob += struct.pack(f"<{len(indices)}H", *indices)
        accessors.append({"bufferView": len(views) - 1, "componentType": 5123, "count": len(indices), "type": "SCALAR"})
        primitives.append({"attributes": {"POSITION": len(accessors) - 2}, "indices": len(accessors) - 1,
                           "material": material, "mode": 4})
    while len(blob) % 4:
        blob.append(0)
    document = {
        "asset": {"version": "2.0", "generator": "hilbridge scripts/make-jacket.py"},
        "scene": 0,
        "scenes": [{"name": "jacket", "nodes": [0]}],
        "nodes": [{"name": "jacket", "mesh": 0}],
        "meshes": [{"name": "jacket", "primitives": primitives}],
        "materials": [
            {"name": "legs", "pbrMetallicRoughness": {"baseColorFactor": LEG_COLOUR, "metallicFactor": 0.0}},
            {"name": "braces", "pbrMetallicRoughness": {"baseColorFactor": BRACE_COLOUR, "metallicFactor": 0.0}},
        ],
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(blob)).decode()}],
        "bufferViews": views,
        "accessors": accessors,
    }
    path.write_text(json.dumps(document, indent=1) + "\n")
    triangles = sum(len(indices) // 3 for _, indices in parts)
    print(f"{path}: {triangles} triangles ({len(parts[0][1]) // 3} in the legs), {len(blob)} bytes of buffer")


if __name__ == "__main__":
    write(Path(sys.argv[1] if len(sys.argv) > 1 else "hw-profiles/scenes/jacket.gltf"))
