"""The patent's joints, checked against what docs/architecture.md §5 and the patent (col. 5–6) promise."""
import math

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from rig.joints import CenterPinJoint, CenterRadialJoint, validate_radial

RECTANGLE = (40.0, 40.0, 40.0)
TRAPEZOID = (40.0, 30.0, 40.0)
FIG9 = (100.0, 50.0, 100.0)        # top width = length, bottom width half of it
# a sweep in half degrees; mutation runs (tests/conftest.py's profile) take 2.5° steps, the same checks
SWEEP_STEP = 2.5 if settings.get_current_profile_name() == "mutation" else 0.5
SWEEP = np.radians(np.arange(-180.0, 180.0001, SWEEP_STEP))


def rot(theta, p):
    c, s = math.cos(theta), math.sin(theta)
    p = np.asarray(p, float)
    return np.stack((c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1]), -1)


def polyline_length(points):
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def outer_inner(joint, angle):
    """(outer polyline through both halves, upper inner edge, lower inner edge)."""
    up, lo = joint.deform(angle)
    if angle >= 0:
        return np.vstack((up.left, lo.left[1:])), up.right, lo.right
    return np.vstack((up.right, lo.right[1:])), up.left, lo.left


def quads(joint, angle):
    """(Q, 4, 2) segments of both halves, corners (left[k], right[k], right[k+1], left[k+1])."""
    out = []
    for lad in joint.deform(angle):
        out.append(np.stack((lad.left[:-1], lad.right[:-1], lad.right[1:], lad.left[1:]), axis=1))
    return np.concatenate(out)


def tri_area(a, b, c):
    return 0.5 * ((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))


def cross_properly(p, q, r, s):
    """Do segments pq and rs cross at a point interior to both?"""
    d1, d2 = tri_area(p, q, r), tri_area(p, q, s)
    d3, d4 = tri_area(r, s, p), tri_area(r, s, q)
    return (d1 * d2 < 0) & (d3 * d4 < 0)


def rest_straight_lengths(j):
    """Lateral edge of each half at rest: corner to tangent point."""
    r, h = j.inner_radius, j.length / 2
    return (math.sqrt((j.top_width / 2) ** 2 + h * h - r * r), math.sqrt((j.bottom_width / 2) ** 2 + h * h - r * r))


def check_joint_at(j, angle, scale):
    """Everything that must hold at one angle (a–d, f, h and the shape half of e)."""
    tol = 1e-9 * scale
    up, lo = j.deform(angle)
    t, b, h = j.top_width / 2, j.bottom_width / 2, j.length / 2
    # b. the top edge never moves; the bottom edge turns rigidly about the pivot
    assert np.allclose(up.left[0], (-t, h), atol=tol) and np.allclose(up.right[0], (t, h), atol=tol)
    assert np.allclose(lo.left[-1], rot(angle, (-b, -h)), atol=tol)
    assert np.allclose(lo.right[-1], rot(angle, (b, -h)), atol=tol)
    # c. the outer edge gains exactly r·|a| (up to the chords), never inside the circle
    outer, inner_up, inner_lo = outer_inner(j, angle)
    s_up, s_lo = rest_straight_lengths(j)
    expected = s_up + s_lo + j.inner_radius * abs(angle)
    n = j.segments
    step = max(s_up, s_lo) / n + j.inner_radius * abs(angle) / (2 * n)
    chord_error = 2 * n * j.inner_radius * (step / j.inner_radius) ** 3 / 24
    got = polyline_length(outer)
    assert expected - chord_error - tol <= got <= expected + tol
    every = np.vstack([lad.left for lad in (up, lo)] + [lad.right for lad in (up, lo)])
    assert np.linalg.norm(every, axis=1).min() >= j.inner_radius - tol
    # d. each inner edge: its rest length minus r·tan(|a|/2), down to a cusp
    shorten = j.inner_radius * math.tan(min(abs(angle) / 2, 1.5707963))
    assert polyline_length(inner_up) == pytest.approx(max(s_up - shorten, 0.0), abs=1e-7 * scale)
    assert polyline_length(inner_lo) == pytest.approx(max(s_lo - shorten, 0.0), abs=1e-7 * scale)
    # f. no crack between the halves below the first critical angle
    if abs(angle) < j.crit_angle1:
        assert np.array_equal(up.left[-1], lo.left[0]) and np.array_equal(up.right[-1], lo.right[0])
    # e. no bow-tie, one orientation: both triangles of every segment turn the rest pose's way
    q = quads(j, angle)
    a1, a2 = tri_area(q[:, 0], q[:, 1], q[:, 2]), tri_area(q[:, 0], q[:, 2], q[:, 3])
    assert (a1 <= tol * scale).all() and (a2 <= tol * scale).all()      # rest orientation is clockwise
    assert ((a1 + a2) < 0).all()                                          # no segment collapses to nothing
    assert not cross_properly(q[:, 0], q[:, 1], q[:, 2], q[:, 3]).any()
    assert not cross_properly(q[:, 1], q[:, 2], q[:, 3], q[:, 0]).any()
    # h. mirror image
    mup, mlo = j.deform(-angle)
    m = np.array([-1.0, 1.0])
    for a_, b_ in ((mup, up), (mlo, lo)):
        assert np.allclose(a_.left, b_.right * m, atol=tol) and np.allclose(a_.right, b_.left * m, atol=tol)


