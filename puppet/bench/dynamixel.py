"""Dynamixel read rate and reader CPU: 16 servos on the simulated bus at an emulated
1 Mbps, Return Delay Time 0, read by DynamixelArmature through the real dynamixel-sdk.

Wire limit of one cycle, 10 bits a byte on the wire:
    Fast Sync Read:  request 14 + N bytes, one reply of 8 + N·(L + 4)
    Sync Read:       request 14 + N bytes, N replies of 11 + L
    cycle = 10 · (request + replies) / baud + Σ return delays
with N servos and L = 4 bytes of Present Position.

The simulator runs in a child process, so its work and the reader's do not share a GIL,
at real-time priority where the system allows it (it stands for servos, which share a CPU
with nobody); the reader runs on the calling thread and time.thread_time() is its CPU.
Noisy buses: each servo's block is corrupted or left out with the given probability
(half and half). Under load: two processes spinning on the CPU beside the reader.
The floor: a bare loop of os.write, select and os.read on a chain of its own, nothing in
between, is the most the pty and the simulator give (the pty passes bytes on from a kernel
worker, both ways, which a busy machine keeps waiting)."""
from __future__ import annotations

import multiprocessing as mp
import time
from contextlib import contextmanager

from puppet.bench import Row, retried
from puppet.bench.stats import rates

SERVOS = 16
BAUD = 1_000_000
LENGTH = 4            # Present Position
FAST_FIRMWARE, SYNC_FIRMWARE = 46, 38
RATE_TARGET = 0.95    # of the wire limit
CPU_TARGET = 0.10     # of one core
NOISE_TARGETS = ((0.01, 0.90), (0.05, 0.75))   # (bad replies per servo, share of the clean rate)
LOAD_TARGET = 0.99    # share of the clean rate with two busy processes beside the reader
OPEN_ATTEMPTS = 5     # opens of the simulated chain before giving up (see open_armature)


def wire_limit_hz(fast: bool, n: int = SERVOS, length: int = LENGTH, baud: int = BAUD,
                  return_delay_s: float = 0.0) -> float:
    request = 14 + n
    replies = 8 + n * (length + 4) if fast else n * (11 + length)
    return 1.0 / (10.0 * (request + replies) / baud + n * return_delay_s)


def _serve(firmware: int, paths, stop, faults) -> None:
    from devices.realtime import realtime_thread
    from devices.sim.bus import SimDynamixelBus

    realtime_thread(20, threads_inherit=True)     # the servos' wire does not wait for a CPU
    bus = SimDynamixelBus(baud=BAUD, timing=True)
    for i in range(1, SERVOS + 1):
        # positions whose bytes never need stuffing, so the reply is exactly the formula's
        bus.add_servo(i, firmware=firmware, position=1000 + 37 * i, return_delay=0)
    with bus.serve_pty() as path:
        paths.put(path)
        while not stop.is_set():
            bad = faults.get()
            if bad is None:
                break
            bus.clear_faults()
            if bad:
                bus.corrupt_crc(p=bad / 2)
                bus.drop_replies(p=bad / 2)


@contextmanager
def simulated_chain(firmware: int = FAST_FIRMWARE):
    """A 16-servo chain in a child process; yields (the path of its pty, set_noise(p))
    where set_noise makes a share p of the servos' replies bad from then on."""
    ctx = mp.get_context("fork")
    paths, stop, faults = ctx.Queue(), ctx.Event(), ctx.Queue()
    sim = ctx.Process(target=_serve, args=(firmware, paths, stop, faults), daemon=True)
    sim.start()

    def set_noise(p: float) -> None:
        faults.put(p)
        time.sleep(0.05)                      # let the simulator take it before reading on

    try:
        yield paths.get(timeout=10), set_noise
    finally:
        stop.set()
        faults.put(None)
        sim.join(5)


def _open(arm, attempts: int = OPEN_ATTEMPTS) -> None:
    """arm.open(), tried again when a servo of the simulated chain missed its deadline."""
    retried(arm.open, attempts)


@contextmanager
def busy_processes(n: int = 2):
    """n processes spinning on the CPU (a render, a compile) for the length of the block."""
    ctx = mp.get_context("fork")
    stop = ctx.Event()
    procs = [ctx.Process(target=_spin, args=(stop,), daemon=True) for _ in range(n)]
    for p in procs:
        p.start()
    try:
        yield
    finally:
        stop.set()
        for p in procs:
            p.join(5)


def _spin(stop) -> None:
    while not stop.is_set():
        for _ in range(10_000):
            pass


def open_armature(path: str, port_class=None, fast: bool = True):
    from devices.dynamixel import DynamixelArmature
    from devices.dynamixel_port import BlockingPortHandler

    # The mode is set, not found out: on a busy machine the simulator, descheduled, misses
    # a reply deadline now and then, and a servo whose firmware went unread at open would
    # make the armature choose Sync Read (once, in CI, a traceback instead of the table).
    arm = DynamixelArmature(path, range(1, SERVOS + 1), BAUD, fast=fast,
                            port_class=port_class or BlockingPortHandler)
    _open(arm)
    for _ in range(50):                       # warm up
        arm.read(0.1)
    return arm


