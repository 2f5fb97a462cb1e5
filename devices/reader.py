"""The reader thread: source -> calibration -> 1€ filter -> PoseBus, at device rate.

The render loop takes the latest pose whenever it draws (PoseBus.latest(): the angles as
one array in the calibration's joint order, matched to a character's joints once, when the
source is connected to it: rig.joint_map); the recorder
taps every sample through `on_sample`, and anything else that must see every sample (OSC
out) through `taps`. Swap sets a sample chooses — by an armature's swap channels
(devices.swap_channels), or by the source itself (a take's recorded swaps, OSC's
/puppet/swap/<set>) — go on `swaps`, a SwapBoard, before the callbacks run, so they see
the states of that sample. Nothing a device or a callback does ends the thread: faults are
counted and shown (Reader.stats()).

`realtime`: the thread asks for real-time priority (devices.realtime) where the system
allows it, so that a busy machine — a window being drawn, its display server — does not
keep it off the CPU when a reply comes in; `puppet live` reads its devices so."""
from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from devices.calibration import Calibration, FilterSettings
from devices.oneeuro import OneEuroFilter
from devices.realtime import realtime_thread
from devices.source import Sample, Source, Status
from devices.swap_channels import SwapBoard, SwapChannels

log = logging.getLogger(__name__)

READ_TIMEOUT = 0.1        # s: how long one read may block, so stop() is prompt
RATE_WINDOW = 0.5         # s over which samples/s is measured


Pose = tuple[np.ndarray, float, int]


class PoseBus:
    """The latest pose, published by one thread and read by any: an (angles, t_arrival, seq)
    tuple swapped whole, so a reader never sees half an update and never waits. `angles`:
    radians, float64, one a joint in `joints` order, read-only (readers share it).

    seq 0 is the rest pose before any sample (all angles 0, t_arrival 0.0); each sample adds one."""

    def __init__(self, joints: Sequence[str] = ()) -> None:
        self.joints = tuple(joints)
        rest = np.zeros(len(self.joints))
        rest.setflags(write=False)
        self._latest: Pose = (rest, 0.0, 0)
        self._lock = threading.Lock()         # between publishers, and for wait_newer
        self._published = threading.Condition(self._lock)

    def publish(self, angles: np.ndarray, t_arrival: float) -> int:
        """`angles` (in `joints` order) is made read-only: readers share it."""
        if len(angles) != len(self.joints):
            raise ValueError(f"{len(angles)} angles for {len(self.joints)} joints")
        angles.setflags(write=False)
        with self._lock:
            seq = self._latest[2] + 1
            self._latest = (angles, t_arrival, seq)
            self._published.notify_all()
        return seq

    def latest(self) -> Pose:
        return self._latest

    def wait_newer(self, seq: int, timeout: float | None) -> Pose:
        """The latest pose as soon as it is newer than `seq`, or at the end of `timeout`
        seconds (None: no end) whatever it is: a frame that may start a little early starts
        the moment a sample arrives, with that sample."""
        with self._published:
            self._published.wait_for(lambda: self._latest[2] != seq, timeout)
            return self._latest


@dataclass(frozen=True)
class ReaderStats:
    """What the HUD shows."""
    status: Status
    samples: int
    samples_per_s: float
    errors: int
    reconnects: int
    detail: Mapping[str, int] = field(default_factory=dict)  # the source's errors by kind
    callback_errors: int = 0
    last_error: str = ""                                      # the latest fault, one line


SampleCallback = Callable[[Sample, np.ndarray], None]


