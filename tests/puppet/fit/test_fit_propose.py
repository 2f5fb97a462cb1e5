"""The proposed skeleton: placed from the figure's extremities and proportions, widths
measured across it, every radial joint buildable, the result a character that loads and
poses. The kid's hand-made skeleton is the reference for where the joints belong."""
import math
import tomllib
from pathlib import Path

import numpy as np
import pygame
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from puppet.fit import propose as proposing
from puppet.fit.model import Figure
from puppet.fit.propose import propose
from puppet.fit.silhouette import Silhouette
from rig.joints import validate_radial
from shared import KID_DIR
from test_fit_figures import stick_figure

KID_TOLERANCE = 0.05        # of the figure's height (670 px: 33 px); the brief asks for ~8 %
DRAWN_TOLERANCE = 0.08      # for the drawn stick figures, whose joints are less distinct
TIP_TOLERANCE = 0.08


def points(fig: Figure) -> dict:
    out = {"pelvis.top": fig.root.top, "pelvis.bottom": fig.root.bottom}
    for limb in fig.limbs:
        out.update({j.name: j.at for j in limb.joints})
        out[f"{limb.name}.tip"] = limb.tip
    return {k: np.asarray(v, float) for k, v in out.items()}


@pytest.fixture(scope="module")
def kid_sil():
    return Silhouette.from_image(KID_DIR / "kid.png")


@pytest.fixture(scope="module")
def kid_fit(kid_sil):
    return propose(kid_sil, "kidfit", "kid.png")


def _near_the_kid(fig, height):
    """Every joint within KID_TOLERANCE of the hand-made kid's; the tips (where the mesh
    ends: the hand-made ones at a toe or a finger, the fitted ones at the farthest pixels
    along the bone) within TIP_TOLERANCE."""
    made = points(Figure.from_data(tomllib.loads((KID_DIR / "character.toml").read_text())))
    got = points(fig)
    assert set(made) == set(got)                      # the standard skeleton is the kid's
    err = {k: float(np.hypot(*(got[k] - made[k]))) / height for k in made}
    for k, e in err.items():
        limit = TIP_TOLERANCE if k.endswith(".tip") else KID_TOLERANCE
        assert e < limit, f"{k} is {e:.1%} of the height away"


def test_the_kid_is_fitted_near_its_hand_made_skeleton(kid_sil, kid_fit):
    fig, notes = kid_fit
    assert notes == [] and fig.unsure == set()
    _near_the_kid(fig, kid_sil.height)


def test_the_fitted_kid_has_the_kids_joint_kinds_and_draw_order(kid_fit):
    fig, _ = kid_fit
    made = Figure.from_data(tomllib.loads((KID_DIR / "character.toml").read_text()))
    kinds = {j.name: j.kind for lb in made.limbs for j in lb.joints}
    assert {j.name: j.kind for lb in fig.limbs for j in lb.joints} == kinds
    assert {lb.name: lb.draw for lb in fig.limbs} == {lb.name: lb.draw for lb in made.limbs}


def test_the_fitted_kid_covers_its_picture(kid_fit):
    """Drawn at rest with the app's renderer, the proposed mesh shows the whole figure."""
    from puppet.draw.renderer import CharacterRenderer
    from puppet.draw.view import View
    from puppet.draw.window import open_screen
    from puppet.fit.silhouette import main_figure

    fig, _ = kid_fit
    ch = fig.character(KID_DIR, (640, 720))
    screen = open_screen((640, 720), headless=True)
    try:
        drawer = CharacterRenderer(screen.renderer, screen.window, ch)
        screen.renderer.draw_color = (255, 0, 255, 255)
        screen.renderer.clear()
        drawer.draw(ch.pose(), View(1.0, (0.0, 0.0)))
        px = pygame.surfarray.array3d(screen.renderer.to_surface()).swapaxes(0, 1).astype(int)
        drawer.close()
    finally:
        screen.close()
    drawn = np.abs(px - (255, 0, 255)).max(axis=-1) > 128
    opaque = pygame.surfarray.array_alpha(pygame.image.load(str(KID_DIR / "kid.png"))).T > 128
    opaque = main_figure(opaque)        # not the specks: the kid's swap drawings are not figure
    assert (drawn & opaque).sum() / opaque.sum() > 0.985


def test_every_radial_joint_of_the_fit_passes_the_rigs_check(kid_fit):
    fig, _ = kid_fit
    for limb in fig.limbs:
        for j in limb.joints:
            if j.kind == "radial":
                validate_radial(j.width[0], j.width[1], j.length)


@settings(max_examples=25)
@given(st.lists(st.floats(-math.pi, math.pi), min_size=14, max_size=14))
def test_the_fitted_kid_poses_at_any_angles(kid_fit, angles):
    fig, _ = kid_fit
    ch = fig.character(KID_DIR, (640, 720))
    mesh = ch.pose(dict(zip(ch.joint_names, angles)))
    assert np.isfinite(mesh.vertices).all()


