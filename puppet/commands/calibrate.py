"""`puppet calibrate ARMATURE.toml`: record the rest pose and each joint's range of motion
from the armature itself, and write them into the armature file (keeping its other
contents and its comments). Prompts go to stdout and answers come from stdin, so a script
can drive it.

During the sweep each joint's first clear turn is shown as the picture would show it
(counter-clockwise on screen is a positive angle). The performer turns every joint
counter-clockwise first, as they face the armature; a joint that turned clockwise is
mounted the other way round, and calibrate offers to flip its `direction`."""
from __future__ import annotations

import sys

from puppet.errors import UserError

NAME = "calibrate"
HELP = "record an armature's rest pose and joint limits into its armature file"


def register(parser) -> None:
    parser.add_argument("armature", metavar="ARMATURE.toml", help="the armature file to calibrate")
    parser.add_argument("--port", help="serial port or URL (default: device.port in the file)")


def run(args) -> int:
    from devices.armature_file import load_armature, save_armature
    from devices.opener import armature_source
    from puppet.commands._calibrate_steps import calibrate

    armature = load_armature(args.armature)
    source = armature_source(armature, args.port)
    calibrated = calibrate(armature, source, ask=_ask_stdin, say=_say)
    path = save_armature(calibrated)
    _say(f"wrote {path}")
    return 0


def _say(text: str) -> None:
    print(text, flush=True)


def _ask_stdin(prompt: str) -> str:
    _say(prompt)
    line = sys.stdin.readline()
    if not line:
        raise UserError("calibration stopped: no more input (the file is unchanged)")
    return line
