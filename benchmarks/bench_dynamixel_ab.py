"""The Dynamixel read rate of two checkouts of puppet, A/B, taking turns in one run.

    python benchmarks/bench_dynamixel_ab.py OLD_TREE [NEW_TREE] [--rounds 8] [--normal]

A tree is a directory holding devices/ and puppet/ (a checkout, or `git archive main | tar -x`);
NEW_TREE defaults to this one. Each round runs, per tree and in turns (the order swapped
every round), one subprocess of `puppet bench`'s Dynamixel conditions (clean, 1 % and 5 %
bad replies, two busy processes: puppet.bench.dynamixel.conditions_runs) with the bare
os.write/select/os.read loop on the same simulated chain (benchmarks/bench_dynamixel.py:
what the pty and the simulator allow), and one of benchmarks/bench_dynamixel_gaps.py,
which splits each cycle into the wire and the time around it (medians, and the mean of
the whole cycle, which the rate follows). Medians over all rounds. --normal: the reading thread at normal priority (the
bench otherwise asks SCHED_FIFO 10 for it; the simulator keeps its own).
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

RATES = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
if sys.argv[3] == "normal":                  # refuse the reader's priority, keep the simulator's
    import devices.realtime as rt
    granted = rt.realtime_thread
    rt.realtime_thread = lambda priority=10, **kw: None if priority == 10 else granted(priority, **kw)
from puppet.bench.dynamixel import conditions_runs, simulated_chain
got = conditions_runs(1, float(sys.argv[2]))
if "bare" in got:
    got["bare"] = got["bare"][0][0]
else:                                        # a tree whose bench did not run the bare loop
    sys.path.insert(0, sys.argv[1] + "/benchmarks")
    from bench_dynamixel import bare_loop_hz
    from devices.realtime import realtime_thread
    if sys.argv[3] != "normal":
        realtime_thread(10)
    with simulated_chain() as (path, _):
        got["bare"] = bare_loop_hz(path, float(sys.argv[2]))
print(json.dumps(got))
"""


def rates(tree: Path, seconds: float, normal: bool) -> dict[str, float]:
    out = subprocess.run([sys.executable, "-c", RATES, str(tree), str(seconds),
                          "normal" if normal else "rt"], capture_output=True, text=True, check=True)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    from puppet.bench.dynamixel import wire_limit_hz

    (clean, cpu), = got["clean"]
    return {"clean": clean / wire_limit_hz(True) * 100, "cpu": cpu * 100,
            "1% bad": got["noise 0.01"][0][0] / clean * 100,
            "5% bad": got["noise 0.05"][0][0] / clean * 100,
            "two busy": got["load"][0][0] / clean * 100,
            "bare loop": got["bare"] / wire_limit_hz(True) * 100}


def gaps(tree: Path, seconds: float, normal: bool) -> dict[str, float]:
    cmd = [sys.executable, str(ROOT / "benchmarks/bench_dynamixel_gaps.py"), "--tree", str(tree),
           "--seconds", str(seconds), "--json"] + (["--normal"] if normal else [])
    got = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
    parts = {k: statistics.median(v) * 1e6 for k, v in got.items() if v and k not in ("rate", "cpu")}
    parts["cycle mean"] = statistics.fmean(got["cycle"]) * 1e6
    return parts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path, nargs="?", default=ROOT)
    parser.add_argument("--rounds", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=1.0, help="per run")
    parser.add_argument("--normal", action="store_true", help="the reading thread at normal priority")
    args = parser.parse_args()
    trees = {"old": args.old.resolve(), "new": args.new.resolve()}
    got: dict[str, dict[str, list[float]]] = {name: {} for name in trees}
    for r in range(args.rounds):
        for name in (list(trees) if r % 2 == 0 else list(trees)[::-1]):
            for measured in (rates(trees[name], args.seconds, args.normal),
                             gaps(trees[name], args.seconds, args.normal)):
                for k, v in measured.items():
                    got[name].setdefault(k, []).append(v)
        print(f"round {r + 1}/{args.rounds}: " + "  ".join(
            f"{name} {statistics.median(got[name]['clean']):.1f} %" for name in trees), flush=True)
    print(f"\nmedians of {args.rounds} rounds, reader {'normal' if args.normal else 'SCHED_FIFO 10'}")
    units = {"clean": "% of wire", "cpu": "% of a core", "1% bad": "% of clean", "5% bad": "% of clean",
             "two busy": "% of clean", "bare loop": "% of wire"}
    print(f"{'':<34}" + "".join(f"{name:>12}" for name in trees))
    for k in got["old"]:
        unit = units.get(k, "µs a cycle")
        print(f"{k + ' (' + unit + ')':<34}" + "".join(
            f"{statistics.median(got[name][k]):12.1f}" if got[name].get(k) else f"{'-':>12}"
            for name in trees))


if __name__ == "__main__":
    main()
