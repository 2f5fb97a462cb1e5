"""FramePacer against a display on a simulated clock: a vsync'd present() returns at the first
refresh after the frame's work is done (plus the loop's wake-up), so what the pacer decides —
when to take the pose — is checked without timing anything."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from puppet.show.pacing import MARGIN, FramePacer


class Display:
    """Refreshes every `period` s from `phase`; the frame's work takes work(k) s."""

    def __init__(self, period=1 / 60, phase=0.0037, wake=0.0002) -> None:
        self.period, self.phase, self.wake = period, phase, wake
        self.now = 0.0
        self.slept = 0.0

    def clock(self) -> float:
        return self.now

    def sleep(self, s: float) -> None:
        self.slept += s
        self.now += s + self.wake

    def refresh_after(self, t: float) -> float:
        k = np.ceil((t - self.phase) / self.period)
        return self.phase + k * self.period


def run(pacer: FramePacer, display: Display, work, frames: int, vsync: bool = True):
    """[(pose taken, frame presented)] for each frame, the loop as LiveShow.run drives it."""
    shown = []
    for k in range(frames):
        pacer.wait()
        t0 = display.now
        display.now += work(k)                              # pose, draw
        t_call = display.now
        if vsync:
            display.now = display.refresh_after(display.now) + display.wake
        pacer.done(t0, t_call, display.now)
        shown.append((t0, display.now))
    return np.array(shown)


def test_the_pose_is_taken_one_render_time_before_the_refresh_not_a_frame_before():
    d = Display()
    pacer = FramePacer(1 / 60, vsync=True, clock=d.clock, sleep=d.sleep)
    shown = run(pacer, d, lambda k: 0.004, 300)[60:]
    age = shown[:, 1] - shown[:, 0]                         # pose taken -> presented
    assert np.all(age < 0.004 + MARGIN + 0.0015)
    assert np.all(np.diff(shown[:, 1]) < 1.5 / 60)          # every refresh, none missed


def test_the_refreshes_are_found_when_the_display_is_not_at_its_nominal_rate():
    # Xvfb's refreshes come every 16.38 ms, not 1/60 s: predicted on the nominal period,
    # the frame would start later and later until it missed
    d = Display(period=0.01638)
    pacer = FramePacer(1 / 60, vsync=True, clock=d.clock, sleep=d.sleep)
    shown = run(pacer, d, lambda k: 0.005, 400)[100:]
    assert abs(pacer.period - 0.01638) < 2e-4
    assert pacer.missed < 20
    assert np.percentile(shown[:, 1] - shown[:, 0], 95) < 0.005 + MARGIN + 0.0015


def test_a_frame_that_misses_its_refresh_makes_the_next_ones_start_earlier():
    d = Display()
    pacer = FramePacer(1 / 60, vsync=True, clock=d.clock, sleep=d.sleep)
    run(pacer, d, lambda k: 0.004, 60)
    lead = pacer.lead
    # the work now takes 3 ms longer than measured for one frame in three: those miss
    run(pacer, d, lambda k: 0.007 if k % 3 == 0 else 0.004, 30)
    assert pacer.missed > 0
    assert pacer.lead > lead + 0.002


def test_work_longer_than_a_refresh_starts_at_once_and_keeps_every_second_refresh():
    d = Display()
    pacer = FramePacer(1 / 60, vsync=True, clock=d.clock, sleep=d.sleep)
    run(pacer, d, lambda k: 0.020, 20)
    d.slept = 0.0
    shown = run(pacer, d, lambda k: 0.020, 80)
    gaps = np.diff(shown[:, 1])
    assert np.allclose(gaps, 2 / 60, atol=0.001)            # no frame waits a third refresh
    assert d.slept == 0.0                                   # nor sleeps: its pose is the newest


def test_without_vsync_the_frames_are_presented_on_deadlines_one_period_apart():
    d = Display()
    pacer = FramePacer(1 / 60, vsync=False, clock=d.clock, sleep=d.sleep)
    shown = run(pacer, d, lambda k: 0.003, 200, vsync=False)[50:]
    assert np.allclose(np.diff(shown[:, 1]), 1 / 60, atol=0.0005)
    assert pacer.missed < 5


def test_without_vsync_a_loop_behind_draws_the_next_frame_at_once():
    d = Display()
    pacer = FramePacer(1 / 60, vsync=False, clock=d.clock, sleep=d.sleep)
    shown = run(pacer, d, lambda k: 0.025, 50, vsync=False)[5:]
    assert np.allclose(np.diff(shown[:, 1]), 0.025, atol=0.0005)   # no sleep between frames


def test_without_vsync_frames_that_vary_never_come_faster_than_the_rate():
    # most frames 5 ms, one in ten 20 ms: the render time's p95 is over a period, and the
    # quick frames must still wait for their deadlines (nothing else holds the loop to 60/s)
    d = Display()
    pacer = FramePacer(1 / 60, vsync=False, clock=d.clock, sleep=d.sleep)
    shown = run(pacer, d, lambda k: 0.020 if k % 10 == 0 else 0.005, 300, vsync=False)[50:]
    assert pacer.lead > 1 / 60
    gaps = np.diff(shown[:, 1])
    assert np.median(gaps) == pytest.approx(1 / 60, abs=1e-4)
    assert len(shown) / (shown[-1, 1] - shown[0, 1]) <= 60.5     # (after a late one, one quick)


