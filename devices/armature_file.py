"""Armature files (config/armatures/NAME.toml): the device, and per channel the joint it
drives and its calibration (the [[channel]] tables: devices.channel_table, which a take's
header shares). Loading checks every key and names the first bad one;
saving writes back into the file, keeping whatever else it holds, its comments and layout
among it (tomlkit edits the file's own document; only the values that changed are new).

    name = "my-armature"
    [device]
    kind = "dynamixel"            # or "serial"
    port = "/dev/ttyUSB0"         # serial: a pyserial URL or path
    baud = 1000000
    [[channel]]
    joint = "elbow_l"             # the character joint it drives
    id = 3                        # dynamixel id (serial channels are in frame order)
    rest = 2048                   # raw value at the rest pose
    direction = 1                 # +1 or -1
    units_per_turn = 4096         # rotary encoders; or for potentiometers:
                                  #   raw_range = [0, 1023]  angle_range = [-135.0, 135.0]
    limits = [-150.0, 150.0]      # degrees, optional
    filter = { mincutoff = 1.0, beta = 0.1, dcutoff = 1.0 }   # optional 1€ settings
    [[channel]]
    swap = "mouth"                # instead of joint: chooses a drawing of a swap set
    id = 15                       # (Dynamixel) its servo
    shapes = { closed = [0, 1800], open = [1900, 4095] }    # raw ranges; or one value: a button
(see devices.swap_channels)
"""
from __future__ import annotations

import copy
import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w
import tomlkit
from tomlkit.items import AoT, InlineTable, Table

from devices.calibration import Calibration
from devices.channel_table import Where, brief, channel_table, read_channels
from devices.errors import DeviceConfigError
from devices.swap_channels import SwapChannel, SwapChannels
from rig import user_file

KINDS = ("dynamixel", "serial")
DEFAULT_BAUD = {"dynamixel": 1_000_000, "serial": 115_200}
# The Baud Rate (8) settings of X-series servos, and what USB serial adapters run at
DYNAMIXEL_BAUDS = (9600, 57_600, 115_200, 1_000_000, 2_000_000, 3_000_000, 4_000_000, 4_500_000)
SERIAL_BAUDS = (300, 4_000_000)


@dataclass(frozen=True)
class DeviceSettings:
    kind: str                 # "dynamixel" or "serial"
    port: str | None          # None: must be given on the command line
    baud: int


@dataclass(frozen=True)
class Armature:
    name: str
    device: DeviceSettings
    calibration: Calibration
    path: Path | None = None
    # The file as read, so that saving elsewhere still keeps the keys puppet does not know.
    document: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)
    swaps: tuple[SwapChannel, ...] = ()       # channels that choose swap drawings

    @property
    def joints(self) -> tuple[str, ...]:
        return self.calibration.joints

    @property
    def ids(self) -> tuple[int | None, ...]:
        """The joint channels' Dynamixel ids, calibration order (None: a serial channel)."""
        return tuple(c.id for c in self.calibration.channels)

    @property
    def channel_names(self) -> tuple[str, ...]:
        """Every channel the device reads, file order: a joint's name, or swap:<set>."""
        names = list(self.joints)
        for c in self.swaps:
            names.insert(c.position, f"swap:{c.swap}")
        return tuple(names)

    @property
    def channel_ids(self) -> tuple[int | None, ...]:
        """Every channel's Dynamixel id, file order (the servos the device reads)."""
        ids = list(self.ids)
        for c in self.swaps:
            ids.insert(c.position, c.id)
        return tuple(ids)

    @property
    def servo_ids(self) -> tuple[int, ...]:
        """Every channel's servo id, file order: a Dynamixel armature's file gives them all."""
        ids = tuple(i for i in self.channel_ids if i is not None)
        if len(ids) != len(self.channel_ids):
            raise DeviceConfigError(f"{self.path or self.name}: a channel without a servo id "
                                    f"cannot be read from a Dynamixel chain")
        return ids

    def port_or(self, port: str | None) -> str:
        """`port`, else the file's device.port; DeviceConfigError when neither names one."""
        port = port or self.device.port
        if not port:
            raise DeviceConfigError(f"{self.path or self.name}: device.port: not set "
                                    "(set it in the file or give --port)")
        return port

    @property
    def swap_channels(self) -> SwapChannels | None:
        """What the reader needs to split a frame (None without swap channels)."""
        if not self.swaps:
            return None
        return SwapChannels(self.swaps, len(self.joints) + len(self.swaps))


