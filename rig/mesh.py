"""A character's mesh in two parts, as Spine's runtimes keep SkeletonData apart from a
Skeleton: the MeshLayout, fixed for the character (what the renderer uploads once), and the
Mesh of one pose (what changes from frame to frame)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class MeshLayout:
    """What every pose of a character shares (Character.layout): built once, never changed.

    Quad q is (left[k], right[k], right[k+1], left[k+1]) of one ladder and splits into
    triangles 2q and 2q+1; quads are in draw order. Vertex indices are those of a Mesh's
    vertices.
    """

    uv: np.ndarray            # (V, 2) float64 in [0, 1]: rest position / image size, the swap
                              # sets' default drawings (a Mesh's uv says which one it shows)
    quads: np.ndarray         # (Q, 4) int32
    triangles: np.ndarray     # (2Q, 3) int32
    quad_part: np.ndarray     # (Q,) int32, index into Character.parts
    quad_kind: np.ndarray     # (Q,) int8: 0 rod, 1 radial-joint segment, 2 pin-joint half, 3 swap
    joint_radius: np.ndarray  # (J,) inner radius of radial joints, 0 for pin joints
    lengths: np.ndarray       # (P,) each part's length
    joint_parts: np.ndarray   # (J,) index of each joint in the parts

    # The overlays' figures are derived on demand: the per-frame path never pays for them.
    def bones(self, mesh: Mesh) -> np.ndarray:
        """(P, 2, 2): centre of each part's top edge and of its bottom edge, posed."""
        c, s, x, y = mesh.frames.T
        top = np.stack((x, -y), axis=1)
        bottom = np.stack((x + s * self.lengths, -(y - c * self.lengths)), axis=1)
        return np.stack((top, bottom), axis=1)

    def joint_pivots(self, mesh: Mesh) -> np.ndarray:
        """(J, 2): each joint's pivot, half way along it, posed."""
        c, s, x, y = mesh.frames[self.joint_parts].T
        half = self.lengths[self.joint_parts] / 2
        return np.stack((x + s * half, -(y - c * half)), axis=1)


class Mesh:
    """One pose of a character (Character.pose): positions in image pixels of its picture
    (x right, y down). `vertices`, `degenerate`, `joint_angles` and `world` are new arrays
    each pose; `uv` is the layout's, or the texture coordinates of the drawings the swap
    sets show in this pose (shared, never written)."""

    __slots__ = ("vertices", "uv", "degenerate", "joint_angles", "world", "_frames")

    def __init__(self, vertices: np.ndarray, uv: np.ndarray, degenerate: np.ndarray,
                 joint_angles: np.ndarray, world: np.ndarray) -> None:
        self.vertices = vertices          # (V, 2) float64, posed
        self.uv = uv                      # (V, 2) float64 in [0, 1]
        self.degenerate = degenerate      # (Q,) bool: the segment has become a triangle
        self.joint_angles = joint_angles  # (J,) pose angles after limits, radians
        self.world = world                # (2, P) complex: each part's frame, rotation r and
                                          # translation t (r·p + t), in image pixels
        self._frames: np.ndarray | None = None

    @property
    def frames(self) -> np.ndarray:
        """(P, 4): each part's frame (cos, sin, x, y) in model space (y up)."""
        if self._frames is None:
            self._frames = model_frames(self.world)
        return self._frames


def model_frames(world: np.ndarray) -> np.ndarray:
    """(P, 4) frames (cos, sin, x, y) in model space (y up) from world frames (2, P): their
    rotations and translations in image pixels (y down), each conjugated."""
    r, t = world
    return np.stack((r.real, -r.imag, t.real, -t.imag), axis=1)
