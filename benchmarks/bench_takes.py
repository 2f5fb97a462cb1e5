"""Takes: the recorder's CPU per sample at 1 kHz with 16 joints (target: under 5 % of one
core, i.e. under 50 µs a sample, fdatasync every 250 ms included) — measured as what it adds
to the reader thread, and alone on a thread woken for each call (the worst case) — reading
a take back, and rendering a 10 s take to GIF and MP4 (time and size). Prints medians of
several runs.

    python benchmarks/bench_takes.py [--quick]
"""
from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from devices.calibration import Calibration, ChannelCalibration  # noqa: E402
from devices.reader import Reader  # noqa: E402
from devices.replay_source import ReplaySource
from devices.source import Sample  # noqa: E402
from takes.format import Take
from takes.reader import read_take
from takes.recorder import Recorder  # noqa: E402
from takes.writer import FLUSH_INTERVAL  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DEMO = ROOT / "config" / "characters" / "kid" / "demo.take.jsonl"
JOINTS = tuple(f"joint{i:02d}" for i in range(16))
RATE = 1000.0


def _calibration() -> Calibration:
    return Calibration(tuple(ChannelCalibration(j, 2048, 1, units_per_turn=4096, id=i + 1)
                             for i, j in enumerate(JOINTS)))


def recorder_alone(folder: Path, seconds: float, flush_interval: float) -> tuple[float, float]:
    """(median, mean) thread CPU µs of Recorder.on_sample called alone, paced at 1 kHz by
    sleeping: the worst case, every call on a thread just woken (cold caches)."""
    rec = Recorder(folder / f"alone-{time.monotonic_ns()}.take.jsonl", JOINTS, {"device": {}},
                   calibration=_calibration(), flush_interval=flush_interval)
    rng = np.random.default_rng(1)
    n = int(seconds * RATE)
    raws = rng.integers(0, 4096, (n, len(JOINTS))).tolist()
    angles = (rng.random((n, len(JOINTS))) - 0.5) * 6
    costs = []
    start = time.monotonic()
    for i in range(n):
        delay = start + i / RATE - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        sample = Sample(time.monotonic(), i, tuple(raws[i]))
        c0 = time.thread_time()
        rec.on_sample(sample, angles[i])
        costs.append(time.thread_time() - c0)
    rec.close()
    assert rec.error is None and read_take(rec.path).frames == n
    return statistics.median(costs) * 1e6, statistics.fmean(costs) * 1e6


def reader_thread_cpu(folder: Path, seconds: float, flush_interval: float | None) -> float:
    """Thread CPU µs a sample of the reader thread itself (ReplaySource of a device take at
    1 kHz -> calibration -> PoseBus), recording (flush_interval) or not (None): the
    difference is what recording costs in a show."""
    n = int(seconds * RATE)
    rng = np.random.default_rng(3)
    raw = rng.integers(1000, 3000, (n, len(JOINTS)))
    take = Take.from_arrays(JOINTS, np.arange(n) / RATE, (raw - 2048) * 360 / 4096, raw=raw,
                            calibration=_calibration())
    source = ReplaySource(take)
    reader = Reader(source, source.calibration)
    rec = None
    if flush_interval is not None:
        rec = Recorder.for_reader(folder / f"reader-{time.monotonic_ns()}.take.jsonl", reader)
        rec._writer._flush_interval = flush_interval
    marks = []

    def tap(sample, angles):
        if rec is not None:
            rec.on_sample(sample, angles)
        if sample.seq in (0, n - 1):
            marks.append(time.thread_time())

    reader.on_sample = tap
    with reader:
        while not source.ended:
            time.sleep(0.05)
    if rec is not None:
        rec.close()
        assert rec.error is None and rec.frames == n
    return (marks[1] - marks[0]) / (n - 1) * 1e6


def read_lines_per_s(folder: Path) -> tuple[float, int]:
    """read_take() of a 60 s, 1 kHz, 16-joint take with raw values."""
    rng = np.random.default_rng(2)
    n = 60_000
    take = Take.from_arrays(JOINTS, np.arange(n) / RATE, rng.random((n, 16)) * 90,
                            raw=rng.integers(0, 4096, (n, 16)))
    from takes.writer import write_take
    path = write_take(take, folder / "read.take.jsonl")
    t0 = time.perf_counter()
    back = read_take(path)
    dt = time.perf_counter() - t0
    assert back.frames == n
    return n / dt, path.stat().st_size


