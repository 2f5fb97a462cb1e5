"""The take format: a performance recorded as JSON Lines, one object a line, append-only.

    {"format": "puppet-take", "version": 1, "joints": [...], "units": "deg", ...}   header
    {"t": 0.0, "q": [0.0, 12.5, ...], "raw": [2048, ...]}     a sample ("raw" from a device)
    {"event": "marker", "t": 3.2, "label": "..."}            a marker
    {"event": "swap", "t": 1.25, "set": "mouth", "shape": "open"}   a swap set's new drawing
    {"end": true, "frames": 1234}                            on a clean close

A swap line says that from `t` on the set shows that shape (until the set's next swap line;
before its first, the character's default). A recorder writes each set's shape at the
first sample and then on every change; a reader that does not know swaps skips the lines.

This module holds what a take is (Take, Marker, SwapEvent, the format's limits) and the
checks of its header and lines. takes.writer writes one (TakeWriter: append-only, synced);
takes.reader reads one (read_take, TakeFile: a block at a time, the file its own index).
A reader ignores keys it does not know and returns the problems it tolerates in
Take.warnings (one-line strings, not Python warnings): a torn last line, a missing end line
(a recording that was cut short). Anything else that is not a take is a TakeError:
'FILE:LINE: reason'. A sample's t is at most MAX_T (a day)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, NoReturn, Protocol, Sequence, TypeGuard

import numpy as np

from devices.calibration import Calibration
from devices.channel_table import Where, read_channels
from takes.errors import TakeError

FORMAT, VERSION = "puppet-take", 1
SUFFIX = ".take.jsonl"
MAX_RESAMPLED = 10_000_000     # frames a resampled take may have: 2.8 h at 1 kHz
MAX_T = 86_400.0               # s: a sample's time at most (a day; a show is hours)
MAX_JOINTS = 1024              # joints a take may name (an armature has tens)
UNITS = {"deg": 1.0, "rad": 180.0 / math.pi}    # to degrees


@dataclass(frozen=True, slots=True)
class Marker:
    t: float                   # s since the first sample
    label: str


@dataclass(frozen=True, slots=True)
class SwapEvent:
    t: float                   # s since the first sample: from here on
    set: str                   # the swap set
    shape: str                 # shows this drawing


def header_character(header: Mapping[str, Any]) -> str | None:
    """The character a take's header names, None where it names none (or not as a name)."""
    name = header.get("character")
    return name if isinstance(name, str) and name else None


