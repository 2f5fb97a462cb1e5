"""Where a Fast Sync Read cycle's time goes beyond the wire: every request and reply of a
run timestamped on both sides of the simulated bus's pty (both processes read the same
CLOCK_MONOTONIC), split into

    host wake     the simulator's write of a reply -> the reader's select() returns
    host turn     select() returns -> the next request is written (read, check, write)
    to the sim    the request written -> the simulator's select() returns with it
    sim answer    the simulator has woken for it -> the emulated wire starts (its own work)
    wire          request and reply at 10 bits a byte, as a real 1 Mbps bus takes them
    sim late      when the emulated wire delivers the reply -> the simulator's write of it

The chain is puppet.bench.dynamixel's (16 servos in a child process at real-time priority,
Return Delay Time 0); the reader is DynamixelArmature, at real-time priority unless
--normal. Medians (and p90) in µs per cycle.

    python benchmarks/bench_dynamixel_gaps.py [--seconds 2] [--normal] [--busy] [--tree DIR] [--json]

--tree: the checkout whose devices/ and puppet/ are measured (default this one), so that
benchmarks/bench_dynamixel_ab.py can split old and new code's cycles in one run.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import select
import statistics
import sys
import time
import types
from pathlib import Path

if __name__ == "__main__" and "--tree" in sys.argv:
    sys.path.insert(0, sys.argv[sys.argv.index("--tree") + 1])
else:
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from puppet.bench import dynamixel as bench  # noqa: E402

PARTS = ("to the sim", "sim answer", "wire", "sim late", "host wake", "host turn", "cycle")


def _traced_sim(firmware, paths, stop, faults, log) -> None:
    """puppet.bench.dynamixel's simulator with the pty server's wake-ups and writes stamped."""
    from devices.sim import bus as sim_bus

    server = sim_bus._PtyServer
    answer, send = server._answer, server._send
    woke, sent, due = [], [], []

    def traced_select(r, w, x, timeout=None):
        ready = select.select(r, w, x, timeout)
        woke.append(time.monotonic())
        return ready

    def traced_answer(self, data, *now):
        answer(self, data, *now)
        if self._pending:
            due.append((woke[-1], self._pending[-1][0]))

    def traced_send(self, data):
        sent.append(time.monotonic())
        send(self, data)

    sim_bus.select = types.SimpleNamespace(select=traced_select)
    server._answer, server._send = traced_answer, traced_send
    try:
        bench._serve(firmware, paths, stop, faults)
    finally:
        log.put((due, sent))


def traced_run(seconds: float, realtime: bool, busy: bool) -> dict[str, list[float]]:
    from devices import dynamixel_reads
    from devices.realtime import realtime_thread, restore_thread

    ctx = mp.get_context("fork")
    paths, stop, faults, log = ctx.Queue(), ctx.Event(), ctx.Queue(), ctx.Queue()
    sim = ctx.Process(target=_traced_sim, args=(bench.FAST_FIRMWARE, paths, stop, faults, log),
                      daemon=True)
    sim.start()
    woke: list[float] = []
    wrote: list[float] = []

    def traced_select(r, w, x, timeout=None):
        ready = select.select(r, w, x, timeout)
        if ready[0]:
            woke.append(time.monotonic())
        return ready

    def traced_write(fd, data):
        wrote.append(time.monotonic())
        return os.write(fd, data)

    traced_os = types.SimpleNamespace(read=os.read, write=traced_write)
    dynamixel_reads.os, dynamixel_reads.select = traced_os, types.SimpleNamespace(select=traced_select)
    old = realtime_thread(10) if realtime else None
    try:
        arm = bench.open_armature(paths.get(timeout=10))
        try:
            for rounds in (woke, wrote):
                rounds.clear()
            if busy:
                with bench.busy_processes(2):
                    time.sleep(0.05)
                    woke.clear(), wrote.clear()
                    rate, cpu = bench.one_run(arm, seconds)
            else:
                rate, cpu = bench.one_run(arm, seconds)
        finally:
            arm.close()
    finally:
        restore_thread(old)
        dynamixel_reads.os, dynamixel_reads.select = os, select
        stop.set()
        faults.put(None)
        due, sent = log.get(timeout=10)
        sim.join(5)
    return _split(woke, wrote, due, sent, rate, cpu)


def _split(woke, wrote, due, sent, rate, cpu) -> dict[str, list[float]]:
    """Pair each request the reader wrote with the simulator's read of it, its due time
    and its reply, and the reply with the reader's wake-up; µs per cycle."""
    import bisect

    wire = 10.0 * ((14 + bench.SERVOS) + (8 + bench.SERVOS * (bench.LENGTH + 4))) / bench.BAUD
    out: dict[str, list[float]] = {k: [] for k in PARTS}
    got_times = [g for g, _ in due]
    for k in range(len(wrote) - 1):
        w = wrote[k]
        i = bisect.bisect_left(got_times, w)
        if i >= len(due) or i >= len(sent):
            break
        got, when = due[i]
        reply = sent[bisect.bisect_left(sent, when)] if bisect.bisect_left(sent, when) < len(sent) else None
        j = bisect.bisect_left(woke, reply) if reply is not None else len(woke)
        if reply is None or j >= len(woke) or woke[j] > wrote[k + 1]:
            continue                                  # a cycle that did not go the usual way
        out["to the sim"].append(got - w)
        out["sim answer"].append(when - wire - got)
        out["wire"].append(wire)
        out["sim late"].append(reply - when)
        out["host wake"].append(woke[j] - reply)
        out["host turn"].append(wrote[k + 1] - woke[j])
        out["cycle"].append(wrote[k + 1] - w)
    out["rate"], out["cpu"] = [rate], [cpu]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--normal", action="store_true", help="the reader at normal priority")
    parser.add_argument("--busy", action="store_true", help="two busy processes beside it")
    parser.add_argument("--tree", help="the checkout to measure (default: this one)")
    parser.add_argument("--json", action="store_true", help="the cycles' parts as JSON")
    args = parser.parse_args()
    got = traced_run(args.seconds, not args.normal, args.busy)
    if args.json:
        print(json.dumps(got))
        return
    limit = bench.wire_limit_hz(True)
    print(f"{got['rate'][0]:.0f} cycles/s = {got['rate'][0] / limit:.1%} of the wire limit "
          f"({limit:.0f}); reader CPU {got['cpu'][0]:.1%}; {len(got['cycle'])} cycles traced")
    for name in PARTS:
        values = sorted(got[name])
        if values:
            print(f"  {name:<12} median {statistics.median(values) * 1e6:7.1f} µs   "
                  f"mean {statistics.fmean(values) * 1e6:7.1f} µs   "
                  f"p90 {values[int(len(values) * 0.9)] * 1e6:7.1f} µs")


if __name__ == "__main__":
    main()
