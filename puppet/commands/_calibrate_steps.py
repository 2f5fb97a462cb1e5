"""The steps of `puppet calibrate` (puppet/commands/calibrate.py): the rest pose from a few
readings of the armature held still, then each joint's range and its first turn's way from a
sweep, read through the armature's own reader thread. Apart from the command so that
`puppet --help` does not import numpy."""
from __future__ import annotations

import math
import threading
import time
from dataclasses import replace
from typing import Callable

import numpy as np

from puppet.errors import UserError

SAMPLE_WAIT = 2.0        # s to wait for the armature to answer before giving up
REST_SAMPLES = 8         # samples averaged (median) for the rest pose
REST_WINDOW = 0.5        # s: at most this long spent collecting them
SETTLE = 0.05            # s of readings after Enter that still count (see _wait_after)
MIN_SWEEP_DEG = 5.0      # a joint that moved less keeps its old limits
FIRST_TURN_DEG = 10.0    # a joint's first turn this far from rest tells its direction


class _Tap:
    """Collects raw samples from the reader thread for the steps of the calibration."""

    def __init__(self) -> None:
        self.cond = threading.Condition()
        self.last_t = -math.inf
        self.collect: list | None = None     # rest step: raw samples after Enter
        self.tracker = None                  # sweep step: angles under the new rest
        self.lo = self.hi = None
        self.first = None                    # sweep step: sign of each joint's first turn (0: none yet)
        self.on_first = None                 # called (channel, sign) when one is first seen

    def __call__(self, sample, _angles) -> None:
        with self.cond:
            self.last_t = sample.t
            if self.collect is not None:
                self.collect.append(sample.values)
            if self.tracker is not None:
                a = self.tracker.update(sample.values)
                self.lo, self.hi = np.fmin(self.lo, a), np.fmax(self.hi, a)
                self._first_turns(a)
            self.cond.notify_all()

    def _first_turns(self, a: np.ndarray) -> None:
        new = (self.first == 0) & (np.abs(a) >= np.radians(FIRST_TURN_DEG))
        if new.any():
            self.first = np.where(new, np.sign(a), self.first)
            if self.on_first is not None:
                for i in np.flatnonzero(new):
                    self.on_first(int(i), int(self.first[i]))

    def wait(self, predicate, timeout: float) -> bool:
        with self.cond:
            return self.cond.wait_for(predicate, timeout)


def calibrate(armature, source, ask: Callable[[str], str], say: Callable[[str], None]):
    """The interactive steps; returns the calibrated Armature (not yet saved)."""
    from devices.calibration import Calibration
    from devices.reader import Reader

    tap = _Tap()
    reader = Reader(source, armature.calibration, on_sample=tap,
                    swap_channels=armature.swap_channels)
    reader.start()
    try:
        got = tap.wait(lambda: tap.last_t > -math.inf, SAMPLE_WAIT)
        _say_news(source, say)
        if not got:
            why = getattr(source, "last_error", "") or "is the armature connected and sending?"
            raise UserError(f"no readings from {_port_name(source)} within {SAMPLE_WAIT:g} s: {why}")
        say(f"Calibrating {armature.name}: {len(armature.joints)} joints "
            f"({', '.join(armature.joints)}).")
        ask("Hold the rest pose (the pose of the picture) and press Enter.")
        cal = _record_rest(armature.calibration, tap, say, _port_name(source))
        with tap.cond:   # sweep under the new rest, without limits, from here on
            free = Calibration(tuple(replace(c, limits=None) for c in cal.channels))
            tap.tracker = free.tracker()
            tap.lo = tap.hi = np.zeros(len(cal))
            tap.first = np.zeros(len(cal))
            tap.on_first = lambda i, sign: say(f"  {cal.channels[i].joint}: turned {_way(sign)} on screen")
        ask("Move each joint through its whole range, then press Enter. Turn each one "
            "counter-clockwise first, as you face the armature (the picture's positive way).")
        _wait_after(tap, time.monotonic(), _port_name(source))
        with tap.cond:
            lo, hi, first = np.degrees(tap.lo), np.degrees(tap.hi), tap.first.copy()
            tap.on_first = None
        _say_news(source, say)
        cal = _set_limits(cal, lo, hi, say)
    finally:
        reader.stop()
    cal = _offer_flips(cal, first, ask, say)
    return replace(armature, calibration=cal)


def _way(sign: int) -> str:
    return "counter-clockwise (+)" if sign > 0 else "clockwise (-)"


