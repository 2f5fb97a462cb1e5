"""What many tests share: the repository's paths, a wait for something another thread or
process does in its own time, puppet's commands run as a user runs them, a serial board's
pseudo-terminal, the pixels a renderer draws, and the simulated Dynamixel bus served as a
show serves it. (Set-up that needs pytest — fixtures, profiles — is in conftest.py.)"""
import contextlib
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data"
CHARACTERS = ROOT / "config" / "characters"
KID_DIR = CHARACTERS / "kid"
KID = KID_DIR / "character.toml"
DEMO = KID_DIR / "demo.take.jsonl"             # the kid's demo take
STICK_DIR = DATA / "stick"
STICK = STICK_DIR / "character.toml"
SIM = ROOT / "config" / "armatures" / "sim.toml"


def wait_until(predicate, limit=30.0):
    """Poll until predicate() holds. A reader thread or a child process runs on its own time,
    so this fails only if it never happens; the limit is generous because a loaded machine
    is slow, and a passing test never waits it out."""
    end = time.monotonic() + limit
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError(f"gave up waiting after {limit:g} s")
        time.sleep(0.005)


# -- the commands, as a user runs them ---------------------------------------------------

def puppet(*args, timeout=120, **kw) -> subprocess.CompletedProcess:
    """`puppet ARGS…` in a subprocess, its output as text (`kw`: env, cwd, stdin …)."""
    return subprocess.run([sys.executable, "-m", "puppet", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, **kw)


def one_line_error(result, *words) -> str:
    """A user's error as puppet gives one: status 2, one line on stderr holding each of
    `words`, no traceback. Returns the line."""
    assert result.returncode == 2, result.stdout + result.stderr
    assert "Traceback" not in result.stdout + result.stderr, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


@contextlib.contextmanager
def puppet_prompting(*args, **kw):
    """`puppet ARGS…` running with its stdin, stdout and stderr piped, for a test that reads
    its prompts (read_until) and answers them (answer); killed if it still runs at the end."""
    proc = subprocess.Popen([sys.executable, "-m", "puppet", *map(str, args)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def read_until(proc, text) -> list[str]:
    """The lines proc writes up to and including the first that holds `text`."""
    lines = []
    while True:
        line = proc.stdout.readline()
        assert line, f"the command ended before {text!r}: {''.join(lines)} {proc.stderr.read()}"
        lines.append(line)
        if text in line:
            return lines


def answer(proc, text="\n") -> None:
    proc.stdin.write(text)
    proc.stdin.flush()


# -- a serial board's end of a pseudo-terminal ------------------------------------------

class RawPty:
    """A pseudo-terminal in raw mode, as a USB serial board looks: `port` is the name a
    program opens; write() and offer() send bytes from the board's side."""

    def __init__(self):
        import tty

        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.port = os.ttyname(self.slave)

    def write(self, data: bytes) -> None:
        """All of `data`, waiting while the pty's buffer is full (nobody reading yet)."""
        while data:
            try:
                data = data[os.write(self.master, data):]
            except BlockingIOError:
                time.sleep(0.002)

    def offer(self, data: bytes) -> None:
        """`data` if there is room, as a board streams whether anyone reads or not."""
        try:
            os.write(self.master, data)
        except BlockingIOError:
            pass

    def close(self) -> None:
        os.close(self.master)
        os.close(self.slave)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# -- drawing -------------------------------------------------------------------------------

MAGENTA = (255, 0, 255, 255)          # nowhere in the kid's picture


def render(screen, drawer, mesh, view=None, clear=MAGENTA):
    """The pixels (H, W, 3) as ints of `mesh` drawn by `drawer` (a CharacterRenderer) on a
    cleared `screen`; `view` by default the picture's pixels one to one."""
    import pygame

    from puppet.draw.view import View

    screen.renderer.draw_color = clear
    screen.renderer.clear()
    drawer.draw(mesh, View(1.0, (0.0, 0.0)) if view is None else view)
    return pygame.surfarray.array3d(screen.renderer.to_surface()).swapaxes(0, 1).astype(int)


def sdk_port_handler(path):
    """The official SDK's PortHandler on `path`, as it is but for one thing: past a packet's
    deadline it looks at the port once more before it calls the reply missing. The SDK reads
    and then checks the clock; its reads spin, so on a loaded machine the host is often
    preempted between the two, and a reply that came while it was away lay unread behind a
    timeout (puppet's own reader looks again too: devices.dynamixel_reads). A reply that
    has not come by the deadline still times out at the same time."""
    import dynamixel_sdk

    class LookingPortHandler(dynamixel_sdk.PortHandler):
        def isPacketTimeout(self):
            if self.getTimeSinceStart() > self.packet_timeout and self.ser.in_waiting:
                return False                  # here already: the next read takes it
            return super().isPacketTimeout()

    return LookingPortHandler(path)


@contextlib.contextmanager
def at_realtime(serving):
    """Enter `serving` — a simulator's serve_pty() or serve_tcp() — with the threads it starts,
    the simulated wire, on SCHED_FIFO where the system allows it (root, or an rtprio limit),
    as `puppet live` runs its simulated armature in a process of its own. A simulated servo
    answers within the host's packet timeout, a few ms; on a loaded machine a thread at normal
    priority is kept off the CPU longer than that, and the test would see a servo that does
    not answer. The host — this thread, or a `puppet` child — stays at its own priority: this
    one raised too, the SDK's reads, which spin, held the simulator up more often than the
    load did."""
    from devices.realtime import realtime_thread, restore_thread
    from puppet.show.sim_armature import WIRE_PRIORITY

    with contextlib.ExitStack() as stack:
        old = realtime_thread(WIRE_PRIORITY, threads_inherit=True)   # inherited by its threads
        try:
            served = stack.enter_context(serving)
        finally:
            restore_thread(old)
        yield served


@contextlib.contextmanager
def as_the_reader():
    """This thread, for the block, at the priority of the show's reader thread
    (puppet.show.inputs.READER_PRIORITY, SCHED_FIFO where allowed): a test that reads the
    servos itself, with a cycle's timeout of some 10 ms, reads them as `puppet live` does,
    not at the mercy of a loaded machine. Threads and processes it starts do not inherit it."""
    from devices.realtime import realtime_thread, restore_thread
    from puppet.show.inputs import READER_PRIORITY

    old = realtime_thread(READER_PRIORITY)
    try:
        yield
    finally:
        restore_thread(old)


# the bus's methods a test calls while it is served, carried out in the serving process
_BUS_CALLS = ("set_position", "follow", "drop_replies", "corrupt_crc", "inject_garbage",
              "clear_faults", "unplug", "replug")


@contextlib.contextmanager
def served_apart(bus, tcp=False):
    """Serve a simulated Dynamixel bus (devices.sim.bus) on a pty, or on 127.0.0.1 with tcp,
    from a process of its own at real-time priority where allowed, as `puppet live` serves
    its simulated armature; yields the port. For a host in this process — the SDK, a
    DynamixelArmature — which at_realtime() cannot keep from holding the simulator up: the
    two share this process's GIL, and a host preempted while holding it, on a loaded
    machine, stops a simulator of the same process however high its priority.

    The process is forked, so it starts with the bus as the test built it. While the block
    runs, the bus's own methods (set_position, drop_replies, unplug, …, servo(i).get/set and
    .table) are carried out there; afterwards the bus here has the servos' state the host
    left them in."""
    import multiprocessing

    from devices.realtime import realtime_thread
    from puppet.show.sim_armature import WIRE_PRIORITY

    here, there = multiprocessing.Pipe()
    pid = os.fork()
    if pid == 0:                              # the serving process: never back into pytest
        status = 1
        try:
            here.close()
            realtime_thread(WIRE_PRIORITY, threads_inherit=True)
            with (bus.serve_tcp() if tcp else bus.serve_pty()) as port:
                there.send(port)
                _serve_calls(bus, there)
            status = 0
        finally:
            os._exit(status)
    there.close()
    try:
        if not here.poll(30):
            raise AssertionError("the simulated bus's process did not start in 30 s")
        port = here.recv()

        def call(servo, name, *args, **kw):
            here.send((servo, name, args, kw))
            ok, value = here.recv()
            if not ok:
                raise value
            return value

        for name in _BUS_CALLS:
            setattr(bus, name, lambda *a, _name=name, **kw: call(None, _name, *a, **kw))
        bus.servo = lambda dxl_id: _RemoteServo(call, dxl_id)
        try:
            yield port
        finally:
            for name in (*_BUS_CALLS, "servo"):
                delattr(bus, name)
            for dxl_id, (table, shaft) in call(None, "state").items():
                bus.servo(dxl_id).table[:], bus.servo(dxl_id).shaft = table, shaft
    finally:
        with contextlib.suppress(OSError):
            here.send(None)
        here.close()
        os.waitpid(pid, 0)


def _serve_calls(bus, conn) -> None:
    while True:
        try:
            asked = conn.recv()
        except EOFError:                      # the test's process went away
            return
        if asked is None:
            return
        servo, name, args, kw = asked
        try:
            if name == "state":
                value = {s.get("id"): (bytes(s.table), s.shaft) for s in bus._chain}
            elif servo is None:
                value = getattr(bus, name)(*args, **kw)
            elif name == "table":
                value = bytes(bus.servo(servo).table)
            else:
                value = getattr(bus.servo(servo), name)(*args, **kw)
            conn.send((True, value))
        except Exception as exc:              # the test's mistake: raised there, in the test
            conn.send((False, exc))


class _RemoteServo:
    """bus.servo(i) while the bus is served apart: get, set and table, carried out there."""

    def __init__(self, call, dxl_id):
        self._call, self._id = call, dxl_id

    def get(self, name):
        return self._call(self._id, "get", name)

    def set(self, name, value):
        return self._call(self._id, "set", name, value)

    @property
    def table(self):
        return self._call(self._id, "table")
