"""The [[channel]] tables of an armature file and of a take's header — per channel the joint
it drives (or the swap set it chooses) and its calibration — read and written in one place.
Reading checks every key and names the first bad one in one line, 'FILE: channel[2]
(elbow_l): rest: expected a number', raised as the caller's error class (an armature file's,
a take's)."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, NoReturn

from devices.calibration import Calibration, ChannelCalibration, FilterSettings
from devices.swap_channels import SwapChannel

DEFAULT_UNITS_PER_TURN = 4096        # Dynamixel X series
FILTER_KEYS = ("mincutoff", "beta", "dcutoff")
MAX_VALUE = 1e12           # raw values, ranges, angles: far past any encoder's, short of overflow


def brief(v: object) -> str:
    """repr(v) cut to a length that suits a one-line message."""
    text = repr(v)
    return text if len(text) <= 60 else f"{text[:50]}… ({len(text)} characters)"


class Where:
    """Builds the one-line messages: 'FILE: channel[2] (elbow_l): rest: expected a number'."""

    def __init__(self, path: Path, error: type[Exception]) -> None:
        self.path, self.error = path, error

    def fail(self, key: str, what: str, channel: tuple[int, Any] | None = None) -> NoReturn:
        place = ""
        if channel is not None:
            index, joint = channel
            place = f"channel[{index}]" + (f" ({joint})" if isinstance(joint, str) and joint else "") + ": "
        raise self.error(f"{self.path}: {place}{key}: {what}")


Chan = tuple[int, Any] | None      # the channel a message names: its index, its joint or set


def _number(value: object, where: Where, key: str, chan: Chan = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not abs(value) <= MAX_VALUE:
        where.fail(key, f"expected a number, got {brief(value)}"
                   + (f" (at most {MAX_VALUE:g} in size)" if _is_big(value) else ""), chan)
    return value                  # checked just above: an int or a float


def _is_big(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and abs(value) > MAX_VALUE


def _pair(value: object, where: Where, key: str, chan: Chan = None, increasing: bool = False,
          distinct: bool = True) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        where.fail(key, f"expected two numbers [a, b], got {brief(value)}", chan)
    a, b = (_number(v, where, key, chan) for v in value)
    if increasing and not a < b:
        where.fail(key, f"expected [low, high] with low < high, got {brief(value)}", chan)
    if distinct and a == b:
        where.fail(key, f"the two ends must differ, got {brief(value)}", chan)
    return (a, b)


def _filter(value: object, where: Where, chan: Chan) -> FilterSettings:
    if not isinstance(value, dict):
        where.fail("filter", f"expected a table {{ mincutoff, beta, dcutoff }}, got {brief(value)}", chan)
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


def _channel(table: object, index: int, kind: str, where: Where) -> ChannelCalibration:
    if not isinstance(table, dict):
        where.fail(f"channel[{index}]", "expected a [[channel]] table")
    joint = table.get("joint")
    chan = (index, joint)
    if not isinstance(joint, str) or not joint.strip() or not joint.isprintable():
        where.fail("joint", f"expected the name of a character joint, got {brief(joint)}", chan)
    ident = table.get("id")
    if kind == "dynamixel":
        if ident is None:
            where.fail("id", "missing (the Dynamixel id of this joint's servo)", chan)
        if isinstance(ident, bool) or not isinstance(ident, int) or not 0 <= ident <= 252:
            where.fail("id", f"expected a Dynamixel id 0..252, got {brief(ident)}", chan)
    direction = table.get("direction", 1)
    if isinstance(direction, bool) or direction not in (1, -1):
        where.fail("direction", f"expected 1 or -1, got {brief(direction)}", chan)
    has_turn = "units_per_turn" in table
    has_range = "raw_range" in table or "angle_range" in table
    upt: float | None = None
    raw_range: tuple[float, float] | None = None
    angle_range: tuple[float, float] | None = None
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
            where.fail("units_per_turn", f"must be > 0, got {brief(upt)}", chan)
    else:
        where.fail("units_per_turn", "missing: give units_per_turn (encoders) or "
                   "raw_range + angle_range (potentiometers)", chan)
    if "rest" in table:
        rest = _number(table["rest"], where, "rest", chan)
    elif upt is not None:   # not calibrated yet: the middle of the range
        rest = upt / 2
    else:
        assert raw_range is not None, "a channel has units_per_turn or its ranges"
        rest = (raw_range[0] + raw_range[1]) / 2
    limits = None
    if "limits" in table:
        limits = _pair(table["limits"], where, "limits", chan, increasing=True)
    filt = _filter(table["filter"], where, chan) if "filter" in table else None
    return ChannelCalibration(joint=joint, rest=rest, direction=direction, units_per_turn=upt,
                              raw_range=raw_range, angle_range=angle_range, limits=limits,
                              filter=filt, id=ident if kind == "dynamixel" else None)


def _swap_channel(table: dict[str, Any], index: int, kind: str, where: Where) -> SwapChannel:
    """A [[channel]] with `swap = "SET"`: raw value ranges that choose the set's shapes."""
    name = table.get("swap")
    chan = (index, f"swap {name}" if isinstance(name, str) else None)
    if not isinstance(name, str) or not name.strip() or not name.isprintable():
        where.fail("swap", f"expected the name of a character's swap set, got {brief(name)}", chan)
    if "joint" in table:
        where.fail("joint", "a channel drives a joint or a swap set, not both", chan)
    extra = sorted(set(table) - {"swap", "shapes", "id"})
    if extra:
        where.fail(extra[0], "not a key of a swap channel (swap, shapes, id)", chan)
    ident = table.get("id")
    if kind == "dynamixel":
        if isinstance(ident, bool) or not isinstance(ident, int) or not 0 <= ident <= 252:
            where.fail("id", f"expected a Dynamixel id 0..252, got {brief(ident)}", chan)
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
                                              f"{brief(r)}", chan)
        else:
            lo = hi = _number(r, where, f"shapes.{shape}", chan)
        ranges.append((shape, float(lo), float(hi)))
    ranges.sort(key=lambda r: r[1])
    for (a, _, a_hi), (b, b_lo, _) in zip(ranges, ranges[1:]):
        if b_lo <= a_hi:
            where.fail(f"shapes.{b}", f"its range overlaps that of {a!r}", chan)
    return SwapChannel(name, tuple(ranges), index, ident if kind == "dynamixel" else None)


