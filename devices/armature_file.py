"""Armature files (config/armatures/NAME.toml): the device, and per channel the joint it
drives and its calibration. Loading checks every key and names the first bad one;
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

from devices.calibration import Calibration, ChannelCalibration, FilterSettings
from devices.errors import DeviceConfigError
from devices.swap_channels import SwapChannel, SwapChannels
from rig import user_file

KINDS = ("dynamixel", "serial")
DEFAULT_BAUD = {"dynamixel": 1_000_000, "serial": 115_200}
DEFAULT_UNITS_PER_TURN = 4096        # Dynamixel X series
FILTER_KEYS = ("mincutoff", "beta", "dcutoff")
# The Baud Rate (8) settings of X-series servos, and what USB serial adapters run at
DYNAMIXEL_BAUDS = (9600, 57_600, 115_200, 1_000_000, 2_000_000, 3_000_000, 4_000_000, 4_500_000)
SERIAL_BAUDS = (300, 4_000_000)
MAX_VALUE = 1e12           # raw values, ranges, angles: far past any encoder's, short of overflow


def _brief(v) -> str:
    """repr(v) cut to a length that suits a one-line message."""
    text = repr(v)
    return text if len(text) <= 60 else f"{text[:50]}… ({len(text)} characters)"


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
    document: dict = field(default_factory=dict, compare=False, repr=False)
    swaps: tuple[SwapChannel, ...] = ()       # channels that choose swap drawings

    @property
    def joints(self) -> tuple[str, ...]:
        return self.calibration.joints

    @property
    def ids(self) -> tuple[int, ...]:
        """The joint channels' Dynamixel ids, calibration order."""
        return tuple(c.id for c in self.calibration.channels)

    @property
    def channel_names(self) -> tuple[str, ...]:
        """Every channel the device reads, file order: a joint's name, or swap:<set>."""
        names = list(self.joints)
        for c in self.swaps:
            names.insert(c.position, f"swap:{c.swap}")
        return tuple(names)

    @property
    def channel_ids(self) -> tuple[int, ...]:
        """Every channel's Dynamixel id, file order (the servos the device reads)."""
        ids = list(self.ids)
        for c in self.swaps:
            ids.insert(c.position, c.id)
        return tuple(ids)

    @property
    def swap_channels(self) -> SwapChannels | None:
        """What the reader needs to split a frame (None without swap channels)."""
        if not self.swaps:
            return None
        return SwapChannels(self.swaps, len(self.joints) + len(self.swaps))


# -- loading ---------------------------------------------------------------------------

