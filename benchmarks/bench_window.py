"""The device read beside the drawing thread, in a real window: every way of presenting,
interleaved run by run, with the simulated Dynamixel armature (puppet.bench.window).

    python benchmarks/bench_window.py [RUNS] [SECONDS]

Needs a display ($DISPLAY) or Xvfb (apt-get install xvfb). Prints, per variant, the median
over the runs of: device samples/s (and as % of the headless variant at the same priority),
frames/s, latency p50 and p95, and whether real-time priority was granted."""
from __future__ import annotations

import os
import sys

import numpy as np

from puppet.bench.window import VARIANTS, compare, headless_of
from puppet.bench.xvfb import a_display


def main() -> int:
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 3.0
    with a_display() as (display, what):
        if display is None:
            print("no display and no Xvfb: nothing to compare", file=sys.stderr)
            return 1
        res = compare(VARIANTS, runs=runs, seconds=seconds, display=display)
    med = lambda v, k: float(np.median([r[k] for r in res[v]]))  # noqa: E731
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"{runs} runs of {seconds:g} s each, interleaved, windows on {what}, load average "
          f"{load} on {os.cpu_count()} cores; medians:")
    print(f"{'variant':<16} {'samples/s':>10} {'% headless':>10} {'frames/s':>9} {'lat p50':>9} "
          f"{'lat p95':>9}  real-time")
    for v in VARIANTS:
        s, head = med(v, "samples_per_s"), med(headless_of(v), "samples_per_s")
        rt = "yes" if all(r["realtime"] for r in res[v]) else "no"
        print(f"{v:<16} {s:>10,.0f} {100 * s / head:>9.1f}% {med(v, 'frames_per_s'):>9.1f} "
              f"{med(v, 'latency_p50') * 1e3:>7.1f}ms {med(v, 'latency_p95') * 1e3:>7.1f}ms  {rt}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
