"""The three texture mappings of the joints side by side: how far `perspective` is from the
exact projective map, how far its texture steps where two quads meet, and what each mapping
costs to draw, the three taking turns frame by frame in one run.

    python benchmarks/bench_mappings.py [--frames 200]

Error: the largest distance, in screen pixels at 1280x720, between where a texel of a
radial-joint segment lands (SDL interpolates texture coordinates affinely per triangle) and
where the segment's homography puts it, over the kid's radial joints bent to +-30, 60, 90,
120 and 150 degrees (within their limits); segments past their critical angle are
triangles, have no homography and are drawn bilinear (no error to measure). Target <= 0.5 px
at the grid the renderer chooses (puppet.draw.perspective.choose_grid); fewer columns for
comparison, and the same grid with its columns cut evenly instead of graded.
Step: the largest difference, in texels, between the texture coordinates the two sides of
an edge give one point of it (0 for affine and bilinear: their texture is continuous).
Render: clear + draw + present of the kid posed by the demo take, headless (SDL's software
renderer); medians and p95 in ms."""
from __future__ import annotations

import argparse
import math
import os
import statistics
import time

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ["SDL_AUDIODRIVER"] = "dummy"

import numpy as np  # noqa: E402

import puppet.draw.perspective as perspective  # noqa: E402
from puppet.bench.render import SIZE, demo_poses  # noqa: E402
from puppet.draw.renderer import CharacterRenderer  # noqa: E402
from puppet.draw.triangles import TriangleLayout, texture_step  # noqa: E402
from puppet.draw.view import View  # noqa: E402
from puppet.draw.window import open_screen  # noqa: E402
from puppet.paths import DEFAULT_CHARACTER  # noqa: E402
from rig.character import Character  # noqa: E402

ANGLES = (30, 60, 90, 120, 150)


def bends(kid):
    """(joint, degrees, mesh) for every radial joint at +-ANGLES within its limits."""
    for p in kid.parts:
        if p.kind != "radial":
            continue
        lo, hi = kid.limits[p.name]
        for deg in ANGLES:
            for a in (math.radians(deg), -math.radians(deg)):
                if lo <= a <= hi:
                    yield p.name, deg, kid.pose({p.name: a})


def worst_by_bend(values):
    out = {}
    for name, deg, v in values:
        if v >= out.get(deg, (-1.0, ""))[0]:
            out[deg] = (v, name)
    return "  ".join(f"{d:3d} deg {v:5.2f} {n:<10}" for d, (v, n) in sorted(out.items()))


def errors(kid, scale):
    t0 = time.perf_counter()
    columns, rows = perspective.choose_grid(kid, scale)
    took = time.perf_counter() - t0
    names = [p.name for p in kid.parts]
    print(f"perspective grid chosen from its error bound: {columns} columns; rows "
          + ", ".join(f"{names[k]} {r}" for k, r in rows.items()) + f"  ({took:.2f} s to choose)")
    meshes = list(bends(kid))
    print(f"perspective: largest error at {SIZE[0]}x{SIZE[1]} (px), by bend; worst joint named")
    graded = perspective.graded_columns
    for label, c, even in ((f"{columns // 2} columns", columns // 2, False),
                           (f"{columns} columns, even cuts", columns, True),
                           (f"{columns} columns (default)", columns, False)):
        if even:       # the same grid, its columns cut evenly: what the grading buys
            perspective.graded_columns = lambda x, ratio: np.broadcast_to(x, (len(ratio), len(x)))
        try:
            layout = TriangleLayout(kid.layout, kid.pose(), "perspective", c, segment_rows=rows)
            print(f"  {label:<28}" + worst_by_bend(
                (n, d, perspective.projective_error(layout, m) * scale) for n, d, m in meshes))
        finally:
            perspective.graded_columns = graded
    layout = TriangleLayout(kid.layout, kid.pose(), "perspective", columns, segment_rows=rows)
    print("perspective: largest texture step across an edge two quads share (texels), default grid")
    print("  " + " " * 28 + worst_by_bend((n, d, float((texture_step(layout, m) * kid.image_size).max())) for n, d, m in meshes))


def render(kid, frames):
    screen = open_screen(SIZE, headless=True)
    view = View.fit(kid.image_size, SIZE)
    meshes = [kid.pose(p) for p in demo_poses(kid, DEFAULT_CHARACTER)]
    drawers = {m: CharacterRenderer(screen.renderer, screen.window, kid, m)
               for m in ("affine", "bilinear", "perspective")}
    times = {m: [] for m in drawers}
    try:
        for i in range(frames + 10):
            mesh = meshes[i % len(meshes)]
            for m, d in drawers.items():
                t0 = time.perf_counter()
                screen.renderer.clear()
                d.draw(mesh, view)
                screen.renderer.present()
                if i >= 10:
                    times[m].append(time.perf_counter() - t0)
        print(f"render at {SIZE[0]}x{SIZE[1]} headless, {frames} frames each, interleaved (median / p95 ms)")
        for m, d in drawers.items():
            ts = sorted(times[m])
            print(f"  {m:<12} {d.layout.n_triangles:6d} triangles  "
                  f"{statistics.median(ts) * 1e3:6.2f} / {ts[int(0.95 * (len(ts) - 1))] * 1e3:6.2f}")
    finally:
        for d in drawers.values():
            d.close()
        screen.close()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=200)
    args = ap.parse_args()
    kid = Character.load(DEFAULT_CHARACTER)
    errors(kid, View.fit(kid.image_size, SIZE).scale)
    render(kid, args.frames)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
