"""Measuring the figure in a picture: its mask (alpha, key colour or border colour), its
specks and hairline gaps, and cuts across it at any angle."""
import argparse
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image, ImageDraw

from puppet.commands._args import colour as parse_colour  # --key-colour's, as --background's
from puppet.errors import UserError
from puppet.fit.silhouette import Silhouette, load_rgba
from test_fit_figures import save, stick_figure


@given(st.integers(0, 0xFFFFFF), st.booleans(), st.booleans())
def test_a_key_colour_reads_as_red_green_blue(v, hash_, upper):
    text = ("#" if hash_ else "") + (f"{v:06X}" if upper else f"{v:06x}")
    assert parse_colour(text) == (v >> 16, (v >> 8) & 255, v & 255)


@pytest.mark.parametrize("bad", ["", "#12345", "#1234567", "red", "#GG0000", "12 34 56"])
def test_a_bad_key_colour_is_one_clear_error(bad):
    with pytest.raises(argparse.ArgumentTypeError, match="expected #RRGGBB"):
        parse_colour(bad)


def _bar(width, angle_deg, length=260, size=400):
    """A transparent picture with one opaque bar of `width` through its centre."""
    img = Image.new("RGBA", (size, size), (0, 0, 0, 0))
    c = size / 2
    d = np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))])
    n = np.array([-d[1], d[0]])
    corners = [c + s * d * length / 2 + t * n * width / 2 for s, t in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    ImageDraw.Draw(img).polygon([tuple(p) for p in corners], fill=(90, 160, 220, 255))
    return np.asarray(img).copy(), d


@settings(max_examples=40)
@given(st.floats(20, 120), st.floats(-180, 180), st.floats(-0.3, 0.3))
def test_a_cut_across_a_bar_measures_its_width_at_any_angle(width, angle, along):
    rgba, d = _bar(width, angle)
    sil = Silhouette(rgba[..., 3] >= 128)
    point = np.array([200.0, 200.0]) + d * along * 260
    cut = sil.across(point, d)
    assert cut.inside
    assert abs(cut.width - width) <= 3.0                  # rasterising: up to 1.5 px a side
    # the bar's middle line: edges found on the pixel grid put the centre up to 1.5 px off, and
    # at that worst case the float rounding of a rotated point lands 5e-15 past it
    assert np.hypot(*(cut.centre - point)) <= 1.5 + 1e-9
    off = np.hypot(*(cut.centre - point))                # centred on the point: wider by the offset
    assert cut.width <= cut.span <= cut.width + 2 * off + 1.0


def test_a_cut_bridges_an_outline_sized_gap_but_not_a_real_one():
    m = np.zeros((200, 300), bool)
    m[50:150, 40:100] = m[50:150, 102:160] = True       # a 2 px hairline: one shape
    m[50:150, 200:260] = True                            # 40 px away: another
    sil = Silhouette(m)
    cut = sil.section((70, 100), (1, 0))
    assert cut.width == pytest.approx(120, abs=1.5)
    assert cut.centre[0] == pytest.approx(100, abs=1)


def test_the_figure_is_its_largest_piece_with_its_hairline_separated_parts_kept():
    rgba = np.zeros((300, 300, 4), np.uint8)
    rgba[100:200, 100:150, 3] = 255          # the body
    rgba[100:200, 152:170, 3] = 255          # a hand drawn as a separate shape, 2 px away
    rgba[10:14, 10:14, 3] = 255              # a speck far off
    sil = Silhouette.from_rgba(rgba, True)
    assert sil.bbox == (100, 100, 170, 200)
    assert not sil.mask[10:14, 10:14].any()


def test_a_picture_without_alpha_is_keyed_by_its_border_or_by_the_given_colour(tmp_path):
    drawn = stick_figure(background=(250, 250, 250, 255))
    opaque = stick_figure().rgba[..., 3] > 0
    for key in (None, (250, 250, 250)):
        rgba, has_alpha = load_rgba(save(drawn, tmp_path / "figure.jpg", "RGB"))
        assert not has_alpha
        sil = Silhouette.from_rgba(rgba, has_alpha, key)
        agree = (sil.mask == opaque).mean()
        assert agree > 0.99


def test_a_chosen_key_colour_wins_over_the_border(tmp_path):
    drawn = stick_figure(background=(0, 200, 0, 255))
    rgba, _ = load_rgba(save(drawn, tmp_path / "green.png", "RGB"))
    sil = Silhouette.from_rgba(rgba, False, parse_colour("#00C800"))
    assert (sil.mask == (stick_figure().rgba[..., 3] > 0)).mean() > 0.99


def test_extremities_are_the_hand_tips_top_and_feet():
    f = stick_figure()
    sil = Silhouette.from_rgba(f.rgba, True)
    x0, y0, x1, y1 = sil.bbox
    for side, truth in (("left", "arm_r.tip"), ("right", "arm_l.tip")):
        got = sil.extreme(side, rows=(y0, y0 + 0.6 * sil.height))
        assert np.hypot(*(got - f.points[truth])) < 0.02 * f.height
    assert abs(sil.extreme("top")[1] - f.points["top"][1]) < 2
    foot = sil.lowest_in(x0, (x0 + x1) / 2)
    assert abs(foot[1] - y1) < 2 and foot[0] < (x0 + x1) / 2


def test_not_an_image_is_one_clear_error(tmp_path):
    p = tmp_path / "notes.png"
    p.write_text("this is not a picture\n")
    with pytest.raises(UserError, match=r"notes\.png: not an image"):
        load_rgba(p)
    with pytest.raises(UserError, match="no such file"):
        load_rgba(tmp_path / "absent.png")


def test_a_tiny_picture_or_figure_is_one_clear_error(tmp_path):
    Image.new("RGBA", (20, 20), (255, 0, 0, 255)).save(tmp_path / "tiny.png")
    with pytest.raises(UserError, match=r"20x20 px; it needs at least 32"):
        load_rgba(tmp_path / "tiny.png")
    rgba = np.zeros((300, 300, 4), np.uint8)
    rgba[100:130, 100:120, 3] = 255
    with pytest.raises(UserError, match=r"figure is only 20x30 px"):
        Silhouette.from_rgba(rgba, True)


@pytest.mark.parametrize("fill", [0, 255])
def test_a_picture_with_no_figure_is_one_clear_error(fill):
    rgba = np.full((200, 200, 4), fill, np.uint8)
    with pytest.raises(UserError, match="no figure found"):
        Silhouette.from_rgba(rgba, True)


def test_key_coloured_paint_inside_the_figure_stays_figure():
    """Only background reached from the picture's edge is keyed out: a white patch on the
    shirt (enclosed by the figure) is part of the figure."""
    drawn = stick_figure(background=(255, 255, 255, 255))
    x, y = (int(v) for v in drawn.points["neck"])
    patch = (slice(y + 40, y + 70), slice(x - 15, x + 15))           # on the torso
    drawn.rgba[patch] = (255, 255, 255, 255)
    sil = Silhouette.from_rgba(drawn.rgba, False, (255, 255, 255))
    assert sil.mask[patch].all()
    assert (sil.mask == (stick_figure().rgba[..., 3] > 0)).mean() > 0.99