# -- loading ---------------------------------------------------------------------------

def _device(doc: dict[str, Any], where: Where) -> DeviceSettings:
    dev = doc.get("device")
    if not isinstance(dev, dict):
        where.fail("device", "missing [device] table (kind, port, baud)")
    kind = dev.get("kind")
    if kind not in KINDS:
        where.fail("device.kind", f"expected one of {', '.join(map(repr, KINDS))}, got {brief(kind)}")
    port = dev.get("port")
    if port is not None and (not isinstance(port, str) or not port.strip() or not port.isprintable()):
        where.fail("device.port", f"expected a port name or URL, got {brief(port)}")
    baud = dev.get("baud", DEFAULT_BAUD[kind])
    if isinstance(baud, bool) or not isinstance(baud, int) or baud <= 0:
        where.fail("device.baud", f"expected a positive whole number, got {brief(baud)}")
    if kind == "dynamixel" and baud not in DYNAMIXEL_BAUDS:
        where.fail("device.baud", f"{baud} is not a rate X-series servos run at (one of "
                                  f"{', '.join(map(str, DYNAMIXEL_BAUDS))})")
    if kind == "serial" and not SERIAL_BAUDS[0] <= baud <= SERIAL_BAUDS[1]:
        where.fail("device.baud", f"{baud} is outside the rates serial adapters run at "
                                  f"({SERIAL_BAUDS[0]} to {SERIAL_BAUDS[1]:,})")
    return DeviceSettings(kind=kind, port=port, baud=baud)


def parse_armature(doc: dict[str, Any], path: Path) -> Armature:
    where = Where(path, DeviceConfigError)
    name = doc.get("name", path.stem)
    if not isinstance(name, str) or not name.strip() or not name.isprintable():
        where.fail("name", f"expected a name, got {brief(name)}")
    device = _device(doc, where)
    calibration, swaps = read_channels(doc.get("channel"), device.kind, where)
    return Armature(name=name, device=device, calibration=calibration, path=path, document=doc,
                    swaps=swaps)


def load_armature(path: str | os.PathLike[str]) -> Armature:
    path = Path(path)
    return parse_armature(user_file.read_toml(path, "armature", DeviceConfigError), path)


# -- saving ----------------------------------------------------------------------------

def armature_document(armature: Armature, base: dict[str, Any]) -> dict[str, Any]:
    """`base` (a file's contents) with the armature's settings written into it."""
    doc = copy.deepcopy(base)
    doc["name"] = armature.name
    dev = dict(doc.get("device") or {})
    dev["kind"] = armature.device.kind
    if armature.device.port is not None:
        dev["port"] = armature.device.port
    dev["baud"] = armature.device.baud
    doc["device"] = dev
    every = [t for t in doc.get("channel", []) if isinstance(t, dict)]
    old = [t for t in every if "swap" not in t]        # swap channels are kept as they are
    by_joint = {t.get("joint"): t for t in old}
    tables = []
    for i, ch in enumerate(armature.calibration.channels):
        same_place = i < len(old) and old[i].get("joint") == ch.joint
        tables.append(channel_table(ch, old[i] if same_place else by_joint.get(ch.joint, {})))
    joint_tables = iter(tables)
    merged = [t if "swap" in t else next(joint_tables, None) for t in every]
    doc["channel"] = [t for t in merged if t is not None] + list(joint_tables)
    return doc