def degenerate_mask(j, angle):
    q = quads(j, angle)
    side = np.minimum(np.linalg.norm(q[:, 1] - q[:, 2], axis=1), np.linalg.norm(q[:, 0] - q[:, 3], axis=1))
    return side < 1e-9


@pytest.mark.parametrize("dims", [RECTANGLE, TRAPEZOID, FIG9, (30.0, 40.0, 40.0)], ids=str)
def test_sweep_minus_180_to_180(dims):
    j = CenterRadialJoint(*dims)
    scale = max(dims)
    prev = None
    for angle in SWEEP:
        check_joint_at(j, float(angle), scale)
        verts = np.concatenate([np.vstack(lad) for lad in j.deform(float(angle))])
        if prev is not None:
            # g. continuity: no vertex moves further than the joint's size times the step
            assert np.abs(verts - prev).max() <= 2 * scale * math.radians(SWEEP_STEP)
        prev = verts
    # e. once a triangle, a triangle for every larger |angle| (both directions)
    for sweep in (SWEEP[SWEEP >= 0], -SWEEP[SWEEP <= 0][::-1]):
        seen = np.zeros_like(degenerate_mask(j, 0.0))
        for angle in sweep:
            now = degenerate_mask(j, float(angle))
            assert now[seen].all()
            seen |= now
        assert seen.any()      # at ±180° something has become a triangle


def test_rest_pose_is_the_trapezoid():
    j = CenterRadialJoint(*TRAPEZOID)
    up, lo = j.deform(0.0)
    t, b, h = 20.0, 15.0, 20.0
    for lad in (up, lo):
        assert np.allclose(lad.left[:, 1], lad.right[:, 1])            # rows are width-wise
        assert np.allclose(lad.left[:, 0], -lad.right[:, 0])
        # every left vertex on the left lateral edge
        frac = (h - lad.left[:, 1]) / (2 * h)
        assert np.allclose(lad.left[:, 0], -(t + (b - t) * frac))
    assert np.all(np.diff(np.concatenate((up.left[:, 1], lo.left[1:, 1]))) < 0)
    assert up.left[-1, 1] == pytest.approx(-j.top_length + h)            # split at the tangent points
    assert np.allclose(lo.left[-1], (-b, -h)) and np.allclose(up.left[0], (-t, h))


def test_formulas_of_the_patent():
    j = CenterRadialJoint(*TRAPEZOID)
    t, b, ln = TRAPEZOID
    diff = (t - b) / (2 * ln)
    r = (t + b) / (4 * math.sqrt(1 + diff * diff))
    assert j.inner_radius == pytest.approx(r)
    assert j.outer_radius1 == pytest.approx(math.hypot(b, ln) / 2)
    assert j.outer_radius2 == pytest.approx(math.hypot(t, ln) / 2)
    assert j.crit_angle1 == pytest.approx(2 * math.acos(r / j.outer_radius1))
    assert j.crit_angle2 == pytest.approx(2 * math.acos(r / j.outer_radius2))
    assert j.mid_width == pytest.approx(35.0)
    # the circle touches the left lateral edge: distance from the pivot to that line is r
    p, q = np.array([-t / 2, ln / 2]), np.array([-b / 2, -ln / 2])
    d = abs((q - p)[0] * -p[1] - (q - p)[1] * -p[0]) / np.linalg.norm(q - p)
    assert d == pytest.approx(r)
    # and the joint splits there: the top part runs from the tangent point up to the top
    # edge, the bottom part down to the bottom edge
    u = (q - p) / np.linalg.norm(q - p)
    touch = p - np.dot(p, u) * u                    # foot of the perpendicular from the pivot
    assert touch[1] == pytest.approx(-2.154, abs=1e-3)      # below the pivot: the top is wider
    assert j.top_length == pytest.approx(ln / 2 - touch[1])
    assert j.bottom_length == pytest.approx(ln / 2 + touch[1])


