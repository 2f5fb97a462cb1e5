"""The patent's joints: the center radial joint and the center pin joint.

Frame of a joint (docs/architecture.md §5): origin at the pivot, half way between the top and
bottom edges; the parent side toward +y, width along x. The top edge (fixed to the
parent) is at y = +L/2, the bottom edge (rigid with the child) at y = −L/2. Angles are
radians, counter-clockwise positive; for angle > 0 the −x side ("left") is the outer,
lengthening side.

Every deformation is computed for a batch of joints at once (arrays of parameters and
angles), because a character poses all its joints every frame; the single-joint
classes are thin views on the batch functions.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

Floats = NDArray[np.float64]
Complexes = NDArray[np.complex128]
Bools = NDArray[np.bool_]

# Index names for the batched arrays: rows[joint, half, row, side, xy].
UPPER, LOWER = 0, 1
LEFT, RIGHT = 0, 1


class Ladder(NamedTuple):
    """A strip of width-wise edges: row k of `left` and `right` is edge k."""

    left: Floats   # (rows, 2)
    right: Floats  # (rows, 2)


def _check_dimension(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return value


def radial_params(top_width: ArrayLike, bottom_width: ArrayLike, length: ArrayLike) -> dict[str, Floats]:
    """The patent's column-5 formulas, vectorised over joints.

    Returns a dict of arrays: inner_radius, outer_radius1/2 (pivot to the corners of the
    narrower / wider end), crit_angle1/2, mid_width, diff_length, top_length, bottom_length.
    """
    t = np.asarray(top_width, dtype=float)
    b = np.asarray(bottom_width, dtype=float)
    ln = np.asarray(length, dtype=float)
    min_w, max_w = np.minimum(t, b), np.maximum(t, b)
    outer1 = np.sqrt(min_w**2 + ln**2) / 2
    outer2 = np.sqrt(max_w**2 + ln**2) / 2
    diff = (t - b) / (2 * ln)
    inner = (t + b) / (4 * np.sqrt(1 + diff**2))
    mid = (t + b) / 2
    diff_len = np.sqrt(np.maximum(inner**2 * (1 - 4 * inner**2 / mid**2), 0.0))
    diff_len = np.where(t < b, -diff_len, diff_len)
    with np.errstate(invalid="ignore"):
        crit1 = 2 * np.arccos(np.clip(inner / outer1, -1, 1))
        crit2 = 2 * np.arccos(np.clip(inner / outer2, -1, 1))
    return dict(
        inner_radius=inner, outer_radius1=outer1, outer_radius2=outer2,
        crit_angle1=crit1, crit_angle2=crit2, mid_width=mid, diff_length=diff_len,
        top_length=ln / 2 + diff_len, bottom_length=ln / 2 - diff_len,
    )


def validate_radial(top_width: float, bottom_width: float, length: float) -> None:
    """Raise ValueError naming the parameter when the joint cannot be built."""
    t = _check_dimension("top_width", top_width)
    b = _check_dimension("bottom_width", bottom_width)
    ln = _check_dimension("length", length)
    p = radial_params(t, b, ln)
    # The inscribed circle must touch the lateral edges between the corners, or the
    # halves have no straight edge to roll along the circle.
    if not abs(float(p["diff_length"])) < ln / 2:
        raise ValueError(
            f"length {ln:g} is too short for widths {t:g} and {b:g}: the tangent points of the "
            "inscribed circle fall outside the lateral edges (taper too steep)"
        )
    # Past a half's critical angle its segments fan out from the cusp. The fan stays one
    # way round only while the arc it spans is on the far side of the circle as seen from
    # the cusp, which holds up to 180° exactly when the tangent points are within 45° of
    # the pivot's width line (sin 45° = 0.7071…).
    off_line = math.degrees(math.asin(min(abs(float(p["diff_length"])) / float(p["inner_radius"]), 1.0)))
    if off_line > 45.0:
        raise ValueError(
            f"widths {t:g} and {b:g} over length {ln:g} taper too steeply: the tangent points of the "
            f"inscribed circle sit {off_line:.0f}° off the pivot line (at most 45°), so the segments "
            "would fold over near 180°"
        )


class RadialSetup(NamedTuple):
    """Per-joint constants of a batch of radial joints, computed once.

    Every vertex of a posed radial joint is rot(turn) · (start + direction · distance),
    with start and direction fixed per half and side, so a pose of all joints is a
    handful of array operations; points are complex numbers x + iy, so a rotation is one
    multiplication. Outer side (left for angle ≥ 0): the upper half starts at its top
    corner, runs straight to the tangent point (turn 0) and then on the arc (turn grows);
    the lower half starts at the tangent point, turns along the arc, then runs straight
    to its corner with the child's turn. Inner side: from each half's corner toward the
    tangent point; the lower half turns with the child.
    Arrays are (J, 2 halves, 1) or (J, 2 halves, 1, 2 sides) unless noted.
    """

    r: Floats                # (J, 1, 1)
    straight: Floats         # (J, 2, 1): each half's lateral edge, corner to tangent point
    arc_from: Floats         # (J, 2, 1): distance along the outer path where the arc starts (upper), 0 (lower)
    cusp_eps: Floats         # (J, 2, 1): an inner edge shorter than this is the cusp
    start: Complexes         # (J, 2, 1, 2)
    direction: Complexes     # (J, 2, 1, 2), unit
    frac: Floats             # (2, n+1): k/n for the upper half, 1 − k/n for the lower (from its corner)
    ramp: Floats             # (n+1,) k/n


_LOWER = np.array([0.0, 1.0])[:, None]      # per half: 0 for the upper, 1 for the lower


def radial_setup(top_width: ArrayLike, bottom_width: ArrayLike, length: ArrayLike, segments: int) -> RadialSetup:
    t = np.atleast_1d(np.asarray(top_width, dtype=float))
    b = np.atleast_1d(np.asarray(bottom_width, dtype=float))
    ln = np.atleast_1d(np.asarray(length, dtype=float))
    p = radial_params(t, b, ln)
    r, yt = p["inner_radius"], -p["diff_length"]
    xt = np.sqrt(np.maximum(r**2 - yt**2, 0.0))
    h = ln / 2
    # Pivot-to-corner distance squared minus r²: the tangent length from each corner.
    s_up = np.sqrt(np.maximum((t / 2) ** 2 + h**2 - r**2, 0.0))
    s_lo = np.sqrt(np.maximum((b / 2) ** 2 + h**2 - r**2, 0.0))
    tl, tr, bl, br = -t / 2 + 1j * h, t / 2 + 1j * h, -b / 2 - 1j * h, b / 2 - 1j * h
    pl, pr = -xt + 1j * yt, xt + 1j * yt

    def halves(upper_left: Complexes, upper_right: Complexes, lower_left: Complexes,
               lower_right: Complexes) -> Complexes:
        return np.stack((np.stack((upper_left, upper_right), -1), np.stack((lower_left, lower_right), -1)),
                        axis=1)[:, :, None, :]

    straight = np.stack((s_up, s_lo), axis=1)[:, :, None]
    ramp = np.linspace(0.0, 1.0, segments + 1)
    return RadialSetup(
        r=r[:, None, None], straight=straight,
        arc_from=np.stack((s_up, np.zeros_like(s_lo)), axis=1)[:, :, None], cusp_eps=1e-9 * straight,
        start=halves(tl, tr, pl, br),
        direction=halves((pl - tl) / s_up, (pr - tr) / s_up, (bl - pl) / s_lo, (pr - br) / s_lo),
        frac=np.stack((ramp, 1.0 - ramp)), ramp=ramp,
    )


def radial_z(setup: RadialSetup, angles: ArrayLike) -> tuple[Complexes, Bools]:
    """Deform a batch of center radial joints.

    Returns the vertices as complex x + iy, shape (J, 2 halves, segments+1 rows, 2 sides),
    and cusped (J, 2): the halves whose inner edge has shrunk to a point. Computed for
    |angle| with the left side outer, then mirrored for negative angles, so deform(−a) is
    exactly the mirror image of deform(a). Outer side: the arc of r·|a| is split at its
    middle between the halves and the vertices are spaced evenly by length along each
    half's path. Inner side: each half's lateral edge shortened by r·tan(|a|/2) to the
    point X where the two tangent lines cross, clamped at the corner (the cusp) past the
    half's critical angle, so a segment that became a triangle stays one.
    """
    su = setup
    theta = np.asarray(angles, dtype=float).reshape(-1)
    a = np.abs(theta)[:, None, None]                        # (J, 1, 1)
    half_arc = su.r * a * 0.5
    dist = np.empty((theta.size, 2, su.ramp.size, 2))
    # Outer side: the distance s along each half's path, of which on_arc on the arc.
    s = su.ramp * (su.straight + half_arc)                  # (J, 2, n+1)
    on_arc = np.minimum(np.maximum(s - su.arc_from, 0.0), half_arc)
    dist[..., 0] = s - on_arc
    turn = on_arc / su.r + _LOWER * (a * 0.5)
    # Inner side; tan is capped so that a = π gives a huge finite shortening, not inf, and
    # lengths within rounding of zero count as the cusp, so no sliver quad survives it.
    shortened = su.straight - su.r * np.tan(np.minimum(a * 0.5, 1.5707963))
    cusped = shortened <= su.cusp_eps                       # (J, 2, 1)
    dist[..., 1] = np.where(cusped, 0.0, shortened) * su.frac
    z = su.start + su.direction * dist
    # the outer side turns row by row; the inner side by one angle a half (a complex
    # exp a vertex was most of a big character's pose)
    z[..., 0] *= np.exp(1j * turn)
    z[..., 1] *= np.exp(1j * (_LOWER * a))
    # The halves share their middle edge: the arc's midpoint always, X while neither has cusped.
    z[:, 1, 0, 0] = z[:, 0, -1, 0]
    shared = ~(cusped[:, 0, 0] | cusped[:, 1, 0])
    z[shared, 1, 0, 1] = z[shared, 0, -1, 1]
    neg = (theta < 0)[:, None, None, None]
    if neg.any():
        z = np.where(neg, -z[..., ::-1].conj(), z)
    return z, cusped[..., 0]


def radial_xy(setup: RadialSetup, angles: ArrayLike) -> tuple[Floats, Floats, Bools]:
    """radial_z as separate x and y arrays, and cusped."""
    z, cusped = radial_z(setup, angles)
    return z.real, z.imag, cusped


def radial_rows(setup: RadialSetup, angles: ArrayLike) -> Floats:
    """radial_xy as points: (J, 2 halves, segments+1 rows, 2 sides, 2)."""
    x, y, _ = radial_xy(setup, angles)
    return np.stack((x, y), axis=-1)


class PinSetup(NamedTuple):
    upper: Floats   # (J, 2 rows, 2 sides, 2): top edge, common edge
    lower: Floats   # (J, 2 rows, 2 sides, 2): common edge, bottom edge (at rest)


def pin_setup(top_width: ArrayLike, bottom_width: ArrayLike, length: ArrayLike) -> PinSetup:
    t = np.atleast_1d(np.asarray(top_width, dtype=float))
    b = np.atleast_1d(np.asarray(bottom_width, dtype=float))
    h = np.atleast_1d(np.asarray(length, dtype=float)) / 2
    m = (t + b) / 4                                        # half the width at the common edge
    z = np.zeros_like(h)

    def edge(half_w: Floats, y: Floats) -> Floats:
        return np.stack((np.stack((-half_w, y), -1), np.stack((half_w, y), -1)), axis=1)

    upper = np.stack((edge(t / 2, h), edge(m, z)), axis=1)
    lower = np.stack((edge(m, z), edge(b / 2, -h)), axis=1)
    return PinSetup(upper, lower)


def pin_rows(setup: PinSetup, angles: ArrayLike) -> Floats:
    """Deform a batch of center pin joints: (J, 2 halves, 2 rows, 2 sides, 2).
    The upper half never moves; the lower half turns rigidly about the pin."""
    theta = np.asarray(angles, dtype=float).reshape(-1)[:, None, None]
    c, s = np.cos(theta), np.sin(theta)
    x, y = setup.lower[..., 0], setup.lower[..., 1]
    lower = np.stack((c * x - s * y, s * x + c * y), axis=-1)
    return np.stack((setup.upper, lower), axis=1)


def _ladders(rows: Floats) -> tuple[Ladder, Ladder]:
    upper, lower = (Ladder(rows[h, :, LEFT].copy(), rows[h, :, RIGHT].copy()) for h in (UPPER, LOWER))
    return upper, lower


@dataclass(frozen=True)
class CenterRadialJoint:
    """A segmented joint that rolls around its inscribed circle (patent FIGS. 7–9)."""

    top_width: float
    bottom_width: float
    length: float
    segments: int = 8
    # Set in __post_init__. Declared for the type checker only: a real field would show in
    # dataclasses.fields() and asdict(), which the joint's dimensions alone should.
    if TYPE_CHECKING:
        _setup: RadialSetup = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        validate_radial(self.top_width, self.bottom_width, self.length)
        if int(self.segments) != self.segments or self.segments < 1:
            raise ValueError(f"segments must be a positive integer, got {self.segments!r}")
        params = {k: float(v) for k, v in radial_params(self.top_width, self.bottom_width, self.length).items()}
        for name, value in params.items():
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_setup", radial_setup(
            self.top_width, self.bottom_width, self.length, int(self.segments)))

    def deform(self, angle: float) -> tuple[Ladder, Ladder]:
        """(upper, lower): upper from the top edge to the middle edge, lower from the
        middle edge to the bottom edge, each (segments+1, 2) for left and right."""
        return _ladders(radial_rows(self._setup, [angle])[0])


@dataclass(frozen=True)
class CenterPinJoint:
    """Two rigid halves pinned at the centre of their common edge (patent FIGS. 5–6)."""

    top_width: float
    bottom_width: float
    length: float
    if TYPE_CHECKING:     # as CenterRadialJoint's
        _setup: PinSetup = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("top_width", "bottom_width", "length"):
            _check_dimension(name, getattr(self, name))
        object.__setattr__(self, "_setup", pin_setup(self.top_width, self.bottom_width, self.length))

    def deform(self, angle: float) -> tuple[Ladder, Ladder]:
        return _ladders(pin_rows(self._setup, [angle])[0])