class _Where:
    """Builds the one-line messages: 'FILE: channel[2] (elbow_l): rest: expected a number'."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, key: str, what: str, channel: tuple[int, Any] | None = None):
        place = ""
        if channel is not None:
            index, joint = channel
            place = f"channel[{index}]" + (f" ({joint})" if isinstance(joint, str) and joint else "") + ": "
        raise DeviceConfigError(f"{self.path}: {place}{key}: {what}")


def _number(value, where, key, chan=None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not abs(value) <= MAX_VALUE:
        where.fail(key, f"expected a number, got {_brief(value)}"
                   + (f" (at most {MAX_VALUE:g} in size)" if _is_big(value) else ""), chan)
    return value


def _is_big(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and abs(value) > MAX_VALUE


def _pair(value, where, key, chan=None, increasing=False, distinct=True) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        where.fail(key, f"expected two numbers [a, b], got {_brief(value)}", chan)
    a, b = (_number(v, where, key, chan) for v in value)
    if increasing and not a < b:
        where.fail(key, f"expected [low, high] with low < high, got {_brief(value)}", chan)
    if distinct and a == b:
        where.fail(key, f"the two ends must differ, got {_brief(value)}", chan)
    return (a, b)


def _filter(value, where, chan) -> FilterSettings:
    if not isinstance(value, dict):
        where.fail("filter", f"expected a table {{ mincutoff, beta, dcutoff }}, got {_brief(value)}", chan)
    unknown = sorted(set(value) - set(FILTER_KEYS))
    if unknown:
        where.fail("filter", f"unknown key {unknown[0]!r} (known: {', '.join(FILTER_KEYS)})", chan)
    settings = {}
    for key in FILTER_KEYS:
        if key in value:
            v = _number(value[key], where, f"filter.{key}", chan)
            if v < 0 or (key != "beta" and v == 0):
                sign = "≥ 0" if key == "beta" else "> 0"
                where.fail(f"filter.{key}", f"must be {sign}, got {v!r}", chan)
            settings[key] = float(v)
    return FilterSettings(**settings)


def _channel(table, index: int, kind: str, where: _Where) -> ChannelCalibration:
    if not isinstance(table, dict):
        where.fail(f"channel[{index}]", "expected a [[channel]] table")
    joint = table.get("joint")
    chan = (index, joint)
    if not isinstance(joint, str) or not joint.strip() or not joint.isprintable():
        where.fail("joint", f"expected the name of a character joint, got {_brief(joint)}", chan)
    ident = table.get("id")
    if kind == "dynamixel":
        if ident is None:
            where.fail("id", "missing (the Dynamixel id of this joint's servo)", chan)
        if isinstance(ident, bool) or not isinstance(ident, int) or not 0 <= ident <= 252:
            where.fail("id", f"expected a Dynamixel id 0..252, got {_brief(ident)}", chan)
    direction = table.get("direction", 1)
    if isinstance(direction, bool) or direction not in (1, -1):
        where.fail("direction", f"expected 1 or -1, got {_brief(direction)}", chan)
    has_turn = "units_per_turn" in table
    has_range = "raw_range" in table or "angle_range" in table
    upt = raw_range = angle_range = None
    if has_turn and has_range:
        where.fail("units_per_turn", "give either units_per_turn or raw_range + angle_range, not both", chan)
    if has_range:
        for key in ("raw_range", "angle_range"):
            if key not in table:
                where.fail(key, "missing (raw_range and angle_range go together)", chan)
        raw_range = _pair(table["raw_range"], where, "raw_range", chan)
        angle_range = _pair(table["angle_range"], where, "angle_range", chan)
    elif has_turn or kind == "dynamixel":
        upt = _number(table.get("units_per_turn", DEFAULT_UNITS_PER_TURN), where, "units_per_turn", chan)
        if upt <= 0:
            where.fail("units_per_turn", f"must be > 0, got {_brief(upt)}", chan)
    else:
        where.fail("units_per_turn", "missing: give units_per_turn (encoders) or "
                   "raw_range + angle_range (potentiometers)", chan)
    if "rest" in table:
        rest = _number(table["rest"], where, "rest", chan)
    else:   # not calibrated yet: the middle of the range
        rest = upt / 2 if upt is not None else (raw_range[0] + raw_range[1]) / 2
    limits = None
    if "limits" in table:
        limits = _pair(table["limits"], where, "limits", chan, increasing=True)
    filt = _filter(table["filter"], where, chan) if "filter" in table else None
    return ChannelCalibration(joint=joint, rest=rest, direction=direction, units_per_turn=upt,
                              raw_range=raw_range, angle_range=angle_range, limits=limits,
                              filter=filt, id=ident if kind == "dynamixel" else None)


def _swap_channel(table, index: int, kind: str, where: _Where) -> SwapChannel:
    """A [[channel]] with `swap = "SET"`: raw value ranges that choose the set's shapes."""
    name = table.get("swap")
    chan = (index, f"swap {name}" if isinstance(name, str) else None)
    if not isinstance(name, str) or not name.strip() or not name.isprintable():
        where.fail("swap", f"expected the name of a character's swap set, got {_brief(name)}", chan)
    if "joint" in table:
        where.fail("joint", "a channel drives a joint or a swap set, not both", chan)
    extra = sorted(set(table) - {"swap", "shapes", "id"})
    if extra:
        where.fail(extra[0], "not a key of a swap channel (swap, shapes, id)", chan)
    ident = table.get("id")
    if kind == "dynamixel":
        if isinstance(ident, bool) or not isinstance(ident, int) or not 0 <= ident <= 252:
            where.fail("id", f"expected a Dynamixel id 0..252, got {_brief(ident)}", chan)
    shapes = table.get("shapes")
    if not isinstance(shapes, dict) or not shapes:
        where.fail("shapes", "expected a table { shape = [low, high] or value, … } of raw "
                             "values", chan)
    ranges = []
    for shape, r in shapes.items():
        if isinstance(r, list):
            lo, hi = _pair(r, where, f"shapes.{shape}", chan, distinct=False)
            if lo > hi:
                where.fail(f"shapes.{shape}", f"expected [low, high] with low <= high, got "
                                              f"{_brief(r)}", chan)
        else:
            lo = hi = _number(r, where, f"shapes.{shape}", chan)
        ranges.append((shape, float(lo), float(hi)))
    ranges.sort(key=lambda r: r[1])
    for (a, _, a_hi), (b, b_lo, _) in zip(ranges, ranges[1:]):
        if b_lo <= a_hi:
            where.fail(f"shapes.{b}", f"its range overlaps that of {a!r}", chan)
    return SwapChannel(name, tuple(ranges), index, ident if kind == "dynamixel" else None)