def test_figure_9_cusps_at_99_then_118_degrees():
    j = CenterRadialJoint(*FIG9)
    assert round(math.degrees(j.crit_angle1)) == 99
    assert round(math.degrees(j.crit_angle2)) == 118
    # the shorter (lower) half cusps first, the upper one later, and not before
    for deg, up_cusp, lo_cusp in ((98.5, False, False), (99.5, False, True), (117.5, False, True), (118.5, True, True)):
        _, inner_up, inner_lo = outer_inner(j, math.radians(deg))
        assert (polyline_length(inner_up) < 1e-9) == up_cusp, deg
        assert (polyline_length(inner_lo) < 1e-9) == lo_cusp, deg
    assert j.bottom_length < j.top_length


def test_rectangle_cusps_both_halves_at_once():
    j = CenterRadialJoint(*RECTANGLE)
    assert j.crit_angle1 == pytest.approx(j.crit_angle2) == pytest.approx(math.pi / 2)
    for deg, cusp in ((89.5, False), (90.5, True)):
        _, a, b = outer_inner(j, math.radians(deg))
        assert (polyline_length(a) < 1e-9) == cusp and (polyline_length(b) < 1e-9) == cusp


def test_continuous_across_the_critical_angles():
    j = CenterRadialJoint(*FIG9)
    for crit in (j.crit_angle1, j.crit_angle2):
        a = np.concatenate([np.vstack(lad) for lad in j.deform(crit - 1e-7)])
        b = np.concatenate([np.vstack(lad) for lad in j.deform(crit + 1e-7)])
        assert np.abs(a - b).max() < 1e-4


valid_dims = st.tuples(st.floats(4, 200), st.floats(4, 200), st.floats(4, 200))


def is_valid(dims):
    try:
        validate_radial(*dims)
        return True
    except ValueError:
        return False


@settings(max_examples=500)
@given(valid_dims, st.floats(-math.pi, math.pi), st.integers(1, 12))
def test_any_valid_joint_at_any_angle(dims, angle, segments):
    assume(is_valid(dims))
    j = CenterRadialJoint(*dims, segments=segments)
    check_joint_at(j, angle, max(dims))


@settings(max_examples=200)
@given(valid_dims, st.floats(-math.pi + 1e-3, math.pi - 1e-3))
@example((4.0, 4.0, 102.0), 3.0625)          # a thin long limb just before its cusp
def test_vertices_move_continuously(dims, angle):
    assume(is_valid(dims))
    j = CenterRadialJoint(*dims)
    a = np.concatenate([np.vstack(lad) for lad in j.deform(angle)])
    b = np.concatenate([np.vstack(lad) for lad in j.deform(angle + 1e-6)])
    # The fastest point is where the inner edges meet, on the bisector at r/cos(θ/2): as a
    # narrow joint nears its critical angle it races out to the corner distance R, at up to
    # R²/(2r) a radian; everything else turns with the child, at most R a radian.
    far = max(j.outer_radius1, j.outer_radius2)
    assert np.abs(a - b).max() <= (far + far * far / (2 * j.inner_radius)) * 1e-6


@pytest.mark.parametrize("args,name", [
    ((0, 10, 10), "top_width"), ((10, -1, 10), "bottom_width"), ((10, 10, float("nan")), "length"),
    ((10, 10, float("inf")), "length"), ((100, 20, 10), "tangent points"), ((4, 23, 7), "fold over"),
])
def test_invalid_geometry_names_the_parameter(args, name):
    with pytest.raises(ValueError, match=name):
        CenterRadialJoint(*args)


def test_invalid_pin_joint():
    with pytest.raises(ValueError, match="length"):
        CenterPinJoint(10, 10, 0)


