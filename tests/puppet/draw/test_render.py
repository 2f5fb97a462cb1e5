"""The renderer draws the kid headless on SDL's software renderer; the checks read the pixels."""
import math

import numpy as np
import pygame
import pytest

from puppet.draw.renderer import CharacterRenderer
from puppet.draw.view import View
from rig.joints import radial_params
from shared import MAGENTA, render


def background(pixels, clear=MAGENTA):
    """Where the clear colour shows (exactly: not even an antialiased edge covers it)."""
    return np.all(pixels == np.array(clear[:3]), axis=-1)


def covered(pixels, clear=MAGENTA):
    """Where the picture is mostly opaque: far from the clear colour."""
    return np.abs(pixels - np.array(clear[:3])).max(axis=-1) > 128


def picture_alpha(kid, margin=8):
    """The picture's alpha without its swap sets' other drawings (tiles in a free corner,
    drawn only in their set's place)."""
    alpha = pygame.surfarray.array_alpha(pygame.image.load(str(kid.image_path))).T.copy()
    for s in kid.swaps.swaps:
        for _, (x, y) in s.shapes:
            if (x, y) != s.at[:2]:
                alpha[max(int(y) - margin, 0):int(y + s.at[3]) + margin,
                      max(int(x) - margin, 0):int(x + s.at[2]) + margin] = 0
    return alpha


@pytest.fixture(params=["affine", "bilinear", "perspective"])
def drawer(request, screen, kid):
    r = CharacterRenderer(screen.renderer, screen.window, kid, request.param)
    yield r
    r.close()


@pytest.fixture(params=["affine", "bilinear"])
def whole_drawer(request, screen, kid):
    """The mappings that keep a bent joint's picture whole (perspective's homographies
    stretch the outline and transparent margin of the joint's outer side into it: README,
    Texture mappings; tests/puppet/draw/test_render_joints.py checks it has no cracks)."""
    r = CharacterRenderer(screen.renderer, screen.window, kid, request.param)
    yield r
    r.close()


def test_the_rest_pose_shows_the_whole_picture(screen, kid, drawer):
    drawn = covered(render(screen, drawer, kid.pose()))
    opaque = picture_alpha(kid) > 128
    overlap = (drawn & opaque).sum() / (drawn | opaque).sum()
    assert overlap > 0.97
    assert drawn.sum() > 0.2 * drawn.size          # the kid fills a good part of the frame


def test_the_forearm_moves_when_the_elbow_bends_and_nothing_else_does(screen, kid, drawer):
    rest_mesh = kid.pose()
    bent_mesh = kid.pose({"elbow_l": math.radians(70)})
    rest, bent = render(screen, drawer, rest_mesh), render(screen, drawer, bent_mesh)
    forearm = [p.name for p in kid.parts].index("forearm_l")
    x, y = kid.layout.bones(rest_mesh)[forearm].mean(axis=0).round().astype(int)
    assert not background(rest[y, x]) and background(bent[y, x])      # it left its place
    x, y = kid.layout.bones(bent_mesh)[forearm].mean(axis=0).round().astype(int)
    assert background(rest[y, x]) and not background(bent[y, x])      # and went where it bends
    changed = np.any(rest != bent, axis=-1)
    ys, xs = np.nonzero(changed)
    assert xs.min() > 320                      # only the character's left arm (viewer's right)


RADIAL = ["waist", "shoulder_r", "elbow_r", "shoulder_l", "elbow_l", "hip_r", "knee_r", "hip_l", "knee_l"]


@pytest.mark.parametrize("sign", [1, -1])
def test_no_background_shows_through_a_bent_radial_joint(screen, kid, whole_drawer, sign):
    """Bent to 90% of its critical angle, each joint's inscribed circle (shrunk to what is
    drawn, not the mesh's transparent margin) is covered by the picture: no crack opens."""
    drawer = whole_drawer
    sk = kid.skeleton
    for name in RADIAL:
        part = sk.parts[[p.name for p in kid.parts].index(name)]
        crit = float(radial_params(part.top_width, part.bottom_width, part.length)["crit_angle1"])
        lo, hi = kid.limits[name]
        angle = float(np.clip(sign * 0.9 * crit, lo, hi))
        mesh = kid.pose({name: angle})
        pixels = render(screen, drawer, mesh)
        j = kid.joint_names.index(name)
        # what is drawn lies up to 8 px inside the mesh (the legs); 2 px more for the edge's
        # antialiasing
        (cx, cy), r = kid.layout.joint_pivots(mesh)[j], kid.layout.joint_radius[j] - 10
        yy, xx = np.mgrid[0:pixels.shape[0], 0:pixels.shape[1]]
        inside = (xx + 0.5 - cx) ** 2 + (yy + 0.5 - cy) ** 2 < r * r
        assert inside.sum() > 100
        assert not background(pixels)[inside].any(), f"{name} at {math.degrees(angle):.0f} deg"