class Reader:
    """Reader(source, calibration, filter_settings=None, on_sample=None).

    `filter_settings`: the 1€ settings for channels whose armature file gives none
    (None: those channels are not filtered; channels with their own settings always are).
    `on_sample(sample, angles)` is called in the reader thread for every sample, angles in
    radians in channel order (a fresh array the callee may keep, read-only: the PoseBus
    carries the same one). `taps`: more callbacks of
    the same kind, called after it, each guarded the same way. `realtime`: the SCHED_FIFO
    priority the thread asks for (None: normal priority).

    `swap_channels`: the frame positions that choose swap drawings (an armature file's swap
    channels); the callbacks get the sample without them, as the calibration sees it.
    A source with a `swap_state()` method (a take, OSC) has its states put on `swaps` too."""

    def __init__(self, source: Source, calibration: Calibration,
                 filter_settings: FilterSettings | Mapping[str, Any] | None = None,
                 on_sample: SampleCallback | None = None, bus: PoseBus | None = None,
                 swap_channels: SwapChannels | None = None,
                 realtime: int | None = None) -> None:
        if isinstance(filter_settings, Mapping):
            filter_settings = FilterSettings(**filter_settings)
        self.source = source
        self.calibration = calibration
        self.joints = calibration.joints
        self.on_sample = on_sample
        self.realtime = realtime
        self.realtime_granted = False      # the thread got it (the system allowed it)
        self.taps: list[SampleCallback] = []
        self.bus = bus if bus is not None else PoseBus(self.joints)
        self.swaps = SwapBoard()
        self.swap_channels = swap_channels
        self._source_swaps = getattr(source, "swap_state", None)
        self._tracker = calibration.tracker()
        self._filter = OneEuroFilter.from_settings(
            [c.filter or filter_settings for c in calibration.channels])
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.callback_errors = 0
        self.last_error = ""
        self._rate = 0.0
        self._rate_mark = (time.monotonic(), 0)

    # -- control ---------------------------------------------------------------------

    def start(self) -> "Reader":
        """Open the source (here, so that an absent port is the caller's DeviceError) and
        start reading."""
        if self._thread is not None:
            raise RuntimeError("reader already started")
        if self.source.status is Status.CLOSED:
            self.source.open()
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="puppet-reader", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread, wait for it, close the source."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5 * READ_TIMEOUT + 1.0)
            self._thread = None
        self.source.close()

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def __enter__(self) -> "Reader":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # -- the thread ------------------------------------------------------------------

    def _run(self) -> None:
        if self.realtime is not None:
            self.realtime_granted = realtime_thread(self.realtime) is not None
        while not self._stop.is_set():
            try:
                sample = self.source.read(READ_TIMEOUT)
            except Exception as exc:  # a source must not raise; if one does, the show goes on
                self._fault("source", exc)
                self._stop.wait(READ_TIMEOUT)
                continue
            if sample is not None:
                self._handle(sample)
            elif self.source.status is Status.CLOSED:   # closed under us: wait, do not spin
                self._stop.wait(READ_TIMEOUT)
            self._measure_rate()

    def _handle(self, sample: Sample) -> None:
        try:
            if self.swap_channels is not None:
                self.swap_channels.read(sample.values, self.swaps)
                sample = Sample(sample.t, sample.seq, self.swap_channels.joint_values(sample.values))
            if self._source_swaps is not None:
                self.swaps.update(self._source_swaps(), device=True)
            angles = self._filter(self._tracker.update(sample.values), sample.t)
            self.bus.publish(angles, sample.t)
        except Exception as exc:      # e.g. a frame whose length does not fit the calibration
            self._fault("calibration", exc)
            return
        for callback in (self.on_sample, *self.taps):
            if callback is None:
                continue
            try:
                callback(sample, angles)
            except Exception as exc:
                self.callback_errors += 1
                self._fault("callback", exc, count=False)

    def _fault(self, where: str, exc: Exception, count: bool = True) -> None:
        message = f"{where}: {type(exc).__name__}: {exc}"
        if message != self.last_error:   # log each new fault once, not at device rate
            log.warning("reader %s", message, exc_info=exc)
        self.last_error = message
        if count:
            self.source.counters.count(where)

    def _measure_rate(self) -> None:
        now = time.monotonic()
        t0, n0 = self._rate_mark
        if now - t0 >= RATE_WINDOW:
            n = self.source.counters.samples
            self._rate = (n - n0) / (now - t0)
            self._rate_mark = (now, n)

    # -- for the HUD -----------------------------------------------------------------

    def stats(self) -> ReaderStats:
        c = self.source.counters
        last = self.last_error or getattr(self.source, "last_error", "") or ""
        return ReaderStats(status=self.source.status, samples=c.samples, samples_per_s=self._rate,
                           errors=c.errors, reconnects=c.reconnects, detail=dict(c.detail),
                           callback_errors=self.callback_errors, last_error=last)
