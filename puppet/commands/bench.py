"""puppet bench: measure the whole path on this machine against the figures of docs/architecture.md §6."""
from __future__ import annotations

NAME = "bench"
HELP = ("measure pose, render, Dynamixel and serial reading, OSC out and end-to-end latency on this "
        "machine (no hardware; headless, plus a real window on your display or a private Xvfb when "
        "there is one; a minute or two)")


def register(parser) -> None:
    parser.add_argument("--json", metavar="OUT", help="also write the rows to this JSON file")
    parser.add_argument("--character", metavar="FILE", help="character to pose and render (default: the kid)")
    parser.add_argument("--quick", action="store_true",
                        help="fewer frames and runs: a smoke test of every row, not figures to quote")
    parser.add_argument("--force", action="store_true",
                        help="replace the --json file if it exists (never the character)")


def run(args) -> int:
    import datetime
    import json
    import os
    import platform
    from pathlib import Path

    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")     # headless by design
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    from puppet.bench import dynamixel, long_take, osc, pose, render, serial, table, window
    from puppet.outputs import check_output, write_text
    from puppet.paths import DEFAULT_CHARACTER, demo_take_of
    from rig.character import Character

    path = Path(args.character) if args.character else DEFAULT_CHARACTER
    if args.json:          # before the half minute of measuring, not after it
        check_output(args.json, args.force, [path], "--json")
    character = Character.load(path)
    picture = Character.load(DEFAULT_CHARACTER).image_path     # under the made-up big characters
    if args.json:
        check_output(args.json, args.force, [character.image_path], "--json")
    frames = 60 if args.quick else 300
    rows = []
    rows += pose.measure(character, frames=300 if args.quick else 3000, picture=picture)
    rows += render.measure(character, path, frames=frames)
    rows += render.measure_big(character, path, pose.many_joints(picture), frames=frames)
    rows += window.measure(runs=1 if args.quick else 3, seconds=1.0 if args.quick else 2.0)
    rows += dynamixel.measure(runs=2 if args.quick else 5, seconds=0.3 if args.quick else 1.0)
    rows += serial.measure(lines=5000 if args.quick else 20_000, runs=3 if args.quick else 7)
    rows += serial.measure_transports(runs=2 if args.quick else 5, lines=5000 if args.quick else 20_000,
                                      seconds=0.3 if args.quick else 1.0)
    rows += osc.measure(character, demo_take_of(DEFAULT_CHARACTER), pairs=2 if args.quick else 5,
                        seconds=0.3 if args.quick else 1.0)
    rows += long_take.measure(minutes=2.0 if args.quick else 10.0, runs=3 if args.quick else 5)
    when = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    machine = f"{platform.node()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    print(f"puppet bench — {when} — {machine}{' — quick' if args.quick else ''}")
    print(table(rows))
    if args.json:
        doc = {"date": when, "machine": machine, "quick": bool(args.quick),
               "rows": [r.as_dict() for r in rows]}
        write_text(args.json, json.dumps(doc, indent=2, ensure_ascii=False) + "\n", "--json")
    return 0
