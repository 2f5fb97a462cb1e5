"""Argument types and the window options the commands that open a window share. No numpy
or pygame here: `--help` stays instant."""
from __future__ import annotations

import argparse
import math
import re

from puppet.draw import BACKGROUND

MAPPINGS = ("affine", "bilinear", "perspective")      # puppet.draw.triangles.MAPPINGS
MAX_SIDE = 16384                                      # px: SDL's largest texture side


def size_from(low: tuple[int, int] = (64, 64)):
    """A parser of WIDTHxHEIGHT, each side from `low`'s to MAX_SIDE."""
    def parse(text: str) -> tuple[int, int]:
        m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
        if not m or not all(lo <= int(v) <= MAX_SIDE for lo, v in zip(low, m.groups())):
            span = f"{low[0]}" if low[0] == low[1] else f"{low[0]}x{low[1]}"
            raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT like 1280x720 ({span} to "
                                             f"{MAX_SIDE}), not {text!r}")
        return int(m.group(1)), int(m.group(2))
    return parse


size = size_from()


def positive(kind):
    """A parser of positive finite numbers of `kind` (int or float)."""
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            value = None
        if value is None or not 0 < value < float("inf"):
            raise argparse.ArgumentTypeError(f"expected a positive number, not {text!r}")
        return value
    return parse


positive_float = positive(float)


def colour(text: str) -> tuple[int, int, int]:
    """'#3a546e' (the # may be left out) -> (58, 84, 110)."""
    m = re.fullmatch(r"#?([0-9a-fA-F]{6})", text.strip())
    if not m:
        raise argparse.ArgumentTypeError(f"expected #RRGGBB, got {text!r}")
    v = int(m.group(1), 16)
    return (v >> 16 & 255, v >> 8 & 255, v & 255)


def between(low: float, high: float):
    """A parser of numbers from `low` (exclusive when 0) to `high`: an fps of 1e-300 would
    sleep past the end of time, one of 1e300 resample into no memory there is."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (low < value <= high if low == 0 else low <= value <= high):
            raise argparse.ArgumentTypeError(f"expected a number from {low:g} to {high:g}, "
                                             f"not {text[:40]!r}")
        return value
    return parse


window_fps = between(1.0, 1000.0)            # frames a second of a window or a rendered video
export_fps = between(0.0, 100_000.0)         # rows a second of an export (and Take.resample's bound)
speed = between(0.01, 100.0)                 # playback speed


def add_window_options(parser, frames_help: str = "stop after N frames") -> None:
    """--size --fullscreen --borderless --background --mapping --fps --headless --frames
    --screenshot --force."""
    parser.add_argument("--size", type=size, default=(1280, 720), metavar="WxH",
                        help="window size (default 1280x720)")
    parser.add_argument("--fullscreen", action="store_true", help="start fullscreen")
    parser.add_argument("--borderless", action="store_true",
                        help="a window without border or title bar (to capture it in OBS)")
    add_drawing_options(parser, "the colour behind the puppet, e.g. #00FF00 to key it out in OBS "
                                "(default: slate blue)")
    parser.add_argument("--fps", type=window_fps, metavar="N",
                        help="frames per second (default: the display's refresh; 60 headless)")
    parser.add_argument("--headless", action="store_true",
                        help="no window: SDL's software renderer, off screen")
    parser.add_argument("--frames", type=positive(int), metavar="N", help=frames_help)
    parser.add_argument("--screenshot", metavar="PNG", help="write the last frame to PNG")
    parser.add_argument("--force", action="store_true",
                        help="replace the --screenshot file if it exists (never an input)")


def add_drawing_options(parser, background_help: str) -> None:
    """How the puppet is drawn, live or rendered: --background --mapping."""
    parser.add_argument("--background", type=colour, default=BACKGROUND, metavar="#RRGGBB",
                        help=background_help)
    parser.add_argument("--mapping", choices=MAPPINGS, default="bilinear",
                        help="texture mapping of the joints (default bilinear)")


def add_take_character_option(parser) -> None:
    """--character of the commands that draw or export a take (puppet.take_character.character_file)."""
    parser.add_argument("--character", metavar="FILE",
                        help="character file (default: the one the take names, else the kid)")
