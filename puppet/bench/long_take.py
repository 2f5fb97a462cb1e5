"""A long take made fast, for measuring: an hour at 1 kHz (3.6 million lines, ~0.9 GB) in
seconds, not the minutes TakeWriter would spend formatting it line by line.

The lines are byte for byte what takes.writer.TakeWriter writes for the same samples (t
rounded to the µs and written as repr() does, q with 4 decimals, raw as integers; the
tests compare the two), made a block at a time with numpy: each number's characters in a
fixed-width field padded with NUL bytes, the rows laid out as one byte table, and the NULs
dropped."""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

JOINTS = ("waist", "neck", "shoulder_l", "elbow_l", "wrist_l", "shoulder_r", "elbow_r",
          "wrist_r", "hip_l", "knee_l", "ankle_l", "hip_r", "knee_r", "ankle_r")
BLOCK = 50_000                 # samples formatted at a time
_PAD = 0


def _digits(v: np.ndarray, width: int) -> np.ndarray:
    """Non-negative integers as right-aligned ASCII digits in `width` columns, NUL-padded
    (0 is "0")."""
    out = np.zeros((len(v), width), np.uint8)
    v = v.astype(np.int64)
    for k in range(width - 1, -1, -1):
        d = (v % 10).astype(np.uint8) + ord("0")
        out[:, k] = np.where((v > 0) | (k == width - 1), d, _PAD)
        v //= 10
    return out


def _fixed(values: np.ndarray, decimals: int, int_width: int) -> np.ndarray:
    """'%.{decimals}f' of each value (rounded half to even as printf is not: the values
    are made exact in that many decimals first, so the two agree)."""
    scaled = np.rint(np.abs(values) * 10 ** decimals).astype(np.int64)
    ip, fp = np.divmod(scaled, 10 ** decimals)
    sign = np.where((values < 0) & (scaled > 0), ord("-"), _PAD).astype(np.uint8)[:, None]
    point = np.full((len(values), 1), ord("."), np.uint8)
    frac = _digits(fp + 10 ** decimals, decimals + 1)[:, 1:]      # leading zeros kept
    return np.hstack([sign, _digits(ip, int_width), point, frac])


def _repr_times(us: np.ndarray) -> np.ndarray:
    """repr(t) of t = us / 1e6 (whole µs, under 10^7 s): '12.345', '0.001', '3.0'."""
    ip, fp = np.divmod(us.astype(np.int64), 1_000_000)
    frac = _digits(fp + 1_000_000, 7)[:, 1:]
    # trailing zeros go, but one digit stays after the point
    zeros = frac == ord("0")
    trailing = np.flip(np.cumprod(np.flip(zeros, 1), 1), 1).astype(bool)
    trailing[:, 0] = False
    frac[trailing] = _PAD
    point = np.full((len(us), 1), ord("."), np.uint8)
    return np.hstack([_digits(ip, 8), point, frac])


def _const(text: str, rows: int) -> np.ndarray:
    return np.tile(np.frombuffer(text.encode(), np.uint8), (rows, 1))


def _body(q: np.ndarray, raw: np.ndarray | None) -> np.ndarray:
    """What follows the time in each sample line, as a NUL-padded byte table."""
    n, joints = q.shape
    parts = [_const(', "q": [', n)]
    for j in range(joints):
        parts += [_fixed(q[:, j], 4, 4)] + ([_const(", ", n)] if j < joints - 1 else [])
    if raw is not None:
        parts.append(_const('], "raw": [', n))
        for j in range(joints):
            neg = np.where(raw[:, j] < 0, ord("-"), _PAD).astype(np.uint8)[:, None]
            parts += [neg, _digits(np.abs(raw[:, j]), 6)] + ([_const(", ", n)] if j < joints - 1 else [])
    parts.append(_const("]}\n", n))
    return np.hstack(parts)


def _table(us: np.ndarray, body: np.ndarray) -> np.ndarray:
    return np.hstack([_const('{"t": ', len(us)), _repr_times(us), body])


def _text(table: np.ndarray) -> bytes:
    return table[table != _PAD].tobytes()


def sample_lines(us: np.ndarray, q: np.ndarray, raw: np.ndarray | None) -> bytes:
    """The sample lines of t = us µs, q degrees (already to 4 decimals), raw (integers)."""
    return _text(_table(us, _body(q, raw)))


def motion(start: int, n: int, joints: int, rate: float, rng) -> tuple[np.ndarray, ...]:
    """Samples start..start+n: a slow swing a joint, encoder steps of 0.088°, jitter of a
    few µs on the times (as a real reader has)."""
    k = np.arange(start, start + n)
    us = np.rint(k * (1e6 / rate)) + rng.integers(0, 40, n) * (k > 0)
    phase = np.arange(joints) * 0.7
    angle = 40 * np.sin(2 * np.pi * (k[:, None] / rate) / (3 + np.arange(joints)) + phase)
    raw = np.rint(2048 + angle * 4096 / 360).astype(np.int64)
    q = np.round((raw - 2048) * 360 / 4096, 4)
    return us.astype(np.int64), q, raw


def header(joints=JOINTS, rate: float = 1000.0) -> dict:
    return {"format": "puppet-take", "version": 1, "joints": list(joints), "units": "deg",
            "started_utc": "2026-12-15T12:00:00Z", "rate_hz": rate,
            "device": {"kind": "dynamixel", "port": "/dev/ttyUSB0"},
            "calibration": [{"joint": j, "rest": 2048, "direction": 1, "id": i + 1,
                             "units_per_turn": 4096} for i, j in enumerate(joints)]}


