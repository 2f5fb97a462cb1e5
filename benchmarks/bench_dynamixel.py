"""Dynamixel read rate and reader CPU: 16 servos on the simulated bus at an emulated
1 Mbps, Return Delay Time 0, read by DynamixelArmature through the real dynamixel-sdk.
Targets: ≥ 95 % of the wire limit, reader ≤ 10 % of one core. The SDK's own PortHandler
(which busy-waits in readPort) is measured in the same run for comparison, and so is a
bare loop of os.write/select/os.read on the pty: the most this simulated wire gives.

The wire limit and how the rate and CPU are measured: puppet.bench.dynamixel (the same
code as `puppet bench`).

    python benchmarks/bench_dynamixel.py
"""
from __future__ import annotations

import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import dynamixel_sdk  # noqa: E402

from devices.dynamixel_port import BlockingPortHandler  # noqa: E402
from devices.realtime import realtime_thread  # noqa: E402
from puppet.bench.dynamixel import (  # noqa: E402
    BAUD,
    FAST_FIRMWARE,
    SERVOS,
    SYNC_FIRMWARE,
    bare_loop,
    read_runs,
    simulated_chain,
    wire_limit_hz,
)

RUNS = 5
SECONDS = 1.5         # per run


def main() -> None:
    realtime_thread(10)               # as `puppet bench` reads: see devices.realtime
    print(f"{SERVOS} servos, emulated {BAUD} baud, Return Delay Time 0; "
          f"medians of {RUNS} runs of {SECONDS} s")
    print(f"{'read':<15} {'port handler':<30} {'cycles/s':>9} {'wire limit':>10} "
          f"{'of limit':>8} {'reader CPU':>10}  errors")
    for label, firmware, fast in (("Fast Sync Read", FAST_FIRMWARE, True), ("Sync Read", SYNC_FIRMWARE, False)):
        limit = wire_limit_hz(fast)
        with simulated_chain(firmware) as (path, _):
            for name, cls in (("BlockingPortHandler (puppet)", BlockingPortHandler),
                              ("sdk.PortHandler (busy-waits)", dynamixel_sdk.PortHandler)):
                results, errors = read_runs(path, cls, fast, RUNS, SECONDS)
                rate = statistics.median(r for r, _ in results)
                cpu = statistics.median(c for _, c in results)
                print(f"{label:<15} {name:<30} {rate:9.0f} {limit:10.0f} {rate / limit:8.0%} "
                      f"{cpu:10.0%}  {errors or '-'}")
    limit = wire_limit_hz(True)
    with simulated_chain(FAST_FIRMWARE) as (path, _):
        rate = statistics.median(bare_loop(path, SECONDS)[0] for _ in range(RUNS))
    print(f"{'Fast Sync Read':<15} {'bare os.write/os.read loop':<30} {rate:9.0f} {limit:10.0f} "
          f"{rate / limit:8.0%}")
    print("targets: ≥ 95 % of the wire limit; reader CPU ≤ 10 % of one core")


if __name__ == "__main__":
    main()
