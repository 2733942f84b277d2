#!/usr/bin/env python3
"""Writes the large benchmark models, assets/benchmarks/large/*.json (500-5,000
voxels each): real-size builds with openings, overhangs and spans. The figure
is written as a MagicaVoxel model (figure.vox) that `brickplan import` turns
into its shape, as a user's model would come in. Run
`python3 assets/scripts/design_large.py`; the witness plans beside the shapes
come from `assets/scripts/benchmark_sets.sh`.
"""
import json
import math
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "benchmarks", "large")


def box(x0, y0, z0, x1, y1, z1):
    return {(x, y, z) for x in range(x0, x1) for y in range(y0, y1) for z in range(z0, z1)}


def write(name, cells):
    cells = {c for c in cells if min(c) >= 0}
    size = [max(c[i] for c in cells) + 1 for i in range(3)]
    cells = sorted(cells, key=lambda c: (c[2], c[1], c[0]))
    os.makedirs(OUT, exist_ok=True)
    with open(os.path.join(OUT, f"{name}.json"), "w") as f:
        f.write('{"name": "%s", "size": %s, "voxels": [\n' % (name, json.dumps(size)))
        f.write(",\n".join("  [%d, %d, %d]" % c for c in cells))
        f.write("\n]}\n")
    return len(cells)


def walls(x0, y0, x1, y1, z0, z1):
    """A one-stud-thick rectangle of walls."""
    return {(x, y, z) for z in range(z0, z1) for x in range(x0, x1) for y in range(y0, y1)
            if x in (x0, x1 - 1) or y in (y0, y1 - 1)}


def house():
    # 18x12 one-stud walls, 9 layers, a door, windows on every side, and a
    # roof slab overhanging by one stud all round: 20x14, so its bricks
    # cantilever from the long walls and meet in the middle.
    w, d, h = 18, 12, 9
    v = walls(1, 1, w + 1, d + 1, 0, h)
    v -= box(7, 1, 0, 11, 2, 4)  # door, 4 wide
    for x0 in (3, 15):  # front and back windows
        v -= box(x0, 1, 4, x0 + 2, 2, 6)
        v -= box(x0, d, 4, x0 + 2, d + 1, 6)
    for y0 in (4, 8):  # side windows
        v -= box(1, y0, 4, 2, y0 + 2, 6)
        v -= box(w, y0, 4, w + 1, y0 + 2, 6)
    v |= box(0, 0, h, w + 2, d + 2, h + 1)
    return v


def tower():
    # A 12x12 tower of 16 layers with one-stud walls, a floor every 4
    # layers, windows, and a balcony cantilevered out of each side.
    v = walls(2, 2, 14, 14, 0, 16)
    for z in (4, 8, 12):
        v |= box(2, 2, z, 14, 14, z + 1)
    for z in (1, 5, 9, 13):
        for a in (5, 9):
            v -= box(a, 2, z, a + 2, 3, z + 2)
            v -= box(a, 13, z, a + 2, 14, z + 2)
            v -= box(2, a, z, 3, a + 2, z + 2)
            v -= box(13, a, z, 14, a + 2, z + 2)
    v |= box(5, 0, 8, 11, 2, 9)  # front balcony
    v |= box(5, 14, 12, 11, 16, 13)  # back balcony
    v |= box(0, 5, 4, 2, 11, 5)  # side balconies
    v |= box(14, 5, 12, 16, 11, 13)
    v |= box(1, 1, 16, 15, 15, 17)  # a roof that overhangs by one stud
    return v


def arch_bridge():
    # Two piers and a corbelled arch: each course steps one stud further
    # over the 22-stud gap from both sides until they meet; a deck on top
    # and parapets; 6 studs wide.
    v = set()
    span, length, wide = 22, 34, 6
    left, right = (length - span) // 2, (length + span) // 2
    courses = span // 2
    for z in range(courses + 1):
        # Course z reaches z studs into the gap from each pier.
        v |= box(0, 0, z, left + z, wide, z + 1)
        v |= box(right - z, 0, z, length, wide, z + 1)
    v |= box(0, 0, courses + 1, length, wide, courses + 2)  # deck
    v |= box(0, 0, courses + 2, length, 1, courses + 4)  # parapets
    v |= box(0, wide - 1, courses + 2, length, wide, courses + 4)
    return v


def tree():
    # A 4x4 trunk 10 layers high, short branches reaching out of it, and a
    # canopy of discs that widen by one stud per layer, then narrow.
    v = box(10, 10, 0, 14, 14, 10)
    v |= box(7, 11, 6, 12, 13, 7) | box(12, 11, 7, 17, 13, 8)
    v |= box(11, 7, 8, 13, 12, 9) | box(11, 12, 5, 13, 17, 6)
    for z, rad in zip(range(10, 18), (3, 4, 5, 6, 7, 7, 6, 4)):
        for x in range(24):
            for y in range(24):
                if (x - 11.5) ** 2 + (y - 11.5) ** 2 <= rad * rad:
                    v.add((x, y, z))
    return v