@settings(max_examples=200)
@given(st.floats(2, 100), st.floats(2, 100), st.floats(2, 100), st.floats(-math.pi, math.pi))
def test_pin_joint_halves_stay_rigid(t, b, ln, angle):
    j = CenterPinJoint(t, b, ln)
    up0, lo0 = j.deform(0.0)
    up, lo = j.deform(angle)
    assert np.array_equal(up.left, up0.left) and np.array_equal(up.right, up0.right)
    assert np.allclose(lo.left, rot(angle, lo0.left), atol=1e-9 * ln)
    assert np.allclose(lo.right, rot(angle, lo0.right), atol=1e-9 * ln)
    # split at the pivot line, pinned at the centre of the common edge
    assert np.allclose(up0.left[1], (-(t + b) / 4, 0.0)) and np.allclose(up0.right[1], ((t + b) / 4, 0.0))
    assert np.allclose(up0.left[0], (-t / 2, ln / 2)) and np.allclose(lo0.left[1], (-b / 2, -ln / 2))
    assert up.left.shape == (2, 2)
    # a triangular gap opens on one side: the common-edge corners part by w·sin(|a|/2)·2/2
    gap = np.linalg.norm(up.right[1] - lo.right[0])
    assert gap == pytest.approx(2 * (t + b) / 4 * abs(math.sin(angle / 2)), abs=1e-9 * ln)


@settings(max_examples=100)
@given(valid_dims, st.floats(-math.pi, math.pi), st.sampled_from([1e-3, 0.05, 0.5, 20.0]))
def test_a_joint_drawn_smaller_or_larger_bends_the_same_way(dims, angle, k):
    """A sprite's two-pixel elbow bends as a poster's two-hundred-pixel one: the shape scales."""
    assume(is_valid(dims))
    tol = 1e-9 * max(dims) * k
    for kind in (CenterRadialJoint, CenterPinJoint):
        shape = kind(*dims).deform(angle)
        scaled = kind(*(d * k for d in dims)).deform(angle)
        for lad, lad_k in zip(shape, scaled):
            assert np.allclose(lad_k.left, lad.left * k, atol=tol) and np.allclose(lad_k.right, lad.right * k, atol=tol)


@pytest.mark.parametrize("segments", [0, -3, 2.5])
def test_a_joint_needs_a_whole_number_of_segments(segments):
    with pytest.raises(ValueError, match=rf"^segments must be a positive integer, got {segments!r}$"):
        CenterRadialJoint(*TRAPEZOID, segments=segments)
    assert len(CenterRadialJoint(*TRAPEZOID, segments=3).deform(0.0)[0].left) == 4


@pytest.mark.parametrize("args, message", [
    ((0, 10, 10), "top_width must be a positive finite number, got 0.0"),
    ((10, 0.5, 10), None),                                         # half a pixel is a width
    ((10, -1, 10), "bottom_width must be a positive finite number, got -1.0"),
    ((10, 10, float("nan")), "length must be a positive finite number, got nan"),
    ((100, 20, 10), "length 10 is too short for widths 100 and 20: the tangent points of the inscribed circle "
                    "fall outside the lateral edges (taper too steep)"),
    ((4, 23, 7), "widths 4 and 23 over length 7 taper too steeply: the tangent points of the inscribed circle "
                 "sit 54° off the pivot line (at most 45°), so the segments would fold over near 180°"),
])
def test_a_joint_that_cannot_be_built_says_why_in_full(args, message):
    if message is None:
        CenterRadialJoint(*args)
        return
    with pytest.raises(ValueError) as err:
        CenterRadialJoint(*args)
    assert str(err.value) == message


@pytest.mark.parametrize("off_line, ok", [(44.5, True), (45.4, False), (45.6, False)])
def test_a_taper_is_drawn_up_to_45_degrees_off_the_pivot_line(off_line, ok):
    """The tangent points' angle off the pivot line is atan(|top − bottom| / (2·length))."""
    dims = (55.0, 55.0 - 40.0 * math.tan(math.radians(off_line)), 20.0)
    if ok:
        check_joint_at(CenterRadialJoint(*dims), math.pi, max(dims))
    else:
        with pytest.raises(ValueError, match=r"taper too steeply: .* sit 4[56]° off the pivot line \(at most 45°\)"):
            CenterRadialJoint(*dims)
