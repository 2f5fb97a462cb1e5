"""Swap sets: a part shows one of several drawings of the same picture, chosen per pose; a
swap changes texture coordinates only, and the renderer draws the chosen drawing."""
import math
import shutil

import numpy as np
import pygame
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from puppet.draw.renderer import CharacterRenderer
from rig.character import Character
from rig.errors import CharacterError
from shared import KID, one_line_error, puppet, render


def kid_copy(tmp_path, swap_text):
    """The kid in tmp_path with its [[swap]] tables replaced by swap_text."""
    d = tmp_path / "kid"
    shutil.copytree(KID.parent, d)
    text = KID.read_text(encoding="utf-8")
    head = text.split("[[swap]]")[0]
    (d / "character.toml").write_text(head + swap_text, encoding="utf-8")
    return d / "character.toml"


def test_the_kid_has_a_mouth_set_and_eyes(kid):
    sets = {s.name: s.names for s in kid.swaps.swaps}
    assert set(sets["mouth"]) == {"closed", "open", "wide", "round"}
    assert set(sets["eyes"]) == {"open", "closed"}


def test_a_swap_changes_texture_coordinates_only(kid):
    a = kid.pose({"neck": 0.3}, {"mouth": "closed"})
    b = kid.pose({"neck": 0.3}, {"mouth": "wide", "eyes": "closed"})
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.degenerate, b.degenerate)   # the layout is the character's
    assert not np.array_equal(a.uv, b.uv)
    # the same choice is the same array, frame after frame: nothing new to upload or blend
    assert kid.pose({}, {"mouth": "wide", "eyes": "closed"}).uv is b.uv
    assert kid.pose().uv is kid.pose({}, {"mouth": "closed", "eyes": "open"}).uv


def test_unknown_sets_and_shapes_show_the_default(kid):
    rest = kid.pose().uv
    assert kid.pose({}, {"nose": "open", "mouth": "shouting"}).uv is rest


@settings(max_examples=40)
@given(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6))
def test_the_swap_quads_move_with_their_part(neck, waist):
    kid = Character.load(KID)
    mesh = kid.pose({"neck": neck, "waist": waist})
    head = [p.name for p in kid.parts].index("head")
    c, s, x, y = mesh.frames[head]
    first = kid.swaps.first_vertex
    corners = mesh.vertices[first:] * (1.0, -1.0)          # back to model space
    local = kid.swaps.local.reshape(-1, 2)
    expect = np.stack((x + c * local[:, 0] - s * local[:, 1], y + s * local[:, 0] + c * local[:, 1]), 1)
    np.testing.assert_allclose(corners, expect, atol=1e-9)
    # and each stays the rectangle it was in the picture
    q = corners.reshape(-1, 4, 2)
    for k, sw in enumerate(kid.swaps.swaps):
        assert math.dist(q[k, 0], q[k, 1]) == pytest.approx(sw.at[2])
        assert math.dist(q[k, 1], q[k, 2]) == pytest.approx(sw.at[3])


def test_the_swap_quads_go_with_their_part_when_it_is_detached(kid):
    """The mouth and eyes stay on the face of a head moved away from the neck."""
    first, rest = kid.swaps.first_vertex, kid.pose()
    moved = kid.with_tweak("head", offset=(0, -20)).pose({"neck": 0.0})
    np.testing.assert_allclose(moved.vertices[first:] - rest.vertices[first:], np.tile((0.0, -20.0), (8, 1)),
                               atol=1e-9)


def test_every_quad_swap_sets_too_is_drawn_as_the_two_triangles_that_cover_it(kid):
    """Quad q (a, b, c, d) of the layout is triangles 2q = (a, b, c) and 2q + 1 = (a, c, d);
    a swap set's quad is its own four vertices, after the skeleton's."""
    lay = kid.layout
    first = kid.swaps.first_vertex
    assert np.array_equal(lay.quads[lay.quad_kind == 3].ravel(), first + np.arange(4 * len(kid.swaps.swaps)))
    tris = lay.triangles.reshape(-1, 2, 3)
    assert len(tris) == len(lay.quads)
    for (a, b, c, d), (t1, t2) in zip(lay.quads.tolist(), tris.tolist()):
        assert sorted(t1) == sorted([a, b, c]) and sorted(t2) == sorted([a, c, d])


