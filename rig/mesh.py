"""The posed mesh a character hands to the renderer."""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True, eq=False)
class Mesh:
    """Positions are image pixels of the character's picture (x right, y down).

    `uv`, `quads`, `triangles`, `quad_part` and `quad_kind` are the same arrays for every
    pose of a character (upload once); `vertices` and the per-pose fields are new arrays.
    Quad q is (left[k], right[k], right[k+1], left[k+1]) of one ladder and splits into
    triangles 2q and 2q+1; quads are in draw order.
    """

    vertices: np.ndarray      # (V, 2) float64, posed
    uv: np.ndarray            # (V, 2) float64 in [0, 1]: bind-pose position / image size
    quads: np.ndarray         # (Q, 4) int32
    triangles: np.ndarray     # (2Q, 3) int32
    quad_part: np.ndarray     # (Q,) int32, index into Character.parts
    quad_kind: np.ndarray     # (Q,) int8: 0 rod, 1 radial-joint segment, 2 pin-joint half
    degenerate: np.ndarray    # (Q,) bool: the segment has become a triangle
    joint_radius: np.ndarray  # (J,) inner radius of radial joints, 0 for pin joints
    joint_angles: np.ndarray  # (J,) pose angles after limits, radians
    world: np.ndarray         # (≥ P, 2) complex: each part's frame (r, t), r·p + t, in image pixels
    lengths: np.ndarray       # (P,) each part's length
    joint_parts: np.ndarray   # (J,) index of each joint in the parts

    # The overlay's figures are derived on demand: the per-frame path never pays for them.
    @cached_property
    def frames(self) -> np.ndarray:
        """(P, 4): each part's frame (cos, sin, x, y) in model space (y up)."""
        return model_frames(self.world, len(self.lengths))

    @cached_property
    def bones(self) -> np.ndarray:
        """(P, 2, 2): centre of each part's top edge and of its bottom edge."""
        c, s, x, y = self.frames.T
        top = np.stack((x, -y), axis=1)
        bottom = np.stack((x + s * self.lengths, -(y - c * self.lengths)), axis=1)
        return np.stack((top, bottom), axis=1)

    @cached_property
    def joint_pivots(self) -> np.ndarray:
        """(J, 2): each joint's pivot, half way along it."""
        c, s, x, y = self.frames[self.joint_parts].T
        half = self.lengths[self.joint_parts] / 2
        return np.stack((x + s * half, -(y - c * half)), axis=1)


def model_frames(world: np.ndarray, parts: int) -> np.ndarray:
    """(parts, 4) frames (cos, sin, x, y) in model space (y up) from the first `parts` rows
    of world frames (r, t) in image pixels (y down): each conjugated."""
    w = world[:parts]
    return np.stack((w[:, 0].real, -w[:, 0].imag, w[:, 1].real, -w[:, 1].imag), axis=1)
