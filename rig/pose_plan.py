"""A skeleton's pose as a fixed plan of whole-array steps, built once per character.

`Skeleton.place` says what a pose is, step by step (pointer-jumping rounds for the chain,
radial_z per joint batch, then the frames); it is what a character's texture coordinates
are made from. `PosePlan.place` computes the same vertices with as few numpy calls as it
can, because on a small character each call's overhead (about a microsecond), not the
arithmetic, is the cost of a pose (docs/architecture.md §6: 50 µs fixed + 1.5 µs a joint). What is
fixed per character — index arrays, the constants of each radial joint already turned by
the fixed part of its chain, the swap corners as rigid points — is worked out here once.

The chain without rounds: every node's world rotation is (the product of the fixed
rotations above it) · e^{i·(sum of the joint angles above it)}, and its world translation
the sum over its ancestors a of r_world(parent of a) · t_a. Both sums over ancestors are
one cumulative sum along an Euler tour of the tree (+value on entering a node, −value on
leaving it), so the chain costs the same dozen calls at any depth. The sums differ from
composing frame by frame only by rounding (well under 1e-9 px on a 200-joint character).
"""
from __future__ import annotations

import numpy as np

from rig.skeleton import Skeleton



def _tour(up: np.ndarray) -> list[tuple[int, int]]:
    """(node, +1 entering | −1 leaving) in depth-first order over the tree `up` (−1: a root)."""
    children: list[list[int]] = [[] for _ in up]
    roots = []
    for n, p in enumerate(up):
        (children[p] if p >= 0 else roots).append(n)
    events, stack = [], [(n, 1) for n in reversed(roots)]
    while stack:
        n, sign = stack.pop()
        events.append((n, sign))
        if sign > 0:
            stack.append((n, -1))
            stack += [(c, 1) for c in reversed(children[n])]
    return events


