"""What drives the puppet in `puppet live`: `--device sim|dynamixel:PORT|serial:URL|
replay:TAKE|osc:PORT|mouse`, each opened into an Input whose PoseBus the render loop reads.
An Input is what the show is driven by (passed around as `drive`); the Source
(devices.source) is what a ReaderInput's reader thread reads from the device.

The spec is parsed and its source built by devices.opener (dynamixel:PORT, serial:URL: a
real armature, calibrated by --armature FILE, or alone on the file's device.port;
replay:TAKE: a take looping at its own pace; osc:[HOST:]PORT: joints sent by OSC). What
needs the application is here:

- sim: the simulated armature, in a process of its own, served on a pseudo-terminal (on
  Windows on a TCP port of 127.0.0.1, read over socket://), moving as the character's demo
  take says: by default config/armatures/sim.toml's Dynamixel chain (devices.sim.bus) read
  through the real dynamixel-sdk; with a serial armature file, a board streaming protocol v1
  (devices.sim.serial_board) read by devices.serial_armature: the whole path, no hardware.
  With --armature and no --device, the file's [device] is the device.
- mouse: no device; the performer drags the limbs (puppet.show.mouse)."""
from __future__ import annotations

import contextlib
import threading
from dataclasses import replace
from pathlib import Path

from devices.opener import DeviceSpec, Setup, armature_source, open_source, parse_spec
from devices.reader import PoseBus, Reader, ReaderStats
from devices.swap_channels import SwapBoard
from puppet.errors import UserError
from puppet.paths import SIM_ARMATURE, demo_take_of

# SCHED_FIFO for the threads that read a device, where the system allows it (devices.realtime):
# the window's drawing and its display server must not hold the reader off the CPU
READER_PRIORITY = 10


def parse_device(text: str) -> DeviceSpec:
    try:
        return parse_spec(text)
    except ValueError as exc:
        raise UserError(f"--device {text!r}: {exc}") from None


def choose_device(spec: DeviceSpec | None, armature_path: str | None) -> DeviceSpec:
    """No --device: the armature file's own device, or the simulated armature without one."""
    if spec is not None:
        return spec
    if armature_path is None:
        return DeviceSpec("sim")
    armature = _load_armature(armature_path)
    return DeviceSpec(armature.device.kind, None)


class Input:
    """What drives the show: a running supply of poses, read from a Source in a thread or
    made by the mouse. `bus.latest()` -> (angles in `bus.joints` order, t_arrival, seq);
    `swaps` the SwapBoard of the drawings its swap sets show (devices.swap_channels)."""

    name = ""
    virtual = False               # no device: what the mouse sets, stays
    reader: Reader | None = None  # the device thread, when there is one (recording taps it)
    warnings: tuple[str, ...] = ()

    def __init__(self) -> None:
        self.bus = PoseBus()
        self.swaps = SwapBoard()

    def stats(self) -> ReaderStats | None:
        return None

    def take_news(self) -> list[str]:
        """What the device said since the last call (a firmware's "#" lines, a stream that
        does not fit the armature file): for the terminal and the HUD."""
        return []

    def close(self) -> None:
        pass


class MouseInput(Input):
    name = "mouse"
    virtual = True


class ReaderInput(Input):
    """A device read by devices.reader.Reader in its own thread. `warnings`: what the device
    found worth fixing when it opened (a servo's Return Delay Time, a slow USB latency timer)."""

    def __init__(self, name: str, reader: Reader, cleanup: contextlib.ExitStack | None = None):
        self.name, self.reader, self._cleanup = name, reader, cleanup
        self.bus, self.swaps = reader.bus, reader.swaps
        self.warnings = tuple(getattr(reader.source, "warnings", ()))

    def stats(self) -> ReaderStats:
        return self.reader.stats()

    def take_news(self) -> list[str]:
        take = getattr(self.reader.source, "take_news", None)
        return take() if take is not None else []

    def close(self) -> None:
        try:
            self.reader.stop()         # closes the source: the port is released
        finally:
            if self._cleanup is not None:
                self._cleanup.close()


def open_input(spec: DeviceSpec | None, character_path: Path, armature_path: str | None = None) -> Input:
    """spec None: the armature file's device (the simulated armature without a file)."""
    spec = choose_device(spec, armature_path)
    if spec.kind == "mouse":
        return MouseInput()
    if spec.kind == "sim":
        return open_sim(character_path, armature_path)
    return open_device(spec, character_path, armature_path)


