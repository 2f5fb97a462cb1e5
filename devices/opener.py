"""One way to open a source: a URL-like spec names the kind of device and what it reads, and
the kind picks the Source class that opens it, as pyserial's serial_for_url picks a handler
by a URL's scheme.

    dynamixel:PORT     a Dynamixel armature (devices.dynamixel); `dynamixel`: the file's port
    serial:URL         a microcontroller armature (devices.serial_armature); `serial`: the same
    replay:TAKE        a recorded take, looping (devices.replay_source)
    osc:[HOST:]PORT    joints sent by OSC (devices.osc_source)
    sim, mouse         the application's own (a simulated armature in a process of its own,
                       the mouse): parsed here, opened by puppet

    spec = parse_spec("dynamixel:/dev/ttyUSB0")
    source = open_source(spec, Setup(armature=load_armature("mine.toml")))

Each Source class declares its `kind` and builds itself from a spec's target and the Setup
(from_spec); a class is imported only when its kind is opened (the Dynamixel SDK is heavy,
and `puppet --help` is instant)."""
from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Mapping, Sequence

from devices.source import Source

if TYPE_CHECKING:
    from devices.armature_file import Armature

USAGE = "expected sim, mouse, dynamixel[:PORT], serial[:URL], replay:TAKE or osc:PORT"

# kind -> the module whose Source class of that kind opens it
SOURCE_MODULES = {
    "dynamixel": "devices.dynamixel",
    "serial": "devices.serial_armature",
    "replay": "devices.replay_source",
    "osc": "devices.osc_source",
}
APP_KINDS = ("sim", "mouse")          # no target; puppet opens them
OPTIONAL_TARGET = ("dynamixel", "serial")   # alone: the armature file's device.port


@dataclass(frozen=True)
class DeviceSpec:
    kind: str
    target: str | None = None     # the port, URL, take or endpoint; None: the armature file's port

    def __str__(self) -> str:
        return self.kind + (f":{self.target}" if self.target else "")


@dataclass(frozen=True)
class Setup:
    """What a source is opened with besides its spec's target."""
    armature: Armature | None = None                       # dynamixel, serial: ids, channels, baud
    joints: tuple[str, ...] = ()                           # osc: the character's joints
    swap_sets: Mapping[str, Sequence[str]] = field(default_factory=dict)   # osc: its swap sets
    loop: bool = True                                      # replay

    def need_armature(self, kind: str) -> Armature:
        if self.armature is None:
            raise ValueError(f"a {kind} source is opened with its armature (Setup(armature=…))")
        return self.armature


def parse_spec(text: str) -> DeviceSpec:
    """`kind[:target]` -> DeviceSpec; ValueError (the message: what is wrong) for anything else."""
    kind, sep, target = text.partition(":")
    if kind in APP_KINDS and not target:
        return DeviceSpec(kind)
    if kind in OPTIONAL_TARGET and (target or not sep):
        return DeviceSpec(kind, target or None)
    if kind in SOURCE_MODULES and kind not in OPTIONAL_TARGET and target:
        if kind == "osc":
            from devices.osc_net import parse_endpoint
            parse_endpoint(target)             # ValueError: says what is wrong with it
        return DeviceSpec(kind, target)
    raise ValueError(USAGE)


def source_class(kind: str) -> type[Source]:
    """The Source class that opens `kind` (KeyError for a kind no Source opens)."""
    module = importlib.import_module(SOURCE_MODULES[kind])
    found: type[Source] = next(c for c in vars(module).values()
                               if isinstance(c, type) and issubclass(c, Source)
                               and c.__module__ == module.__name__ and c.kind == kind)
    return found


def open_source(spec: DeviceSpec, setup: Setup = Setup()) -> Source:
    """The Source for the spec, not opened yet (its open() is the reader's)."""
    return source_class(spec.kind).from_spec(spec.target, setup)


def armature_source(armature: Armature, port: str | None = None) -> Source:
    """The Source that reads this armature: its device's kind, on `port` (default: the file's
    device.port)."""
    return open_source(DeviceSpec(armature.device.kind, port), Setup(armature=armature))
