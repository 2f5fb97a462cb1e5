"""A skeleton's pose as a fixed plan of whole-array steps, built once per character.

`Skeleton.place` says what a pose is, step by step (pointer-jumping rounds for the chain,
radial_z per joint batch, then the frames); it is what a character's texture coordinates
are made from. `PosePlan.place` computes the same vertices with as few numpy calls as it
can, because on a small character each call's overhead (about a microsecond), not the
arithmetic, is the cost of a pose (docs/architecture.md §6: 50 µs fixed + 1.5 µs a joint). What is
fixed per character — index arrays, each radial vertex's constants as tables, the swap
corners as rigid points, the scratch arrays a pose writes into — is worked out here once.

The chain without rounds: every node's world rotation is (the product of the fixed
rotations above it) · e^{i·(sum of the joint angles above it)}, and its world translation
the sum over its ancestors a of r_world(parent of a) · t_a. Both sums over ancestors are
one cumulative sum along an Euler tour of the tree (+value on entering a node, −value on
leaving it), so the chain costs the same dozen calls at any depth. The sums differ from
composing frame by frame only by rounding (well under 1e-9 px on a 200-joint character).

The radial joints: every quantity of joints.radial_z that is affine in a joint's |angle|
(where each row lies along its half's outer path, how far along the arc it may go, half
the angle) is one row of a table K·|a| + C, so it costs two calls for all joints together;
the sines and cosines a pose needs — the chain's rotations, each outer row's turn on the
arc, each joint's whole turn — are one cos and one sin over one array.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rig.skeleton import Skeleton


def _tour(up: np.ndarray) -> list[tuple[int, int]]:
    """(node, +1 entering | −1 leaving) in depth-first order over the tree `up` (−1: a root)."""
    children: list[list[int]] = [[] for _ in up]
    roots: list[int] = []
    for n, p in enumerate(up.tolist()):
        (children[p] if p >= 0 else roots).append(n)
    events: list[tuple[int, int]] = []
    stack = [(n, 1) for n in reversed(roots)]
    while stack:
        n, sign = stack.pop()
        events.append((n, sign))
        if sign > 0:
            stack.append((n, -1))
            stack += [(c, 1) for c in reversed(children[n])]
    return events


def _node_tree(sk: Skeleton) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The chain's nodes as a tree: each node's parent (−1: a root), fixed rotation and
    translation in its parent's frame (model space).

    Nodes: parts 0..P−1, joint ends P..P+J−1, radial pivots P+J..P+J+R−1, each joint end's
    tail P+J+R..P+J+R+J−1 (the end's own step down, −i·h·e^{ia}, as a node of its own, so
    that every node's translation is its parent's rotation times a constant)."""
    parts, joints, radial = sk.parts, sk.joints, list(sk._radial)
    P, J = len(parts), len(joints)
    tails = P + J + len(radial)
    N = tails + J
    jpos = {j: k for k, j in enumerate(joints)}
    up = np.full(N, -1, dtype=np.intp)
    for i, p in enumerate(parts):
        if p.parent >= 0:
            up[i] = tails + jpos[p.parent] if parts[p.parent].is_joint else p.parent
    up[P: P + J] = joints
    up[P + J: tails] = radial
    up[tails:] = np.arange(P, P + J)
    r0 = np.ones(N, dtype=complex)
    t0 = np.zeros(N, dtype=complex)
    r0[: P + J], t0[: P + J] = sk._node_r0[:-1], sk._node_t0[:-1]
    end_k = -1j * sk._half_length                     # a joint end: t = −i·h·(1 + e^{ia})
    t0[P: P + J] = end_k
    t0[tails:] = end_k
    t0[P + J: tails] = -0.5j * np.array([parts[i].length for i in radial])   # the pivot, half way along
    return up, r0, t0