def ten_second_take() -> Take:
    """The kid's demo dance, 2.5 passes: 10 s at 100 Hz."""
    demo = read_take(DEMO)
    n = 1001
    t = np.arange(n) / 100.0
    q = demo.q[np.arange(n) % demo.frames]
    return Take.from_arrays(demo.joints, t, q, character="kid")


def render_once(take: Take, out: Path) -> tuple[float, int, int]:
    """(seconds, bytes, frames) for `puppet render` defaults of that output kind."""
    from puppet.export.render import DEFAULT_FPS, DEFAULT_SIZE, output_kind, render_frames
    from puppet.take_character import character_angles, character_file
    from rig.character import Character

    kind = output_kind(out)
    warn = lambda text: None  # noqa: E731
    character = Character.load(character_file(take, None, warn))
    q = character_angles(take, character, warn)
    _, frames = take.resample(DEFAULT_FPS[kind], q)
    t0 = time.perf_counter()
    n = render_frames(character, frames, out, DEFAULT_FPS[kind], DEFAULT_SIZE[kind])
    return time.perf_counter() - t0, out.stat().st_size, n


def main() -> int:
    quick = "--quick" in sys.argv
    runs = 2 if quick else 5
    folder = Path(tempfile.mkdtemp(prefix="bench-takes-", dir=ROOT / "benchmarks"))
    try:
        fs = subprocess.run(["df", "-T", str(folder)], capture_output=True, text=True).stdout
        fs_type = fs.splitlines()[-1].split()[1] if fs.strip() else "?"
        secs = 1.0 if quick else 3.0
        print(f"recorder: 16 joints with raw values at 1 kHz on {fs_type}, {runs} runs of {secs:g} s")
        for label, flush in ((f"lines a {FLUSH_INTERVAL * 1e3:g} ms at a time (default)", FLUSH_INTERVAL),
                             ("every line as it comes", 0.0)):
            base = [reader_thread_cpu(folder, secs, None) for _ in range(runs)]
            rec = [reader_thread_cpu(folder, secs, flush) for _ in range(runs)]
            alone = [recorder_alone(folder, secs, flush) for _ in range(runs)]
            extra = statistics.median(rec) - statistics.median(base)
            print(f"  {label}:")
            print(f"    in the reader thread: +{extra:.1f} µs a sample "
                  f"({statistics.median(base):.0f} -> {statistics.median(rec):.0f}) "
                  f"= {extra * RATE / 1e4:.2f} % of one core (target < 5 %)")
            print(f"    alone, each call on a thread just woken: median "
                  f"{statistics.median(a[0] for a in alone):.1f} µs, mean "
                  f"{statistics.median(a[1] for a in alone):.1f} µs "
                  f"= {statistics.median(a[1] for a in alone) * RATE / 1e4:.2f} %")

        rate, size = read_lines_per_s(folder)
        print(f"reader: {rate:,.0f} lines/s (60 s at 1 kHz, 16 joints: {size / 1e6:.1f} MB)")

        take = ten_second_take()
        for name in ("take.gif", "take.mp4"):
            try:
                timed = [render_once(take, folder / f"{k}-{name}") for k in range(2 if quick else 3)]
            except Exception as exc:       # e.g. MP4 without imageio-ffmpeg
                print(f"render 10 s to {name[5:].upper()}: skipped: {exc}")
                continue
            secs = statistics.median(t[0] for t in timed)
            _, size, frames = timed[0]
            from puppet.export.render import DEFAULT_FPS, DEFAULT_SIZE, output_kind
            kind = output_kind(name)
            w, h = DEFAULT_SIZE[kind]
            print(f"render 10 s to {kind.upper()} ({w}x{h}, {DEFAULT_FPS[kind]:g} fps, {frames} frames): "
                  f"median {secs:.2f} s ({secs / frames * 1e3:.1f} ms a frame), {size / 1e6:.2f} MB")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
