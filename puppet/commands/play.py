"""`puppet play TAKE`: the live window driven by a take, at the take's own pace (through the
same reader thread as a device: devices.replay_source.ReplaySource). Space pauses the take,
Left/Right seek 5 s, Home goes back to the start, Page Down/Up go to the next/previous
marker, [ and ] halve and double the speed; R records what is shown into a new take, as in
`puppet live`. --at starts at a time or a marker. Without --loop the puppet holds the last
pose at the end. Headless (or without a display) it plays the take once (or --frames N
frames) and writes the last frame to --screenshot. A long take file is read as it plays
(takes.feed.open_take): a line in it that is not a take's stops the take there, and
the command ends with that line and status 2."""
from __future__ import annotations

import sys
import time

NAME = "play"
HELP = "play a take in the live window (pause, seek, speed), or headless to a screenshot"

HEADLESS_FPS = 60.0
FIRST_SAMPLE_WAIT = 1.0        # s: the first pose is shown, not the rest pose before it


def register(parser) -> None:
    from puppet.commands._args import add_take_character_option, add_window_options, speed
    from puppet.osc.links import add_show_options

    parser.add_argument("take", metavar="TAKE", help="the take file (.take.jsonl)")
    parser.add_argument("--speed", type=speed, default=1.0, metavar="S",
                        help="playback speed (default 1: the take's own pace)")
    parser.add_argument("--loop", action="store_true",
                        help="play it over and over (a take whose header says loop always does)")
    add_take_character_option(parser)
    parser.add_argument("--at", metavar="WHERE",
                        help="start there: a time in seconds, or a marker's label")
    add_window_options(parser, "stop after N frames (headless default: the take once)")
    add_show_options(parser)


def run(args) -> int:

    from devices.replay_source import ReplaySource
    from puppet.draw.window import display_available
    from puppet.outputs import check_output
    from puppet.take_character import character_file, check_joints, load_take, stderr_warner
    from rig.character import Character

    warn = stderr_warner(NAME)
    if args.screenshot:
        check_output(args.screenshot, args.force, [args.take, args.character], "--screenshot")
    take = load_take(args.take, warn, lazy=True)     # an hour's take starts at once
    loop = args.loop or take.header.get("loop") is True
    character = Character.load(character_file(take, args.character, warn))
    if args.screenshot:
        check_output(args.screenshot, args.force, [character.spec.source, character.image_path],
                     "--screenshot")
    check_joints(take.joints, character, warn)
    headless = args.headless
    if not headless and not display_available():
        print(f"puppet {NAME}: no display (DISPLAY and WAYLAND_DISPLAY are unset): "
              f"playing headless", file=sys.stderr)
        headless = True
    fps = args.fps or (HEADLESS_FPS if headless else None)
    replay = ReplaySource(take, speed=args.speed, loop=loop)
    if args.at is not None:
        replay.seek(start_at(take, args.at))
    return _show(args, character, replay, headless, fps, args.frames)


def _show(args, character, replay, headless, fps, frames) -> int:
    from devices.reader import Reader
    from puppet.commands._show import staged
    from puppet.show.play import PlayInput, PlayShow

    with staged(NAME, args) as stage:
        stage.drive = drive = PlayInput(Reader(replay, replay.calibration).start(), replay)
        stage.open_links(character)
        screen = stage.open_screen(f"puppet play: {replay.take.name()}", headless, fps)
        # headless without --frames: the take once (one pass of a loop), its last pose shown
        stage.show = PlayShow(screen, character, drive,
                              stage.options(frames=frames, screenshot=args.screenshot),
                              stop_at_end=headless and frames is None)
        _wait_first_sample(drive)     # the reader reads it while the window and texture are made
        stage.show.run()
    show = stage.show
    if headless:
        done = f"{show.frames} frames headless, {replay.counters.samples} samples of the take"
        print(f"puppet {NAME}: {done}" + (f", wrote {args.screenshot}" if args.screenshot else ""))
    if replay.error is not None:      # a line met while playing that is not a take's
        print(f"puppet {NAME}: {replay.error}", file=sys.stderr)
        return 2
    return 0


def start_at(take, where: str) -> float:
    """--at: seconds into the take, or the time of the first marker of that label."""
    import math

    from puppet.errors import UserError
    from takes.reader import TakeFile

    try:
        t = float(where)
    except ValueError:
        markers = take.markers() if isinstance(take, TakeFile) else take.markers
        found = next((m for m in markers if m.label == where), None)
        if found is None:
            labels = ", ".join(dict.fromkeys(m.label for m in markers))
            have = f"its markers: {labels[:200]}" if labels else "it has no markers"
            raise UserError(f"--at {where!r}: no such marker in {take.path}; {have}") from None
        return found.t
    if not math.isfinite(t) or t < 0:
        raise UserError(f"--at {where}: expected a time in seconds (0 or more) or a marker's label")
    return t


def _wait_first_sample(drive) -> None:
    end = time.monotonic() + FIRST_SAMPLE_WAIT
    while drive.bus.latest()[2] == 0 and time.monotonic() < end:
        time.sleep(0.002)