def _offer_flips(cal, first: np.ndarray, ask, say):
    """Joints that turned clockwise first: flip their direction, if the performer says so."""
    backwards = [i for i, s in enumerate(first) if s < 0]
    if not backwards:
        return cal
    names = ", ".join(cal.channels[i].joint for i in backwards)
    try:
        answer = ask(f"{names} turned clockwise on screen when turned counter-clockwise first: "
                     f"flip {'its' if len(backwards) == 1 else 'their'} direction? [y/N]")
    except UserError:                     # no more input: a script that did not expect this
        answer = ""
    if answer.strip().lower() not in ("y", "yes"):
        say("  directions kept")
        return cal
    for i in backwards:
        ch = cal.channels[i]
        limits = (-ch.limits[1], -ch.limits[0]) if ch.limits else None
        cal = cal.replace_channel(i, direction=-ch.direction, limits=limits)
        say(f"  {ch.joint}: direction = {-ch.direction}"
            + (f", limits = [{limits[0]:g}, {limits[1]:g}] degrees" if limits else ""))
    return cal


def _say_news(source, say) -> None:
    """What the device said (a firmware's "#" lines), each once."""
    take = getattr(source, "take_news", None)
    for line in take() if take is not None else ():
        say(f"  ({line})")


def _port_name(source) -> str:
    return str(getattr(source, "url", None) or getattr(source, "port", None) or "the armature")


def _wait_after(tap: _Tap, t0: float, port: str) -> None:
    """Wait until every reading sent before t0 has been handled. A sample stamped after t0
    is not enough: its chunk may have been read just after t0, and the bytes that came in
    during that read wait for the next chunk. The chunk after it holds them all."""
    # Then a little longer (SETTLE s of readings), which a person cannot tell from at once and
    # which covers a reader thread that was kept off the CPU just then.
    settled = t0 + SETTLE
    for _ in range(2):
        if not tap.wait(lambda: tap.last_t > t0, SAMPLE_WAIT):
            raise UserError(f"the armature on {port} stopped sending (nothing for {SAMPLE_WAIT:g} s)")
        with tap.cond:
            t0 = tap.last_t
    if not tap.wait(lambda: tap.last_t > settled, SAMPLE_WAIT):
        raise UserError(f"the armature on {port} stopped sending (nothing for {SAMPLE_WAIT:g} s)")


def _record_rest(cal, tap: _Tap, say, port: str):
    with tap.cond:
        tap.collect = []
    t0 = time.monotonic()
    _wait_after(tap, t0, port)
    tap.wait(lambda: len(tap.collect) >= REST_SAMPLES, REST_WINDOW)
    with tap.cond:
        samples, tap.collect = tap.collect, None
    for i, ch in enumerate(cal.channels):
        readings = [s[i] for s in samples if s[i] is not None]
        if not readings:
            say(f"  {ch.joint}: no reading (check its wiring); rest kept at {ch.rest:g}")
            continue
        rest = settle(readings, ch.units_per_turn)
        cal = cal.replace_channel(i, rest=rest)
        say(f"  {ch.joint}: rest = {rest:g}")
    return cal


def settle(readings, units_per_turn=None) -> int:
    """The median of a few raw readings of a joint held still; an encoder's readings are
    first taken on the same turn as the last one, so a joint resting on the seam works."""
    r = np.asarray(readings, dtype=np.float64)
    if units_per_turn:
        step = r - r[-1]
        r = r[-1] + step - units_per_turn * np.round(step / units_per_turn)
        return int(np.rint(np.median(r))) % int(units_per_turn)
    return int(np.rint(np.median(r)))


def _set_limits(cal, lo_deg: np.ndarray, hi_deg: np.ndarray, say):
    for i, ch in enumerate(cal.channels):
        lo, hi = float(lo_deg[i]), float(hi_deg[i])
        if hi - lo < MIN_SWEEP_DEG:
            kept = f"[{ch.limits[0]:g}, {ch.limits[1]:g}]" if ch.limits else "none"
            say(f"  {ch.joint}: moved only {hi - lo:.1f}°; limits kept ({kept})")
            continue
        limits = (math.floor(lo * 10) / 10, math.ceil(hi * 10) / 10)
        cal = cal.replace_channel(i, limits=limits)
        say(f"  {ch.joint}: limits = [{limits[0]:g}, {limits[1]:g}] degrees")
    return cal
