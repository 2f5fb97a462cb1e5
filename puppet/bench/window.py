"""The device in a window: samples/s and latency of the live loop with the simulated
Dynamixel armature, in a real window beside the same loop headless. The window has its
display's vsync where there is one; Xvfb has none (SDL's stand-in for it, a sleep, is
turned off: puppet.draw.window), and the loop paces itself there as headless.

Each run is a child process (`python -m puppet.bench.window VARIANT SECONDS`, one JSON line
out): SDL picks its video driver once a process, and the headless and windowed runs must be
alike in every other way. Variants, run interleaved so that the machine's load falls on all:

    headless         the dummy driver, paced by sleeping to 60 frames/s (`puppet live --headless`)
    window           a window, present() through ctypes: the lock released (`puppet live`)
    headless-normal  as headless, the simulator and the reader thread at normal priority
    window-normal    as window, the same (before they asked for real-time priority)
    window-pygame    as window-normal with pygame-ce's Renderer.present(), which holds the
                     lock through a vsync's wait (before that; the same as window-normal
                     where there is no vsync)

`puppet live` runs its simulated armature and its reader thread at real-time priority where
the system allows it (devices.realtime): the -normal variants measure what that buys.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np

from puppet.bench import Row

SIZE = (1280, 720)
VARIANTS = ("headless", "window", "headless-normal", "window-normal", "window-pygame")
WARM_FRAMES = 30            # the reader's first reconnect and the first texture upload
SHARE_TARGET = 95.0         # % of the headless samples/s
LATENCY_OVER_RENDER_MS = 3.0   # the latency's p95 above the frame's render time (docs/architecture.md §6)
RUN_TIMEOUT = 60.0


def run_variant(variant: str, seconds: float) -> dict:
    """In this process: open the screen, run the live loop on the sim armature, measure."""
    from puppet.draw.window import open_screen
    from puppet.paths import DEFAULT_CHARACTER
    from puppet.show.inputs import open_sim
    from puppet.show.live import LiveOptions, LiveShow
    from puppet.show.meters import Percentiles
    from rig.character import Character

    headless = variant.startswith("headless")
    character = Character.load(DEFAULT_CHARACTER)
    screen = open_screen(SIZE, headless=headless, vsync=True)
    screen.release_lock = variant != "window-pygame"
    fps = None if screen.vsync else screen.refresh_rate()
    drive = open_sim(DEFAULT_CHARACTER, realtime=variant in ("headless", "window"))
    show = LiveShow(screen, character, drive, LiveOptions(fps=fps, frames=WARM_FRAMES))
    try:
        show.run()
        n0, t0 = drive.stats().samples, time.monotonic()
        show.latency = Percentiles(100_000)
        show.options.frames = WARM_FRAMES + max(1, round(seconds * (fps or screen.refresh_rate())))
        show.run()
        elapsed = time.monotonic() - t0
        samples = drive.stats().samples - n0
        lat = show.latency.get(50, 95) or (float("nan"), float("nan"))
        render = show.pacer.render.get(95) or (float("nan"),)
        return {"variant": variant, "samples_per_s": samples / elapsed,
                "frames_per_s": (show.frames - WARM_FRAMES) / elapsed,
                "latency_p50": lat[0], "latency_p95": lat[1], "render_p95": render[0],
                "late_frames": show.pacer.missed, "vsync": screen.vsync,
                "refresh_hz": screen.refresh_rate(),
                "presents_unlocked": screen.presents_unlocked,
                "realtime": drive.reader.realtime_granted}
    finally:
        show.close()
        drive.close()
        screen.close()


def run_child(variant: str, seconds: float, env: dict) -> dict:
    done = subprocess.run([sys.executable, "-m", "puppet.bench.window", variant, str(seconds)],
                          env=env, capture_output=True, text=True, timeout=RUN_TIMEOUT)
    if done.returncode != 0 or not done.stdout.strip():
        raise RuntimeError(f"{variant}: {done.stderr.strip().splitlines()[-1:] or done.returncode}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def compare(variants=VARIANTS, runs: int = 3, seconds: float = 2.0, display: str | None = None):
    """{variant: [result, …]}, the variants interleaved run by run. The windowed ones need
    `display`; without one only headless runs."""
    import os

    from puppet.bench.xvfb import window_env

    env_headless = dict(os.environ, SDL_VIDEODRIVER="dummy")
    results: dict[str, list[dict]] = {v: [] for v in variants}
    for _ in range(runs):
        for v in variants:
            if v.startswith("headless"):
                results[v].append(run_child(v, seconds, env_headless))
            elif display is not None:
                results[v].append(run_child(v, seconds, window_env(display)))
    return results


def headless_of(variant: str) -> str:
    """The headless variant a windowed one is compared with: the one at the same priority."""
    return "headless" if variant in ("headless", "window") else "headless-normal"


def _median(results, key):
    return float(np.median([r[key] for r in results]))


def measure(runs: int = 3, seconds: float = 2.0) -> list[Row]:
    """The two rows: samples/s in a window as a share of headless, and the window's latency.
    No rows (and a note on stderr) when there is no display and no Xvfb."""
    from puppet.bench.xvfb import a_display

    with a_display() as (display, what):
        if display is None:
            print("puppet bench: no display and no Xvfb (apt-get install xvfb): "
                  "the rows in a window are not measured", file=sys.stderr)
            return []
        res = compare(("headless", "window"), runs=runs, seconds=seconds, display=display)
    head = _median(res["headless"], "samples_per_s")
    shares = [100.0 * r["samples_per_s"] / head for r in res["window"]]
    lat50 = [r["latency_p50"] * 1e3 for r in res["window"]]
    lat95 = [r["latency_p95"] * 1e3 for r in res["window"]]
    win = _median(res["window"], "samples_per_s")
    fps = _median(res["window"], "frames_per_s")
    paced = "with vsync" if all(r["vsync"] for r in res["window"]) else "paced by the loop (no vsync there)"
    render = _median(res["window"], "render_p95") * 1e3
    return [
        Row("device samples/s in a window", float(np.median(shares)), float(np.percentile(shares, 5)),
            "% of headless", SHARE_TARGET, higher_is_better=True,
            note=f"sim armature, live loop in a window on {what} {paced} ({fps:.0f} frames/s): "
                 f"{win:,.0f} samples/s beside {head:,.0f} headless, {runs} runs each, interleaved"),
        Row("sample arrival → presented, in a window", float(np.median(lat50)), float(np.median(lat95)),
            "ms", render + LATENCY_OVER_RENDER_MS, on_p95=True,
            note=f"the same runs (p95: the median run's); each frame starts one render time before "
                 f"the refresh (or, with no vsync, the deadline) it aims at (puppet.show.pacing), so "
                 f"the target is that render time (p95 {render:.1f} ms) plus {LATENCY_OVER_RENDER_MS:g} ms"),
    ]


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    variant, seconds = argv[0], float(argv[1])
    print(json.dumps(run_variant(variant, seconds)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