_NUMBER_ARRAY = re.compile(r"= \[\n((?:[ \t]+[-+0-9.eEinfa_]+,\n)+)[ \t]*\]")


def _compact_number_arrays(text: str) -> str:
    """tomli_w puts every array item on a line of its own; `limits = [-60.0, 60.0]` reads
    better. Only arrays of plain numbers are joined (tomli_w writes strings on one line,
    so such lines cannot be inside a string)."""
    def join(m: re.Match[str]) -> str:
        return "= [" + ", ".join(line.strip().rstrip(",") for line in m.group(1).splitlines()) + "]"
    return _NUMBER_ARRAY.sub(join, text)


def save_armature(armature: Armature, path: str | os.PathLike[str] | None = None) -> Path:
    """Write the armature to `path` (default: the file it came from), keeping the other
    keys, the comments and the layout of the file already there. Written to a temporary
    file, then renamed: a crash never leaves half a file."""
    path = Path(path) if path is not None else armature.path
    if path is None:
        raise DeviceConfigError(f"armature {armature.name!r}: no file to save it to")
    text = None
    if path.exists():
        try:
            text = _edited(path.read_text("utf-8"), armature)
        except (OSError, UnicodeDecodeError):
            text = None       # unreadable: the armature's own copy of its file is the best base
    if text is None:
        text = _compact_number_arrays(tomli_w.dumps(armature_document(armature, armature.document)))
    mode = path.stat().st_mode & 0o777 if path.exists() else 0o644
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        os.chmod(tmp, mode)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise
    return path


def _edited(text: str, armature: Armature) -> str | None:
    """The file's text with the armature's settings written into it, comments kept; None
    when it is not TOML tomlkit can read."""
    try:
        doc = tomlkit.parse(text)
    except Exception:             # tomlkit's parse errors share no base class worth naming
        return None
    _merge(doc, armature_document(armature, doc.unwrap()))
    return tomlkit.dumps(doc)


def _merge(table: Any, new: dict[str, Any]) -> None:
    """Make the tomlkit `table` hold `new`, touching only what differs."""
    for key in [k for k in table if k not in new]:
        del table[key]
    for key, value in new.items():
        old = table.get(key)
        if old is None:
            _add(table, key, value)
        elif isinstance(old, AoT) and isinstance(value, list) and len(old) == len(value):
            for sub, v in zip(old, value):
                _merge(sub, v)
        elif isinstance(old, Table) and isinstance(value, dict):
            _merge(old, value)
        elif _plain_value(old) != value:
            _replace(table, key, old, value)


def _add(table: Any, key: str, value: Any) -> None:
    """A new key after the table's last key, not after the comments that lead into the
    next table (tomlkit keeps those in this one's body)."""
    body = getattr(getattr(table, "value", table), "body", None)
    insert_at = getattr(getattr(table, "value", table), "_insert_at", None)
    if body is not None and insert_at is not None and not isinstance(value, (dict, list)):
        last = max((i for i, (k, _) in enumerate(body) if k is not None), default=None)
        if last is not None and last + 1 < len(body):
            try:
                insert_at(last + 1, key, tomlkit.item(value))
                return
            except Exception:     # a tomlkit without this private helper: append instead
                pass
    table[key] = value


def _plain_value(item: Any) -> Any:
    return item.unwrap() if hasattr(item, "unwrap") else item


def _replace(table: Any, key: str, old: Any, value: Any) -> None:
    """A new value in the old one's place, with the comment that followed it on its line."""
    if isinstance(old, InlineTable) and isinstance(value, dict):
        new = tomlkit.inline_table()
        new.update(value)
    else:
        new = tomlkit.item(value)
    trivia = getattr(old, "trivia", None)
    if trivia is not None and trivia.comment:
        new.trivia.comment, new.trivia.comment_ws = trivia.comment, trivia.comment_ws
    table[key] = new

