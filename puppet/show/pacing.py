"""When a frame of the live loop starts: as late as it can and still be shown at the next refresh.

What a performer feels is the time from a sample's arrival to the frame that shows it being
presented. A loop that takes the pose as soon as the last present() has returned takes it a
whole refresh before its frame is shown, and the sample waits the frame's idle time too.
FramePacer starts the frame — the pose taken, drawn, presented — one render time before the
next refresh, and sleeps until then (other threads, the device's reader among them, run
while it sleeps as they ran while present() waited):

- the next refresh is predicted from when present() returned: a vsync'd present returns at
  the display's refresh, never before it, and later only by the time the loop took to wake,
  so the earliest return times mark the refreshes (their period is measured too: a display
  — is seldom exactly at its nominal rate). Without vsync (headless, `--fps`, a display
  with none SDL can set: puppet.draw.window) the refreshes are the loop's own deadlines,
  one period apart.
- the render time is a running high percentile (RENDER_PERCENTILE) of the frame's own work,
  from its start to its drawing done (Screen.finish: the pixels rasterised, which SDL's
  software renderer and Mesa's software OpenGL would otherwise do inside present(), where
  it looked like waiting for the display); how late present() returns after the refresh is
  the display's and is not counted. A frame that misses its refresh (shown a period late)
  widens the margin above it, and the margin shrinks back slowly while frames are on time.
- a sleep ends late by the thread's wake-up; the pacer ends its sleeps that much sooner.
- without vsync a frame is shown when it is drawn, so it may start a little before its
  deadline, the moment a sample arrives (PoseBus.wait_newer): it shows that sample as soon
  as it can be drawn, rather than the one before it a sample interval later.
"""
from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from collections import deque

import numpy as np

from puppet.show.meters import Percentiles

RENDER_PERCENTILE = 95
MARGIN = 0.0005             # s above the render time at first and at least
MARGIN_MAX = 0.008          # s: a machine this late is behind anyway
MISS_STEP = 0.001           # s the margin widens on each frame that misses its refresh
HIT_STEP = 0.00002          # s it narrows on each frame on time
PERIOD_FRAMES = 120         # presents whose intervals measure the display's period
ANCHOR_FOLLOW = 0.1         # how far a present later than predicted moves the prediction
SAMPLE_WAIT = 0.003         # s without vsync a frame may start early, when a sample arrives
FRAME_NICE = -10            # the frame thread's niceness while the show runs, where allowed


@contextlib.contextmanager
def frame_priority(nice: int = FRAME_NICE):
    """The calling thread — the one that draws the frames — given a larger share of a busy
    machine's CPU while the block runs (Linux, where the system allows it: root or a nice
    limit in /etc/security/limits.conf), and put back after. The device's reader and the
    simulated armature run on real-time priority (devices.realtime), so on a loaded machine
    they take their time first and the frames shared what was left with every other
    process: about half the frames of the mouse alone. Niceness is fairer than a real-time
    frame thread: a frame that cannot keep up still leaves the rest of the machine its share.
    Yields whether it was granted."""
    old, tid = None, threading.get_native_id()
    if sys.platform.startswith("linux"):        # elsewhere a thread's niceness is not its own
        try:
            old = os.getpriority(os.PRIO_PROCESS, tid)
            if old > nice:
                os.setpriority(os.PRIO_PROCESS, tid, nice)
            else:
                old = None
        except OSError:
            old = None
    try:
        yield old is not None
    finally:
        if old is not None:
            with contextlib.suppress(OSError):
                os.setpriority(os.PRIO_PROCESS, tid, old)


