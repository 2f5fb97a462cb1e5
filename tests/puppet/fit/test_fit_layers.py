"""`puppet fit`'s layers: each limb drawn from a region of its own, the body painted in where
a limb drawn over it hid it, so a moved limb leaves no copy of itself on the body, and the
rest pose still shows the picture."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from puppet.fit import evaluate, layers
from puppet.fit.session import open_session
from rig.character import Character

SCREEN_SIZE = (640, 640)            # the screen fixture's (conftest.py)

NURSE = evaluate.SET / "nurse.png"          # hands on her hips: her arms lie on her body


@pytest.fixture(scope="module")
def nurse(tmp_path_factory):
    out = tmp_path_factory.mktemp("layers") / "nurse"
    session = open_session(NURSE, out, None, strict=True)
    try:
        path = session.save()
        return path, session.layers, session.figure
    finally:
        session.close()


def test_the_saved_image_holds_the_picture_and_each_limb_beside_it(nurse):
    path, made, _ = nurse
    ch = Character.load(path)
    assert ch.image_path.name == "nurse_layers.png" and (path.parent / "nurse.png").is_file()
    assert ch.picture_size == made.picture and ch.image_size[0] > made.picture[0]
    assert {lb.name for lb in ch.spec.limbs if lb.texture != (0.0, 0.0)} == {
        "arm_r", "arm_l", "leg_r", "leg_l", "head"}
    atlas = np.asarray(Image.open(ch.image_path).convert("RGBA"))
    picture = np.asarray(Image.open(path.parent / "nurse.png").convert("RGBA"))
    w, h = made.picture
    for limb in ("arm_r", "leg_l"):                 # each region copies the limb's own pixels
        x0, y0, x1, y1 = made.regions[limb]
        dx, dy = made.offsets[limb]
        region = atlas[y0:y1, x0:x1]
        m = 16                                      # a region's gutter may reach past the picture
        source = np.pad(picture, ((m, m), (m, m), (0, 0)))[y0 - dy + m:y1 - dy + m, x0 - dx + m:x1 - dx + m]
        shown = region[..., 3] > 0
        assert shown.sum() > 200 and np.array_equal(region[shown], source[shown])
    # the body is painted in where the arms lay on it, opaque
    assert made.filled.sum() > 100 and (atlas[:h, :w][made.filled][:, 3] == 255).all()


def test_at_rest_the_layers_draw_the_picture(nurse, screen):
    path, _, fig = nurse
    layered = Character.load(path)
    flat = fig.character(path.parent, layered.picture_size)
    a = evaluate.render_rest(layered, screen)
    b = evaluate.render_rest(flat, screen)
    figure = evaluate.truth(NURSE)
    pad = np.zeros(a.shape[:2], bool)
    pad[:figure.shape[0], :figure.shape[1]] = figure
    assert evaluate.differs(a, b)[pad].mean() < 0.01


def test_a_moved_arm_leaves_no_copy_of_itself_on_the_body(nurse, screen):
    path, made, fig = nurse
    layered = Character.load(path)
    flat = fig.character(path.parent, layered.picture_size)
    with_layers = evaluate.ghost_share(layered, made, screen, path.parent)
    one_picture = evaluate.ghost_share(flat, made, screen, path.parent)
    assert one_picture > 0.10                       # the arm's copy on her dress, as before
    assert with_layers < one_picture / 2


def _gap_shown(ch, gap, owner, screen) -> float:
    """Of the figure's pixels in the chin's gap, the most that show the background, the head
    turned either way as far as MOVES turns it."""
    import pygame

    from puppet.draw.renderer import CharacterRenderer
    from puppet.draw.view import View

    w, h = ch.picture_size
    ren = CharacterRenderer(screen.renderer, screen.window, ch, "bilinear")
    seen = []
    try:
        for _, turn in evaluate.MOVES["head"]:
            screen.renderer.draw_color = (*evaluate.GREY, 255)
            screen.renderer.clear()
            ren.draw(ch.pose({"neck": math.radians(turn)}), View(1.0, (0.0, 0.0)))
            drawn = pygame.surfarray.array3d(screen.renderer.to_surface()).transpose(1, 0, 2)[:h, :w]
            background = np.abs(drawn.astype(int) - evaluate.GREY).max(-1) <= 8
            seen.append(background[gap & (owner >= 0)].mean())
    finally:
        ren.close()
    return max(seen)


def test_a_turning_head_opens_no_gap_beside_its_neck(tmp_path, screen):
    """The wedge a turned neck's pin joint opens shows the chest, reaching on under the chin,
    painted in; before, the chest ended below the neck and the background showed there."""
    from puppet.fit.propose import chest_to_neck

    session = open_session(evaluate.SET / "teddy.png", tmp_path / "t", None, strict=True)
    try:
        path = session.save()
        fig, made = session.figure, session.layers
    finally:
        session.close()
    ch = Character.load(path)
    gap = layers.chin_zone(ch, ch.picture_size)[1]
    before = fig.copy()
    chest_to_neck(before)
    flat = before.character(path.parent, ch.picture_size)
    was, now = _gap_shown(flat, gap, made.owner, screen), _gap_shown(ch, gap, made.owner, screen)
    print(f"the chin's gap showing the background: {was:.1%} before, {now:.1%} now")
    assert was > 0.3 and now < was / 4      # the rest: where the chest is narrower than the neck


def test_reopening_a_layered_character_edits_its_picture(nurse):
    path, _, fig = nurse
    session = open_session(path.parent)
    try:
        picture = np.asarray(Image.open(path.parent / "nurse.png").convert("RGBA"))
        assert np.array_equal(session.rgba, picture)
        assert session.figure.image == "nurse.png" and "fit" not in session.figure.extra
        assert session.figure.to_data() == fig.to_data()
    finally:
        session.close()


@settings(max_examples=40)
@given(st.integers(0, 2 ** 32 - 1), st.integers(2, 12), st.integers(2, 12))
def test_a_fill_keeps_what_is_known_and_paints_within_its_colours(seed, hw, hh):
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (32, 32, 3), dtype=np.uint8)
    known = np.ones((32, 32), bool)
    y, x = rng.integers(0, 32 - hh), rng.integers(0, 32 - hw)
    hole = np.zeros((32, 32), bool)
    hole[y:y + hh, x:x + hw] = True
    known &= ~hole
    known[:, :int(rng.integers(0, 8))] = False          # unknown pixels are no source either
    rgb[~known & ~hole] = 255
    out = layers.fill(rgb, known, hole)
    assert np.array_equal(out[~hole], rgb[~hole])
    src = rgb[known]
    assert (out[hole] >= src.min(0)).all() and (out[hole] <= src.max(0)).all()