def _device(doc, where: _Where) -> DeviceSettings:
    dev = doc.get("device")
    if not isinstance(dev, dict):
        where.fail("device", "missing [device] table (kind, port, baud)")
    kind = dev.get("kind")
    if kind not in KINDS:
        where.fail("device.kind", f"expected one of {', '.join(map(repr, KINDS))}, got {_brief(kind)}")
    port = dev.get("port")
    if port is not None and (not isinstance(port, str) or not port.strip() or not port.isprintable()):
        where.fail("device.port", f"expected a port name or URL, got {_brief(port)}")
    baud = dev.get("baud", DEFAULT_BAUD[kind])
    if isinstance(baud, bool) or not isinstance(baud, int) or baud <= 0:
        where.fail("device.baud", f"expected a positive whole number, got {_brief(baud)}")
    if kind == "dynamixel" and baud not in DYNAMIXEL_BAUDS:
        where.fail("device.baud", f"{baud} is not a rate X-series servos run at (one of "
                                  f"{', '.join(map(str, DYNAMIXEL_BAUDS))})")
    if kind == "serial" and not SERIAL_BAUDS[0] <= baud <= SERIAL_BAUDS[1]:
        where.fail("device.baud", f"{baud} is outside the rates serial adapters run at "
                                  f"({SERIAL_BAUDS[0]} to {SERIAL_BAUDS[1]:,})")
    return DeviceSettings(kind=kind, port=port, baud=baud)


def parse_armature(doc: dict, path: Path) -> Armature:
    where = _Where(path)
    name = doc.get("name", path.stem)
    if not isinstance(name, str) or not name.strip() or not name.isprintable():
        where.fail("name", f"expected a name, got {_brief(name)}")
    device = _device(doc, where)
    tables = doc.get("channel")
    if not isinstance(tables, list) or not tables:
        where.fail("channel", "no [[channel]] tables: the armature needs at least one joint")
    channels, swaps = [], []
    for i, t in enumerate(tables):
        if isinstance(t, dict) and "swap" in t:
            swaps.append(_swap_channel(t, i, device.kind, where))
        else:
            channels.append((i, _channel(t, i, device.kind, where)))
    if not channels:
        where.fail("channel", "no channel drives a joint: the armature needs at least one")
    seen: dict = {}
    keyed = [(i, ch.joint, (("joint", ch.joint), ("id", ch.id))) for i, ch in channels]
    keyed += [(c.position, f"swap {c.swap}", (("swap", c.swap), ("id", c.id))) for c in swaps]
    for i, label, keys in sorted(keyed, key=lambda k: k[0]):
        for key, value in keys:
            if value is None:
                continue
            if (key, value) in seen:
                where.fail(key, f"{_brief(value)} is also used by channel[{seen[key, value]}]", (i, label))
            seen[key, value] = i
    return Armature(name=name, device=device,
                    calibration=Calibration(tuple(ch for _, ch in channels)),
                    path=path, document=doc, swaps=tuple(swaps))


