#!/usr/bin/env python3
"""Writes the designed benchmark shapes: assets/benchmarks/handmade/*.json and
the furniture and objects of assets/benchmarks/stablelego/ (beside StableLego's
own two objects, copied from assets/reference). Run
`python3 assets/scripts/design_benchmarks.py`; the witness plans beside them
come from `assets/scripts/benchmark_sets.sh`.

Every shape is a union of boxes (x0, y0, z0, x1, y1, z1), half-open.
"""
import json
import os

def box(x0, y0, z0, x1, y1, z1):
    return {(x, y, z) for x in range(x0, x1) for y in range(y0, y1) for z in range(z0, z1)}

def union(*boxes):
    out = set()
    for b in boxes:
        out |= box(*b)
    return out

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "benchmarks")

def write(folder, name, cells):
    folder = os.path.join(ROOT, folder)
    size = [max(c[i] for c in cells) + 1 for i in range(3)]
    cells = sorted(cells, key=lambda c: (c[2], c[1], c[0]))
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, f"{name}.json"), "w") as f:
        f.write('{"name": "%s", "size": %s, "voxels": [\n' % (name, json.dumps(size)))
        f.write(",\n".join("  [%d, %d, %d]" % c for c in cells))
        f.write("\n]}\n")

H = "handmade"
# Stairs: a spine wall with treads cantilevered out of it, each 2 studs higher
# along x; only the spine touches the plate.
write(H, "stairs", union((0, 0, 0, 12, 1, 1), *[(2 * k, 0, k + 1, 2 * k + 4, 4, k + 2) for k in range(5)],
                         *[(2 * k, 0, 1, 2 * k + 2, 1, k + 1) for k in range(1, 6)]))
# Lever: a seesaw; a 2x2 pivot carries a two-layer beam of 14 studs with a block on each end.
write(H, "lever", union((6, 0, 0, 8, 2, 3), (0, 0, 3, 14, 2, 5), (0, 0, 5, 2, 2, 6), (12, 0, 5, 14, 2, 6)))
# Arch: two pillars, corbels stepping inwards, and a keystone course over a 6-stud gap.
write(H, "arch", union((0, 0, 0, 2, 2, 4), (10, 0, 0, 12, 2, 4), (0, 0, 4, 4, 2, 5), (8, 0, 4, 12, 2, 5),
                       (1, 0, 5, 11, 2, 6), (0, 0, 6, 12, 2, 7)))
# Table: four 1x1 legs and an 8x6 top, two layers thick so that its bricks interlock.
write(H, "table", union((0, 0, 0, 1, 1, 3), (7, 0, 0, 8, 1, 3), (0, 5, 0, 1, 6, 3), (7, 5, 0, 8, 6, 3),
                        (0, 0, 3, 8, 6, 5)))
# Mushroom: a 2x2 stem under an 8x8 cap and a 6x6 crown that ties the cap's bricks together.
write(H, "mushroom", union((3, 3, 0, 5, 5, 3), (0, 0, 3, 8, 8, 4), (1, 1, 4, 7, 7, 5)))
# Gallows: a post, a two-layer beam reaching 10 studs out, and a rope hanging from its tip.
write(H, "gallows", union((0, 1, 0, 2, 3, 6), (0, 1, 6, 12, 3, 8), (10, 1, 3, 12, 2, 6)))
# Chair: four legs, a 6x6 seat, and a backrest that rises from the seat's back edge.
write(H, "chair", union((0, 0, 0, 1, 1, 3), (5, 0, 0, 6, 1, 3), (0, 5, 0, 1, 6, 3), (5, 5, 0, 6, 6, 3),
                        (0, 0, 3, 6, 6, 4), (0, 5, 4, 6, 6, 9)))
# Balcony tower: a 2x4 tower with 4x4 balconies on alternating sides, the top one with a parapet.
write(H, "balcony_tower", union((4, 0, 0, 6, 4, 9), (0, 0, 3, 4, 4, 4), (6, 0, 5, 10, 4, 6),
                                (0, 0, 7, 4, 4, 8), (0, 0, 8, 1, 4, 9)))
# Bridge: two piers, a 16-stud deck with a 12-stud span, and parapets.
write(H, "bridge", union((0, 0, 0, 2, 4, 2), (14, 0, 0, 16, 4, 2), (0, 0, 2, 16, 4, 3), (0, 0, 3, 16, 1, 4),
                         (0, 3, 3, 16, 4, 4)))
# Crane: a mast, a two-layer jib reaching 10 studs out with a 4-stud counter-jib, and a hook.
write(H, "crane", union((4, 0, 0, 6, 2, 6), (0, 0, 6, 16, 2, 8), (0, 0, 4, 2, 2, 6), (14, 0, 3, 15, 1, 6)))

S = "stablelego"
# Bench: two slab legs and a seat.
write(S, "bench", union((0, 0, 0, 1, 4, 2), (9, 0, 0, 10, 4, 2), (0, 0, 2, 10, 4, 3)))
# Stool: four legs and a two-layer 6x6 seat.
write(S, "stool", union((0, 0, 0, 1, 1, 4), (5, 0, 0, 6, 1, 4), (0, 5, 0, 1, 6, 4), (5, 5, 0, 6, 6, 4),
                        (0, 0, 4, 6, 6, 6)))
# Desk: two side panels and a top with a drawer hanging under one side.
write(S, "desk", union((0, 0, 0, 1, 5, 4), (11, 0, 0, 12, 5, 4), (0, 0, 4, 12, 5, 5), (1, 0, 3, 5, 5, 4)))
# Lamp: a base, a pole, a shade with a rim hanging under its edge.
write(S, "lamp", union((1, 1, 0, 5, 5, 1), (2, 2, 1, 4, 4, 8), (0, 0, 8, 6, 6, 9),
                       *[(0, 0, 7, 6, 1, 8), (0, 5, 7, 6, 6, 8), (0, 1, 7, 1, 5, 8), (5, 1, 7, 6, 5, 8)]))
# Bookshelf: a back panel with three shelves reaching forward.
write(S, "bookshelf", union((0, 0, 0, 8, 1, 6), (0, 1, 0, 8, 4, 1), (0, 1, 2, 8, 4, 3), (0, 1, 5, 8, 4, 6)))
# Bed: four short legs, a 10x6 frame and a headboard.
write(S, "bed", union((0, 0, 0, 1, 1, 1), (9, 0, 0, 10, 1, 1), (0, 5, 0, 1, 6, 1), (9, 5, 0, 10, 6, 1),
                      (0, 0, 1, 10, 6, 2), (0, 0, 2, 1, 6, 5)))