def test_a_swap_set_is_drawn_over_its_part_and_under_what_comes_after_it(kid):
    """Each set's quad comes right after the last quad of its part in the draw order."""
    kind, part = kid.layout.quad_kind, kid.layout.quad_part
    head = [p.name for p in kid.parts].index("head")
    swaps = np.flatnonzero(kind == 3)
    own = np.flatnonzero((part == head) & (kind != 3))
    assert len(swaps) == 2 and np.all(part[swaps] == head)
    assert own.max() + 1 == swaps.min() and swaps.max() - swaps.min() == 1
    assert swaps.max() + 1 == len(part) or part[swaps.max() + 1] != head


@pytest.mark.parametrize("mapping", ["affine", "bilinear"])
def test_the_renderer_draws_the_chosen_drawing_there_and_nothing_else_changes(screen, kid, mapping):
    drawer = CharacterRenderer(screen.renderer, screen.window, kid, mapping)
    try:
        closed = render(screen, drawer, kid.pose({}, {"mouth": "closed"}))
        opened = render(screen, drawer, kid.pose({}, {"mouth": "open"}))
        again = render(screen, drawer, kid.pose({}, {"mouth": "closed"}))
    finally:
        drawer.close()
    mouth = next(s for s in kid.swaps.swaps if s.name == "mouth")
    x, y, w, h = (int(v) for v in mouth.at)
    inside = np.zeros(closed.shape[:2], bool)
    inside[y - 1:y + h + 1, x - 1:x + w + 1] = True
    changed = np.abs(closed - opened).max(axis=-1) > 40
    assert changed[inside].sum() > 100                 # the open mouth is drawn...
    assert not changed[~inside].any()                  # ...in the mouth's place only
    np.testing.assert_array_equal(closed, again)
    # the open drawing is the picture's tile, pixel for pixel (where it is opaque)
    pic = pygame.surfarray.array3d(pygame.image.load(str(kid.image_path))).swapaxes(0, 1).astype(int)
    tx, ty = (int(v) for v in dict(mouth.shapes)["open"])
    diff = np.abs(opened[y + 2:y + h - 2, x + 2:x + w - 2] - pic[ty + 2:ty + h - 2, tx + 2:tx + w - 2])
    assert np.median(diff) <= 2


@pytest.mark.parametrize("swap, words", [
    ('[[swap]]\nname = "mouth"\npart = "nose"\nat = [296, 128, 48, 28]\nshapes = { closed = [296, 128] }\n',
     ["swap 'mouth' part", "no such part 'nose'"]),
    ('[[swap]]\nname = "mouth"\npart = "head"\nat = [296, 128, 48, 28]\nshapes = { closed = [296, 128], open = [620, 10] }\n',
     ["swap 'mouth' shapes.open", "outside the 640x720 picture"]),
    ('[[swap]]\nname = "mouth"\npart = "head"\nat = [296, 128, 48, 28]\nshapes = { closed = [296, 128] }\ndefault = "open"\n',
     ["swap 'mouth' default", "no shape named 'open'"]),
    ('[[swap]]\nname = "mouth"\npart = "head"\nat = [296, 128, 0, 28]\nshapes = { closed = [296, 128] }\n',
     ["swap 'mouth' at", "positive size"]),
])
def test_check_names_a_bad_swap_in_one_line(tmp_path, swap, words):
    f = kid_copy(tmp_path, swap)
    r = puppet("check", f)
    one_line_error(r, str(f), *words)
    assert not r.stdout
    with pytest.raises(CharacterError) as info:
        Character.load(f)
    assert str(info.value).startswith(f"{f}: {words[0]}")


def test_check_accepts_the_kid_with_its_swaps():
    r = puppet("check", KID)
    assert r.returncode == 0, r.stdout
