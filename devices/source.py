"""The interface every input implements, and the sample it produces."""
from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Self

if TYPE_CHECKING:
    from devices.opener import Setup


class Status(str, enum.Enum):
    CONNECTED = "connected"
    RECONNECTING = "reconnecting"
    CLOSED = "closed"


@dataclass(frozen=True, slots=True)
class Sample:
    t: float                          # time.monotonic() when the data arrived
    seq: int                          # 0, 1, 2 … per source
    values: tuple[float | None, ...]  # raw channel values in channel order (a device's are ints);
                                      # None: no answer this cycle


@dataclass(slots=True)
class Counters:
    samples: int = 0
    errors: int = 0          # dropped or bad frames, stale channels
    reconnects: int = 0
    detail: dict[str, int] = field(default_factory=dict)   # errors by kind: "crc", "timeout", …

    def count(self, kind: str, n: int = 1) -> None:
        self.errors += n
        self.detail[kind] = self.detail.get(kind, 0) + n


class Source:
    """open(), read(timeout) -> Sample | None (blocks at most timeout s), close().

    Faults are data: read() never raises for a device fault; it counts it in
    `counters` and moves `status` to reconnecting when the device went away."""

    kind: ClassVar[str] = ""      # how a device spec and a take's header name it ("dynamixel")
    channels: tuple[str, ...] = ()
    status: Status = Status.CLOSED
    uses_raw = True               # its values are a device's raw channel values (a take keeps them)

    def __init__(self) -> None:
        self.counters = Counters()
        self.status = Status.CLOSED

    @classmethod
    def from_spec(cls, target: str | None, setup: Setup) -> Source:
        """The source a device spec names (devices.opener): `target` the part after the kind."""
        raise NotImplementedError(f"{cls.__name__} is not opened from a device spec")

    def open(self) -> None:
        raise NotImplementedError

    def read(self, timeout: float) -> Sample | None:
        raise NotImplementedError

    def close(self) -> None:
        self.status = Status.CLOSED

    @property
    def address(self) -> str | None:
        """The port, URL or endpoint it reads, where it has one."""
        return None

    @property
    def label(self) -> str:
        """How the HUD and the run's last line name it: its kind and address."""
        return f"{self.kind} {self.address}" if self.address is not None else self.kind

    def device_info(self) -> dict[str, Any]:
        """The device as a take's header names it: its kind, and its address when it has one."""
        info: dict[str, Any] = {"kind": self.kind}
        if self.address is not None:
            info["port"] = self.address
        return info

    def __enter__(self) -> Self:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
