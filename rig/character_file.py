"""Reading a character file's data (already parsed from TOML) into a checked spec.

Every complaint is one line naming the file, the part or key, and what is wrong.
Positions are image pixels of the picture; angles in the file are degrees.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn, TypeGuard

from rig.errors import CharacterError
from rig.swaps import SwapSpec, parse_swaps

KINDS = ("radial", "pin")


@dataclass(frozen=True)
class Tweak:
    length: float = 1.0                          # scale of the part's length
    width: float = 1.0                           # scale of the widths the part owns
    offset: tuple[float, float] = (0.0, 0.0)     # image px: detach the part from its parent


@dataclass(frozen=True)
class RootSpec:
    name: str
    top: tuple[float, float]
    bottom: tuple[float, float]
    width: tuple[float, float]
    draw: int
    where: str = "[root]"
    texture: tuple[float, float] = (0.0, 0.0)    # px: where its texels are, from its rest position


@dataclass(frozen=True)
class JointSpec:
    name: str
    at: tuple[float, float]
    kind: str
    length: float
    width: tuple[float, float]
    limits: tuple[float, float]    # radians


@dataclass(frozen=True)
class TipSpec:
    at: tuple[float, float]
    width: float


@dataclass(frozen=True)
class LimbSpec:
    name: str
    parent: str
    draw: int
    start: tuple[float, float] | None
    joints: tuple[JointSpec, ...]
    rods: tuple[str, ...]
    tip: TipSpec
    where: str
    texture: tuple[float, float] = (0.0, 0.0)    # px: where its texels are, from its rest position


@dataclass(frozen=True)
class CharacterSpec:
    source: Path
    name: str
    image: Path
    segments: int
    root: RootSpec
    limbs: tuple[LimbSpec, ...]
    tweaks: dict[str, Tweak] = field(default_factory=dict)
    swaps: tuple[SwapSpec, ...] = ()              # [[swap]]: see rig.swaps
    picture: tuple[float, float] | None = None    # the picture's size within the image (layers)


_CONTROL = re.compile(r"[\x00-\x1f\x7f]")
MAX_INTEGER = 10 ** 6     # draw orders and counts; beyond it, a typo


def _finite(v: object) -> TypeGuard[int | float]:
    """A number that is a finite float: not a bool, not nan or inf, not an integer of
    hundreds of digits (TOML's integers have no size limit in tomllib)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    return math.isfinite(v) if isinstance(v, float) else abs(v) < 2 ** 1023


def _brief(v: object) -> str:
    """repr(v) cut to a length that suits a one-line message."""
    text = repr(v)
    return text if len(text) <= 60 else f"{text[:50]}… ({len(text)} characters)"


class _Fields:
    """Typed access to one TOML table, with the file and the table named in every error."""

    def __init__(self, table: object, path: Path, where: str) -> None:
        self.path, self.where = path, where
        if not isinstance(table, dict):
            self.fail("", "must be a table")
        self.t: dict[str, object] = table

    def fail(self, key: str, what: str) -> NoReturn:
        at = f"{self.where} {key}".strip() if key else self.where
        raise CharacterError(f"{self.path}: {at}: {what}")

    def get(self, key: str, default: object = ...) -> object:
        if key not in self.t:
            if default is ...:
                self.fail(key, "missing")
            return default
        return self.t[key]

    def string(self, key: str, default: object = ...) -> str:
        v = self.get(key, default)
        if not isinstance(v, str) or not v:
            self.fail(key, f"must be a non-empty string, got {_brief(v)}")
        if _CONTROL.search(v):     # a NUL in a name or path ends in a crash far from here
            self.fail(key, f"must not hold control characters, got {_brief(v)}")
        return v

    def number(self, key: str, default: object = ..., positive: bool = False) -> float:
        v = self.get(key, default)
        if not _finite(v):
            self.fail(key, f"must be a number, got {_brief(v)}")
        if positive and v <= 0:
            self.fail(key, f"must be a positive number, got {v!r}")
        return float(v)

    def integer(self, key: str, default: object = ...) -> int:
        v = self.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or abs(v) > MAX_INTEGER:
            self.fail(key, f"must be an integer (at most {MAX_INTEGER:,} in size), got {_brief(v)}")
        return v

    def pair(self, key: str, default: object = ..., positive: bool = False) -> tuple[float, float]:
        v = self.get(key, default)
        if (not (isinstance(v, list) and len(v) == 2 and all(_finite(x) for x in v))
                or (positive and min(v) <= 0)):
            kind = "positive numbers" if positive else "numbers"
            self.fail(key, f"must be a pair of {kind} [a, b], got {_brief(v)}")
        return (float(v[0]), float(v[1]))

    def optional_pair(self, key: str, positive: bool = False) -> tuple[float, float] | None:
        """pair(), or None where the key is absent (or None, in data not read from TOML)."""
        return None if self.t.get(key) is None else self.pair(key, positive=positive)

    def widths(self, key: str) -> tuple[float, float]:
        """One positive number (a rectangle) or [top, bottom]."""
        v = self.get(key)
        if isinstance(v, list):
            return self.pair(key, positive=True)
        w = self.number(key, positive=True)
        return (w, w)


def _joint(table: object, path: Path, where: str) -> JointSpec:
    f = _Fields(table, path, where)
    name = f.string("name")
    f.where = f"{where} joint {name!r}"
    kind = f.string("kind", "radial")
    if kind not in KINDS:
        f.fail("kind", f"must be one of {', '.join(KINDS)}, got {kind!r}")
    lo, hi = f.pair("limits", [-180.0, 180.0])
    if not -360 <= lo < hi <= 360:
        f.fail("limits", f"must be [low, high] in degrees, -360 <= low < high <= 360, got [{lo:g}, {hi:g}]")
    return JointSpec(name, f.pair("at"), kind, f.number("length", positive=True), f.widths("width"),
                     (math.radians(lo), math.radians(hi)))


def _limb(table: object, path: Path, k: int) -> LimbSpec:
    f = _Fields(table, path, f"limb #{k + 1}")
    name = f.string("name")
    f.where = where = f"limb {name!r}"
    tables = f.get("joints")
    if not isinstance(tables, list) or not tables:
        f.fail("joints", "must be a non-empty list of joint tables")
    joints = tuple(_joint(j, path, where) for j in tables)
    rods = f.get("rods", [])
    if not isinstance(rods, list) or not all(isinstance(r, str) and r for r in rods) or len(rods) > len(joints):
        f.fail("rods", f"must be a list of non-empty rod names, at most one a joint ({len(joints)})")
    tip = _Fields(f.get("tip"), path, f"{where} tip")
    return LimbSpec(name, f.string("parent"), f.integer("draw", 0), f.optional_pair("start"), joints,
                    tuple(rods), TipSpec(tip.pair("at"), tip.number("width", positive=True)), where,
                    f.pair("texture", [0.0, 0.0]))


def _tweaks(table: object, path: Path) -> dict[str, Tweak]:
    out = {}
    for name, t in _Fields(table, path, "[tweak]").t.items():
        f = _Fields(t, path, f"[tweak.{name}]")
        out[name] = Tweak(f.number("length", 1.0, positive=True), f.number("width", 1.0, positive=True),
                          f.pair("offset", [0.0, 0.0]))
    return out


def parse_character(data: dict[str, object], path: Path) -> CharacterSpec:
    path = Path(path)
    top = _Fields(data, path, "")
    top.where = "top level"
    segments = top.integer("segments", 8)
    if not 1 <= segments <= 64:
        top.fail("segments", f"must be between 1 and 64, got {segments}")
    r = _Fields(top.get("root"), path, "[root]")
    root = RootSpec(r.string("name"), r.pair("top"), r.pair("bottom"), r.widths("width"), r.integer("draw", 0),
                    texture=r.pair("texture", [0.0, 0.0]))
    limbs = top.get("limb", [])
    if not isinstance(limbs, list):
        top.fail("limb", "must be an array of tables ([[limb]])")
    return CharacterSpec(
        source=path, name=top.string("name"), image=path.parent / top.string("image"),
        segments=segments, root=root, limbs=tuple(_limb(t, path, k) for k, t in enumerate(limbs)),
        tweaks=_tweaks(top.get("tweak", {}), path),
        swaps=parse_swaps(top.get("swap", []), path),
        picture=top.optional_pair("picture", positive=True),
    )


MAX_TWEAK = 10.0       # a tweak scales a part at most this much


def check_extent(spec: CharacterSpec, image_size: tuple[int, int]) -> None:
    """Positions and sizes a character drawn from this picture can have: every point within
    one picture size of its edge, every length and width under twice its larger side, tweaks
    at most MAX_TWEAK times. A point at 1e12, or a width of 1e308, is a typo; drawing it
    would allocate without bound or turn into NaN."""
    w, h = image_size
    side = max(w, h)

    def fail(where: str, what: str) -> NoReturn:
        raise CharacterError(f"{spec.source}: {where}: {what} (the picture is {w}x{h})")

    def point(where: str, key: str, p: tuple[float, float] | None) -> None:
        if p is not None and not (-side <= p[0] <= w + side and -side <= p[1] <= h + side):
            fail(f"{where} {key}", f"[{p[0]:g}, {p[1]:g}] is far outside the picture")

    def size(where: str, key: str, *values: float) -> None:
        if max(values) > 2 * side:
            fail(f"{where} {key}", f"{max(values):g} px is more than twice the picture's size")

    if spec.picture is not None and (spec.picture[0] > w or spec.picture[1] > h):
        fail("top level picture", f"[{spec.picture[0]:g}, {spec.picture[1]:g}] is larger than the image")
    r = spec.root
    point(r.where, "top", r.top)
    point(r.where, "bottom", r.bottom)
    size(r.where, "width", *r.width)
    for limb in spec.limbs:
        point(limb.where, "start", limb.start)
        for j in limb.joints:
            where = f"{limb.where} joint {j.name!r}"
            point(where, "at", j.at)
            size(where, "length", j.length)
            size(where, "width", *j.width)
        point(f"{limb.where} tip", "at", limb.tip.at)
        size(f"{limb.where} tip", "width", limb.tip.width)
    for name, t in spec.tweaks.items():
        if max(t.length, t.width) > MAX_TWEAK:
            fail(f"[tweak.{name}]", f"scales the part more than {MAX_TWEAK:g} times")
        if max(abs(t.offset[0]), abs(t.offset[1])) > side:
            fail(f"[tweak.{name}] offset", "moves the part more than the picture's size")
