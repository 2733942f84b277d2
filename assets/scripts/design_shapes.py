#!/usr/bin/env python3
"""Writes brickplan's benchmark shapes (assets/shapes/*.json).

Each shape is a voxel set built from boxes; run
`python3 assets/scripts/design_shapes.py` to regenerate them. The shapes are designed to exercise the planner: overhangs,
bridges, cantilevers and caps that need bricks interlocking across layers.
"""
import json
import os

def box(x0, y0, z0, x1, y1, z1):
    return {(x, y, z) for x in range(x0, x1) for y in range(y0, y1) for z in range(z0, z1)}

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "shapes")

def write(name, size, cells):
    cells = sorted(cells, key=lambda c: (c[2], c[1], c[0]))
    assert all(0 <= c[i] < size[i] for c in cells for i in range(3)), name
    with open(os.path.join(OUT, f"{name}.json"), "w") as f:
        f.write('{"name": "%s", "size": %s, "voxels": [\n' % (name, json.dumps(size)))
        f.write(",\n".join("  [%d, %d, %d]" % c for c in cells))
        f.write("\n]}\n")

# Stairs: four steps, 2 studs deep, 4 wide.
write("stairs", [8, 4, 4], set().union(*[box(0, 0, z, 8 - 2 * z, 4, z + 1) for z in range(4)]))
# Arch: two pillars and a lintel that bridges a 4-stud gap.
write("arch", [8, 2, 5], box(0, 0, 0, 2, 2, 4) | box(6, 0, 0, 8, 2, 4) | box(0, 0, 4, 8, 2, 5))
# Lever: a column with a long arm cantilevered to one side at the top.
write("lever", [8, 2, 5], box(0, 0, 0, 2, 2, 4) | box(0, 0, 4, 8, 2, 5))
# Table: four legs and a 6x4 top.
write("table", [6, 4, 4], box(0, 0, 0, 1, 1, 3) | box(5, 0, 0, 6, 1, 3) | box(0, 3, 0, 1, 4, 3)
      | box(5, 3, 0, 6, 4, 3) | box(0, 0, 3, 6, 4, 4))
# Tower: a 2x2 column, 8 layers high.
write("tower", [2, 2, 8], box(0, 0, 0, 2, 2, 8))
# Wall with a window: 8 wide, 1 deep, 5 high, a 2x2 hole in the middle.
write("window_wall", [8, 1, 5], box(0, 0, 0, 8, 1, 5) - box(3, 0, 1, 5, 1, 3))
# Bridge: two 2x2 piers and a deck over a 4-stud span, with parapets.
write("bridge", [8, 4, 4], box(0, 0, 0, 2, 4, 2) | box(6, 0, 0, 8, 4, 2) | box(0, 0, 2, 8, 4, 3)
      | box(0, 0, 3, 8, 1, 4) | box(0, 3, 3, 8, 4, 4))
# T-pillar: a column carrying a wide cap that overhangs on both sides.
write("t_pillar", [8, 2, 4], box(3, 0, 0, 5, 2, 3) | box(0, 0, 3, 8, 2, 4))
# Mushroom: a stem with a two-layer cap that overhangs 2 studs on every side.
write("mushroom", [6, 6, 5], box(2, 2, 0, 4, 4, 3) | box(0, 0, 3, 6, 6, 5))
# Pyramid: 6x6, 4x4, 2x2.
write("pyramid", [6, 6, 3], box(0, 0, 0, 6, 6, 1) | box(1, 1, 1, 5, 5, 2) | box(2, 2, 2, 4, 4, 3))
# L-arm: a column with an arm reaching out along y at mid height, and a hook down.
write("l_arm", [2, 8, 5], box(0, 0, 0, 2, 2, 5) | box(0, 0, 3, 2, 6, 4) | box(0, 5, 2, 2, 6, 3))
# Double overhang: a step pyramid upside down (each layer wider than the last).
write("overhang", [6, 2, 4], box(2, 0, 0, 4, 2, 1) | box(1, 0, 1, 5, 2, 2) | box(0, 0, 2, 6, 2, 4))
# Gate: two towers joined by a bridge with a hanging block below its middle.
write("gate", [10, 2, 6], box(0, 0, 0, 2, 2, 5) | box(8, 0, 0, 10, 2, 5) | box(0, 0, 5, 10, 2, 6)
      | box(4, 0, 4, 6, 2, 5))
