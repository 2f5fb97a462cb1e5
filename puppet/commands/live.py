"""`puppet live`: the live puppet. An armature (by default the simulated Dynamixel one, so
this one command shows the whole path on any machine), a take or the mouse drives the
character on screen; on a machine without a display it runs headless and writes a PNG."""
from __future__ import annotations

import argparse
import sys
import time

from puppet.commands._args import add_window_options
from puppet.osc.links import add_show_options
from puppet.paths import DEFAULT_CHARACTER

NAME = "live"
HELP = "the live puppet: an armature, a take or the mouse drives the character on screen"

NO_DISPLAY_FRAMES, NO_DISPLAY_PNG = 180, "puppet-live.png"
HEADLESS_FPS = 60.0


def _device(text: str):
    from devices.opener import USAGE
    from puppet.errors import UserError
    from puppet.show.inputs import parse_device

    try:
        return parse_device(text)
    except UserError:
        raise argparse.ArgumentTypeError(f"{USAGE}, not {text!r}") from None


def register(parser) -> None:
    parser.add_argument("--device", type=_device, default=None,
                        metavar="sim|dynamixel[:PORT]|serial[:URL]|replay:TAKE|osc:PORT|mouse",
                        help="what drives the puppet (default: the --armature file's device; "
                             "without one, sim: the simulated Dynamixel armature; sim with --armature "
                             "simulates that file's Dynamixel chain or serial board). dynamixel or "
                             "serial without a port: the armature file's device.port")
    parser.add_argument("--armature", metavar="FILE",
                        help="armature file: its device, channels, joints, calibration (default "
                             "for sim and dynamixel: config/armatures/sim.toml)")
    parser.add_argument("--character", metavar="FILE", default=str(DEFAULT_CHARACTER),
                        help="character file (default: the kid)")
    parser.add_argument("--record", metavar="TAKE",
                        help="record from the start into this take file (R starts and stops "
                             "recording; numbered takes go beside it, or into recordings/)")
    parser.add_argument("--voice", nargs="?", const="", metavar="FILE.wav",
                        help="the voice drives the character's mouth: a WAV file played in, or "
                             "alone the default input device (needs the voice extra, "
                             "sounddevice, and PortAudio)")
    add_window_options(parser)
    add_show_options(parser)

def run(args) -> int:
    from puppet.draw.window import display_available
    from puppet.outputs import check_output, fresh_name
    from rig.character import Character

    headless, frames, shot, fps = args.headless, args.frames, args.screenshot, args.fps
    if shot is not None:
        check_output(shot, args.force, inputs(args), "--screenshot")
    if not headless and not display_available():
        shot = shot or fresh_name(NO_DISPLAY_PNG)
        print(f"puppet live: no display (DISPLAY and WAYLAND_DISPLAY are unset): running headless "
              f"for {NO_DISPLAY_FRAMES / HEADLESS_FPS:g} s and writing {shot}")
        headless, frames = True, frames or NO_DISPLAY_FRAMES
    if headless:
        fps = fps or HEADLESS_FPS
        frames = frames or NO_DISPLAY_FRAMES
    character = Character.load(args.character)
    if args.screenshot is not None:
        check_output(shot, args.force, [character.image_path], "--screenshot")
    return _show(args, character, headless, frames, shot, fps)


def inputs(args) -> list:
    """The files this run reads (an output must not be one of them)."""
    replay = args.device.target if getattr(args.device, "kind", None) == "replay" else None
    return [args.character, args.armature, replay, args.record, getattr(args, "voice", None) or None]


def _show(args, character, headless, frames, shot, fps) -> int:
    from puppet.commands._show import staged
    from puppet.draw.renderer import CharacterRenderer
    from puppet.show.inputs import OpeningInput
    from puppet.show.live import LiveShow

    opening = OpeningInput(args.device, character.spec.source, args.armature)
    with staged(NAME, args, abandon=opening.abandon) as stage:
        screen = stage.open_screen(f"puppet: {character.name}", headless, fps)
        drawer = CharacterRenderer(screen.renderer, screen.window, character, args.mapping)
        stage.drive = drive = opening.result()
        _warn_unmatched(drive, character)
        stage.open_links(character)
        stage.links += _voice(args)
        stage.show = LiveShow(screen, character, drive,
                              stage.options(frames=frames, screenshot=shot, record=args.record),
                              drawer=drawer)
        started, samples0 = time.monotonic(), _samples(drive)
        stage.show.run()
        rate = (_samples(drive) - samples0) / max(time.monotonic() - started, 1e-9)
    print(summary(stage.show, shot, headless, rate))
    return 0


def _warn_unmatched(drive, character) -> None:
    """The device's own warnings, and channels the character has no joint or swap set for."""
    from puppet.take_character import check_joints, stderr_warner

    for warning in drive.warnings:
        print(f"puppet live: {warning}", file=sys.stderr)
    if drive.reader is None:
        return
    # the character's joints no channel drives are the mouse's: not worth a warning
    check_joints(drive.reader.joints, character, stderr_warner(NAME), "the device", idle=None)
    chosen = drive.reader.swap_channels.sets if drive.reader.swap_channels else ()
    lacking = [s for s in chosen if s not in {x.name for x in character.swaps.swaps}]
    if lacking:
        print(f"puppet live: {character.name} has no swap set {', '.join(lacking)}: "
              f"{'that channel does' if len(lacking) == 1 else 'those channels do'} nothing",
              file=sys.stderr)


def _voice(args) -> list:
    """The voice's link when --voice asks for it."""
    if args.voice is None:
        return []
    from devices.voice_input import open_voice
    from puppet.show.voice_link import VoiceLink

    return [VoiceLink(open_voice(args.voice))]


def _samples(drive) -> int:
    stats = drive.stats()
    return 0 if stats is None else stats.samples


def summary(show, shot, headless: bool, samples_per_s: float) -> str:
    """The run's last line: the device first, then what reached the screen."""
    frame = show.frame_ms.get(50)
    lat = show.latency.get(50, 95)
    stats = show.drive.stats()
    parts = [f"{show.frames} frames {'headless' if headless else 'in a window'}",
             f"{show.fps.value:.0f} fps"]
    if frame:
        parts.append(f"frame p50 {frame[0]:.1f} ms")
    if stats is not None:
        parts.append(f"{samples_per_s:,.0f} samples/s" + (f" ({stats.errors} errors)" if stats.errors else ""))
    if lat:
        parts.append(f"latency p50 {lat[0] * 1e3:.1f} ms p95 {lat[1] * 1e3:.1f} ms")
    if shot:
        parts.append(f"wrote {shot}")
    return f"puppet live: {show.drive.name}: " + ", ".join(parts)
