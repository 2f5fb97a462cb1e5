"""A take as the positions of a simulated Dynamixel chain (devices.sim.bus.SimDynamixelBus.follow):
the servos report exactly the recorded ticks, a jaw's the values that choose the take's swaps."""
from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

from devices.calibration import Calibration
from devices.sim.take_raw import load_take, raw_stream
from devices.swap_channels import SwapChannel
from takes.errors import TakeError
from takes.format import Take
from takes.swap_track import SwapTrack

if TYPE_CHECKING:
    from devices.sim.bus import SimDynamixelBus


def take_positions(take: Take | str | os.PathLike[str], calibration: Calibration | None = None, *,
                   speed: float = 1.0, loop: bool = False) -> Callable[[float], dict[int, int]]:
    """fn(t) -> {servo id: ticks}: the take as the positions of a Dynamixel chain, t in s
    from the start (for devices.sim.bus.SimDynamixelBus.follow). Each position is the
    sample's at or before t (held: the servos report exactly the recorded ticks)."""
    take = load_take(take)
    raw, cal, _ = raw_stream(take, calibration)
    ids = [c.id for c in cal.channels]
    servo_ids = [i for i in ids if i is not None]
    if len(servo_ids) != len(ids):
        raise TakeError(f"{take.path or 'take'}: its calibration has no Dynamixel ids; "
                        f"give the armature file")
    rows: list[dict[int, int]] = [dict(zip(servo_ids, row)) for row in raw.tolist()]
    times, period = take.t, take.loop_period

    def positions(t: float) -> dict[int, int]:
        tt = t * speed
        if loop and period > 0:
            tt %= period
        return rows[max(int(np.searchsorted(times, tt, side="right")) - 1, 0)]

    return positions


def swap_positions(take: Take | str | os.PathLike[str], swap_channels: Sequence[SwapChannel], *,
                   speed: float = 1.0,
                   loop: bool = False) -> Callable[[float], dict[int, int]]:
    """fn(t) -> {servo id: ticks} for the servos of swap channels (devices.swap_channels;
    a jaw): each at a value that chooses the shape the take's swap lines show at t (none
    before a set's first line)."""
    take = load_take(take)
    track, period = SwapTrack(take.swaps), take.loop_period
    channels = [c for c in swap_channels if c.id is not None]

    def positions(t: float) -> dict[int, int]:
        tt = t * speed
        if loop and period > 0:
            tt %= period
        state = track.at(tt)
        out: dict[int, int] = {}
        for c in channels:
            value = c.value_of(state[c.swap]) if c.swap in state else None
            if value is not None and c.id is not None:
                out[c.id] = value
        return out

    return positions


def follow_take(bus: SimDynamixelBus, take: Take | str | os.PathLike[str],
                calibration: Calibration | None = None, swap_channels: Sequence[SwapChannel] = (),
                **options: Any) -> None:
    """Let a SimDynamixelBus play the take from now (see take_positions), its swap lines
    too on the servos of `swap_channels` (swap_positions)."""
    joints = take_positions(take, calibration, **options)
    if not swap_channels:
        bus.follow(joints)
        return
    swaps = swap_positions(take, swap_channels, **options)
    bus.follow(lambda t: {**joints(t), **swaps(t)})
