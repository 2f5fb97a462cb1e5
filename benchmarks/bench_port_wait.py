"""How the Dynamixel reader waits for the servos, compared in one run: select() on the
port's file descriptor (Linux and macOS serial ports), and pyserial's own read with the
packet timeout (where there is no descriptor: Windows' COM ports, and socket:// or loop://
on every system), on the same pty; and socket:// to the same chain served over TCP on
127.0.0.1 (a network bridge, and the simulated armature on Windows). 16 servos, emulated
1 Mbps, Return Delay Time 0, Fast Sync Read; rate and reader CPU measured as
`puppet bench` does (puppet.bench.dynamixel.read_runs), the three interleaved run by run.

    python benchmarks/bench_port_wait.py
"""
from __future__ import annotations

import multiprocessing as mp
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from devices.dynamixel_port import BlockingPortHandler  # noqa: E402
from puppet.bench.dynamixel import BAUD, FAST_FIRMWARE, SERVOS, read_runs, wire_limit_hz  # noqa: E402

RUNS = 7
SECONDS = 1.5         # per run


class PyserialWaits(BlockingPortHandler):
    use_select = False


def _serve(tcp: bool, paths, stop) -> None:
    from devices.sim.bus import SimDynamixelBus

    bus = SimDynamixelBus(baud=BAUD, timing=True)
    for i in range(1, SERVOS + 1):
        bus.add_servo(i, firmware=FAST_FIRMWARE, position=1000 + 37 * i, return_delay=0)
    with bus.serve_tcp() if tcp else bus.serve_pty() as port:
        paths.put(port)
        stop.wait()


def main() -> None:
    ctx = mp.get_context("fork")
    stop = ctx.Event()
    sims, ports = [], []
    for tcp in (False, True):             # a chain a process, as puppet live serves it
        paths = ctx.Queue()
        sims.append(ctx.Process(target=_serve, args=(tcp, paths, stop), daemon=True))
        sims[-1].start()
        ports.append(paths.get(timeout=10))
    try:
        pty, url = ports
        ways = (("pty, select() on the fd", pty, BlockingPortHandler),
                ("pty, pyserial read", pty, PyserialWaits),
                ("socket://, pyserial read", url, BlockingPortHandler))
        results = {name: [] for name, _, _ in ways}
        errors = {name: {} for name, _, _ in ways}
        for _ in range(RUNS):                  # interleaved: the machine's load hits all alike
            for name, port, cls in ways:
                out, errs = read_runs(port, cls, True, 1, SECONDS)
                results[name] += out
                for k, v in errs.items():
                    errors[name][k] = errors[name].get(k, 0) + v
    finally:
        stop.set()
        for sim in sims:
            sim.join(5)
    limit = wire_limit_hz(True)
    print(f"{SERVOS} servos, emulated {BAUD} baud, Fast Sync Read; medians of {RUNS} runs of {SECONDS} s")
    print(f"{'wait':<28} {'cycles/s':>9} {'of limit':>8} {'reader CPU':>10}  errors")
    for name, _, _ in ways:
        rate = statistics.median(r for r, _ in results[name])
        cpu = statistics.median(c for _, c in results[name])
        print(f"{name:<28} {rate:9.0f} {rate / limit:8.0%} {cpu:10.0%}  {errors[name] or '-'}")
    print(f"wire limit {limit:.0f} cycles/s; targets: >= 85 % of it, reader CPU <= 30 % of one core")


if __name__ == "__main__":
    main()
