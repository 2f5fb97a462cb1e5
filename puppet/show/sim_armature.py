"""The simulated armature of `--device sim`, in a process of its own.

    python -m puppet.show.sim_armature ARMATURE.toml [TAKE.jsonl]    # prints "port PATH"; stops at EOF

Like the real thing it is another machine on the end of a serial line: a child process
serves, on a pseudo-terminal (where there are none, as on Windows, on a TCP port of
127.0.0.1: PATH is then socket://127.0.0.1:PORT, which puppet opens as it would a network
bridge), the armature the file describes, moving as the character's demo take says: for a
Dynamixel file devices.sim.bus's servo chain, which `puppet live` reads through the real
dynamixel-sdk; for a serial file a board streaming protocol v1 (devices.sim.serial_board). In a
thread of the live process it would compete with the render loop for the interpreter lock
and miss its reply deadlines; in its own process it answers on time, as hardware does. It
asks for real-time priority (devices.realtime, above the reader's) where the system allows
it: the wire of a real armature does not wait for a CPU, so a busy machine — the window's
drawing beside it — must not slow the simulated one either."""
from __future__ import annotations

import contextlib
import queue
import signal
import subprocess
import sys
import threading

import numpy as np

from devices.sim.serial_board import has_ptys
from puppet.errors import UserError

START_TIMEOUT = 15.0          # s for the child to come up (a fresh interpreter)
WIRE_PRIORITY = 20            # SCHED_FIFO, above the reader's (puppet.show.inputs.READER_PRIORITY)
NORMAL_PRIORITY = "--normal-priority"


def serve(armature_path: str, take_path: str | None, say=print, wait=None) -> None:
    """Build the armature, serve it, say where ("port PATH"), then serve until `wait()`
    returns (default: until stdin closes: the live process went away or said stop)."""
    from devices.armature_file import load_armature

    armature = load_armature(armature_path)
    serving = serve_chain if armature.device.kind == "dynamixel" else serve_board
    with serving(armature, take_path) as port:
        say(f"port {port}")
        (wait or sys.stdin.read)()


@contextlib.contextmanager
def serve_chain(armature, take_path: str | None):
    """A Dynamixel chain: the file's servos, turning as the take says, round and round."""
    from devices.sim.bus import SimDynamixelBus
    from devices.sim.chain_follow import follow_take

    cal = armature.calibration
    bus = SimDynamixelBus(baud=armature.device.baud, timing=True)
    rest = list(zip(armature.ids, cal.to_raw([0.0] * len(cal)).tolist()))
    rest += [(c.id, c.value_of(c.shapes[0])) for c in armature.swaps]    # a jaw: shut
    for dxl_id, ticks in rest:
        # firmware new enough for Fast Sync Read, as on a current X-series servo
        bus.add_servo(dxl_id, position=ticks, baud=armature.device.baud, firmware=46)
    if take_path is not None:       # the servos turn as the take says, round and round
        follow_take(bus, take_path, cal, swap_channels=armature.swaps, loop=True)
    with (bus.serve_pty() if has_ptys() else bus.serve_tcp()) as port:
        yield port


@contextlib.contextmanager
def serve_board(armature, take_path: str | None):
    """A serial board streaming protocol v1: the take's angles as the raw values the
    file's calibration reads back, round and round (without a take: every channel at rest)."""
    from devices.sim.serial_board import serve_take
    from takes.format import Take
    from takes.reader import read_take

    if take_path is not None:
        take = read_take(take_path)
    else:                          # a still board: every channel at rest, 100 lines a second
        take = Take.from_arrays(armature.joints, [0.0, 0.01], np.zeros((2, len(armature.joints))))
    with serve_take(take, calibration=armature.calibration, loop=True,
                    swap_channels=armature.swaps) as board:
        yield board.path


class SimArmatureProcess:
    """Start it, read `port`, stop() it. The child is `python -m puppet.show.sim_armature`: a
    plain process of its own, whatever started the live one. `realtime` False: it keeps
    normal priority (benchmarks compare the two)."""

    def __init__(self, armature_path, take_path=None, realtime: bool = True) -> None:
        args = [sys.executable, "-m", "puppet.show.sim_armature", str(armature_path)]
        if not realtime:
            args.insert(3, NORMAL_PRIORITY)
        if take_path is not None:
            args.append(str(take_path))
        self._proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        try:
            line = _first_line(self._proc.stdout, START_TIMEOUT)
        except BaseException:   # Ctrl-C while the child starts: it must not outlive us
            self._proc.kill()
            self.stop()
            raise
        if not line.startswith("port "):
            self.stop()
            raise UserError("the simulated armature did not start (see the messages above)")
        self.port: str = line[5:].strip()

    def stop(self) -> None:
        if self._proc.stdin is not None and not self._proc.stdin.closed:
            try:
                self._proc.stdin.close()          # the child's cue to stop
            except OSError:
                pass
        try:
            self._proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            self._proc.terminate()
            self._proc.wait(timeout=2.0)
        if self._proc.stdout is not None:
            self._proc.stdout.close()


def _first_line(stream, timeout: float) -> str:
    """The stream's first line, "" if none in `timeout` s. A thread reads it: select() on a
    pipe is POSIX only."""
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: lines.put(stream.readline()), daemon=True).start()
    try:
        return lines.get(timeout=timeout)
    except queue.Empty:
        return ""


def main(argv=None) -> int:
    from devices.realtime import realtime_thread

    signal.signal(signal.SIGINT, signal.SIG_IGN)       # Ctrl-C is for the live process to handle
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == [NORMAL_PRIORITY]:
        argv = argv[1:]
    else:
        realtime_thread(WIRE_PRIORITY, threads_inherit=True)   # the threads serving the port too
    if not 1 <= len(argv) <= 2:
        print(f"usage: python -m puppet.show.sim_armature [{NORMAL_PRIORITY}] ARMATURE.toml [TAKE.jsonl]",
              file=sys.stderr)
        return 2
    try:
        serve(argv[0], argv[1] if len(argv) > 1 else None, say=lambda s: print(s, flush=True))
    except BrokenPipeError:     # the live process went away before reading the port: so do we
        sys.stdout = None       # nothing left to flush at exit either
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
