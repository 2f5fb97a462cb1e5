"""Run the whole test suite again and again under a load this script makes, one line a run.

    python tools/suite_runs.py [--runs 20] [--busy 2] [--log FILE] [--repo DIR]

Each run is the README's test command (`pytest`, here `python -m pytest -p no:cacheprovider
-q`) in DIR (default: this checkout), at whatever commit DIR has checked out: give it a clone
at a fixed commit so that the runs test one thing. Beside the runs, --busy N processes spin
(`python -c 'while True: pass'`, at the nice value this script has), started before the first
run and stopped after the last, so each run shares the CPUs with them as well as with
whatever else the machine is doing; `uptime`'s load averages before and after each run say
how busy it was. Every run's line goes to stdout and to --log: commit, start (UTC),
duration, passed/failed counts, the load, and the id of each test that failed or errored (and a
failed run's whole output beside the log, LOG.runK.txt). It
goes on after a failure (the question is how many in a row pass) and stops early only when
told to (Ctrl-C, SIGTERM): the busy processes stop with it. Exit status: 0 if every run
passed, 1 otherwise."""
from __future__ import annotations

import argparse
import datetime
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SUMMARY = re.compile(r"^=*\s*((?:\d+ \w+,? ?)+) in [\d.]+s", re.M)   # with -q, no =
FAILED = re.compile(r"^(FAILED|ERROR) (\S+)", re.M)


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def counts(summary: str) -> dict[str, int]:
    """{'passed': 850, 'failed': 1, …} from pytest's last line."""
    return {k: int(n) for n, k in re.findall(r"(\d+) (\w+)", summary)}


def one_run(repo: Path, python: str) -> tuple[str, int, float, str, list[str], str]:
    """(commit, pytest's status, seconds, its summary, failed test ids, its output)."""
    commit = subprocess.run(["git", "-C", str(repo), "rev-parse", "--short=10", "HEAD"],
                            capture_output=True, text=True, check=True).stdout.strip()
    t0 = time.monotonic()
    # a session of its own, so that stopping this script stops pytest's workers too
    proc = subprocess.Popen([python, "-m", "pytest", "-p", "no:cacheprovider", "-q"], cwd=repo,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        out, err = proc.communicate()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    done = subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
    seconds = time.monotonic() - t0
    found = SUMMARY.findall(done.stdout)
    return (commit, done.returncode, seconds, found[-1] if found else "no summary",
            [" ".join(f) for f in FAILED.findall(done.stdout)], done.stdout + done.stderr)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--busy", type=int, default=2, help="spinning processes beside the runs")
    ap.add_argument("--repo", type=Path, default=ROOT, help="the checkout to test")
    ap.add_argument("--python", default=sys.executable, help="the environment's python")
    ap.add_argument("--log", type=Path, help="append each run's line here too")
    args = ap.parse_args()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))    # stop the busy ones on the way out
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.busy)]
    in_a_row = failures = 0
    try:
        for k in range(1, args.runs + 1):
            start = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
            before = load()
            commit, status, seconds, summary, failed, output = one_run(args.repo, args.python)
            c = counts(summary)
            ok = status == 0 and not failed
            in_a_row = in_a_row + 1 if ok else 0
            failures += not ok
            line = (f"run {k}/{args.runs} commit {commit} start {start} duration {seconds:.0f}s "
                    f"{'passed' if ok else 'FAILED'} ({c.get('passed', 0)} passed, "
                    f"{c.get('failed', 0)} failed, {c.get('error', c.get('errors', 0))} errors; "
                    f"status {status}) load {before} -> {load()} busy {args.busy} "
                    f"in-a-row {in_a_row}" + "".join(f"\n    {f}" for f in failed))
            print(line, flush=True)
            if args.log:
                with args.log.open("a", encoding="utf-8") as f:
                    f.write(line + "\n")
                if not ok:                    # the whole output, for the causes
                    args.log.with_name(f"{args.log.name}.run{k}.txt").write_text(output, encoding="utf-8")
    finally:
        for p in busy:
            p.kill()
            p.wait()
    return 0 if failures == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