def one_run(arm, seconds: float) -> tuple[float, float]:
    """(samples per second, reader CPU share of one core) over `seconds`."""
    n = 0
    wall0, cpu0 = time.monotonic(), time.thread_time()
    while time.monotonic() - wall0 < seconds:
        if arm.read(0.1) is not None:
            n += 1
    wall, cpu = time.monotonic() - wall0, time.thread_time() - cpu0
    return n / wall, cpu / wall


def bare_loop(path: str, seconds: float) -> tuple[float, float]:
    """(cycles per second, CPU share of one core) of Fast Sync Read requests and their
    replies with nothing in between: what the pty and the simulator allow."""
    import os
    import select
    import termios
    import tty

    from devices import protocol2 as p2

    request = p2.build_packet(p2.BROADCAST_ID, p2.FAST_SYNC_READ,
                              bytes((132, 0, LENGTH, 0)) + bytes(range(1, SERVOS + 1)))
    whole = 8 + (LENGTH + 4) * SERVOS
    fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    try:
        tty.setraw(fd)
        attrs = termios.tcgetattr(fd)
        attrs[4] = attrs[5] = termios.B1000000
        termios.tcsetattr(fd, termios.TCSANOW, attrs)
        n, t0, cpu0 = 0, time.monotonic(), time.thread_time()
        while time.monotonic() - t0 < seconds:
            os.write(fd, request)
            got = 0
            while got < whole and select.select([fd], [], [], 0.02)[0]:
                got += len(os.read(fd, 4096))
            n += 1
        wall = time.monotonic() - t0
        return n / wall, (time.thread_time() - cpu0) / wall
    finally:
        os.close(fd)


def read_runs(path: str, port_class=None, fast: bool = True, runs: int = 5, seconds: float = 1.5):
    """Per run: (cycles per second, reader CPU share of one core); and the error counters."""
    arm = open_armature(path, port_class, fast)
    try:
        return [one_run(arm, seconds) for _ in range(runs)], dict(arm.counters.detail)
    finally:
        arm.close()


def conditions_runs(runs: int, seconds: float) -> dict[str, list[tuple[float, float]]]:
    """Clean, noisy and loaded runs and the bare loop's ("bare", on a chain of its own),
    interleaved run by run so that the machine's own ups and downs fall on all of them
    alike; the reading thread at real-time priority where the system allows
    (devices.realtime.realtime_thread)."""
    from devices.realtime import realtime_thread, restore_thread

    names = ["clean"] + [f"noise {p:g}" for p, _ in NOISE_TARGETS] + ["load", "bare"]
    out: dict[str, list] = {name: [] for name in names}
    with simulated_chain(FAST_FIRMWARE) as (path, set_noise), \
            simulated_chain(FAST_FIRMWARE) as (bare_path, _):
        old = realtime_thread(10)
        arm = open_armature(path)
        try:
            for _ in range(runs):
                out["clean"].append(one_run(arm, seconds))
                for p, _ in NOISE_TARGETS:
                    set_noise(p)
                    out[f"noise {p:g}"].append(one_run(arm, seconds))
                    set_noise(0.0)
                with busy_processes(2):
                    time.sleep(0.05)
                    out["load"].append(one_run(arm, seconds))
                out["bare"].append(bare_loop(bare_path, seconds))
        finally:
            arm.close()
            restore_thread(old)
    return out


def measure(runs: int = 5, seconds: float = 1.0) -> list[Row]:
    limit = wire_limit_hz(True)
    got = conditions_runs(runs, seconds)
    clean = [r for r, _ in got["clean"]]
    rate_med, rate_slow = rates(clean)
    cpu = sorted(c for _, c in got["clean"])
    cpu_med, cpu_p95 = cpu[len(cpu) // 2] * 100, cpu[-1] * 100
    bare_med, _ = rates([r for r, _ in got["bare"]])
    formula = (f"wire limit = 1 / (10·((14+N) + (8+N·(L+4))) / baud) = {limit:.0f} cycles/s "
               f"for N={SERVOS}, L={LENGTH}, baud={BAUD:,}, return delay 0")
    rows = [
        Row("Dynamixel read rate (Fast Sync Read)", rate_med / limit * 100, rate_slow / limit * 100,
            "% of wire", RATE_TARGET * 100, higher_is_better=True,
            note=f"{rate_med:.0f} cycles/s; a bare write/select/read loop with nothing in "
                 f"between, on the same pty and simulator, same run: {bare_med / limit:.1%} of "
                 f"the wire; {formula}"),
        Row("Dynamixel reader CPU", cpu_med, cpu_p95, "% of a core", CPU_TARGET * 100,
            note="time.thread_time() of the reading thread over wall time, at that rate"),
    ]
    for p, target in NOISE_TARGETS:
        share = [r / c * 100 for (r, _), c in zip(got[f"noise {p:g}"], clean)]
        med, slow = rates(share)
        rows.append(Row(f"Dynamixel rate, {p:.0%} bad replies", med, slow, "% of clean",
                        target * 100, higher_is_better=True,
                        note="each servo's reply corrupted or left out with that probability "
                             "(half each); each run against the clean run before it"))
    share = [r / c * 100 for (r, _), c in zip(got["load"], clean)]
    med, slow = rates(share)
    rows.append(Row("Dynamixel rate, two busy processes", med, slow, "% of clean", LOAD_TARGET * 100,
                    higher_is_better=True, note="two processes spinning beside the reader"))
    return rows
