"""Character.pose of two checkouts of puppet, A/B, taking turns in one run.

    python benchmarks/bench_pose_ab.py OLD_TREE [NEW_TREE] [--rounds 6] [--frames 400]

A tree is a directory holding rig/ and puppet/ (a checkout, or `git archive main | tar -x`);
NEW_TREE defaults to this one. Each round runs one short subprocess per tree, in turns, that
poses the kid (14 joints) and made-up characters of 1, 50, 100 and 200 radial joints
(puppet.bench.pose.many_joints) with random poses; the medians are over all rounds. The
cost a joint and the fixed cost are the least-squares line through the made-up sizes
(docs/architecture.md §6: ≤ 1.5 µs a joint, ≤ 50 µs fixed).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SIZES = (1, 50, 100, 200)

CHILD = r"""
import json, sys, time
from pathlib import Path
from puppet.heap import keep_freed_memory
keep_freed_memory()                      # as puppet's commands do
from rig.character import Character
from puppet.bench.pose import many_joints, pose_times
kid = Character.load(Path(sys.argv[1]) / "config/characters/kid/character.toml")
chars = {"kid": kid} | {str(n): many_joints(kid.image_path, n) for n in (1, 50, 100, 200)}
out = {name: pose_times(ch, int(sys.argv[2]), warm=50) for name, ch in chars.items()}
print(json.dumps(out))
"""


def run(tree: Path, frames: int) -> dict[str, list[float]]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    res = subprocess.run([sys.executable, "-c", CHILD, str(ROOT), str(frames)], env=env, cwd=tree,
                         capture_output=True, text=True, check=True)
    return json.loads(res.stdout)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", type=Path)
    ap.add_argument("new", type=Path, nargs="?", default=ROOT)
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--frames", type=int, default=400)
    a = ap.parse_args(argv)
    trees = {"old": a.old.resolve(), "new": a.new.resolve()}
    times: dict[str, dict[str, list[float]]] = {k: {} for k in trees}
    for r in range(a.rounds):
        for label in (("old", "new") if r % 2 == 0 else ("new", "old")):
            for name, ts in run(trees[label], a.frames).items():
                times[label].setdefault(name, []).extend(ts)
    names = ["1", "kid", "50", "100", "200"]
    print(f"Character.pose median µs, {a.rounds} rounds × {a.frames} poses, old and new taking turns")
    print("        " + "".join(f"{n + (' (14)' if n == 'kid' else ''):>11}" for n in names)
          + "   µs/joint   fixed µs")
    for label in trees:
        med = {n: float(np.median(times[label][n])) * 1e6 for n in names}
        slope, fixed = np.polyfit(SIZES, [med[str(n)] for n in SIZES], 1)
        print(f"  {label:5s} " + "".join(f"{med[n]:11.1f}" for n in names) + f"   {slope:8.2f}   {fixed:8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