@settings(max_examples=12)
@given(arm=st.floats(-30, 30), leg=st.floats(5, 28), arm_len=st.floats(0.28, 0.42),
       leg_len=st.floats(0.38, 0.46), torso=st.floats(0.26, 0.34), scale=st.floats(0.35, 1.4))
def test_drawn_figures_are_fitted_where_their_joints_are(arm, leg, arm_len, leg_len, torso, scale):
    f = stick_figure(arm, leg, arm_len, leg_len, torso, scale)
    fig, _ = propose(Silhouette.from_rgba(f.rgba, True), "drawn", "drawn.png")
    got = points(fig)
    err = {k: float(np.hypot(*(got[k] - np.asarray(p)))) / f.height for k, p in f.points.items() if k in got}
    worst = max(err, key=err.get)
    assert err[worst] < DRAWN_TOLERANCE, f"{worst} is {err[worst]:.1%} of the height away"
    ch = fig.character(Path("."), (f.rgba.shape[1], f.rgba.shape[0]))
    assert np.isfinite(ch.pose({n: 1.0 for n in ch.joint_names}).vertices).all()


def _blob():
    rgba = np.zeros((300, 300, 4), np.uint8)
    yy, xx = np.mgrid[:300, :300]
    rgba[(xx - 150) ** 2 + (yy - 150) ** 2 < 100 ** 2, 3] = 255
    return Silhouette.from_rgba(rgba, True)


def test_a_figure_with_no_limbs_apart_gets_the_skeleton_at_the_standard_proportions():
    """A disc: no hand, foot or head shows apart from the body. It still gets a character,
    inside its box, and says which joints are guesses."""
    fig, notes = propose(_blob(), "blob", "blob.png")
    assert {"shoulder_r", "elbow_l", "hip_r", "ankle_l"} <= fig.unsure
    assert notes[0].startswith("unsure of ") and "shoulder_r" in notes[0]
    x0, y0, x1, y1 = 50, 50, 250, 250
    for name, p in points(fig).items():
        assert x0 - 15 <= p[0] <= x1 + 15 and y0 - 15 <= p[1] <= y1 + 15, name
    ch = fig.character(Path("."), (300, 300))
    assert len(ch.joint_names) == 14


def _one_joint_limb(width, length, span=200.0):
    """A pelvis and a one-joint limb (the template's head) hanging from it."""
    fig = proposing.template("t", "t.png")
    fig.limbs = [next(lb for lb in fig.limbs if lb.name == "head")]
    fig.limbs[0].parent = "pelvis"
    limb = fig.limbs[0]
    j = limb.joints[0]
    j.at, limb.tip = [100.0, 300.0], [100.0, 300.0 - span]
    j.kind, j.width, j.length = "radial", list(width), length
    return fig, limb, j


def test_a_steep_taper_is_lengthened_into_a_valid_radial_joint():
    fig, limb, j = _one_joint_limb((90, 45), 20.0)
    with pytest.raises(ValueError):
        validate_radial(90, 45, 20.0)
    assert proposing.settle(fig) == []
    assert j.kind == "radial" and j.length > 20.0
    validate_radial(*j.width, j.length)


def test_a_taper_too_steep_for_the_room_falls_back_to_a_pin_joint():
    fig, limb, j = _one_joint_limb((160, 20), 10.0, span=20.0)
    notes = proposing.settle(fig)
    assert j.kind == "pin"
    assert "neck: widths 160 and 20 taper too steeply" in notes[0]


@settings(max_examples=60)
@given(st.lists(st.floats(1, 300), min_size=1, max_size=6), st.floats(1, 200),
       st.lists(st.floats(0.1, 0.95), min_size=6, max_size=6, unique=True))
def test_the_covering_trapezoid_covers_every_cut(need, a_min, ts):
    t = np.sort(np.asarray(ts[: len(need)]))
    need = np.asarray(need)
    a, b = proposing._cover_pair(t, need, a_min)
    assert a >= a_min - 1e-6 and b >= 1 - 1e-6
    assert np.all(a * (1 - t) + b * t >= need - 1e-6)


def test_the_kid_as_a_jpeg_on_white_is_fitted_as_well(tmp_path):
    """No alpha: the white border is keyed out, the cream stripes and white socks inside
    the outline are kept, and the joints land where they do from the PNG."""
    from PIL import Image

    from puppet.fit.silhouette import load_rgba

    im = Image.open(KID_DIR / "kid.png")
    flat = Image.new("RGBA", im.size, (255, 255, 255, 255))
    flat.alpha_composite(im)
    flat.convert("RGB").save(tmp_path / "kid.jpg", quality=85)
    rgba, has_alpha = load_rgba(tmp_path / "kid.jpg")
    sil = Silhouette.from_rgba(rgba, has_alpha)
    fig, _ = propose(sil, "kidjpg", "kidjpg.png")
    assert fig.unsure == set()
    _near_the_kid(fig, sil.height)
