"""The rigid frames a character's parts hang from, and the rods that ride in them."""
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rig import transforms
from rig.character import Character
from rig.errors import CharacterError
from rig.rods import Rod
from shared import STICK

coord = st.floats(-1e3, 1e3)
frame = st.builds(lambda a, x, y: (math.cos(a), math.sin(a), x, y), st.floats(-math.pi, math.pi), coord, coord)


def moved(f, p):
    """Where frame f puts the local point p: R·p + t, written out."""
    c, s, x, y = f
    return (x + c * p[0] - s * p[1], y + s * p[0] + c * p[1])


@given(frame, frame, coord, coord)
def test_composing_is_moving_by_one_frame_then_the_other(a, b, px, py):
    assert moved(transforms.compose(a, b), (px, py)) == pytest.approx(moved(a, moved(b, (px, py))), abs=1e-9)


@given(frame, coord, coord)
def test_the_inverse_takes_a_point_back(a, px, py):
    assert moved(transforms.inverse(a), moved(a, (px, py))) == pytest.approx((px, py), abs=1e-9)
    assert transforms.compose(transforms.inverse(a), a) == pytest.approx(transforms.IDENTITY, abs=1e-9)


@given(frame, coord, coord)
def test_a_translation_moves_along_the_frames_own_axes(a, x, y):
    assert transforms.compose(a, transforms.translation(x, y)) == pytest.approx((a[0], a[1], *moved(a, (x, y))), abs=1e-9)


def test_a_joint_end_turns_about_the_joints_pivot():
    length, angle = 10.0, 0.3
    end = transforms.joint_end(length, angle)
    pivot = (0.0, -length / 2)
    # the child's origin is half a joint below the pivot, turned by the angle about it
    assert moved(end, (0.0, 0.0)) == pytest.approx((pivot[0] + 5 * math.sin(angle), pivot[1] - 5 * math.cos(angle)))
    assert (end[0], end[1]) == pytest.approx((math.cos(angle), math.sin(angle)))


def test_an_axis_frame_points_its_y_along_up():
    up = (0.6, 0.8)
    f = transforms.axis_frame((3.0, 4.0), up)
    assert moved(f, (0.0, 0.0)) == (3.0, 4.0)
    assert moved(f, (0.0, 1.0)) == pytest.approx((3.6, 4.8))
    assert moved(f, (1.0, 0.0)) == pytest.approx((3.8, 3.4))      # x is y turned clockwise


@pytest.mark.parametrize("value", [0.0, -1.0, math.inf, math.nan])
def test_a_rod_shrunk_to_nothing_is_refused_naming_the_part(value):
    stick = Character.load(STICK)
    with pytest.raises(CharacterError, match=r"part 'forearm_l': length must be a positive finite number"):
        stick.with_tweak("forearm_l", length=value)
    assert stick.with_tweak("forearm_l", length=1e-3).pose({}).vertices.size   # small is fine


@pytest.mark.parametrize("field, dims", [("top_width", (0, 2, 3)), ("bottom_width", (1, -2, 3)),
                                         ("length", (1, 2, math.inf)), ("top_width", ("1", 2, 3))])
def test_a_rod_names_the_size_that_is_wrong(field, dims):
    with pytest.raises(ValueError, match=f"^{field} must be a positive finite number, got "):
        Rod(*dims)


def test_a_rods_rows_are_its_top_and_bottom_edges():
    rows = Rod(4.0, 2.0, 5.0).rows()
    assert np.array_equal(rows, [[[-2, 0], [2, 0]], [[-1, -5], [1, -5]]])
