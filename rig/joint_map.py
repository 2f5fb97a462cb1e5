"""A source's channels matched to a character's joints by name, once, when the source is
connected to the character: afterwards a sample's angles reach the character's joint order
with one gather, never through a mapping from names (docs/architecture.md §2)."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np


class JointMap:
    """JointMap(channels, joints): `map(angles)` takes angles in `channels` order to `joints`
    order. A joint no channel drives keeps its rest angle (0); a channel no joint has is left
    out (puppet.take_character.check_joints is what warns of them)."""

    def __init__(self, channels: Sequence[str], joints: Sequence[str]) -> None:
        self.channels, self.joints = tuple(channels), tuple(joints)
        at = {name: k for k, name in enumerate(self.channels)}   # a repeated name: its last channel
        source = np.array([at.get(j, -1) for j in self.joints], dtype=np.intp)
        self.identity = self.channels == self.joints
        self._source = np.maximum(source, 0)
        self._rest_at = np.flatnonzero(source < 0)
        rest = np.zeros(len(self.joints))
        rest.setflags(write=False)
        self._rest = rest

    def map(self, angles: np.ndarray) -> np.ndarray:
        """`angles` (one a channel) in joint order: `angles` itself when the orders are the
        same, else a new array."""
        if self.identity:
            return angles
        if not self.channels:
            return self._rest
        out = angles.take(self._source)
        if len(self._rest_at):
            out[self._rest_at] = 0.0
        return out