class FramePacer:
    """FramePacer(period, vsync) — wait() before a frame; done(t_start, t_call, t_presented)
    after its present() (time.monotonic() at the frame's start, when its drawing was done
    and present() called, and when present() returned)."""

    def __init__(self, period: float, vsync: bool, clock=time.monotonic, sleep=time.sleep) -> None:
        self.nominal = self.period = period
        self.vsync = vsync
        self.clock, self.sleep = clock, sleep
        self.render = Percentiles(240)        # s, the frame's own work
        self.slack = Percentiles(240)         # s between the work done and the refresh
        self.overslept = Percentiles(60)      # s the sleeps before a frame ended late
        self.margin = MARGIN
        self.frames = self.missed = 0
        self._anchor: float | None = None     # the time of a refresh (predicted or seen)
        self._target: float | None = None     # the refresh the frame being drawn aims at
        self._presents: deque[float] = deque(maxlen=PERIOD_FRAMES)

    # -- before the frame -------------------------------------------------------------------

    @property
    def lead(self) -> float:
        """How long before the refresh a frame starts: its render time and the margin."""
        r = self.render.get(RENDER_PERCENTILE)
        return (r[0] if r else 0.0) + self.margin

    def next_refresh(self, now: float, lead: float | None = None) -> float | None:
        """The refresh a frame started now aims at (None: none known yet): with vsync the
        first one it can still reach, without it the loop's next deadline."""
        if self._anchor is None:
            return None
        if not self.vsync:
            return self._anchor + self.period
        lead = self.lead if lead is None else lead
        k = max(1, -(-(now + lead - self._anchor) // self.period))
        return self._anchor + k * self.period

    def start_at(self, now: float) -> float:
        """When the next frame should start (now or later). A frame that takes a refresh or
        more starts at once: its render time varies by more than the sleep could gain, and
        a frame started late for a later refresh would show fewer refreshes, not newer poses.
        Without vsync nothing holds the loop to its rate but this: no frame starts before
        the deadline of the one before it."""
        lead = self.lead                # a percentile over the last frames: once a frame
        target = self.next_refresh(now, lead)
        self._target = target
        if target is None or (self.vsync and lead >= self.period):
            return now
        return max(now, target - min(lead, self.period))

    def wait(self, newer=None) -> None:
        """Sleep until the frame should start. `newer(timeout)`: returns as soon as a sample
        newer than the one the frame would take arrives (PoseBus.wait_newer), or when the
        timeout is up. Without vsync nothing holds the frame to a refresh: its picture is
        shown when it is drawn, so a frame may start up to SAMPLE_WAIT early, the moment a
        sample arrives, and show it a sample interval sooner than one started on its
        deadline with the sample before (with vsync the frame is shown at the refresh all
        the same, and an early start would not take a newer sample)."""
        now = self.clock()
        start = self.start_at(now)
        if newer is not None and not self.vsync and start > now:
            self._sleep_until(now, start - SAMPLE_WAIT)
            newer(max(0.0, start - self.clock()))
        else:
            self._sleep_until(now, start)

    def _sleep_until(self, now: float, t: float) -> None:
        """A sleep ends late by the time the thread takes to be woken and run: ended that
        much sooner (the median of the last ones), so the frame starts when it should."""
        late = self.overslept.get(50)
        ask = t - now - (late[0] if late else 0.0)
        if ask > 0:
            self.sleep(ask)
            self.overslept.add(self.clock() - now - ask)

    # -- after it ---------------------------------------------------------------------------

    def done(self, t_start: float, t_call: float, t_presented: float) -> None:
        self.frames += 1
        target = self._target
        if self.vsync:
            self._measure_period(t_presented)
            self._follow(t_presented)
            on_time = target is not None and t_presented < target + self.period / 2
            # On time, the frame's work ended at the call (Screen.finish has had the
            # drawing done): present() only waited for the refresh, and returned after it
            # by the loop's wake-up — a display server's jitter, not the frame's work. A
            # frame that misses counts its whole time, as nothing waited for it.
            waited = t_presented - t_call if on_time else 0.0
            slack = max(0.0, min(t_presented, target) - t_call) if on_time else 0.0
        else:
            # the loop's own deadlines, one period apart; a frame late: from it on (the
            # loop does not try to catch up)
            on_time = target is not None and t_presented <= target
            self._anchor = target if on_time else t_presented
            waited, slack = 0.0, (target - t_presented if on_time else None)
        self.render.add(max(0.0, t_presented - t_start - waited))
        if target is None:
            return
        if on_time:
            self.slack.add(slack)
            self.margin = max(self.margin - HIT_STEP, MARGIN)
        else:                                           # shown late: start earlier
            self.missed += 1
            self.margin = min(self.margin + MISS_STEP, MARGIN_MAX)

    def _follow(self, t: float) -> None:
        """The refreshes' phase from a vsync'd present that returned at t."""
        if self._anchor is None:
            self._anchor = t
            return
        k = round((t - self._anchor) / self.period)
        predicted = self._anchor + k * self.period
        error = t - predicted
        if abs(error) > self.period / 4:       # not at a refresh we know of: start again
            self._anchor = t
        elif error < 0:                         # a refresh is never after present() returns
            self._anchor = t
        else:                                   # late by the loop's wake-up, or drift
            self._anchor = predicted + ANCHOR_FOLLOW * error

    def _measure_period(self, t: float) -> None:
        """The display's period: roughly, the median interval of presents one nominal period
        apart; then, to a hundredth of a millisecond, the median over spans of half the
        presents kept, each divided by the refreshes in it (a return's jitter, up to a
        millisecond, spread over 60 refreshes)."""
        self._presents.append(t)
        n = len(self._presents)
        if n < 20 or n % 10:
            return
        p = np.asarray(self._presents)
        gaps = np.diff(p)
        gaps = gaps[(gaps > 0.8 * self.nominal) & (gaps < 1.2 * self.nominal)]
        if len(gaps) < 10:
            return
        rough = float(np.median(gaps))
        spans = p[n // 2:] - p[:n - n // 2]
        self.period = float(np.median(spans / np.maximum(1.0, np.round(spans / rough))))

    # -- for the HUD ------------------------------------------------------------------------

    def budget_line(self) -> str:
        r, s = self.render.get(RENDER_PERCENTILE), self.slack.get(50)
        if r is None:
            return "frame budget: -"
        aim = "the refresh" if self.vsync else "its deadline"
        return (f"frame budget: render p{RENDER_PERCENTILE} {r[0] * 1e3:.1f} ms, starts "
                f"{self.lead * 1e3:.1f} ms before {aim} ({self.period * 1e3:.1f} ms), "
                f"slack {(s[0] * 1e3 if s else 0.0):.1f} ms, late {self.missed}/{self.frames}")
