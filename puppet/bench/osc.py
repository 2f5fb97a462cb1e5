"""OSC out at device rate: from a sample's arrival (Sample.t, stamped by the source as a
device stamps it) to its bundle leaving (sendto returned), and the CPU the tap adds.

A paced source hands the reader thread the kid's 14 joints at 500 samples/s (the demo
take's angles, looping); the reader calibrates, filters, publishes and calls its taps as
in `puppet live`. Runs alternate without and with an OscOut tap sending to a socket on
127.0.0.1 that never reads (a receiver's pace never reaches the sender). The CPU added is
the reader thread's CPU time spent inside the tap over wall time; the note gives, as a
cross-check, that thread's whole CPU with the tap minus without, pair by pair."""
from __future__ import annotations

import socket
import time

import numpy as np

from devices.reader import Reader
from devices.replay_source import identity_calibration
from devices.source import Sample, Source, Status
from puppet.bench import Row
from puppet.bench.stats import times_ms

RATE = 500.0                 # samples/s
LATENCY_TARGET_MS = 1.0      # p95
CPU_TARGET = 5.0             # % of a core, added by the tap at RATE


class PacedSource(Source):
    """Rows of degrees at `rate` a second, each stamped when it is handed over."""

    def __init__(self, joints, rows: np.ndarray, rate: float = RATE) -> None:
        super().__init__()
        self.channels = tuple(joints)
        self._rows = [tuple(r) for r in rows.tolist()]
        self._period = 1.0 / rate
        self._next = 0.0
        self._seq = 0

    def open(self) -> None:
        self._next = time.monotonic()
        self.status = Status.CONNECTED

    def read(self, timeout: float) -> Sample | None:
        wait = self._next - time.monotonic()
        if wait > timeout:
            time.sleep(timeout)
            return None
        if wait > 0:
            time.sleep(wait)
        self._next += self._period
        values = self._rows[self._seq % len(self._rows)]
        sample = Sample(time.monotonic(), self._seq, values)
        self._seq += 1
        self.counters.samples += 1
        return sample


def _thread_cpu(reader) -> float:
    return time.clock_gettime(time.pthread_getcpuclockid(reader._thread.ident))


def _run(joints, rows, seconds: float, out=None) -> tuple[float, float]:
    """(reader thread CPU, CPU inside the tap), each over wall time, of one run."""
    source = PacedSource(joints, rows)
    reader = Reader(source, identity_calibration(joints))
    in_tap = [0.0]
    if out is not None:
        def tap(sample, angles):
            c0 = time.thread_time()
            out.tap(sample, angles)
            in_tap[0] += time.thread_time() - c0
        reader.taps.append(tap)
    with reader:
        wall0, cpu0 = time.monotonic(), _thread_cpu(reader)
        time.sleep(seconds)
        wall, cpu = time.monotonic() - wall0, _thread_cpu(reader) - cpu0
    return cpu / wall, in_tap[0] / wall


def measure(character, demo_take, pairs: int = 5, seconds: float = 1.0) -> list[Row]:
    from puppet.osc.out import OscOut, UdpTargets
    from takes.reader import read_take

    joints = character.joint_names
    take = read_take(demo_take)
    rows = np.array([[take.q[i, take.joints.index(j)] if j in take.joints else 0.0 for j in joints]
                     for i in range(take.frames)])
    deaf = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    deaf.bind(("127.0.0.1", 0))
    latencies, in_tap, ab, sent = [], [], [], 0
    try:
        for _ in range(pairs):
            without, _ = _run(joints, rows, seconds)
            out = OscOut(UdpTargets([deaf.getsockname()]), joints, measure=True)
            with_tap, tap_cpu = _run(joints, rows, seconds, out)
            out.close()
            latencies += out.counters.latency[10:]            # past the thread's start
            sent += out.counters.sent
            in_tap.append(tap_cpu * 100)
            ab.append((with_tap - without) * 100)
    finally:
        deaf.close()
    lat_med, lat_p95 = times_ms(latencies)
    cpu = np.asarray(in_tap)
    bundle = len(OscOut(UdpTargets([]), joints).template.datagram)
    return [
        Row(f"OSC out: sample arrival → bundle sent ({RATE:.0f}/s)", lat_med, lat_p95, "ms",
            LATENCY_TARGET_MS, on_p95=True,
            note=f"{len(joints)} joints, {bundle}-byte bundles, {sent} sent in {pairs} runs of "
                 f"{seconds:g} s; Sample.t to sendto returned, in the reader thread"),
        Row(f"OSC out: CPU added ({RATE:.0f}/s)", float(np.median(cpu)), float(np.percentile(cpu, 95)),
            "% of a core", CPU_TARGET,
            note=f"the reader thread's CPU inside the tap over wall time; its whole CPU with "
                 f"the tap minus without, runs alternated: median {np.median(ab):+.1f} %"),
    ]
