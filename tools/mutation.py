#!/usr/bin/env python3
"""Mutation testing of puppet's core: break the code one small change at a time (mutmut)
and see whether the tests notice. Slow (minutes to an hour a target), so not in CI: run it
after changing a module or its tests.

    python tools/mutation.py                 # every target, one after another
    python tools/mutation.py protocol2 take  # some of them
    python tools/mutation.py --list
    python tools/mutation.py --report take   # the last run's results again, without running
    python tools/mutation.py --again take    # only what the last run did not kill, after new tests

Each target mutates a few modules against only the tests that exercise them, in a copy of
the working tree under build/mutation/<target>/ (mutmut wants its settings in the
pyproject.toml of the directory it runs in, and a mutants/ directory beside it). The result
of each target: killed / survived / ... and the kill rate, then the surviving mutants by
name; `cd build/mutation/<target> && mutmut show NAME` prints one as a diff.

Needs mutmut in the active environment: pip install -e '.[mutation]'."""
from __future__ import annotations

import argparse
import fnmatch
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
    "rig": (["rig/joints.py", "rig/rods.py", "rig/transforms.py"],
            ["tests/rig/test_joints.py", "tests/rig/test_transforms.py", "tests/rig/test_rest_pose.py", "tests/rig/test_character.py",
             "tests/rig/test_pose_plan.py"], []),
    "pose_plan": (["rig/pose_plan.py"],
                  ["tests/rig/test_pose_plan.py", "tests/rig/test_rest_pose.py", "tests/rig/test_character.py",
                   "tests/rig/test_skeleton.py"], []),
    "skeleton": (["rig/skeleton.py", "rig/mesh.py"],
                 ["tests/rig/test_character.py", "tests/rig/test_rest_pose.py", "tests/rig/test_pose_plan.py",
                  "tests/rig/test_skeleton.py", "tests/puppet/export/test_export_bvh.py",
                  "tests/puppet/draw/test_render_triangles.py"], []),
    "character": (["rig/character.py", "rig/character_file.py"],
                  ["tests/rig/test_character.py", "tests/rig/test_character_extent.py", "tests/rig/test_rest_pose.py",
                   "tests/rig/test_pose_plan.py", "tests/rig/test_swaps.py", "tests/puppet/export/test_export_bvh.py",
                   "tests/puppet/fit/test_fit_toml.py", "tests/puppet/fit/test_fit_layers.py",
                   "tests/puppet/fit/test_fit_swaps.py"], []),
    "protocol2": (["devices/protocol2.py"],
                  ["tests/devices/test_protocol2.py", "tests/devices/sim/test_simbus.py",
                   "-k", "not sdk_ and not wire_timing and not unplug"], []),
    "calibration": (["devices/calibration.py"],
                    ["tests/devices/test_calibration.py", "tests/puppet/commands/test_serial_calibrate.py"], []),
    "serial": (["devices/serial_protocol.py", "devices/serial_armature.py", "devices/port_source.py"],
               ["tests/devices/test_serial_protocol.py", "tests/devices/test_serial_armature.py", "tests/devices/test_serial_ports.py",
                "tests/devices/test_serial_stream.py",
                "tests/puppet/commands/test_hardware_path.py::test_a_serial_port_is_opened_for_one_reader_only",
                "tests/devices/test_opener.py::test_an_armature_opens_its_own_kind_on_the_port_asked_or_its_file_s"], []),
    # the take format: its writer, its reader and the lazy reader of long takes
    "take": (["takes/format.py", "takes/writer.py", "takes/reader.py"],
             ["tests/takes/test_take.py", "tests/takes/test_take_durable.py", "tests/takes/test_recording.py",
              "tests/takes/test_take_file.py", "tests/takes/test_take_swaps.py", "tests/puppet/export/test_export_csv.py",
              "--deselect", "tests/takes/test_recording.py::test_markers_land_between_the_samples_they_were_set_at",
              "--deselect",
              "tests/takes/test_take_swaps.py::test_a_take_recorded_with_the_voice_keeps_its_mouth_and_its_sound"],
             []),
    "bvh": (["puppet/export/bvh.py"],
            ["tests/puppet/export/test_export_bvh.py",
             "tests/puppet/test_no_overwrite.py::test_an_export_does_not_replace_a_file_unless_forced"], []),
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
        # in mutmut's own process (no xdist): the workers tests/conftest.py starts would hide
        # from mutmut what each test ran
        'pytest_add_cli_args = ["-p", "no:cacheprovider", "-p", "no:xdist", "-q", "-x", "--hypothesis-profile=mutation"]',
        # which tests run which code is measured with every test making its own module
        # fixtures (tests/conftest.py): mutmut credits what a test runs to that test alone, so
        # a mutant in set-up shared through a fixture would be tried only against the first
        # test of a module that made it (a survivor the other tests kill)
        'pytest_add_cli_args_stats_run = ["--fresh-fixtures"]',
        # a mutant is a timeout (killed: it hung) past 5 times its tests' clean time, not
        # mutmut's 15: on a shared machine a test that waits on the wall clock is slowed a
        # little, a loop that no longer ends forever
        "timeout_multiplier = 5.0",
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