def load_armature(path: str | os.PathLike) -> Armature:
    path = Path(path)
    return parse_armature(user_file.read_toml(path, "armature", DeviceConfigError), path)


# -- saving ----------------------------------------------------------------------------

def _plain(x: float):
    """2048.0 -> 2048, so that files keep whole raw values whole."""
    return int(x) if float(x).is_integer() else float(x)


def _channel_table(ch: ChannelCalibration, old: dict) -> dict:
    t = dict(old)
    t["joint"] = ch.joint
    if ch.id is not None:
        t["id"] = ch.id
    t["rest"] = _plain(ch.rest)
    t["direction"] = ch.direction
    for key in ("units_per_turn", "raw_range", "angle_range", "limits", "filter"):
        if getattr(ch, key) is None:
            t.pop(key, None)
    if ch.units_per_turn is not None:
        t["units_per_turn"] = _plain(ch.units_per_turn)
    else:
        t["raw_range"] = [_plain(v) for v in ch.raw_range]
        t["angle_range"] = [float(v) for v in ch.angle_range]
    if ch.limits is not None:
        t["limits"] = [float(v) for v in ch.limits]
    if ch.filter is not None:
        t["filter"] = {k: getattr(ch.filter, k) for k in FILTER_KEYS}
    return t


def armature_document(armature: Armature, base: dict) -> dict:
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
        tables.append(_channel_table(ch, old[i] if same_place else by_joint.get(ch.joint, {})))
    joint_tables = iter(tables)
    merged = [t if "swap" in t else next(joint_tables, None) for t in every]
    doc["channel"] = [t for t in merged if t is not None] + list(joint_tables)
    return doc


_NUMBER_ARRAY = re.compile(r"= \[\n((?:[ \t]+[-+0-9.eEinfa_]+,\n)+)[ \t]*\]")


def _compact_number_arrays(text: str) -> str:
    """tomli_w puts every array item on a line of its own; `limits = [-60.0, 60.0]` reads
    better. Only arrays of plain numbers are joined (tomli_w writes strings on one line,
    so such lines cannot be inside a string)."""
    def join(m: re.Match) -> str:
        return "= [" + ", ".join(line.strip().rstrip(",") for line in m.group(1).splitlines()) + "]"
    return _NUMBER_ARRAY.sub(join, text)


def save_armature(armature: Armature, path: str | os.PathLike | None = None) -> Path:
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


def _merge(table, new: dict) -> None:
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


def _add(table, key, value) -> None:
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


def _plain_value(item):
    return item.unwrap() if hasattr(item, "unwrap") else item


def _replace(table, key, old, value) -> None:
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


# -- the source ------------------------------------------------------------------------

def make_source(armature: Armature, port: str | None = None):
    """The Source that reads this armature: a DynamixelArmature or a SerialArmature.
    `port` overrides the file's device.port."""
    port = port or armature.device.port
    if not port:
        raise DeviceConfigError(f"{armature.path or armature.name}: device.port: not set "
                                "(set it in the file or give --port)")
    if armature.device.kind == "dynamixel":
        from devices.dynamixel import DynamixelArmature   # the SDK is heavy: only when needed
        return DynamixelArmature(port, armature.channel_ids, armature.device.baud,
                                 channels=armature.channel_names)
    from devices.serial_armature import SerialArmature
    return SerialArmature(port, channels=armature.channel_names, baudrate=armature.device.baud)