def test_a_display_server_answering_late_is_not_counted_as_the_frames_render_time():
    # a display server's present() returns up to half a millisecond after the refresh
    # (Xvfb's up to 1.5), whenever the frame was done: that is the display's, and a frame
    # started that much earlier would only wait longer
    d = Display()
    rng = np.random.default_rng(1)
    pacer = FramePacer(1 / 60, vsync=True, clock=d.clock, sleep=d.sleep)
    shown = []
    for _ in range(300):
        pacer.wait()
        t0 = d.now
        d.now += 0.004                                      # the frame's work, drawn
        t_call = d.now
        d.now = d.refresh_after(d.now) + d.wake + rng.uniform(0, 0.0005)
        pacer.done(t0, t_call, d.now)
        shown.append((t0, d.now))
    assert pacer.render.get(95)[0] == pytest.approx(0.004, abs=1e-6)
    assert pacer.lead < 0.004 + MARGIN + 0.0005
    assert pacer.missed < 5


class Samples:
    """A device whose samples arrive every `interval` s from `phase`, on the display's clock:
    newer(timeout) returns at the next arrival if it comes within the timeout, as
    PoseBus.wait_newer does."""

    def __init__(self, display: Display, interval=0.002, phase=0.0003) -> None:
        self.d, self.interval, self.phase = display, interval, phase
        self.waited = 0

    def next_after(self, t: float) -> float:
        return self.phase + np.floor((t - self.phase) / self.interval + 1) * self.interval

    def newer(self, timeout: float) -> None:
        self.waited += 1
        self.d.now = min(self.next_after(self.d.now), self.d.now + timeout)

    def last_before(self, t: float) -> float:
        return self.next_after(t) - self.interval


def test_without_vsync_a_frame_starts_the_moment_a_sample_arrives_just_before_its_start():
    d = Display(wake=0.0)
    samples = Samples(d)
    pacer = FramePacer(1 / 60, vsync=False, clock=d.clock, sleep=d.sleep)
    starts, presented = [], []
    for _ in range(200):
        pacer.wait(samples.newer)
        t0 = d.now
        d.now += 0.004
        pacer.done(t0, d.now, d.now)
        starts.append(t0)
        presented.append(d.now)
    starts = np.array(starts[20:])
    age = starts - np.array([samples.last_before(t + 1e-12) for t in starts])
    assert samples.waited > 0
    assert np.all(age < 1e-9)                 # the pose it takes has only just arrived
    rate = (len(starts) - 1) / (starts[-1] - starts[0])
    assert rate == pytest.approx(60, abs=0.5)  # and the loop keeps its rate


def test_with_vsync_a_frame_does_not_start_early_for_a_sample():
    d = Display()
    samples = Samples(d)
    pacer = FramePacer(1 / 60, vsync=True, clock=d.clock, sleep=d.sleep)
    run_with = []
    for _ in range(100):
        pacer.wait(samples.newer)
        t0 = d.now
        d.now = d.refresh_after(d.now + 0.004) + d.wake
        pacer.done(t0, t0 + 0.004, d.now)
        run_with.append(d.now - t0)
    assert samples.waited == 0                # shown at the refresh all the same
    assert np.all(np.array(run_with[40:]) < 0.004 + MARGIN + 0.0015)


def test_the_hud_shows_the_frame_budget_the_pacer_works_to():
    d = Display()
    pacer = FramePacer(1 / 60, vsync=True, clock=d.clock, sleep=d.sleep)
    assert pacer.budget_line() == "frame budget: -"
    run(pacer, d, lambda k: 0.004, 100)
    line = pacer.budget_line()
    assert line.startswith("frame budget: render p95 4.0 ms, starts 4.5 ms before the refresh (16.7 ms)")
    assert line.endswith(f"late {pacer.missed}/100")
    headless = FramePacer(1 / 120, vsync=False, clock=d.clock, sleep=d.sleep)
    run(headless, d, lambda k: 0.003, 20, vsync=False)
    assert "starts 3.5 ms before its deadline (8.3 ms)" in headless.budget_line()


@settings(max_examples=40)
@given(period=st.floats(1 / 144, 1 / 30), work=st.floats(0.0005, 0.03),
       phase=st.floats(0, 0.03), wake=st.floats(0, 0.001))
def test_a_frame_is_never_started_earlier_than_the_refresh_before_its_own(period, work, phase, wake):
    """Whatever the display and the work: no frame's pose is older at its refresh than one
    refresh plus the work (what the loop without a pacer gave), and none sleeps a refresh away."""
    d = Display(period=period, phase=phase, wake=wake)
    pacer = FramePacer(period, vsync=True, clock=d.clock, sleep=d.sleep)
    shown = run(pacer, d, lambda k: work, 120)[40:]
    age = shown[:, 1] - shown[:, 0]
    assert np.all(age <= max(work, period) + period + 2 * wake + 1e-9)
    # refreshes the frames reach: every one the work allows
    per_frame = max(1, int(np.ceil((work + wake) / period - 1e-9)))
    assert np.median(np.diff(shown[:, 1])) <= (per_frame + 1) * period + 1e-9


def test_the_frame_thread_gets_a_larger_share_while_the_show_runs_and_its_own_after():
    import os
    import threading

    from puppet.show.pacing import FRAME_NICE, frame_priority

    tid = threading.get_native_id()
    get = getattr(os, "getpriority", None)
    before = get(os.PRIO_PROCESS, tid) if get else None
    with frame_priority() as granted:
        if granted:                                   # root, or a nice limit that allows it
            assert get(os.PRIO_PROCESS, tid) == FRAME_NICE
        elif get is not None:
            assert get(os.PRIO_PROCESS, tid) == before   # not allowed: nothing changes
    if get is not None:
        assert get(os.PRIO_PROCESS, tid) == before       # the thread as it was