def run(name: str, children: int, only: list[str]) -> dict[str, list[str]]:
    work = prepare(name)
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy")
    subprocess.run(["mutmut", "run", "--max-children", str(children), *(only or TARGETS[name][2])],
                   cwd=work, env=env, check=False)
    return results(work)


def saved(name: str) -> dict[str, list[str]]:
    path = OUT / f"{name}.json"
    return json.loads(path.read_text()) if path.is_file() else {}


def save(name: str, by_status: dict[str, list[str]]) -> None:
    (OUT / f"{name}.json").write_text(json.dumps(by_status, indent=1, ensure_ascii=False))


def again(name: str, children: int, survivors_only: bool = False,
          redo: tuple[str, ...] = (), among: tuple[str, ...] = ()) -> dict[str, list[str]]:
    """The last run's mutants that were not killed (survived, no test ran them, or not
    checked yet when a run was stopped; only the survivors with `survivors_only`) against
    the tests as they are now: those killed now move to killed, the rest of the last run
    stands. `redo`: patterns of mutants to run afresh whatever their last status (a function
    changed since: mutmut numbers its mutants anew). `among`: only those of the not killed
    that match these patterns (the ones a new test is for: a survivor runs all its tests)."""
    def matches(m: str, patterns: tuple[str, ...] | list[str]) -> bool:
        return any(fnmatch.fnmatchcase(m, p) for p in patterns)

    before = {st: [m for m in ms if not matches(m, redo)] for st, ms in saved(name).items()}
    same = equivalent(name)
    only = TARGETS[name][2]
    unchecked = [] if survivors_only else [m for m in before.get("not checked", [])
                                           if not only or matches(m, only)]   # not those left out
    survivors = [m for m in before.get("survived", []) + before.get("no tests", []) + unchecked
                 if m not in same and (not among or matches(m, among))]
    if not survivors and not redo:
        return before
    now = run(name, children, survivors + list(redo))
    status_of = {m: st for st, ms in before.items() for m in ms}
    # a redone mutant not reached (the run stopped) stays "not checked", for the next --again
    status_of.update({m: st for st, ms in now.items() for m in ms
                      if m in survivors or matches(m, redo)})
    merged: dict[str, list[str]] = {}
    for m, st in status_of.items():
        merged.setdefault(st, []).append(m)
    return merged


EQUIVALENT_FILE = ROOT / "tools" / "mutation_equivalent.toml"


def equivalent(name: str) -> dict[str, str]:
    """Survivors judged equivalent (no input can tell them from the code), with why."""
    import tomllib

    if not EQUIVALENT_FILE.is_file():
        return {}
    return dict(tomllib.loads(EQUIVALENT_FILE.read_text(encoding="utf-8")).get(name, {}))


def report(name: str, by_status: dict[str, list[str]]) -> str:
    """Killed (a test failed, or the mutant hung: a timeout) against the survivors that are
    not equivalent (tools/mutation_equivalent.toml says why each listed one is); "no tests"
    is code no selected test runs (for mutmut: also code run at import, such as a table
    built when the module loads), listed apart; "not checked": left out by the target."""
    same = equivalent(name)
    killed, timeout = len(by_status.get("killed", [])), len(by_status.get("timeout", []))
    survived = [m for m in by_status.get("survived", []) if m not in same]
    equal = [m for m in by_status.get("survived", []) if m in same]
    tried = killed + timeout + len(survived)
    rate = 100.0 * (killed + timeout) / tried if tried else 0.0
    other = {k: len(v) for k, v in by_status.items() if k not in ("killed", "timeout", "survived")}
    lines = [f"{name}: {killed + timeout} of {tried} non-equivalent mutants killed ({rate:.1f} %): "
             f"killed {killed}, timeout {timeout}, survived {len(survived)}, equivalent {len(equal)}"
             + "".join(f", {k} {v}" for k, v in other.items())]
    lines += [f"    survived {m}" for m in survived]
    lines += [f"    equivalent {m}: {same[m]}" for m in equal]
    lines += [f"    {status} {m}" for status, ms in by_status.items()
              if status not in ("killed", "timeout", "survived", "not checked") for m in ms]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("targets", nargs="*", help=f"of {', '.join(TARGETS)} (default: all)")
    ap.add_argument("--list", action="store_true", help="the targets, their modules and tests")
    ap.add_argument("--children", type=int, default=1, help="mutants run at once (default 1)")
    ap.add_argument("--report", action="store_true", help="only report the last run of each target")
    ap.add_argument("--survivors", action="store_true", help="with --again: only the survivors")
    ap.add_argument("--redo", action="append", default=[], metavar="PATTERN",
                    help="with --again: also these mutants afresh (a function changed since the "
                         "run); once a pattern, so that it cannot take the targets' names")
    ap.add_argument("--among", action="append", default=[], metavar="PATTERN",
                    help="with --again: only the not killed that match (once a pattern)")
    ap.add_argument("--again", action="store_true",
                    help="rerun only what the last run did not kill (after adding tests), keeping the rest")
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
    summary = []
    for name in names:
        if args.report:
            by_status = saved(name) or (results(OUT / name) if (OUT / name / "mutants").is_dir() else {})
        else:
            by_status = (again(name, args.children, args.survivors, tuple(args.redo), tuple(args.among))
                         if args.again
                         else run(name, args.children, []))
            save(name, by_status)
        if by_status:
            summary.append(report(name, by_status))
    print("\n".join(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
