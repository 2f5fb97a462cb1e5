"""Recording a show: the Recorder the reader thread feeds, a line a sample as the device
sent it (a takes.writer.TakeWriter underneath).

    recorder = Recorder.for_reader(next_take_path("takes"), reader, {"character": "kid"})
    reader.on_sample = recorder.on_sample        # every sample, as the device sent it
    recorder.marker("jump")                      # from any thread
                                                 # reader.swaps' changes become swap lines
    recorder.close()                             # the end line; recorder.error says if it failed
"""
from __future__ import annotations

import logging
import math
import os
import re
from pathlib import Path
from typing import Any, Mapping, Protocol, Sequence

import numpy as np

from devices.calibration import Calibration
from devices.source import Sample, Source
from devices.swap_channels import SwapBoard
from takes.audio import TakeAudio
from takes.errors import TakeError
from takes.format import SUFFIX
from takes.writer import FLUSH_INTERVAL, TakeWriter

log = logging.getLogger(__name__)

DEG = 180.0 / math.pi


def next_take_path(folder: str | os.PathLike[str], prefix: str = "take") -> Path:
    """folder/take-0001.take.jsonl, numbered one past the highest there (the folder is made
    when missing). The writer creates it exclusively, so a take is never overwritten."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise TakeError(f"{folder}: cannot make the takes folder: {exc.strerror or exc}") from None
    pattern = re.compile(rf"{re.escape(prefix)}-(\d+){re.escape(SUFFIX)}$")
    numbers = [int(m.group(1)) for p in folder.iterdir() if (m := pattern.match(p.name))]
    return folder / f"{prefix}-{max(numbers, default=0) + 1:04d}{SUFFIX}"


class Reads(Protocol):
    """What a recorder is made for: a devices.reader.Reader's source, joints and calibration."""
    source: Source
    joints: tuple[str, ...]
    calibration: Calibration


class Recorder:
    """Recorder(path, joints, header_extra=None, calibration=None, raw=None).

    on_sample(sample, angles) is the devices.reader.Reader callback (angles in radians,
    joints order): one line a sample, in the device thread. marker(label) from any thread.
    close() writes the end line. A write failure (full disk, a vanished drive) never raises:
    it stops the recording, logs it once and sets `error` (one line); the show goes on.

    `calibration`: the armature's, stored in the header so the take can be turned back
    into the wire stream. `raw`: keep each sample's raw channel values (default: when a
    calibration is given). `flush_interval`: lines reach the file at most this long after
    their sample (see takes.writer.TakeWriter). `swaps`: a SwapBoard whose states are
    written as swap lines — every set's at the first sample, then each change at the
    sample that first sees it. Creating the file raises TakeError (it exists, no
    permission)."""

    def __init__(self, path: str | os.PathLike[str], joints: Sequence[str],
                 header_extra: Mapping[str, Any] | None = None, *,
                 calibration: Calibration | None = None, raw: bool | None = None,
                 flush_interval: float = FLUSH_INTERVAL, swaps: SwapBoard | None = None) -> None:
        self.path = Path(path)
        self.raw = calibration is not None if raw is None else raw
        self.error: str | None = None
        self._frames_at_stop, self._duration_at_stop = 0, 0.0    # kept when a failure stops it
        self._writer: TakeWriter | None = TakeWriter(path, joints, calibration=calibration,
                                                     header=header_extra, angle_scale=DEG,
                                                     flush_interval=flush_interval)
        self.joints = self._writer.joints
        self.swaps = swaps
        self._swaps_written: Mapping[str, str] = {}
        self.audio: TakeAudio | None = None     # the take's sound: t = 0 is told it
        self._audio_told = False

    @classmethod
    def for_reader(cls, path: str | os.PathLike[str], reader: Reads,
                   header_extra: Mapping[str, Any] | None = None) -> "Recorder":
        """A recorder for what `reader` reads: its joints, its calibration and raw values
        when the source is a device (not when it replays a take without them), and the
        device in the header."""
        source = reader.source
        raw = source.uses_raw
        header = {"device": source.device_info()}
        header.update(header_extra or {})
        return cls(path, reader.joints, header, calibration=reader.calibration if raw else None,
                   raw=raw, swaps=getattr(reader, "swaps", None))

    @property
    def recording(self) -> bool:
        return self._writer is not None and not self._writer.closed

    @property
    def frames(self) -> int:
        w = self._writer
        return w.frames if w is not None else self._frames_at_stop

    @property
    def duration(self) -> float:
        """Seconds recorded so far (the last sample's t)."""
        w = self._writer
        return w.last_t if w is not None else self._duration_at_stop

    def on_sample(self, sample: Sample, angles: Sequence[float] | np.ndarray) -> None:
        w = self._writer
        if w is None:
            return
        try:
            if self.swaps is not None and self.swaps.state is not self._swaps_written:
                self._write_swaps(w, self.swaps, sample.t)
            w.sample(sample.t, angles, sample.values if self.raw else None)   # radians
            if not self._audio_told and self.audio is not None:
                self._audio_told = True
                self.audio.start_at(sample.t if w.t0 is None else w.t0)
        except Exception as exc:      # the device thread must go on whatever happens here
            self._fail(w, exc)

    def _write_swaps(self, w: TakeWriter, swaps: SwapBoard, t: float) -> None:
        state, old = swaps.state, self._swaps_written
        for name, shape in state.items():
            if old.get(name) != shape:
                w.swap(name, shape, t)
        self._swaps_written = state

    def marker(self, label: str) -> None:
        w = self._writer
        if w is None:
            return
        try:
            w.marker(label)
        except Exception as exc:
            self._fail(w, exc)

    def close(self) -> Path:
        """The end line; the take is complete. Returns its path. Never raises."""
        w = self._writer
        if w is not None:
            try:
                w.close()
            except Exception as exc:
                self._fail(w, exc)
        if self.audio is not None:
            self.audio.close()
        return self.path

    def _fail(self, writer: TakeWriter, exc: BaseException) -> None:
        if self._writer is not writer:       # another thread got here first
            return
        self._frames_at_stop, self._duration_at_stop = writer.frames, writer.last_t
        self._writer = None
        writer.abandon()
        self.error = str(exc) if isinstance(exc, TakeError) else \
            f"{self.path}: recording stopped: {type(exc).__name__}: {exc}"
        log.error("%s", self.error)