def read_channels(tables: Any, kind: str, where: Where
                  ) -> tuple[Calibration, tuple[SwapChannel, ...]]:
    """The joint channels' calibration and the swap channels of a list of tables, for a
    device of `kind` ("dynamixel": every channel has its servo's id)."""
    if not isinstance(tables, list) or not tables:
        where.fail("channel", "no [[channel]] tables: the armature needs at least one joint")
    channels, swaps = [], []
    for i, t in enumerate(tables):
        if isinstance(t, dict) and "swap" in t:
            swaps.append(_swap_channel(t, i, kind, where))
        else:
            channels.append((i, _channel(t, i, kind, where)))
    if not channels:
        where.fail("channel", "no channel drives a joint: the armature needs at least one")
    _distinct(channels, swaps, where)
    return Calibration(tuple(ch for _, ch in channels)), tuple(swaps)


def _distinct(channels: list[tuple[int, ChannelCalibration]], swaps: list[SwapChannel],
              where: Where) -> None:
    """No joint, swap set or servo id used by two channels."""
    seen: dict[tuple[str, Any], int] = {}
    keyed = [(i, ch.joint, (("joint", ch.joint), ("id", ch.id))) for i, ch in channels]
    keyed += [(c.position, f"swap {c.swap}", (("swap", c.swap), ("id", c.id))) for c in swaps]
    for i, label, keys in sorted(keyed, key=lambda k: k[0]):
        for key, value in keys:
            if value is None:
                continue
            if (key, value) in seen:
                where.fail(key, f"{brief(value)} is also used by channel[{seen[key, value]}]", (i, label))
            seen[key, value] = i


# -- writing ---------------------------------------------------------------------------

def _plain(x: float) -> int | float:
    """2048.0 -> 2048, so that files keep whole raw values whole."""
    return int(x) if float(x).is_integer() else float(x)


def channel_table(ch: ChannelCalibration, old: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """One [[channel]] table of a joint channel (JSON and TOML alike): `old`, a table the file
    had, with the channel's settings written into it (its other keys kept)."""
    t = dict(old or {})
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
    elif ch.raw_range is not None and ch.angle_range is not None:
        t["raw_range"] = [_plain(v) for v in ch.raw_range]
        t["angle_range"] = [float(v) for v in ch.angle_range]
    if ch.limits is not None:
        t["limits"] = [float(v) for v in ch.limits]
    if ch.filter is not None:
        t["filter"] = {k: getattr(ch.filter, k) for k in FILTER_KEYS}
    return t


def channel_tables(calibration: Calibration) -> list[dict[str, Any]]:
    """The calibration as [[channel]] tables (a take's header keeps them as JSON)."""
    return [channel_table(ch) for ch in calibration.channels]
