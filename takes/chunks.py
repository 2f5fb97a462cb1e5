"""A take's samples as a stream of chunks, for writing it out (CSV, BVH) without holding
it: a Take in memory in slices, a take file (takes.reader.TakeFile) a block at a
time, every line checked in order as read_take does. Resampled at a frame rate, a chunk's
frames are those due before its last sample, interpolated between the samples around
them, exactly as Take.resample does over the whole take.

    for times, q in chunks(take_file, fps=30.0, names=character.joint_names):
        ...                       # q: (frames, names) degrees, 0 for names the take lacks
"""
from __future__ import annotations

import math
from typing import Iterator, Sequence

import numpy as np

from takes.format import Take, interpolate, resampled_frames
from takes.reader import TakeFile

ROWS = 65_536                  # samples a chunk of a take in memory


class Holder:
    """Gaps in the angles (nan) hold the joint's last value, 0 before its first, across
    the blocks of a take read a block at a time (as takes.format._hold does whole)."""

    def __init__(self, joints: int) -> None:
        self.last = np.zeros(joints)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        if len(q) == 0:
            return q
        if not np.isfinite(q).all():
            q = np.vstack([self.last[None, :], q])
            rows = np.where(np.isfinite(q), np.arange(len(q))[:, None], 0)
            np.maximum.accumulate(rows, axis=0, out=rows)
            q = q[rows, np.arange(q.shape[1])][1:]
            q = np.where(np.isfinite(q), q, 0.0)
        self.last = q[-1].copy()
        return q


def samples(take: Take | TakeFile) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """(t, q in degrees) chunks of the take's own samples, in order."""
    if isinstance(take, Take):
        for a in range(0, take.frames, ROWS):
            yield take.t[a:a + ROWS], take.q[a:a + ROWS]
        return
    hold = Holder(len(take.joints))
    for block in take.blocks():
        if len(block):
            yield block.t, hold(block.q)


def _columns(joints: Sequence[str], names: Sequence[str] | None) -> np.ndarray | None:
    """The take's column for each name (-1: the take lacks it), or None: its own order."""
    if names is None:
        return None
    index = {j: i for i, j in enumerate(joints)}
    return np.array([index.get(n, -1) for n in names], np.int64)


def _pick(q: np.ndarray, cols: np.ndarray | None) -> np.ndarray:
    if cols is None:
        return q
    out = q[:, np.maximum(cols, 0)]
    out[:, cols < 0] = 0.0              # the rest pose for joints the take lacks
    return out


def frame_count(take: Take | TakeFile, fps: float) -> int:
    """The frames resampling at fps makes (TakeError past MAX_RESAMPLED)."""
    return resampled_frames(take.duration, fps, take.path)


def chunks(take: Take | TakeFile, fps: float | None = None,
           names: Sequence[str] | None = None) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """(times, q) chunks: the samples (fps None), or frames 0, 1/fps, … up to the last
    sample, linearly interpolated and held at the ends; q's columns are `names` (default
    the take's joints)."""
    cols = _columns(take.joints, names)
    if fps is None:
        for t, q in samples(take):
            yield t, _pick(q, cols)
        return
    total = frame_count(take, fps)
    done = 0
    prev: tuple[np.ndarray, np.ndarray] | None = None     # the last sample before the chunk
    for t, q in samples(take):
        q = _pick(q, cols)
        if prev is not None:
            t, q = np.concatenate([prev[0], t]), np.concatenate([prev[1], q])
        # the frames due before this chunk's last sample: the samples around each are in it
        upto = _frames_before(float(t[-1]), fps, done, total)
        if upto > done:
            times = np.arange(done, upto) / fps
            yield times, interpolate(t, q, times)
            done = upto
        prev = (t[-2:], q[-2:])          # two: at the end, the same sum Take.resample does
    if done < total and prev is not None:          # at and after the last sample: held
        times = np.arange(done, total) / fps
        yield times, interpolate(prev[0], prev[1], times)


def _frames_before(t: float, fps: float, done: int, total: int) -> int:
    """The first frame number k >= done with k / fps >= t (at most total)."""
    k = min(max(math.ceil(t * fps), done), total)
    while k > done and (k - 1) / fps >= t:
        k -= 1
    while k < total and k / fps < t:
        k += 1
    return k