class OpeningInput:
    """open_input in a thread of its own: the window and the character's texture are made
    while the device opens — the simulated armature's process starts a Python of its own,
    a second or more on a busy machine. result() is the Input, or raises what open_input
    raised (a bad file or port: the same one line); abandon() closes it whenever it opens.
    The armature file is read here first, so a broken one is one line before any window."""

    def __init__(self, spec: DeviceSpec | None, character_path: Path, armature_path: str | None = None):
        if armature_path is not None:
            _load_armature(armature_path)
        self._lock = threading.Lock()
        self._done = threading.Event()
        self._drive: Input | None = None
        self._error: BaseException | None = None
        self._abandoned = False
        threading.Thread(target=self._open, args=(spec, character_path, armature_path),
                         name="puppet-open-input", daemon=True).start()

    def _open(self, spec: DeviceSpec | None, character_path: Path, armature_path: str | None) -> None:
        drive: Input | None = None
        try:
            drive = open_input(spec, character_path, armature_path)
        except BaseException as exc:          # handed to result(), raised there
            self._error = exc
        with self._lock:
            self._drive = drive
            self._done.set()
            abandoned = self._abandoned
        if abandoned and drive is not None:
            drive.close()

    def result(self) -> Input:
        self._done.wait()                     # Ctrl-C interrupts the wait
        if self._error is not None:
            raise self._error
        return self._drive

    def abandon(self) -> None:
        """The caller gives up before taking the input (an error, Ctrl-C): it is closed."""
        with self._lock:
            self._abandoned = True
            drive, self._drive = (self._drive, None) if self._done.is_set() else (None, None)
        if drive is not None:
            drive.close()


def open_device(spec: DeviceSpec, character_path: Path, armature_path: str | None = None) -> Input:
    """A source devices.opener builds, read in its own thread: an armature calibrated by its
    file, a take or OSC by their own calibration (TakeError: not a take, FILE:LINE;
    DeviceError: an absent port, a UDP port taken)."""
    armature = setup = None
    if spec.kind in ("dynamixel", "serial"):
        armature_path, armature = _armature_for(spec, armature_path)
        setup = Setup(armature=armature)
    elif spec.kind == "osc":
        from rig.character import Character
        character = Character.load(character_path)
        setup = Setup(joints=character.joint_names,
                      swap_sets={s.name: s.names for s in character.swaps.swaps})
    source = open_source(spec, setup or Setup())
    calibration = armature.calibration if armature else source.calibration
    reader = Reader(source, calibration, swap_channels=armature.swap_channels if armature else None,
                    realtime=READER_PRIORITY).start()
    name = source.label + (f" ({Path(armature_path).name})" if armature is not None else "")
    return ReaderInput(name, reader)


def open_replay(path: str) -> Input:
    return open_device(DeviceSpec("replay", path), Path())


def _load_armature(path):
    from devices.armature_file import load_armature
    return load_armature(path)


def _armature_for(spec: DeviceSpec, armature_path: str | None):
    """(its path, the armature) a real armature on spec.target is calibrated by (None: the
    file's device.port)."""
    asked = f"--device {spec}"
    if armature_path is None:
        if spec.kind == "serial":
            raise UserError(f"{asked}: needs --armature FILE "
                            "(which joint each value drives, and its calibration)")
        if spec.target is None:
            raise UserError(f"{asked}: which port? give --device dynamixel:PORT, or --armature "
                            "FILE whose device.port names it (`puppet ports` lists the ports)")
        armature_path = SIM_ARMATURE      # ids 1..14 on the default character's joints
        armature = replace(_load_armature(armature_path), swaps=())   # not its simulated jaw
    else:
        armature = _load_armature(armature_path)
    if armature.device.kind != spec.kind:
        raise UserError(f"{armature_path}: device.kind is {armature.device.kind!r}, "
                        f"but --device asks for {spec.kind}")
    if not (spec.target or armature.device.port):
        raise UserError(f"{armature_path}: device.port: not set: write your adapter's port there "
                        f"(`puppet ports` lists them), or give --device {spec.kind}:PORT "
                        f"(--device sim simulates this armature)")
    return armature_path, armature


def open_sim(character_path: Path, armature_path: str | None = None, realtime: bool = True) -> Input:
    """The simulated armature (its own process, on a pty or TCP) following the character's demo
    take: the file's Dynamixel chain, or its serial board. `realtime` False: the simulator and
    the reader at normal priority (for benchmarks)."""
    from puppet.show.sim_armature import SimArmatureProcess

    path = armature_path or SIM_ARMATURE
    armature = _load_armature(path)             # a bad file is reported here, in one line
    take = demo_take_of(character_path)
    if take is not None:
        from takes.reader import read_take
        read_take(take)                         # a broken take: one line here, not in the child
    stack = contextlib.ExitStack()
    try:
        sim = SimArmatureProcess(path, take, realtime)
        stack.callback(sim.stop)
        reader = Reader(armature_source(armature, sim.port), armature.calibration,
                        swap_channels=armature.swap_channels,
                        realtime=READER_PRIORITY if realtime else None).start()
    except BaseException:
        stack.close()
        raise
    n = len(armature.joints)
    jaw = f" and {len(armature.swaps)} for the {', '.join(c.swap for c in armature.swaps)}" \
        if armature.swaps else ""
    if armature.device.kind == "dynamixel":
        name = f"sim: {n} simulated Dynamixel servos{jaw}, {armature.device.baud // 1000} kbps"
    else:
        name = f"sim: a simulated serial board, {n} channels{jaw}"
    return ReaderInput(name, reader, stack)