class PosePlan:
    """Immutable: built from a skeleton and any extra rigid points (a character's swap
    corners), `place(angles)` returns new arrays every call."""

    def __init__(self, sk: Skeleton, extra_z=(), extra_part=(), quad_half=None):
        parts, joints = sk.parts, sk.joints
        P, J = len(parts), len(joints)
        radial = list(sk._radial)
        R = len(radial)
        # nodes: parts 0..P−1, joint ends P..P+J−1, radial pivots P+J..P+J+R−1, then a
        # sentinel (rotation 1) for the root's parent
        N = P + J + R
        jpos = {j: k for k, j in enumerate(joints)}
        up = np.full(N, -1, dtype=np.intp)
        for i, p in enumerate(parts):
            if p.parent >= 0:
                up[i] = P + jpos[p.parent] if parts[p.parent].is_joint else p.parent
        up[P: P + J] = joints
        up[P + J:] = radial
        r0 = np.ones(N, dtype=complex)
        t0 = np.zeros(N, dtype=complex)
        r0[: P + J], t0[: P + J] = sk._node_r0[:-1], sk._node_t0[:-1]
        end_k = -1j * sk._half_length                     # a joint end: t = −i·h·(1 + e^{ia})
        t0[P: P + J] = end_k
        t0[P + J:] = -0.5j * np.array([parts[i].length for i in radial])   # the pivot, half way along
        fixed = np.ones(N + 1, dtype=complex)             # product of the fixed rotations from the root
        events = _tour(up)
        angle_ev, angle_sign, node_pos = [], [], np.zeros(N + 1, dtype=np.intp)
        for n, sign in events:
            if sign > 0:
                fixed[n] = fixed[up[n]] * r0[n] if up[n] >= 0 else r0[n]
            if P <= n < P + J:
                angle_ev.append(n - P)
                angle_sign.append(float(sign))
            if sign > 0:
                node_pos[n] = len(angle_ev)
        node_pos[N] = 0
        self._n, self._p, self._j = N, P, J
        self._angle_ev = np.array(angle_ev, dtype=np.intp)
        self._angle_sign = np.array(angle_sign)
        self._node_pos = node_pos
        self._fixed = fixed
        self._up = np.where(up < 0, N, up)
        self._t0 = t0
        self._end_k = end_k
        last = max(k for k, (_, s) in enumerate(events) if s > 0)
        self._tour = np.array([n if s > 0 else N + n for n, s in events[: last + 1]], dtype=np.intp)
        entry = np.zeros(N, dtype=np.intp)
        for k, (n, s) in enumerate(events[: last + 1]):
            if s > 0:
                entry[n] = k
        self._entry = entry
        # rigid vertices: rods, pins, swap corners, each riding one node's frame
        self._rigid = np.concatenate((sk._static, np.asarray(extra_z, dtype=complex)))
        self._rigid_frame = np.concatenate((sk._static_frame, np.asarray(extra_part, dtype=np.intp)))
        self._nr = sk._n_radial_vertices
        self._v = self._nr + len(self._rigid)
        half = sk._quad_half if quad_half is None else np.asarray(quad_half)
        self._quad_half = np.where(half < 0, 2 * R, half).astype(np.intp)
        self._q = len(half)
        self._setup_radial(sk, R)

    def _setup_radial(self, sk: Skeleton, R: int) -> None:
        """The radial constants laid out joint last, (…, R): every per-frame array operation
        then runs along the joints in memory, whatever the (small) numbers of halves, rows
        and sides in front of it (with the joints first, numpy's inner loops ran two
        elements, the two sides, at a time)."""
        self._r = R
        if not R:
            return
        su, n1 = sk._rsetup, sk.segments + 1
        first = self._p + self._j
        self._pivots = slice(first, first + R)             # the pivot nodes, in joint order
        self._radial_pos = np.asarray(sk._radial_pos)
        self._all_radial = np.array_equal(self._radial_pos, np.arange(self._j))
        r = su.r[:, 0, 0]
        self._rad = r                                                       # (R,)
        self._inv_rad = 1.0 / r
        self._straight = np.ascontiguousarray(su.straight[:, :, 0].T)[:, None]   # (2, 1, R)
        self._arc_from = np.ascontiguousarray(su.arc_from[:, :, 0].T)[:, None]
        self._eps = np.ascontiguousarray(su.cusp_eps[:, :, 0].T)[:, None]
        self._ramp = su.ramp[:, None]                                       # (rows, 1)
        self._frac = su.frac[:, :, None]                                    # (2, rows, 1)
        # (2 sides, 2 halves, 1, R): the side's start and direction in each half
        self._start = np.ascontiguousarray(su.start[:, :, 0, :].transpose(2, 1, 0))[:, :, None]
        self._dir = np.ascontiguousarray(su.direction[:, :, 0, :].transpose(2, 1, 0))[:, :, None]
        self._shape = (2, 2, n1, R)          # the skeleton numbers radial vertices so
        self._row_turn = 1.0 / (sk.segments * r)                            # row spacing / r
        self._arc_start = np.exp(-1j * su.arc_from[:, 0, 0] / r)           # the upper half's row 0
        self._rows = n1

    def place(self, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(vertices (V, 2) in image pixels (y down), frames (P, 4) (cos, sin, x, y) in model
        space (y up), has-become-a-triangle per quad) for the geometric joint angles."""
        rt = self._chain(angles)
        out = np.empty(self._v, dtype=complex)
        nr = self._nr
        at = rt[self._rigid_frame]
        np.multiply(at[:, 0], self._rigid, out=out[nr:])
        np.add(out[nr:], at[:, 1], out=out[nr:])
        if self._r:
            cusped = self._radial(angles, rt, out[:nr].reshape(self._shape))
            degenerate = cusped[self._quad_half]
        else:
            degenerate = np.zeros(self._q, dtype=bool)
        xy = out.view(np.float64).reshape(-1, 2)
        np.negative(xy[:, 1], out=xy[:, 1])               # model space (y up) to image pixels (y down)
        return xy, rt[: self._p].view(np.float64).reshape(-1, 4), degenerate

    def _chain(self, angles: np.ndarray) -> np.ndarray:
        """Each node's world frame as rows (r, t) of complex numbers, r·p + t."""
        N = self._n
        ev = angles[self._angle_ev]
        ev *= self._angle_sign
        sums = np.empty(len(ev) + 1)
        sums[0] = 0.0
        np.add.accumulate(ev, out=sums[1:])        # np.cumsum costs 4× the call
        if sums[-1] != sums[-1]:
            return self._chain_nan(angles)
        phi = sums[self._node_pos]                   # (N + 1,): the sentinel's is 0
        rt = np.empty((N + 1, 2), dtype=complex)
        r = rt[:, 0]
        np.cos(phi, out=r.real)
        np.sin(phi, out=r.imag)
        r *= self._fixed
        c = np.empty(2 * N, dtype=complex)
        np.multiply(r[self._up], self._t0, out=c[:N])
        ends = c[self._p: self._p + self._j]
        ends += r[self._p: self._p + self._j] * self._end_k
        np.negative(c[:N], out=c[N:])
        walk = c[self._tour]
        np.add.accumulate(walk, out=walk)
        walk.take(self._entry, out=rt[:N, 1])
        return rt

    def _chain_nan(self, angles: np.ndarray) -> np.ndarray:
        """_chain where some angle is NaN: NaN frames below that joint only. (In the running
        sums a NaN would spoil every node after it in the walk, whatever its branch.)"""
        bad = np.isnan(angles)
        rt = self._chain(np.where(bad, 0.0, angles))
        inside = np.zeros(len(self._angle_ev) + 1)           # NaN joints entered, not left
        np.add.accumulate(bad[self._angle_ev] * self._angle_sign, out=inside[1:])
        rt[: self._n][inside[self._node_pos[: self._n]] > 0] = np.nan
        return rt

    def _radial(self, angles, rt, out) -> np.ndarray:
        """The radial joints' vertices (joints.radial_z's steps, all joints at once) written
        into `out` (2 sides, 2 halves, rows, R joints: the skeleton's numbering); returns
        each half's cusped flag, and False for quads of no radial joint, as one (2R + 1,)
        array. Every array here has the joints last, along memory: numpy's inner loops run
        over all the joints at once (with them first, the loops ran two sides at a time)."""
        R, n1 = self._r, self._rows
        th = angles if self._all_radial else angles[self._radial_pos]
        # the few angles that need a sine and cosine, per joint: each half's turn from one
        # row to the next while on the arc, 0, a/2 and a
        x = np.zeros((5, R))
        a = np.abs(th, out=x[4])
        ha = np.multiply(a, 0.5, out=x[3])
        half_arc = self._rad * ha
        length = self._straight + half_arc                                  # (2, 1, R): each half's outer path
        np.multiply(length[:, 0], self._row_turn, out=x[:2])
        e = np.empty((5, R), dtype=complex)
        np.cos(x, out=e.real)
        np.sin(x, out=e.imag)
        z = np.empty((2, 2, n1, R), dtype=complex)
        # outer side: s along each half's path, of which `on` on the arc
        s = length * self._ramp                                             # (2, rows, R)
        on = s - self._arc_from
        before, past = on <= 0.0, on >= half_arc
        np.maximum(on, 0.0, out=on)
        np.minimum(on, half_arc, out=on)
        np.subtract(s, on, out=s)
        # the outer side's turn, row by row: e^{i·turn} as a running product of each half's
        # row-to-row turn (a sine a row was most of a big character's pose), held at 0
        # before the arc and at a/2 past it; the lower half starts turned by a/2
        turn = np.empty_like(s, dtype=complex)
        turn[0, 0] = self._arc_start
        turn[1, 0] = e[3]
        turn[:, 1:] = e[:2, None]
        np.multiply.accumulate(turn, axis=1, out=turn)
        np.copyto(turn, e[2:4, None], where=before)
        np.copyto(turn, e[3:5, None], where=past)
        np.multiply(self._dir[0], s, out=z[0])
        # inner side: each half's edge shortened by r·tan(a/2) to where the tangents cross,
        # or to the cusp; tan is capped so that a = π gives a huge finite shortening
        short = np.minimum(ha, 1.5707963)
        np.tan(short, out=short)
        short = self._straight - self._rad * short                         # (2, 1, R)
        cus = short <= self._eps
        np.copyto(short, 0.0, where=cus)
        np.multiply(self._dir[1], short * self._frac, out=z[1])
        z += self._start
        z[0] *= turn
        z[1, 1] *= e[4]                           # the inner side's lower half turns with the child
        # the halves share their middle edge: the outer side's always, the inner side's
        # while neither half has cusped
        z[0, 1, 0] = z[0, 0, n1 - 1]
        np.copyto(z[1, 1, 0], z[1, 0, n1 - 1], where=~(cus[0, 0] | cus[1, 0]))
        # a negative angle is the mirror image, −conj(z) with the sides swapped; then the
        # joint's frame
        neg = th < 0.0
        frame = rt[self._pivots]
        if neg.any():
            z.real *= np.where(neg, -1.0, 1.0)
            np.copyto(z, z[::-1].copy(), where=neg)
        np.multiply(z, frame[:, 0], out=out)
        out += frame[:, 1]
        cusped = np.zeros(2 * R + 1, dtype=bool)
        cusped[: 2 * R].reshape(R, 2).T[...] = cus[:, 0]
        return cusped
