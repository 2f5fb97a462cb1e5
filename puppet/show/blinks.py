"""Automatic blinks: a character's `eyes` swap set closes for a moment every 2-6 s, at random
(a regular blink looks mechanical), unless a channel drives the eyes."""
from __future__ import annotations

import random

EYES = "eyes"
EVERY_S = (2.0, 6.0)        # the gap between blinks, drawn uniformly
SHUT_S = 0.15               # how long the eyes stay shut


class Blinker:
    """Blinker(seed=None) — shape(t) is "closed" during a blink and None otherwise (the
    set's default shows); `on` switches blinking."""

    def __init__(self, seed: int | None = None, every=EVERY_S, shut: float = SHUT_S) -> None:
        self.rng = random.Random(seed)
        self.every, self.shut = every, shut
        self.on = True
        self._next: float | None = None

    def shape(self, t: float) -> str | None:
        if not self.on:
            return None
        if self._next is None:
            self._next = t + self.rng.uniform(*self.every)
        if t >= self._next + self.shut:                # the blink is over: schedule the next
            self._next = t + self.rng.uniform(*self.every)
        return "closed" if t >= self._next else None

    def toggle(self) -> str:
        self.on = not self.on
        self._next = None
        return "blinks on" if self.on else "blinks off"


class SwapChoice:
    """The drawing each swap set shows in a frame: what is on the board (a SwapBoard: the
    device's swap channels or take, the voice), with the automatic blink written on it
    where the character has eyes and the device does not drive them."""

    def __init__(self, character, board=None, seed: int | None = None) -> None:
        from devices.swap_channels import SwapBoard

        self.sets = {s.name: s for s in character.swaps.swaps}
        self.board = board if board is not None else SwapBoard()
        self.blinker = Blinker(seed)

    def choice(self, t: float):
        """The board's state, the same dict while nothing changes (the mesh's texture
        coordinates are then the same array, and nothing is recomputed)."""
        board = self.board
        eyes = self.sets.get(EYES)
        if eyes is not None and EYES not in board.device_sets:
            board.set(EYES, self.blinker.shape(t) or eyes.default)
        return board.state
