"""Hour-long takes: a take of --minutes at 1 kHz (14 joints with raw values, a marker a
minute; an hour is 3.6 million samples, ~0.9 GB) made in a temporary folder, then, for this
checkout and a baseline (--baseline REF, a git revision checked out beside it with
`git archive`), taking turns, each a fresh process measured from outside (its wall time
and its own peak RSS, os.wait4):

- the first frame of `puppet play TAKE --headless --frames 1` and of `puppet live
  --device replay:TAKE --headless --frames 1` (the whole command: Python, pygame and the
  character too, so the same command with a 1-second take is measured as the floor);
- `puppet export-csv TAKE` (one row a sample) and `puppet export-bvh TAKE --fps 30`;
- `puppet play TAKE --at "cue N"` to the last marker (this checkout only: the baseline has
  no --at).

Targets (issue 16): first frame <= 2 s, memory <= the file's size, the exports streaming.

    python benchmarks/bench_long_takes.py --baseline e829171 [--minutes 60] [--runs 3]
        [--skip-baseline-exports | --skip-exports]
"""
from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from puppet.bench.long_take import run_measured, write_long_take  # noqa: E402

CHARACTER = ROOT / "config" / "characters" / "kid" / "character.toml"


def checkout(ref: str, folder: Path) -> Path:
    """The tree of `ref` in folder/ref, to run with PYTHONPATH."""
    out = folder / f"baseline-{ref.replace('/', '_')}"
    out.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", ref], capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(out)], input=archive.stdout, check=True)
    return out


def commands(take: Path, out: Path, cue: str | None) -> dict[str, list[str]]:
    play = ["play", str(take), "--headless", "--frames", "1", "--character", str(CHARACTER),
            "--screenshot", str(out / "shot.png"), "--force"]
    cmds = {
        "play: first frame": play,
        "replay: first frame": ["live", "--headless", "--frames", "1", "--device", f"replay:{take}",
                                "--character", str(CHARACTER)],
        "export-csv": ["export-csv", str(take), str(out / "take.csv"), "--force"],
        "export-bvh --fps 30": ["export-bvh", str(take), str(out / "take.bvh"), "--fps", "30",
                                "--character", str(CHARACTER), "--force"],
    }
    if cue is not None:
        cmds[f"play --at {cue!r}"] = play + ["--at", cue]
    return cmds


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--baseline", metavar="REF", help="git revision to compare with (e.g. main before)")
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--skip-baseline-exports", action="store_true",
                    help="the baseline's exports of an hour take minutes and ~9 GB each: leave them out")
    ap.add_argument("--skip-exports", action="store_true", help="the first frames only")
    args = ap.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="bench-long-takes-"))
    try:
        t0 = time.perf_counter()
        take = write_long_take(folder / "hour.take.jsonl", args.minutes * 60.0)
        made = time.perf_counter() - t0
        size = take.stat().st_size / 1e6
        tiny = write_long_take(folder / "tiny.take.jsonl", 1.0)
        cues = int(args.minutes)
        print(f"take: {args.minutes:g} min at 1 kHz, 14 joints with raw values, {cues} markers: "
              f"{size:.0f} MB, made in {made:.1f} s")
        trees = {"new": ROOT}
        if args.baseline:
            trees["old"] = checkout(args.baseline, folder)
        results: dict[tuple[str, str], list[tuple[float, float]]] = {}
        for run in range(args.runs):
            for name, tree in trees.items():
                env = dict(os.environ, PYTHONPATH=str(tree), SDL_VIDEODRIVER="dummy",
                           SDL_AUDIODRIVER="dummy", PYGAME_HIDE_SUPPORT_PROMPT="1")
                env.pop("DISPLAY", None)
                out = folder / f"out-{name}"
                out.mkdir(exist_ok=True)
                cue = f"cue {cues}" if name == "new" and cues else None
                todo = commands(take, out, cue)
                todo["floor: play a 1-s take"] = commands(tiny, out, None)["play: first frame"]
                for what, argv in todo.items():
                    if what.startswith("export") and (args.skip_exports or (
                            name == "old" and args.skip_baseline_exports)):
                        continue
                    wall, rss, status, last = run_measured([sys.executable, "-m", "puppet", *argv],
                                                           tree, env)
                    if status != 0:
                        print(f"  {name} {what}: status {status}: {last}")
                        continue
                    results.setdefault((what, name), []).append((wall, rss))
                    print(f"  run {run + 1} {name:3s} {what}: {wall:.2f} s, {rss:.0f} MB", flush=True)
        print(f"\nmedians of {args.runs} runs (file {size:.0f} MB; target: first frame <= 2 s, "
              f"memory <= {size:.0f} MB)")
        for what in dict.fromkeys(w for w, _ in results):
            cells = []
            for name in trees:
                got = results.get((what, name))
                if got:
                    cells.append(f"{name} {statistics.median(g[0] for g in got):7.2f} s "
                                 f"{statistics.median(g[1] for g in got):6.0f} MB")
            print(f"  {what:28s} " + "   ".join(cells))
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