def hull():
    # A boat hull 30 long: a keel, sides two studs thick that flare one stud
    # per layer (each layer overhangs the one below by one stud and rests on
    # it by the other), bow and stern closed, a deck with a hatch, a cabin.
    v = set()
    length, mid, layers = 30, 12, 5
    for z in range(0, layers):
        half = 2 + z
        for x in range(length):
            taper = min(x, length - 1 - x)
            hw = min(half, 2 + taper)
            for y in range(mid - hw, mid + hw):
                edge = min(y - (mid - hw), mid + hw - 1 - y)
                if z == 0 or edge < 2 or taper < 2:
                    v.add((x, y, z))
    for x in range(length):  # deck
        taper = min(x, length - 1 - x)
        hw = min(2 + layers - 1, 2 + taper)
        for y in range(mid - hw, mid + hw):
            v.add((x, y, layers))
    v -= box(8, 11, layers, 12, 13, layers + 1)  # hatch
    # A cabin and its roof.
    v |= walls(16, 9, 24, 15, layers + 1, layers + 4) | box(15, 8, layers + 4, 25, 16, layers + 5)
    return v


def castle():
    # A 48x48 curtain wall 13 layers high with a gate, four hollow 8x8
    # corner towers 17 layers high, an 18x18 keep of 19 layers with windows,
    # and battlements (every other stud) on every top: one stud thick,
    # about a thousand bricks.
    n, wall, tw, tower_h, k0, k1, keep_h = 48, 13, 8, 17, 15, 33, 19
    v = walls(0, 0, n, n, 0, wall)
    v -= box(21, 0, 0, 27, 1, 7)  # gate
    corners = ((0, 0), (n - tw, 0), (0, n - tw), (n - tw, n - tw))

    def in_tower(x, y):
        return any(x0 <= x < x0 + tw and y0 <= y < y0 + tw for x0, y0 in corners)

    def crenels(x0, y0, x1, y1, z):
        return {(x, y, z) for (x, y, _) in walls(x0, y0, x1, y1, 0, 1) if (x + y) % 2 == 0}

    for x0, y0 in corners:
        v |= walls(x0, y0, x0 + tw, y0 + tw, 0, tower_h)
        v |= crenels(x0, y0, x0 + tw, y0 + tw, tower_h)
    v |= walls(k0, k0, k1, k1, 0, keep_h)
    for z in (4, 9, 14):
        for a in (18, 23, 28):
            v -= box(a, k0, z, a + 2, k0 + 1, z + 2)
            v -= box(a, k1 - 1, z, a + 2, k1, z + 2)
            v -= box(k0, a, z, k0 + 1, a + 2, z + 2)
            v -= box(k1 - 1, a, z, k1, a + 2, z + 2)
    v |= crenels(k0, k0, k1, k1, keep_h)
    v |= {c for c in crenels(0, 0, n, n, wall) if not in_tower(c[0], c[1])}
    return v


def pyramid():
    # A stepped pyramid, 16x16 at the base, 8 steps.
    return {(x, y, z) for z in range(8) for x in range(z, 16 - z) for y in range(z, 16 - z)}


def block():
    # A solid block, 20x20x10.
    return box(0, 0, 0, 20, 20, 10)


def figure_cells():
    # A standing figure: legs, hips, a torso, arms held out, a head.
    v = set()
    v |= box(3, 4, 0, 6, 7, 10) | box(8, 4, 0, 11, 7, 10)  # legs
    v |= box(3, 3, 10, 11, 8, 12)  # hips
    v |= box(2, 3, 12, 12, 8, 20)  # torso
    v |= box(0, 4, 18, 2, 7, 20) | box(12, 4, 18, 14, 7, 20)  # shoulders
    v |= box(-6, 4, 18, 0, 6, 20) | box(14, 4, 18, 20, 6, 20)  # arms held out
    v |= box(5, 3, 20, 9, 8, 21)  # neck
    v |= box(4, 2, 21, 10, 9, 27)  # head
    return {(x + 6, y, z) for (x, y, z) in v}


def write_vox(path, cells):
    """A MagicaVoxel .vox file (version 150): SIZE, XYZI, no palette."""
    size = [max(c[i] for c in cells) + 1 for i in range(3)]
    xyzi = struct.pack("<i", len(cells)) + b"".join(
        struct.pack("<BBBB", x, y, z, 1) for (x, y, z) in sorted(cells))
    chunks = (b"SIZE" + struct.pack("<ii", 12, 0) + struct.pack("<iii", *size)
              + b"XYZI" + struct.pack("<ii", len(xyzi), 0) + xyzi)
    with open(path, "wb") as f:
        f.write(b"VOX " + struct.pack("<i", 150))
        f.write(b"MAIN" + struct.pack("<ii", 0, len(chunks)) + chunks)


if __name__ == "__main__":
    counts = {}
    for name, f in [("house", house), ("tower", tower), ("arch_bridge", arch_bridge), ("tree", tree),
                    ("hull", hull), ("castle", castle), ("pyramid", pyramid), ("block", block)]:
        counts[name] = write(name, f())
    os.makedirs(OUT, exist_ok=True)
    write_vox(os.path.join(OUT, "figure.vox"), figure_cells())
    for name, n in counts.items():
        print(f"{name}: {n} voxels")
    print("figure.vox written; import it with: brickplan import figure.vox -o figure.json")