@dataclass(frozen=True, eq=False)
class Take:
    """A take in memory. `q` in degrees, `joints` order; `raw` the device's channel values
    (nan where a channel gave none) or None for a take that did not come from a device."""
    joints: tuple[str, ...]
    t: np.ndarray                          # (N,) s since the first sample, non-decreasing
    q: np.ndarray                          # (N, J) degrees
    raw: np.ndarray | None = None          # (N, J) float64, nan: no value
    markers: tuple[Marker, ...] = ()
    header: Mapping[str, Any] = field(default_factory=dict)
    calibration: Calibration | None = None  # the armature's, when the take came from one
    path: Path | None = None
    complete: bool = True                  # the end line was there
    warnings: tuple[str, ...] = ()
    swaps: tuple[SwapEvent, ...] = ()      # in time order

    @classmethod
    def from_arrays(cls, joints: Sequence[str], t: Any, q: Any, raw: Any = None, *,
                    markers: Iterable[tuple[float, str]] = (),
                    calibration: Calibration | None = None,
                    swaps: Iterable[tuple[float, str, str]] = (), **header: Any) -> Take:
        """A take made in memory (a generated motion, a test); `header` adds header keys."""
        t = np.asarray(t, np.float64).reshape(-1)
        q = np.asarray(q, np.float64).reshape(len(t), len(joints))
        if raw is not None:
            raw = np.asarray(raw, np.float64).reshape(q.shape)
        head = {"format": FORMAT, "version": VERSION, "joints": list(joints), "units": "deg"}
        head.update(header)
        return cls(tuple(joints), t - (t[0] if len(t) else 0.0), q, raw,
                   tuple(Marker(float(mt), str(label)) for mt, label in markers), head, calibration,
                   swaps=tuple(sorted((SwapEvent(float(st), str(a), str(b)) for st, a, b in swaps),
                                      key=lambda e: e.t)))

    @property
    def frames(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    @property
    def character(self) -> str | None:
        return header_character(self.header)

    @property
    def rate_hz(self) -> float:
        """The header's rate, else the one measured from the samples (0 with under 2)."""
        rate = self.header.get("rate_hz")
        if _is_finite(rate) and rate > 0:
            return float(rate)
        dt = self.sample_interval
        return 1.0 / dt if dt > 0 else 0.0

    @property
    def sample_interval(self) -> float:
        """The typical time between samples (median), 0 with under 2 samples."""
        if len(self.t) < 2:
            return 0.0
        return float(np.median(np.diff(self.t)))

    @property
    def loop_period(self) -> float:
        """How long one pass lasts when the take loops: the last sample is held for one
        sample interval, so the first sample comes round again one interval after it."""
        return self.duration + self.sample_interval

    def name(self) -> str:
        if self.path is None:
            return "take"
        n = self.path.name
        return n[:-len(SUFFIX)] if n.endswith(SUFFIX) else self.path.stem

    def columns(self, names: Sequence[str]) -> tuple[np.ndarray, list[str]]:
        """q in degrees with one column per name, in that order (e.g. a character's joints):
        0 (the rest pose) for names the take lacks, which come back as the second value."""
        index = {j: i for i, j in enumerate(self.joints)}
        out = np.zeros((len(self.t), len(names)))
        missing = []
        for k, name in enumerate(names):
            if name in index:
                out[:, k] = self.q[:, index[name]]
            else:
                missing.append(name)
        return out, missing

    def resampled_frames(self, fps: float) -> int:
        """How many frames resample(fps) makes (see resampled_frames)."""
        return resampled_frames(self.duration, fps, self.path)

    def resample(self, fps: float, q: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(times, angles) at `fps` from 0 to the last sample, linearly interpolated
        (`q`: other columns to resample, default the take's own)."""
        q = self.q if q is None else q
        if not len(self.t):
            return np.zeros(0), np.zeros((0, q.shape[1]))
        n = self.resampled_frames(fps)
        times = np.arange(n) / fps
        return times, interpolate(self.t, q, times)


def resampled_frames(duration: float, fps: float, path: object = None) -> int:
    """How many frames a take of `duration` s resampled at `fps` has; a TakeError, before
    anything is allocated, when that is more than MAX_RESAMPLED (no one means 29 TiB of
    frames)."""
    n = math.floor(duration * fps + 1e-9) + 1 if math.isfinite(duration * fps) else math.inf
    if not 0 < fps < math.inf or n > MAX_RESAMPLED:
        where = f"{path}: " if path is not None else ""
        raise TakeError(f"{where}{duration:g} s at {fps:g} frames a second is "
                        f"{n:g} frames; at most {MAX_RESAMPLED:,} (lower the fps)")
    return int(n)


def interpolate(t: np.ndarray, q: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Rows of q (sampled at the non-decreasing t) linearly interpolated at `times`,
    held at the ends."""
    if len(t) == 1:
        return np.repeat(q[:1], len(times), axis=0)
    hi = np.clip(np.searchsorted(t, times, side="right"), 1, len(t) - 1)
    lo = hi - 1
    span = t[hi] - t[lo]
    # samples at the same time: the later one, as between samples (side="right") — at the
    # ends too, where hi is clipped onto them
    w = np.clip(np.divide(times - t[lo], span, out=np.ones_like(times), where=span > 0), 0.0, 1.0)
    out: np.ndarray = q[lo] + (q[hi] - q[lo]) * w[:, None]
    return out


# -- the calibration in a header ---------------------------------------------------------

def _parse_calibration(tables: Any, where: str) -> Calibration:
    """The header's channel tables, checked as an armature file's are (devices.channel_table),
    messages included: a Dynamixel chain's when every channel has a servo id."""
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise TakeError(f"{where}: expected a list of channel tables")
    kind = "dynamixel" if tables and all("id" in t for t in tables) else "serial"
    calibration, _ = read_channels(tables, kind, Where(Path(where), TakeError))
    return calibration


# -- reading ---------------------------------------------------------------------------

def _is_number(v: object) -> TypeGuard[int | float]:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_finite(v: object) -> TypeGuard[int | float]:
    """A number that is a finite float: JSON's 1e400 is inf, and an integer of 400 digits
    is too large for one."""
    return _is_number(v) and (math.isfinite(v) if type(v) is float else abs(v) < _FLOAT_MAX)


def _is_whole(v: object) -> TypeGuard[int | float]:
    return _is_finite(v) and v == int(v)


def _brief(v: object) -> str:
    """repr(v) cut to a length that suits a one-line message."""
    text = repr(v)
    return text if len(text) <= 60 else f"{text[:50]}… ({len(text)} characters)"


_FLOAT_MAX = 2 ** 1023   # well inside float range: anything larger is not a count or a time


class Fails(Protocol):
    """What the line checks report through: fail(lineno, reason) raises the one-line error."""

    def fail(self, lineno: int, reason: str) -> NoReturn: ...


class _Lines:
    """Builds the one-line errors: 'FILE:LINE: reason'."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, lineno: int, reason: str) -> NoReturn:
        raise TakeError(f"{self.path}:{lineno}: {reason}")


def _header(obj: object, where: Fails) -> tuple[dict[str, Any], tuple[str, ...], float]:
    if not isinstance(obj, dict) or obj.get("format") != FORMAT:
        where.fail(1, f"not a puppet take (the first line must be its header, "
                      f'{{"format": "{FORMAT}", ...}})')
    version = obj.get("version")
    if not _is_whole(version):
        where.fail(1, f"version: expected a whole number, got {_brief(version)}")
    if version > VERSION:
        where.fail(1, f"take format version {version}: this puppet reads version {VERSION}; "
                      f"update puppet")
    joints = obj.get("joints")
    if (not isinstance(joints, list) or not joints
            or not all(isinstance(j, str) and j.strip() and j.isprintable() for j in joints)):
        where.fail(1, f"joints: expected a list of joint names, got {_brief(joints)}")
    if len(joints) > MAX_JOINTS:
        where.fail(1, f"joints: {len(joints)} of them; a take holds at most {MAX_JOINTS}")
    if len(set(joints)) != len(joints):
        seen: set[str] = set()
        twice = next(j for j in joints if j in seen or seen.add(j))  # type: ignore[func-returns-value]
        where.fail(1, f"joints: {_brief(twice)} is listed twice")
    units = obj.get("units", "deg")
    if not isinstance(units, str) or units not in UNITS:
        where.fail(1, f"units: expected 'deg' or 'rad', got {_brief(units)}")
    return obj, tuple(joints), UNITS[units]


def _values(v: object, n: int, what: str, lineno: int, where: Fails,
            integers: bool = False) -> list[int | float | None]:
    if not isinstance(v, list) or len(v) != n:
        where.fail(lineno, f"{what}: expected a list of {n} values (one a joint), got "
                           f"{len(v) if isinstance(v, list) else type(v).__name__}")
    kinds = set(map(type, v))             # one pass in C: this runs once a line
    if not kinds <= _NUMBER_TYPES:
        bad = next(x for x in v if type(x) not in _NUMBER_TYPES)
        where.fail(lineno, f"{what}: expected numbers, got {_brief(bad)}")
    if integers and float in kinds:
        bad = next((x for x in v if type(x) is float and not _is_whole(x)), None)
        if bad is not None:
            where.fail(lineno, f"{what}: expected whole numbers, got {_brief(bad)}")
    return v                              # its items' types were checked just above


_NUMBER_TYPES = {int, float, type(None)}      # not bool, whose type is its own


def _swap_event(obj: dict[str, Any], lineno: int, where: Fails) -> SwapEvent:
    st, name, shape = obj.get("t"), obj.get("set"), obj.get("shape")
    if not _is_finite(st):
        where.fail(lineno, f"swap t: expected a time in s, got {_brief(st)}")
    for key, v in (("set", name), ("shape", shape)):
        if not isinstance(v, str) or not v:
            where.fail(lineno, f"swap {key}: expected a name, got {_brief(v)}")
    return SwapEvent(float(st), str(name), str(shape))


def _hold(q: np.ndarray) -> np.ndarray:
    """Fill gaps (null, nan) with the joint's last value, 0 before its first."""
    bad = ~np.isfinite(q)
    if not bad.any():
        return q
    rows = np.where(~bad, np.arange(len(q))[:, None], 0)
    np.maximum.accumulate(rows, axis=0, out=rows)
    held = q[rows, np.arange(q.shape[1])]
    return np.where(np.isfinite(held), held, 0.0)
