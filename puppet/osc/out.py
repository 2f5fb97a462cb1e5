"""`--osc-out HOST:PORT`: every pose as one OSC bundle per sample — at device rate, from
the reader thread where the recorder taps it; at frame rate with the mouse alone.

The bundle: `/puppet/joint/<name> <degrees>` (float32) for each joint of the source, then
`/puppet/t <seconds>` (float64, the sample's time since the first one sent), then
`/puppet/swap/<set> <shape>` (a string) for each swap set of the character, the drawing it
shows as of that sample (the device's swap channels chose it in that sample; the voice and
the blinks as they last did). The swap messages are encoded once a shape, and a sample's
bundle is the filled joint part and the messages of the shapes shown. UDP, sent
non-blocking: a receiver that is absent, slow or gone never slows the show; a datagram the
system could not take is a counted drop."""
from __future__ import annotations

import socket
import time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from pythonosc.parsing import osc_types

from devices.osc_source import JOINT_PREFIX, SWAP_PREFIX, TIME_ADDRESS  # what `osc:PORT` reads
from puppet.osc.bundle import BundleTemplate, encode_message


@dataclass
class SendCounters:
    sent: int = 0
    dropped: int = 0
    last_error: str = ""
    latency: list = field(default_factory=list)   # arrival -> sent (s), when measuring


class UdpTargets:
    """Where datagrams go: (host, port) pairs, names resolved once here (a lookup at device
    rate could block), one non-blocking socket a family."""

    def __init__(self, targets: Sequence[tuple[str, int]]) -> None:
        self.addresses: list[tuple[socket.socket, tuple]] = []
        self._socks: dict[int, socket.socket] = {}
        for host, port in targets:
            info = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)[0]   # gaierror
            family, addr = info[0], info[4]
            if family not in self._socks:
                sock = socket.socket(family, socket.SOCK_DGRAM)
                sock.setblocking(False)
                self._socks[family] = sock
            self.addresses.append((self._socks[family], addr))
        self.counters = SendCounters()

    def send(self, data) -> None:
        c = self.counters
        for sock, addr in self.addresses:
            try:
                sock.sendto(data, addr)
                c.sent += 1
            except OSError as exc:       # BlockingIOError: the buffer is full; others: no route
                c.dropped += 1
                c.last_error = f"{addr[0]}:{addr[1]}: {exc.strerror or type(exc).__name__}"

    def close(self) -> None:
        for sock in self._socks.values():
            sock.close()
        self._socks.clear()
        self.addresses.clear()


class SwapMessages:
    """The bundle elements of `/puppet/swap/<set> <shape>`, one a shape, encoded once;
    tail(state) the elements of a state's shapes (the set's default where it has none),
    kept while the state is the same dict."""

    def __init__(self, swap_specs=()) -> None:
        self.sets = tuple((s.name, s.default) for s in swap_specs)
        self._element = {(s.name, shape): _element(SWAP_PREFIX + s.name, shape)
                         for s in swap_specs for shape in s.names}
        self._last: tuple[object, bytes] = (None, b"")

    def tail(self, state) -> bytes:
        if state is self._last[0]:
            return self._last[1]
        element = self._element
        tail = b"".join(element.get((name, state.get(name, default))) or element[name, default]
                        for name, default in self.sets)
        self._last = (state, tail)
        return tail


def _element(address: str, text: str) -> bytes:
    data = encode_message(address, [("s", text)])[0]
    return osc_types.write_int(len(data)) + data


class OscOut:
    """OscOut(targets, joints, swaps=None, swap_specs=()): `tap(sample, angles)` is a reader
    tap (radians in `joints` order); `pose(angles, t)` sends the render loop's pose (the
    mouse; radians in `joints` order, the character's). `swaps`: the SwapBoard whose states go out with each pose, for the swap
    sets `swap_specs` (the character's, rig.swaps.SwapSpec)."""

    label = "osc out"

    def __init__(self, targets: UdpTargets, joints: Sequence[str], measure: bool = False,
                 swaps=None, swap_specs=()) -> None:
        self.targets, self.joints = targets, tuple(joints)
        self.template = BundleTemplate([(JOINT_PREFIX + j, [("f", None)]) for j in self.joints]
                                       + [(TIME_ADDRESS, [("d", None)])])
        self.measure = measure
        self.swaps, self.swap_messages = swaps, SwapMessages(swap_specs)
        self._t0: float | None = None

    @property
    def counters(self) -> SendCounters:
        return self.targets.counters

    def renamed(self, joints: Sequence[str]) -> "OscOut":
        """The same targets, other joints (the mouse's, after a switch of character)."""
        return OscOut(self.targets, joints, self.measure, self.swaps, ())

    def set_character(self, character) -> None:
        """Another character's swap sets (after a switch of character)."""
        self.swap_messages = SwapMessages(character.swaps.swaps)

    def tap(self, sample, angles: np.ndarray) -> None:
        self.send(np.degrees(angles), sample.t)

    def pose(self, angles: np.ndarray, t: float) -> None:
        self.send(np.degrees(angles), t)

    def send(self, degrees, t: float) -> None:
        if self._t0 is None:
            self._t0 = t
        data = self.template.fill(degrees, (t - self._t0,))
        if self.swap_messages.sets:
            data = data + self.swap_messages.tail(self.swaps.state if self.swaps is not None else {})
        self.targets.send(data)
        if self.measure:
            self.counters.latency.append(time.monotonic() - t)

    def close(self) -> None:
        self.targets.close()
