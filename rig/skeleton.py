"""The skeleton: a tree of rods and joints and the transformational chain through it.

A `Skeleton` is immutable setup data: the parts, their dimensions, how each hangs from
its parent, and the fixed vertex layout of the mesh. `place(angles)` poses it and
returns new arrays; nothing in the skeleton changes.

Every part has a frame whose origin is the centre of its top edge (the edge toward
its parent), local +y pointing toward the parent; the part extends to y = −length.
A child of a joint starts where the joint's bottom edge ends up after the joint's
rotation; a child of a rod hangs at a fixed transform in the rod's frame (the next
joint of a limb at its far end, an arm at the shoulder of the chest).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rig import transforms
from rig.joints import Bools, Complexes, Floats, pin_setup, radial_setup, radial_z, validate_radial
from rig.rods import Rod
from rig.transforms import Frame

ROD, RADIAL, PIN = "rod", "radial", "pin"
KIND_CODE = {ROD: 0, RADIAL: 1, PIN: 2}


@dataclass(frozen=True)
class Part:
    name: str
    kind: str                 # "rod" | "radial" | "pin"
    parent: int               # index of the parent part, −1 for the root
    top_width: float
    bottom_width: float
    length: float
    attach: Frame             # in the parent's frame (ignored for children of joints: they follow the joint)
    offset: tuple[float, float] = (0.0, 0.0)   # detachment, in the part's own frame
    draw: int = 0

    @property
    def is_joint(self) -> bool:
        return self.kind != ROD


class Skeleton:
    """Parts in topological order (a parent before its children)."""

    def __init__(self, parts: list[Part], segments: int) -> None:
        self.parts = tuple(parts)
        self.segments = int(segments)
        for i, p in enumerate(self.parts):
            if not -1 <= p.parent < i:
                raise ValueError(f"part {p.name!r}: its parent must come before it")
            try:
                if p.kind == RADIAL:
                    validate_radial(p.top_width, p.bottom_width, p.length)
                else:
                    Rod(p.top_width, p.bottom_width, p.length)
            except ValueError as exc:
                raise ValueError(f"part {p.name!r}: {exc}") from None
        self.joints = tuple(i for i, p in enumerate(self.parts) if p.is_joint)
        self._radial = [i for i in self.joints if self.parts[i].kind == RADIAL]
        self._pin = [i for i in self.joints if self.parts[i].kind == PIN]
        self._rods = [i for i, p in enumerate(self.parts) if p.kind == ROD]
        self._build_layout()

    # -- setup, once --------------------------------------------------------------
    def _dims(self, idx: list[int]) -> tuple[list[float], list[float], list[float]]:
        ps = [self.parts[i] for i in idx]
        return ([p.top_width for p in ps], [p.bottom_width for p in ps], [p.length for p in ps])

    def _build_layout(self) -> None:
        """The fixed vertex layout: radial joints first (they deform), then everything that
        only moves rigidly. A pin joint's upper half rides in the joint's frame and its
        lower half in the joint's end frame, so pins cost nothing per pose beyond the chain.
        Frames are indexed as parts 0..P−1, then joint end frames P..P+J−1."""
        n, parts = self.segments, self.parts
        end_frame = {j: len(parts) + k for k, j in enumerate(self.joints)}
        self._rsetup = radial_setup(*self._dims(self._radial), n) if self._radial else None
        pos = {j: k for k, j in enumerate(self.joints)}
        self._radial_pos = np.array([pos[i] for i in self._radial], dtype=np.intp)
        # Radial rows live in the pivot frame; the joint's frame has its pivot at y = −length/2.
        self._r_shift = -0.5j * np.array([parts[i].length for i in self._radial]).reshape(-1, 1, 1, 1)
        # (part, frame of each row-pair, static rows (rows, 2, 2) or None, rows)
        ladders: list[tuple[int, int, Floats | None, int]] = []
        ladders += [(i, i, None, n + 1) for i in self._radial for _ in range(2)]
        for i in self._pin:
            up, lo = pin_setup(*self._dims([i]))
            h = parts[i].length / 2
            ladders.append((i, i, up[0] + (0.0, -h), 2))       # in the joint's frame
            ladders.append((i, end_frame[i], lo[0] + (0.0, h), 2))   # in the child's frame
        ladders += [(i, i, Rod(parts[i].top_width, parts[i].bottom_width, parts[i].length).rows(), 2)
                    for i in self._rods]
        frame_of: list[int] = []          # each vertex's frame
        corners: list[tuple[int, int, int, int]] = []
        part_of: list[int] = []           # each quad's part
        static: list[Floats] = []
        row = 0
        for part, frame, rows_xy, rows in ladders:
            frame_of += [frame] * (2 * rows)
            if rows_xy is not None:
                static.append(rows_xy.reshape(-1, 2))
            corners += [(2 * (row + k), 2 * (row + k) + 1, 2 * (row + k + 1) + 1, 2 * (row + k + 1))
                        for k in range(rows - 1)]
            part_of += [part] * (rows - 1)
            row += rows
        static_xy = np.concatenate(static) if static else np.zeros((0, 2))
        self._static = static_xy[:, 0] + 1j * static_xy[:, 1]
        self._n_radial_vertices = len(self._radial) * 2 * (n + 1) * 2
        # The radial vertices numbered joint last, (side, half, row, joint): the pose works
        # them as arrays with the joints along memory, and writes them in place as they are.
        perm = np.arange(len(frame_of))
        R = len(self._radial)
        perm[: self._n_radial_vertices] = np.arange(self._n_radial_vertices).reshape(2, 2, n + 1, R) \
            .transpose(3, 1, 2, 0).ravel()
        quads = perm[np.array(corners, dtype=np.int32).reshape(-1, 4)].astype(np.int32)
        vertex_frame = np.array(frame_of, dtype=np.intp)
        vertex_frame[perm] = vertex_frame.copy()
        quad_part = np.array(part_of, dtype=np.int32)
        # Which radial half each quad belongs to (for "has become a triangle"); −1 if none.
        half = np.full(len(quads), -1, dtype=np.intp)
        half[: 2 * n * len(self._radial)] = np.repeat(np.arange(2 * len(self._radial)), n)
        # Draw order: by the part's draw key, then parent before child (the patent's lower
        # half over the upper half past the critical angle).
        order = np.lexsort((np.arange(len(quads)), quad_part, [parts[i].draw for i in quad_part]))
        self.quads = quads[order]
        self.quad_part = quad_part[order]
        self._quad_half = half[order]
        self.quad_kind = np.array([KIND_CODE[parts[i].kind] for i in self.quad_part], dtype=np.int8)
        q = self.quads
        self.triangles = np.stack((q[:, [0, 1, 2]], q[:, [0, 2, 3]]), axis=1).reshape(-1, 3)
        self.vertex_frame = np.array(vertex_frame, dtype=np.intp)
        self.lengths = np.array([p.length for p in parts])
        self._build_chain(end_frame)

    def _build_chain(self, end_frame: dict[int, int]) -> None:
        """The chain of frames as a tree of nodes (parts 0..P−1, joint ends P..P+J−1, and
        an identity at P+J), each a rigid map r·p + t in complex numbers: r₀, t₀ the fixed
        ones, a joint end's filled in per pose. World frames are found by pointer jumping:
        each round composes every node with the partial chain above it and doubles how far
        up it reaches, so a pose costs a few array operations a round and log₂(depth)
        rounds, whatever the number of joints (a Python loop a part was most of a big
        character's pose)."""
        parts = self.parts
        n = len(parts) + len(self.joints)
        up = np.full(n + 1, n, dtype=np.intp)
        r0, t0 = np.ones(n + 1, dtype=complex), np.zeros(n + 1, dtype=complex)
        for i, p in enumerate(parts):
            follows_joint = p.parent >= 0 and parts[p.parent].is_joint
            c, s_, x, y = transforms.IDENTITY if follows_joint else p.attach
            up[i] = end_frame[p.parent] if follows_joint else (p.parent if p.parent >= 0 else n)
            r0[i], t0[i] = complex(c, s_), complex(x, y) + complex(c, s_) * complex(*p.offset)
        for j, e in end_frame.items():
            up[e] = j
        rounds: list[NDArray[np.intp]] = []
        reach = up.copy()
        while (reach[:n] != n).any():
            rounds.append(reach.copy())
            reach = reach[reach]
        self._node_r0, self._node_t0, self._rounds = r0, t0, rounds
        self._ends = slice(len(parts), n)
        self._half_length = np.array([parts[j].length / 2 for j in self.joints])
        self._radial_node = np.array(self._radial, dtype=np.intp)
        self._static_frame = self.vertex_frame[self._n_radial_vertices:]

    # -- posing, every frame --------------------------------------------------------
    def world(self, angles: ArrayLike) -> tuple[Complexes, Complexes]:
        """Every node's world frame as (r, t), complex, r·p + t: the parts', then every
        joint's end frame (its child before any detachment offset). `angles` are the
        geometric joint angles, one per joint."""
        r, t = self._node_r0.copy(), self._node_t0.copy()
        turn = np.exp(1j * np.asarray(angles, dtype=float))
        # joint_end: down to the pivot, turn, down again: t = −i·h·(1 + e^{ia})
        r[self._ends], t[self._ends] = turn, -1j * self._half_length * (1.0 + turn)
        for above in self._rounds:
            r_up = r[above]
            t = t[above] + r_up * t
            r = r_up * r
        return r[:-1], t[:-1]

    def place(self, angles: ArrayLike) -> tuple[Floats, Floats, Bools]:
        """Pose: (vertices (V, 2) in world coordinates, frames (P + J, 4), has-become-a-triangle
        per quad). Points are complex x + iy here, so each vertex's frame is one multiply
        and one add, and the result is viewed as (V, 2) floats without a copy."""
        angles = np.asarray(angles, dtype=float)
        r, t = self.world(angles)
        fr = np.stack((r.real, r.imag, t.real, t.imag), axis=1)
        world = np.empty(len(self.vertex_frame), dtype=complex)
        nr = self._n_radial_vertices
        if self._rsetup is not None:     # there are radial joints
            rz, cusped = radial_z(self._rsetup, angles[self._radial_pos])
            # a radial joint's rows all ride in its own frame: one (r, t) a joint
            rj = r[self._radial_node].reshape(-1, 1, 1, 1)
            tj = t[self._radial_node].reshape(-1, 1, 1, 1)
            world[:nr].reshape(2, 2, -1, len(rz))[...] = ((rz + self._r_shift) * rj + tj).transpose(3, 1, 2, 0)
            degenerate = np.append(cusped.reshape(-1), False)[self._quad_half]
        else:
            degenerate = np.zeros(len(self.quads), dtype=bool)
        frame = self._static_frame
        world[nr:] = self._static * r[frame] + t[frame]
        return world.view(np.float64).reshape(-1, 2), fr, degenerate