def write_long_take(path: str | os.PathLike, seconds: float, rate: float = 1000.0, *,
                    joints=JOINTS, marker_every: float = 60.0, end: bool = True,
                    seed: int = 16) -> Path:
    """A take of `seconds` at `rate` with raw values, a marker every `marker_every` s
    (labelled 'cue 1', 'cue 2', …) and, with `end`, its end line. Never replaces a file.

    The angles of one block are made once and come round again every BLOCK samples (only
    the times are new each block): the motion does not matter to what is measured, and
    formatting the angles is most of the work."""
    path = Path(path)
    rng = np.random.default_rng(seed)
    total = int(math.floor(seconds * rate)) + 1
    every = max(int(marker_every * rate), 1) if marker_every > 0 else None
    _, q, raw = motion(0, min(BLOCK, total), len(joints), rate, rng)
    body = _body(q, raw)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    with os.fdopen(fd, "wb") as f:
        f.write((json.dumps(header(joints, rate)) + "\n").encode())
        cue = 0
        for start in range(0, total, BLOCK):
            n = min(BLOCK, total - start)
            k = np.arange(start, start + n)
            us = np.rint(k * (1e6 / rate)).astype(np.int64) + rng.integers(0, 40, n) * (k > 0)
            table = _table(us, body[:n])
            # a marker after the sample at each multiple of `every` (not before the first)
            cuts = [] if every is None else [c - start for c in range(-(-start // every) * every,
                                                                      start + n, every) if c > 0]
            a = 0
            for c in cuts:
                f.write(_text(table[a:c + 1]))
                cue += 1
                f.write(b'{"event": "marker", "t": %r, "label": "cue %d"}\n'
                        % (round(int(us[c]) / 1e6, 6), cue))
                a = c + 1
            f.write(_text(table[a:]))
        if end:
            f.write(b'{"end": true, "frames": %d}\n' % total)
    return path


# -- measuring ---------------------------------------------------------------------------

def run_measured(argv: list[str], cwd, env: dict | None = None) -> tuple[float, float, int, str]:
    """(wall s, peak RSS MB, status, stderr's last line) of a command run to its end: the
    child's own rusage (os.wait4), not this process's."""
    import subprocess
    import time

    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, stdin=subprocess.DEVNULL)
    err = proc.stderr.read().decode(errors="replace")
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    last = err.strip().splitlines()[-1] if err.strip() else ""
    return wall, usage.ru_maxrss / 1024, proc.returncode, last


def first_sample(path) -> tuple[float, float]:
    """(s, peak MB traced) from a take file's name to its first sample out of a replay, as
    `puppet play` and `--device replay:` open it."""
    import time
    import tracemalloc

    from devices.replay_source import ReplaySource

    tracemalloc.start()
    t0 = time.perf_counter()
    source = ReplaySource(path)
    source.open()
    sample = source.read(5.0)
    dt = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    assert sample is not None and sample.seq == 0
    return dt, peak


def find_markers(path) -> tuple[float, int]:
    """(s, markers) to list the markers of a take file."""
    import time

    from takes.reader import TakeFile

    t0 = time.perf_counter()
    with TakeFile(path) as f:
        n = len(f.markers())
    return time.perf_counter() - t0, n


def measure(minutes: float = 10.0, runs: int = 5) -> list:
    """`puppet bench` rows: a take of `minutes` at 1 kHz (14 joints with raw values) made in
    a temporary folder; opening it to its first sample (the time a replay needs does not
    grow with the take: its header, its last lines and its first block), the memory that
    takes, and its markers."""
    import shutil
    import statistics
    import tempfile

    from puppet.bench import Row
    from puppet.bench.stats import times_ms

    folder = Path(tempfile.mkdtemp(prefix="puppet-bench-take-"))
    try:
        path = write_long_take(folder / "long.take.jsonl", minutes * 60.0)
        size = path.stat().st_size / 1e6
        firsts = [first_sample(path) for _ in range(runs)]
        scans = [find_markers(path)[0] for _ in range(max(2, runs // 2))]
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    med, p95 = times_ms([f[0] for f in firsts])
    mem = statistics.median(f[1] for f in firsts)
    mem_p95 = max(f[1] for f in firsts)
    per_hour = 60.0 / minutes                    # the scan reads the whole file: scaled to an hour
    scan_med, scan_p95 = times_ms([s * per_hour for s in scans])
    what = f"a {minutes:g}-min take at 1 kHz, 14 joints with raw values ({size:.0f} MB)"
    return [
        Row("long take: its name to its first sample", med, p95, "ms", 2000.0,
            note=f"ReplaySource(path) to its first sample, as play and replay: open it, for {what} "
                 f"(the time does not grow with the take); {mem:.1f} MB traced"),
        Row("long take: its markers, an hour's", scan_med, scan_p95, "ms", 2000.0,
            note=f"a scan of the file for its marker and swap lines, for {what}, times {per_hour:g}"),
        Row("long take: memory to open it", mem / size * 100, mem_p95 / size * 100, "% of the file",
            100.0, note=f"the most Python and numpy held at once (tracemalloc) from the take's name to "
                        f"its first sample, {mem:.1f} MB, for {what}; the file itself is read "
                        f"through the page cache, a block at a time"),
    ]
