#!/usr/bin/env python3
"""Mutation testing of puppet's core: break the code one small change at a time (mutmut)
and see whether the tests notice. Slow (minutes to an hour a target), so not in CI: run it
after changing a module or its tests.

    python tools/mutation.py                 # every target, one after another
    python tools/mutation.py protocol2 take  # some of them
    python tools/mutation.py --list
    python tools/mutation.py --report take   # the last run's results again, without running

Each target mutates a few modules against only the tests that exercise them, in a copy of
the working tree under build/mutation/<target>/ (mutmut wants its settings in the
pyproject.toml of the directory it runs in, and a mutants/ directory beside it). The result
of each target: killed / survived / ... and the kill rate, then the surviving mutants by
name; `cd build/mutation/<target> && mutmut show NAME` prints one as a diff.

Needs mutmut in the active environment: pip install -e '.[mutation]'."""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "build" / "mutation"

# target: (modules to mutate, tests that exercise them [pytest arguments], mutants to run:
# fnmatch patterns of mutmut's names, or none for all). Tests that race the wall clock (a
# servo process answering within the SDK's timeout, a reader thread keeping pace) are left
# out: under mutmut's trampolines on a loaded machine they fail without a mutant.
TARGETS: dict[str, tuple[list[str], list[str], list[str]]] = {
    "rig": (["rig/joints.py", "rig/rods.py", "rig/frames.py"],
            ["tests/test_joints.py", "tests/test_frames.py", "tests/test_rest_pose.py", "tests/test_character.py",
             "tests/test_pose_plan.py"], []),
    "pose_plan": (["rig/pose_plan.py"],
                  ["tests/test_pose_plan.py", "tests/test_rest_pose.py", "tests/test_character.py"], []),
    "skeleton": (["rig/skeleton.py", "rig/mesh.py"], ["tests/test_character.py"], []),
    "character": (["rig/character.py", "rig/character_file.py"],
                  ["tests/test_character.py", "tests/test_rest_pose.py", "tests/test_pose_plan.py"], []),
    "protocol2": (["devices/protocol2.py"],
                  ["tests/test_protocol2.py", "tests/test_simbus.py",
                   "-k", "not sdk_ and not wire_timing and not unplug"], []),
    "calibration": (["devices/calibration.py"],
                    ["tests/test_calibration.py", "tests/test_serial_calibrate.py"], []),
    "serial": (["devices/serial_protocol.py", "devices/serial_armature.py", "devices/port_source.py"],
               ["tests/test_serial_protocol.py", "tests/test_serial_armature.py", "tests/test_serial_ports.py",
                "tests/test_hardware_path.py::test_a_serial_port_is_opened_for_one_reader_only"], []),
    # the take format: its writer and its reader
    "take": (["devices/take.py"],
             ["tests/test_take.py", "tests/test_take_durable.py", "tests/test_recording.py",
              "--deselect", "tests/test_recording.py::test_markers_land_between_the_samples_they_were_set_at"],
             ["devices.take.xǁTakeWriterǁ*", "devices.take.x_write_take*", "devices.take.x_read_take*",
              "devices.take.x__body*", "devices.take.x__header*", "devices.take.x__values*"]),
    "bvh": (["puppet/export/bvh.py"], ["tests/test_export_bvh.py"], []),
}

# The packages and data the tests need, copied unmutated beside the mutants (those that exist:
# packages move between releases).
PACKAGES = ["rig", "devices", "takes", "puppet", "config"]


COPY = [*PACKAGES, "tests", "pyproject.toml"]


def prepare(name: str) -> Path:
    """A fresh copy of the tree with the target's mutmut settings."""
    modules, tests, _ = TARGETS[name]
    work = OUT / name
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    for item in COPY:
        src = ROOT / item
        if not src.exists():
            continue
        if src.is_dir():
            shutil.copytree(src, work / item, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(src, work / item)
    settings = "\n".join([
        "", "[tool.mutmut]",
        f"source_paths = {json.dumps(modules)}",
        # the other packages the tests import, unmutated
        f"also_copy = {json.dumps([p + '/' for p in PACKAGES if (ROOT / p).is_dir()])}",
        f"pytest_add_cli_args_test_selection = {json.dumps(tests)}",
        # tests/conftest.py's mutation profile: few property examples, the same every run,
        # no deadlines (mutated code runs slower under mutmut's trampolines)
        'pytest_add_cli_args = ["-p", "no:cacheprovider", "-q", "-x", "--hypothesis-profile=mutation"]',
        "",
    ])
    with open(work / "pyproject.toml", "a", encoding="utf-8") as f:
        f.write(settings)
    return work


def results(work: Path) -> dict[str, list[str]]:
    out = subprocess.run(["mutmut", "results", "--all", "true"], cwd=work, capture_output=True,
                         text=True).stdout
    by_status: dict[str, list[str]] = {}
    for line in out.splitlines():
        if ":" in line:
            mutant, status = line.rsplit(":", 1)
            by_status.setdefault(status.strip(), []).append(mutant.strip())
    return by_status


def run(name: str, children: int) -> dict[str, list[str]]:
    work = prepare(name)
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy")
    subprocess.run(["mutmut", "run", "--max-children", str(children), *TARGETS[name][2]], cwd=work,
                   env=env, check=False)
    return results(work)


def report(name: str, by_status: dict[str, list[str]]) -> str:
    """Killed (a test failed, or the mutant hung: a timeout) against survived; "no tests"
    is code no selected test runs (for mutmut: also code run at import, such as a table
    built when the module loads), listed apart; "not checked": left out by the target."""
    killed = len(by_status.get("killed", [])) + len(by_status.get("timeout", []))
    survived = by_status.get("survived", [])
    tried = killed + len(survived)
    rate = 100.0 * killed / tried if tried else 0.0
    other = {k: len(v) for k, v in by_status.items() if k not in ("killed", "timeout", "survived")}
    lines = [f"{name}: {killed} killed, {len(survived)} survived of {tried} ({rate:.1f} %)"
             + (f"; besides: {other}" if other else "")]
    lines += [f"    survived {m}" for m in survived]
    lines += [f"    {status} {m}" for status, ms in by_status.items()
              if status not in ("killed", "timeout", "survived", "not checked") for m in ms]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("targets", nargs="*", help=f"of {', '.join(TARGETS)} (default: all)")
    ap.add_argument("--list", action="store_true", help="the targets, their modules and tests")
    ap.add_argument("--children", type=int, default=1, help="mutants run at once (default 1)")
    ap.add_argument("--report", action="store_true", help="only report the last run of each target")
    args = ap.parse_args(argv)
    if args.list:
        for name, (modules, tests, only) in TARGETS.items():
            print(f"{name}: {' '.join(modules)}  <-  {' '.join(tests)}"
                  + (f"  (only {' '.join(only)})" if only else ""))
        return 0
    unknown = [t for t in args.targets if t not in TARGETS]
    if unknown:
        print(f"mutation: no target {', '.join(unknown)} (have {', '.join(TARGETS)})", file=sys.stderr)
        return 2
    if shutil.which("mutmut") is None:
        print("mutation: mutmut is not installed: pip install -e '.[mutation]'", file=sys.stderr)
        return 2
    names = args.targets or list(TARGETS)
    if args.report:
        summary = [report(n, results(OUT / n)) for n in names if (OUT / n / "mutants").is_dir()]
    else:
        summary = [report(name, run(name, args.children)) for name in names]
    print("\n".join(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