class PosePlan:
    """Built from a skeleton and any extra rigid points (a character's swap corners);
    `place(angles)` returns new arrays every call. It works in scratch arrays of its own,
    so one plan poses in one thread at a time (a Character keeps a plan for each thread
    that poses it)."""

    def __init__(self, sk: Skeleton, extra_z: Sequence[complex] | np.ndarray = (),
                 extra_part: Sequence[int] | np.ndarray = (), quad_half: np.ndarray | None = None):
        P, J, R = len(sk.parts), len(sk.joints), len(sk._radial)
        self._p, self._j = P, J
        up, r0, t0 = _node_tree(sk)
        self._n = len(up)
        self._setup_chain(up, r0, t0)
        # rigid vertices: rods, pins, swap corners, each riding one node's frame (a pin's
        # lower half rides its joint's end, whole only with the end's tail)
        self._rigid = np.concatenate((sk._static, np.asarray(extra_z, dtype=complex))).conj()
        frame = np.concatenate((sk._static_frame, np.asarray(extra_part, dtype=np.intp)))
        tails = P + J + R                                 # the joint ends' tails (_node_tree)
        self._rigid_frame = np.where((frame >= P) & (frame < P + J), frame - P + tails, frame)
        self._nr = sk._n_radial_vertices
        self._v = self._nr + len(self._rigid)
        half = sk._quad_half if quad_half is None else np.asarray(quad_half)
        # the cusped flags are laid out (half, joint), behind them one False for the quads
        # of no radial joint
        self._quad_half = np.where(half < 0, 2 * R, (half % 2) * R + half // 2).astype(np.intp)
        self._q = len(half)
        # scratch: the one array of angles whose sine and cosine a pose takes (the chain's
        # running sums of the joint angles, then the radial joints')
        n_sums = len(self._angle_ev) + 1
        self._setup_radial(sk, R)
        self._x = np.zeros(n_sums + self._n_trig)
        self._e = np.zeros(len(self._x), dtype=complex)
        self._e_cos, self._e_sin = self._e.real, self._e.imag
        self._sums = self._x[:n_sums]                 # [0] stays 0: the sentinel's and the roots'
        self._rot = self._e[:n_sums]
        if R:
            self._setup_radial_views(n_sums)

    def _setup_chain(self, up: np.ndarray, r0: np.ndarray, t0: np.ndarray) -> None:
        """The Euler tour of the node tree (_node_tree) and what a pose sums along it: where
        each joint's angle enters and leaves the running sum, each node's fixed rotation, and
        the walk's terms of the translations."""
        N, P, J = len(up), self._p, self._j
        # each node's product of the fixed rotations from the root; behind them a sentinel
        # (rotation 1) for the roots' parent
        fixed = np.ones(N + 1, dtype=complex)
        events = _tour(up)
        angle_ev: list[int] = []
        angle_sign: list[float] = []
        node_pos = np.zeros(N + 1, dtype=np.intp)
        for n, sign in events:
            if sign > 0:
                fixed[n] = fixed[up[n]] * r0[n] if up[n] >= 0 else r0[n]
            if P <= n < P + J:
                angle_ev.append(n - P)
                angle_sign.append(-float(sign))      # image space: y down, turns clockwise
            if sign > 0:
                node_pos[n] = len(angle_ev)
        node_pos[N] = 0
        self._angle_ev = np.array(angle_ev, dtype=np.intp)
        self._angle_sign = np.array(angle_sign)
        self._node_pos = node_pos
        # the chain is worked in image pixels (y down): each constant conjugated, each
        # angle negated, so the vertices come out as the renderer takes them
        fixed, t0 = fixed.conj(), t0.conj()
        self._fixed = fixed
        # the walk's terms, ±r_world(parent)·t0, as (where the parent's angle sum is) ·
        # (±its fixed rotation · t0)
        last = max(k for k, (_, s) in enumerate(events) if s > 0)
        walk = np.array([n for n, _ in events[: last + 1]], dtype=np.intp)
        walk_sign = np.array([s for _, s in events[: last + 1]], dtype=float)
        parent = np.where(up < 0, N, up)[walk]
        # one gather for both: each node's rotation, then each walk term's
        self._rot_at = np.concatenate((node_pos, node_pos[parent]))
        self._walk_k = walk_sign * fixed[parent] * t0[walk]
        entry = np.zeros(N, dtype=np.intp)
        for k, (n, s) in enumerate(events[: last + 1]):
            if s > 0:
                entry[n] = k
        self._entry = entry

    def _setup_radial(self, sk: Skeleton, R: int) -> None:
        """The radial constants laid out joint last, (…, R): every per-frame array operation
        then runs along the joints in memory, whatever the (small) numbers of halves, rows
        and sides in front of it."""
        self._r = R
        n1 = sk.segments + 1
        self._rows = n1
        self._n_trig = (2 * n1 + 1) * R if R else 0
        if not R:
            return
        su = sk._rsetup
        assert su is not None
        first = self._p + self._j
        self._pivots = slice(first, first + R)             # the pivot nodes, in joint order
        self._radial_pos = np.asarray(sk._radial_pos)
        self._all_radial = bool(np.array_equal(self._radial_pos, np.arange(self._j)))
        r = su.r[:, 0, 0]
        straight = su.straight[:, :, 0].T                                   # (2 halves, R)
        arc_from = su.arc_from[:, :, 0].T
        ramp = su.ramp[None, :, None]                                       # (1, rows, 1)
        # the affine table, rows (…, R): s, each outer row's distance along its half's
        # path, ramp·(straight + r·a/2); o, how far past the arc's start it is, s − arc_from;
        # the bounds of o on the arc, 0 and r·a/2 (the arc's length a half); then a/2. The
        # lower half's s, o and bounds are shifted by r·a/2, the upper half's arc, so that
        # o/r is the row's whole turn (the lower half starts turned by a/2).
        half_arc = 0.5 * r
        shift = np.array([0.0, 1.0])[:, None, None] * half_arc              # (2, 1, R)
        s_c = np.broadcast_to(ramp * straight[:, None], (2, n1, R))
        s_k = ramp * half_arc + shift
        k = np.concatenate((np.broadcast_to(s_k, (2, n1, R)).reshape(-1, R),
                            np.broadcast_to(s_k, (2, n1, R)).reshape(-1, R),
                            np.broadcast_to(shift, (2, n1, R)).reshape(-1, R),
                            np.broadcast_to(shift + half_arc, (2, n1, R)).reshape(-1, R), np.full((2, R), 0.5)))
        c = np.concatenate((s_c.reshape(-1, R), (s_c - arc_from[:, None]).reshape(-1, R),
                            np.zeros((4 * n1 + 2, R))))
        # (the table is of −|a|, which is also where e^{−i·|a|}, the inner side's lower
        # half's turn in image space, is taken)
        self._k, self._c = np.ascontiguousarray(-k), np.ascontiguousarray(c)
        self._ones = np.ones(R)
        self._minus = -self._ones
        self._y = np.empty_like(self._k)
        rows = 2 * n1
        self._y_s = self._y[:rows].reshape(2, n1, R)
        self._y_o = self._y[rows: 2 * rows].reshape(2, n1, R)
        # (the bounds row by row: numpy's calls on arrays of one shape cost less than broadcasting)
        self._y_lo = self._y[2 * rows: 3 * rows].reshape(2, n1, R)
        self._y_hi = self._y[3 * rows: 4 * rows].reshape(2, n1, R)
        self._y_half = self._y[4 * rows:]                                  # (2, R): a/2, twice
        self._on = np.empty((2, n1, R))
        self._inv_rad = np.ascontiguousarray(np.broadcast_to(-1.0 / r, (2, n1, R)))   # image space:
                                                  # the arc turns clockwise
        self._rad = np.ascontiguousarray(np.broadcast_to(r, (2, R)))
        self._straight = np.ascontiguousarray(straight)
        self._eps = np.ascontiguousarray(su.cusp_eps[:, :, 0].T)           # (2, R)
        self._frac = su.frac[:, :, None]                                    # (2, rows, 1)
        self._tan = np.empty((2, R))
        self._short = np.empty((2, R))
        self._short_rows = self._short[:, None]
        self._cusped = np.zeros(2 * R + 1, dtype=bool)
        self._cus = self._cusped[: 2 * R].reshape(2, R)
        self._cus_up, self._cus_lo = self._cus
        self._both = np.empty(R, dtype=bool)
        self._neg = np.empty(R, dtype=bool)
        self._sign = np.empty(R)
        dist = np.empty((2, 2, n1, R))                      # (side, half, row, joint)
        self._dist, self._dist_in = dist, dist[1]
        w = np.empty((2, 2, n1, R), dtype=complex)
        self._w, self._w_out, self._w_in_lo, self._w_swapped = w, w[0], w[1, 1], w[::-1]
        # the middle edge: the lower half's first row, the upper half's last
        self._mid_out, self._mid_out_up = w[0, 1, 0], w[0, 0, n1 - 1]
        self._mid_in, self._mid_in_up = w[1, 1, 0], w[1, 0, n1 - 1]
        # (2 sides, 2 halves, 1, R): the side's start and direction in each half
        self._start = np.ascontiguousarray(su.start[:, :, 0, :].transpose(2, 1, 0).conj())[:, :, None]
        self._dir = np.ascontiguousarray(su.direction[:, :, 0, :].transpose(2, 1, 0).conj())[:, :, None]

    def _setup_radial_views(self, at: int) -> None:
        """Where the radial angles lie in the sine-and-cosine array: each outer row's turn
        (2 halves, rows, R), then each joint's −|a|."""
        R, n1 = self._r, self._rows
        self._turn_x = self._x[at: at + 2 * n1 * R].reshape(2, n1, R)
        self._turn = self._e[at: at + 2 * n1 * R].reshape(2, n1, R)
        self._neg_abs = self._x[at + 2 * n1 * R:]
        self._whole = self._e[at + 2 * n1 * R:]

    def place(self, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(vertices (V, 2) in image pixels (y down), every node's world frame in image pixels
        as (2, nodes): rotations r, translations t, the parts first (rig.mesh.model_frames
        turns them into model space), and has-become-a-triangle per quad) for the geometric joint angles, each in [−π, π] or NaN."""
        bad = self._angle_sums(angles)
        if self._r:
            th = angles if self._all_radial else angles.take(self._radial_pos)
            self._radial_angles(th)
        np.cos(self._x, out=self._e_cos)
        np.sin(self._x, out=self._e_sin)
        rt = self._frames()
        if bad is not None:
            self._spoil(rt, bad)
        out = np.empty(self._v, dtype=complex)
        nr = self._nr
        rigid = out[nr:]
        at = rt.take(self._rigid_frame, axis=1)
        np.multiply(at[0], self._rigid, out=rigid)
        np.add(rigid, at[1], out=rigid)
        if self._r:
            self._radial(th, rt, out[:nr].reshape(2, 2, self._rows, self._r))
            degenerate = self._cusped.take(self._quad_half)
        else:
            degenerate = np.zeros(self._q, dtype=bool)
        return out.view(np.float64).reshape(-1, 2), rt, degenerate

    def _angle_sums(self, angles: np.ndarray) -> np.ndarray | None:
        """The running sums of the joint angles along the tour, into the sine-and-cosine
        array (a node's rotation is the sum where it is entered); returns which angles are NaN, if any is (in the running sums a NaN would spoil
        every node after it in the walk, whatever its branch: they are summed as 0 and
        _spoil marks what lies below them)."""
        sums = self._sums
        ev = angles.take(self._angle_ev)
        ev *= self._angle_sign
        np.add.accumulate(ev, out=sums[1:])        # np.cumsum costs 4× the call
        bad = None
        if sums[-1] != sums[-1]:
            bad = np.isnan(angles)
            ev = np.where(bad, 0.0, angles).take(self._angle_ev)
            ev *= self._angle_sign
            np.add.accumulate(ev, out=sums[1:])
        return bad

    def _frames(self) -> np.ndarray:
        """Each node's world frame as columns (r, t) of complex numbers, r·p + t, from the
        rotations' cosines and sines: a row of rotations, a row of translations."""
        rt = np.empty((2, self._n + 1), dtype=complex)
        rot = self._rot.take(self._rot_at)
        np.multiply(rot[: self._n + 1], self._fixed, out=rt[0])
        walk = rot[self._n + 1:]
        walk *= self._walk_k
        np.add.accumulate(walk, out=walk)
        walk.take(self._entry, out=rt[1, : self._n])
        return rt

    def _spoil(self, rt: np.ndarray, bad: np.ndarray) -> None:
        """NaN frames below the NaN joints only, NaN in every component (as composing frame
        by frame gives: a rotation of nan + 0j would read as a frame with a sine of 0)."""
        inside = np.zeros(len(self._angle_ev) + 1)           # NaN joints entered, not left
        np.add.accumulate(bad[self._angle_ev] * self._angle_sign, out=inside[1:])
        rt[:, : self._n][:, inside[self._node_pos[: self._n]] != 0] = complex(np.nan, np.nan)

    def _radial_angles(self, th: np.ndarray) -> None:
        """What the radial joints need of their angles before the sines and cosines: the
        affine table, each outer row's distance on the arc, and its turn."""
        a = np.copysign(th, self._minus, out=self._neg_abs)
        y = np.multiply(self._k, a, out=self._y)
        y += self._c
        # the outer side: of each row's distance s along its half's path, `on` lies on the
        # arc, which turns it by on/r
        on = np.maximum(self._y_o, self._y_lo, out=self._on)
        np.minimum(on, self._y_hi, out=on)
        np.subtract(self._y_s, on, out=self._dist[0])
        np.multiply(on, self._inv_rad, out=self._turn_x)

    def _radial(self, th: np.ndarray, rt: np.ndarray, out: np.ndarray) -> None:
        """The radial joints' vertices (joints.radial_z's steps, all joints at once) written
        into `out` (2 sides, 2 halves, rows, R joints: the skeleton's numbering), their
        halves' cusped flags into self._cusped."""
        # inner side: each half's edge shortened by r·tan(a/2) to where the tangents cross,
        # or to the cusp (a ≤ π, so the tangent is finite: huge at a = π)
        tan = np.tan(self._y_half, out=self._tan)
        np.multiply(self._rad, tan, out=tan)
        short = np.subtract(self._straight, tan, out=self._short)
        cus = np.less_equal(short, self._eps, out=self._cus)
        np.copyto(short, 0.0, where=cus)
        np.multiply(self._short_rows, self._frac, out=self._dist_in)
        w = np.multiply(self._dir, self._dist, out=self._w)
        w += self._start
        self._w_out *= self._turn
        self._w_in_lo *= self._whole              # the inner side's lower half turns with the child
        # the halves share their middle edge: the outer side's always, the inner side's
        # while neither half has cusped
        self._mid_out[...] = self._mid_out_up
        both = np.logical_or(self._cus_up, self._cus_lo, out=self._both)
        np.logical_not(both, out=both)
        np.copyto(self._mid_in, self._mid_in_up, where=both)
        # a negative angle (−0 too: its mirror image is itself) is the mirror image,
        # −conj(z) with the sides swapped; then the joint's frame
        neg = np.signbit(th, out=self._neg)
        z = np.where(neg, self._w_swapped, w)
        zr = z.real
        np.multiply(zr, np.copysign(self._ones, th, out=self._sign), out=zr)
        frame = rt[:, self._pivots]
        np.multiply(z, frame[0], out=out)
        out += frame[1]
