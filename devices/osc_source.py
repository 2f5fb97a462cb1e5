"""`--device osc:PORT`: joints driven by OSC messages, so a phone app, TouchDesigner or
another puppet (`--osc-out`) can move the puppet.

Each datagram (one message or a bundle) that sets at least one joint is one Sample: the
address scheme is the one `--osc-out` sends, `/puppet/joint/<name> <degrees>` (an int or a
float); a joint a datagram leaves out keeps its last angle. `/puppet/t` (the sender's time)
is accepted and not used. `/puppet/swap/<set> <shape>` chooses a drawing of one of the
character's swap sets (a shape's name, or its index in the character file's order): a
datagram that does is a Sample too, and the set's shape goes on the reader's swap board
(`swap_state()`), so it is drawn, recorded and sent on as an armature's would be. Show-control addresses (`/puppet/record` …) go to `control` when
one is attached. Everything else is counted in `counters` and ignored: packets that are not
OSC ("bad packet") or hold no message ("empty"), unknown addresses or joints ("address"), wrong or missing arguments
("type"). The port is bound to 127.0.0.1 unless another address is named.

Calibration-free: a channel's raw value is its angle in millidegrees (ints, as a device's
raw values are; a take records them with the calibration that turns them back), unfiltered,
unclamped (the character's limits apply)."""
from __future__ import annotations

import time
from socket import socket as UdpSocket
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

from devices.calibration import Calibration, ChannelCalibration
from devices.osc_net import LOOPBACK, bind_udp, is_number, messages, parse_endpoint, receive
from devices.source import Sample, Source, Status

if TYPE_CHECKING:
    from devices.opener import Setup

JOINT_PREFIX = "/puppet/joint/"
SWAP_PREFIX = "/puppet/swap/"
TIME_ADDRESS = "/puppet/t"
MILLI = 1000                   # raw units a degree
MAX_DEGREES = 100_000.0        # past this a value is a sender's bug, not a pose

# control(address, args, sender, sock): show control received on this port
ControlSink = Callable[[str, list[Any], tuple[str, int], object], bool]


def millidegree_calibration(joints: Sequence[str]) -> Calibration:
    return Calibration(tuple(ChannelCalibration(joint=j, rest=0.0, raw_range=(0.0, MILLI),
                                                angle_range=(0.0, 1.0)) for j in joints))


class OscSource(Source):
    """OscSource(port, joints, host="127.0.0.1", swap_sets=None): `joints` the character's,
    in channel order; `swap_sets` its swap sets, {set: (shape, …)}."""

    kind = "osc"

    def __init__(self, port: int, joints: Sequence[str], host: str = LOOPBACK,
                 swap_sets: Mapping[str, Sequence[str]] | None = None) -> None:
        super().__init__()
        self.host, self.port = host, int(port)
        self.port_name = f"{host}:{self.port}"
        self.channels = tuple(joints)
        self.calibration = millidegree_calibration(self.channels)
        self.control: ControlSink | None = None
        self.last_error = ""
        self._index = {j: k for k, j in enumerate(self.channels)}
        self._values = [0] * len(self.channels)
        self.swap_sets = {k: tuple(v) for k, v in (swap_sets or {}).items()}
        self._swaps: Mapping[str, str] = {}
        self._sock: UdpSocket | None = None
        self._seq = 0

    @classmethod
    def from_spec(cls, target: str | None, setup: Setup) -> OscSource:
        """`osc:[HOST:]PORT` (HOST default 127.0.0.1): the character's joints and swap sets."""
        host, port = parse_endpoint(target or "")
        return cls(port, setup.joints, host, swap_sets=setup.swap_sets)

    @property
    def address(self) -> str:
        return self.port_name

    def open(self) -> None:
        if self._sock is None:
            self._sock = bind_udp(self.host, self.port, f"osc:{self.port}")   # DeviceError
        self.status = Status.CONNECTED

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None
        super().close()

    @property
    def socket(self) -> UdpSocket | None:
        return self._sock

    def read(self, timeout: float) -> Sample | None:
        deadline = time.monotonic() + timeout
        while self._sock is not None:
            try:
                got = receive(self._sock, deadline - time.monotonic())
            except (OSError, ValueError) as exc:    # closed under us, or a socket fault
                self._error("socket", exc)
                return None
            if got is None:
                return None
            t = time.monotonic()
            if self.take(*got):
                sample = Sample(t, self._seq, tuple(self._values))
                self._seq += 1
                self.counters.samples += 1
                return sample
            if time.monotonic() >= deadline:
                return None
        return None

    def take(self, data: bytes, sender: tuple[str, int]) -> bool:
        """Apply one datagram; True when it set a joint."""
        try:
            batch = list(messages(data))
        except Exception as exc:       # python-osc raises ParseError, and worse on crafted bytes
            self._error("bad packet", exc)
            return False
        if not batch:                  # an empty bundle, or one python-osc read nothing from
            self._error("empty", "a datagram without messages")
        moved = False
        for msg in batch:
            moved |= self._message(msg.address, list(msg.params), sender)
        return moved

    def swap_state(self) -> Mapping[str, str]:
        """The swap sets chosen so far (the reader puts them on its board)."""
        return self._swaps

    def _swap(self, address: str, args: list[Any]) -> bool:
        name = address[len(SWAP_PREFIX):]
        shapes = self.swap_sets.get(name)
        if shapes is None:
            self._error("address", f"no swap set {name!r:.40}")
            return False
        shape = args[0] if len(args) == 1 else None
        if isinstance(shape, int) and not isinstance(shape, bool) and 0 <= shape < len(shapes):
            shape = shapes[shape]
        if shape not in shapes:
            self._error("type", f"{address} expects one of {', '.join(shapes)} (or 0-{len(shapes) - 1}), "
                                f"got {args!r:.60}")
            return False
        if self._swaps.get(name) != shape:
            self._swaps = {**self._swaps, name: shape}     # replaced whole: read from another thread
        return True

    def _message(self, address: str, args: list[Any], sender: tuple[str, int]) -> bool:
        if address.startswith(SWAP_PREFIX):
            return self._swap(address, args)
        if address.startswith(JOINT_PREFIX):
            k = self._index.get(address[len(JOINT_PREFIX):])
            if k is None:
                self._error("address", f"no joint {address[len(JOINT_PREFIX):]!r}")
                return False
            if len(args) != 1 or not is_number(args[0]) or not abs(args[0]) <= MAX_DEGREES:
                self._error("type", f"{address} expects one number of degrees, got {args!r:.60}")
                return False
            self._values[k] = int(round(args[0] * MILLI))
            return True
        if address == TIME_ADDRESS:
            return False
        if self.control is not None and self.control(address, args, sender, self._sock):
            return False
        self._error("address", f"unknown address {address!r:.60}")
        return False

    def _error(self, kind: str, what: object) -> None:
        self.counters.count(kind)
        self.last_error = f"{kind}: {what}"
