"""How long a frame of the kid takes at 1280x720, headless (SDL's software renderer).

    python benchmarks/bench_render.py [--frames 300]

For each texture mapping: `render` is clear + draw the posed character + present;
`frame` is the live loop's whole frame (LiveShow.step: events, pose, render, HUD, present)
driven by the demo take. Medians of --frames frames (poses from the demo take); targets:
render <= 6 ms, frame <= 8.3 ms (120 Hz). Also the per-triangle pygame path, for scale, and
the latency from a sample's arrival to the frame that shows it being presented, with the
simulated Dynamixel armature at a 120 Hz loop (target: p95 <= the render time's p95 + 3 ms)."""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ["SDL_AUDIODRIVER"] = "dummy"

from puppet.bench.render import SIZE, demo_poses, frame_times, latency, render_times  # noqa: E402
from puppet.draw.triangles import DEFAULT_GRID  # noqa: E402
from puppet.draw.window import open_screen  # noqa: E402
from puppet.paths import DEFAULT_CHARACTER  # noqa: E402
from rig.character import Character  # noqa: E402


def med(xs):
    return statistics.median(xs) * 1e3


def p95(xs):
    return sorted(xs)[int(0.95 * (len(xs) - 1))] * 1e3


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=300)
    args = ap.parse_args()
    kid = Character.load(DEFAULT_CHARACTER)
    poses = demo_poses(kid, DEFAULT_CHARACTER)
    screen = open_screen(SIZE, headless=True)
    print(f"kid at {SIZE[0]}x{SIZE[1]} headless, {args.frames} frames each (median / p95 ms)")
    t0 = time.perf_counter()
    for _ in range(200):
        kid.pose(poses[0])
    print(f"  Character.pose                       {(time.perf_counter() - t0) / 200 * 1e3:6.3f} ms")
    for mapping, grid in (("affine", 1), ("bilinear", 2), ("bilinear", DEFAULT_GRID), ("bilinear", 4)):
        times, n = render_times(screen, kid, poses, mapping, grid, args.frames)
        label = mapping if mapping == "affine" else f"{mapping} {grid}x{grid}"
        print(f"  render {label:<14} {n:5d} triangles  {med(times):6.2f} / {p95(times):6.2f}   (target <= 6)")
    for mapping in ("affine", "bilinear"):
        times = frame_times(screen, kid, DEFAULT_CHARACTER, mapping, args.frames)
        print(f"  frame  {mapping:<14} pose+render+HUD   {med(times):6.2f} / {p95(times):6.2f}   (target <= 8.3)")
    print(f"  (bilinear {DEFAULT_GRID}x{DEFAULT_GRID} is puppet live's default)")
    times, n = render_times(screen, kid, poses, "affine", 1, max(args.frames // 5, 20), batched=False)
    print(f"  render affine, one draw_triangle call a triangle ({n})  {med(times):6.2f} ms")
    for mapping in ("affine", "bilinear"):
        lat, fps, render = latency(screen, kid, DEFAULT_CHARACTER, mapping, args.frames)
        print(f"  latency {mapping:<9} sim armature -> presented, 120 Hz loop ({fps:.0f} fps): "
              f"p50 {lat[0] * 1e3:.1f} ms  p95 {lat[1] * 1e3:.1f} ms   "
              f"(target p95 <= render p95 {render * 1e3:.1f} + 3)")
    screen.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