def test_perspective_draws_a_swap_sets_choice_as_bilinear_does(screen, kid):
    """A swap set's quad is rigid, so every mapping draws its chosen drawing the same; in
    `perspective` the texture coordinates are worked out every frame from the mesh's, which
    the choice changes."""
    pictures = {}
    for mapping in ("bilinear", "perspective"):
        r = CharacterRenderer(screen.renderer, screen.window, kid, mapping)
        pictures[mapping] = [render(screen, r, kid.pose({}, {"mouth": m})) for m in ("closed", "wide")]
        r.close()
    x, y, w, h = (int(v) for v in next(s for s in kid.swaps.swaps if s.name == "mouth").at)
    mouth = np.s_[y + 2:y + h - 2, x + 2:x + w - 2]

    def unlike(a, b):     # SDL rounds each triangle's texels its own way: strokes move a pixel
        return (np.abs(a[mouth] - b[mouth]).max(axis=-1) > 40).mean()   # (affine to bilinear: 2.5 %)

    assert unlike(*pictures["perspective"]) > 0.2                        # the drawing changed
    for a, b in zip(pictures["bilinear"], pictures["perspective"]):
        assert unlike(a, b) < 0.08                                       # and is the same drawing


BENT = {"elbow_l": 1.2, "knee_r": -0.9, "waist": 0.3, "neck": 0.4, "shoulder_r": -1.0}


@pytest.mark.parametrize("mapping", ["bilinear", "perspective"])
def test_batched_and_per_triangle_drawing_give_the_same_picture(screen, kid, mapping):
    """(In `perspective` the texture coordinates change every frame: a second pose too.)"""
    pictures = []
    for batched in (True, False):
        r = CharacterRenderer(screen.renderer, screen.window, kid, mapping, batched=batched,
                              unblended_opaque=False)
        assert r.batched is batched
        pictures.append([render(screen, r, kid.pose(bend)) for bend in (BENT, {"elbow_r": 0.8})])
        r.close()
    for a, b in zip(*pictures):
        assert np.array_equal(a, b)


def test_opaque_triangles_drawn_unblended_look_the_same(screen, kid):
    """The software renderer's shortcut: triangles over opaque texels only, unblended."""
    mesh = kid.pose(BENT)
    split = CharacterRenderer(screen.renderer, screen.window, kid, "bilinear")
    plain = CharacterRenderer(screen.renderer, screen.window, kid, "bilinear", unblended_opaque=False)
    try:
        assert split.batches is not None and any(opaque for opaque, _ in split.batches)
        a, b = render(screen, split, mesh), render(screen, plain, mesh)
    finally:
        split.close()
        plain.close()
    differ = np.any(a != b, axis=-1)
    assert differ.sum() <= 20                  # a few outline pixels at most, of 460,800


def _opaque_batch_texels(drawer, size):
    """The texels each unblended draw call covers."""
    uv = drawer.layout.uv.astype(float) * size
    out = []
    for opaque, indices in drawer.batches:
        if opaque:
            a, b, c = (uv[indices.reshape(-1, 3)[:, k]] for k in range(3))
            cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
            out.append(0.5 * np.abs(cross).sum())
    return out


def test_a_many_jointed_character_is_drawn_in_few_calls_and_looks_the_same(screen, kid):
    """Each draw call costs the software renderer its own 10-20 us: 200 narrow joints, each
    with a little opaque run, drawn unblended run by run took 150 calls and longer than the
    same triangles blended in one. Only runs worth a call get one; the picture is the same."""
    from puppet.bench.pose import many_joints, random_poses
    from puppet.draw.triangles import MIN_OPAQUE_TEXELS

    big = many_joints(kid.image_path)
    mesh = big.pose(random_poses(big, 1)[0])
    split = CharacterRenderer(screen.renderer, screen.window, big, "bilinear")
    plain = CharacterRenderer(screen.renderer, screen.window, big, "bilinear", unblended_opaque=False)
    try:
        assert len(split.batches) <= 10
        assert all(t >= MIN_OPAQUE_TEXELS for t in _opaque_batch_texels(split, big.image_size))
        assert sum(len(i) for _, i in split.batches) == 3 * split.layout.n_triangles
        a, b = render(screen, split, mesh), render(screen, plain, mesh)
    finally:
        split.close()
        plain.close()
    assert np.any(a != MAGENTA[:3])
    assert np.any(a != b, axis=-1).sum() <= 20


def test_the_kid_keeps_its_big_opaque_runs_unblended(screen, kid):
    r = CharacterRenderer(screen.renderer, screen.window, kid, "bilinear")
    try:
        texels = _opaque_batch_texels(r, kid.image_size)
    finally:
        r.close()
    from puppet.draw.triangles import MIN_OPAQUE_TEXELS
    assert len(texels) >= 5 and min(texels) >= MIN_OPAQUE_TEXELS


def test_a_view_fits_and_centres_the_character(kid):
    v = View.fit(kid.image_size, (1280, 720))
    w, h = kid.image_size
    corner = v.to_screen([[0, 0], [w, h]])
    assert corner[1, 1] - corner[0, 1] == pytest.approx(0.92 * 720)
    assert (corner[0, 0] + corner[1, 0]) / 2 == pytest.approx(640)
    assert np.allclose(v.to_image(v.to_screen([[10.0, 20.0]])[0]), [10, 20])
