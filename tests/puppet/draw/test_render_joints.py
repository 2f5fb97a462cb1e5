"""Every radial joint of every character in config/characters/, bent through its whole range
in 5 degree steps, drawn headless on SDL's software renderer: in `affine` and `bilinear` the
pixels of the joint must be whole (no background inside its inscribed circle) and its
texture must run on into both neighbouring rods (no seam wider than one pixel where they
meet). In `perspective` neither can hold (each segment's homography stretches the outer
side's outline and transparent margin into the circle, and steps at the segments' and the
rods' edges: README, Texture mappings); what must hold is that its cells leave no crack:
drawn with the picture made opaque, no background shows inside the circle.

Only the joint's neighbourhood is drawn: a small window, the character placed so that the
joint's pivot is at its centre, one renderer per character and mapping."""
import math
import shutil

import numpy as np
import pygame
import pytest

from puppet.draw.renderer import CharacterRenderer
from puppet.draw.view import View
from puppet.draw.window import open_screen
from rig.character import Character
from shared import CHARACTERS, MAGENTA, render

CHARACTER_FILES = sorted(CHARACTERS.glob("*/character.toml"))
STEP = math.radians(5)
OFFSETS = (-1.5, 0.0, 1.5)               # across a joint-rod edge, px
WHOLE = ("affine", "bilinear")           # the mappings that keep a bent joint's picture whole
TOLERANCE = 40                           # of 255, per channel: a stripe or outline antialiased
STRAY = 3        # mismatched points allowed an edge (of ~160): a pixel or two at the crease,
                 # where SDL rounds a sliver triangle's corners together; a seam spans the edge
NEIGHBOURS = [(dx, dy) for dy in (-1, 0, 1) for dx in (-1, 0, 1)]
TEXELS = [(dx, dy) for dy in range(-2, 3) for dx in range(-2, 3)]


def radial_joints(character):
    """[(joint name, joint part index, parent rod index, child rod index)]."""
    parts = character.parts
    out = []
    for i, p in enumerate(parts):
        if p.kind != "radial":
            continue
        child = next(k for k, c in enumerate(parts) if c.parent == i)
        out.append((p.name, i, p.parent, child))
    return out


def angles_within(character, name):
    lo, hi = character.limits[name]
    first = math.ceil(lo / STEP - 1e-9)
    return [k * STEP for k in range(first, int(math.floor(hi / STEP + 1e-9)) + 1)]


class Sweep:
    """One character in one small window: draws it posed with a joint at the centre."""

    def __init__(self, path):
        self.character = Character.load(path)
        self.rest = self.character.pose()
        sk = self.character.skeleton.parts
        reach = max(math.hypot(max(p.top_width, p.bottom_width), p.length) / 2
                    for p in sk if p.kind == "radial")
        self.half = int(math.ceil(reach)) + 8
        self.screen = open_screen((2 * self.half, 2 * self.half), headless=True)
        image = pygame.image.load(str(self.character.image_path))
        self.rgba = np.dstack([pygame.surfarray.array3d(image).swapaxes(0, 1),
                               pygame.surfarray.array_alpha(image).T]).astype(int)
        self.drawers = {}

    def drawer(self, mapping):
        if mapping not in self.drawers:
            self.drawers[mapping] = CharacterRenderer(self.screen.renderer, self.screen.window,
                                                      self.character, mapping)
        return self.drawers[mapping]

    def draw(self, mapping, mesh, pivot):
        view = View(1.0, (self.half - round(pivot[0]), self.half - round(pivot[1])))
        return render(self.screen, self.drawer(mapping), mesh, view), np.asarray(view.offset, float)

    def draw_joint(self, mapping, mesh, j, radius):
        """Drawn with joint j at the centre: (pixels, offset, how many background pixels
        show within `radius` of its pivot)."""
        pivot = self.character.layout.joint_pivots(mesh)[j]
        pixels, offset = self.draw(mapping, mesh, pivot)
        cx, cy = pivot + offset
        yy, xx = np.mgrid[0:2 * self.half, 0:2 * self.half] + 0.5
        inside = (xx - cx) ** 2 + (yy - cy) ** 2 < radius ** 2
        return pixels, offset, int(background(pixels)[inside].sum())

    def close(self):
        for d in self.drawers.values():
            d.close()
        self.screen.close()


@pytest.fixture(scope="module", params=CHARACTER_FILES, ids=lambda p: p.parent.name)
def sweep(request):
    s = Sweep(request.param)
    yield s
    s.close()


def background(pixels):
    return np.all(pixels == np.array(MAGENTA[:3]), axis=-1)


def opaque_radius(sweep, joint_part):
    """Radius of the joint's inscribed circle that its picture covers: the circle touches
    the mesh's lateral edges, and the picture may leave a transparent margin inside them.
    Measured at rest across the pivot, less 2 px for the outline's antialiasing."""
    j = sweep.character.joint_names.index(sweep.character.parts[joint_part].name)
    (cx, cy), r = sweep.character.layout.joint_pivots(sweep.rest)[j], sweep.character.layout.joint_radius[j]
    c, s = sweep.rest.frames[joint_part][:2]
    across = np.array([c, -s])                 # the joint's x axis, in image coordinates
    ts = np.arange(-r, r + 0.25, 0.25)
    pts = np.array([cx, cy]) + ts[:, None] * across
    alpha = sweep.rgba[pts[:, 1].astype(int), pts[:, 0].astype(int), 3]
    solid = ts[alpha == 255]
    return min(-solid.min(), solid.max()) - 2.0


def edge(layout, sel, which):
    """Posed corners (left, right) of the joint's top (0) or bottom (1) edge."""
    q = layout.quads[sel[0]] if which == 0 else layout.quads[sel[-1]]
    a, b = (q[0], q[1]) if which == 0 else (q[3], q[2])
    return a, b


def texel_at(layout, xy, order, points):
    """For each screen point: the texture coordinate (u, v) the triangle drawn last over it gives it,
    and that triangle (-1: none). xy: the layout's screen positions; order: the triangles
    to consider, in draw order."""
    tri = xy[layout.indices.reshape(-1, 3)[order]]               # (T, 3, 2)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    p = points[:, None, :] - a[None]
    w1 = (p[..., 0] * (c[:, 1] - a[:, 1]) - p[..., 1] * (c[:, 0] - a[:, 0])) / det
    w2 = (p[..., 1] * (b[:, 0] - a[:, 0]) - p[..., 0] * (b[:, 1] - a[:, 1])) / det
    inside = (w1 >= -1e-9) & (w2 >= -1e-9) & (w1 + w2 <= 1 + 1e-9)
    last = np.where(inside.any(axis=1), len(order) - 1 - np.argmax(inside[:, ::-1], axis=1), -1)
    k = np.maximum(last, 0)
    w1, w2 = w1[np.arange(len(points)), k], w2[np.arange(len(points)), k]
    uv = layout.uv[layout.indices.reshape(-1, 3)[order[k]]].astype(float)      # (P, 3, 2)
    texel = (1 - w1 - w2)[:, None] * uv[:, 0] + w1[:, None] * uv[:, 1] + w2[:, None] * uv[:, 2]
    return texel, np.where(last >= 0, order[k], -1)


def seam_failures(sweep, drawer, mesh, pixels, offset, joint_part, rod, which):
    """Points across the edge between the joint and `rod` whose drawn pixel shows none of
    the texels within one of the texel its triangle maps there: a gap, a dropped triangle
    or a texture that breaks. The texel each side shows is the one its own triangles give,
    so a joint's legitimate stretch beside the edge is not taken for a seam; both sides
    give the same texels on the edge itself, which they share. Points drawn over by other
    parts (a folded limb) or by the joint's other half are not the seam's to judge."""
    layout = drawer.layout
    h, w = pixels.shape[:2]
    xy = layout.positions(mesh.vertices) + offset
    quad_part = sweep.character.layout.quad_part
    sel = np.flatnonzero(quad_part == joint_part)
    half = sel[:len(sel) // 2] if which == 0 else sel[len(sel) // 2:]    # the half at this edge
    ia, ib = edge(sweep.character.layout, sel, which)
    p0, p1 = mesh.vertices[ia] + offset, mesh.vertices[ib] + offset
    along = (p1 - p0) / np.hypot(*(p1 - p0))
    normal = np.array([-along[1], along[0]])
    s = np.linspace(0.025, 0.975, 24)[:, None]      # not the corners: the outline meets there
    points = np.concatenate([p0 + (p1 - p0) * s + d * normal for d in OFFSETS])
    # the triangles that may cover the points (or their neighbours), in draw order
    corner = xy[layout.indices.reshape(-1, 3)]
    lo, hi = points.min(axis=0) - 2, points.max(axis=0) + 2
    near = np.all(corner.max(axis=1) >= lo, axis=1) & np.all(corner.min(axis=1) <= hi, axis=1)
    near[layout.flat_triangles(xy, mesh.degenerate)] = False
    order = np.flatnonzero(near)
    shifted = np.concatenate([points + o for o in NEIGHBOURS])
    texels_near, tris_near = texel_at(layout, xy, order, shifted)
    centre = NEIGHBOURS.index((0, 0)) * len(points)
    t = tris_near[centre:centre + len(points)]
    quad = layout.triangle_quad[np.maximum(t, 0)]
    mine = (t >= 0) & ((quad_part[quad] == rod) | np.isin(quad, half))
    tw, th = sweep.character.image_size
    sx, sy = np.floor(points).astype(int).T
    drawn = pixels[np.clip(sy, 0, h - 1), np.clip(sx, 0, w - 1)]
    # one pixel of slack, and two texels: SDL's software renderer truncates corners to
    # whole pixels and texture coordinates to whole texels, which moves a stripe by up to
    # two pixels anywhere (a rod too); a seam, a gap or a lost triangle moves it further
    txy = np.floor(texels_near * (tw, th)).astype(int).reshape(len(NEIGHBOURS), len(points), 2)
    tx, ty = txy[..., 0].T, txy[..., 1].T                   # (P, neighbours)
    mine &= (tx[:, 4] > 1) & (ty[:, 4] > 1) & (tx[:, 4] < tw - 2) & (ty[:, 4] < th - 2)
    dx, dy = np.array(TEXELS).T
    gx = np.clip(tx[:, :, None] + dx, 0, tw - 1).reshape(len(points), -1)
    gy = np.clip(ty[:, :, None] + dy, 0, th - 1).reshape(len(points), -1)
    texels = sweep.rgba[gy, gx]                             # (P, neighbours x texels, 4)
    best = np.abs(drawn[:, None, :] - texels[..., :3]).max(axis=-1).min(axis=1)
    inner = [k for k, (a, b) in enumerate(TEXELS) if abs(a) < 2 and abs(b) < 2]
    solid = np.all(texels.reshape(len(points), len(NEIGHBOURS), len(TEXELS), 4)[:, 4, inner, 3] == 255, axis=1)
    judged = mine & solid
    return int((judged & (best > TOLERANCE)).sum()), int(judged.sum())


@pytest.mark.parametrize("mapping", WHOLE)
def test_every_bend_of_every_radial_joint_is_drawn_whole(sweep, mapping):
    ch = sweep.character
    problems = []
    frames = 0
    for name, part, parent, child in radial_joints(ch):
        j = ch.joint_names.index(name)
        radius = opaque_radius(sweep, part)
        assert radius > 4, f"{name}: its picture leaves too little of the inscribed circle to judge"
        for angle in angles_within(ch, name):
            mesh = ch.pose({name: angle})
            pixels, offset, holes = sweep.draw_joint(mapping, mesh, j, radius)
            frames += 1
            where = f"{ch.name} {name} at {math.degrees(angle):.0f} deg ({mapping})"
            if holes:
                problems.append(f"{where}: {holes} background pixels inside the inscribed circle")
            for rod, which in ((parent, 0), (child, 1)):
                fails, checked = seam_failures(sweep, sweep.drawer(mapping), mesh, pixels, offset,
                                               part, rod, which)
                if fails > STRAY:
                    problems.append(f"{where}: {fails} of {checked} texels break at the edge with "
                                    f"{ch.parts[rod].name}")
    assert frames > 100
    assert not problems, "\n".join(problems[:20]) + f"\n({len(problems)} in all)"


@pytest.fixture(scope="module", params=CHARACTER_FILES, ids=lambda p: p.parent.name)
def opaque_sweep(request, tmp_path_factory):
    """The character with its picture made opaque everywhere, margins included: whatever
    background shows inside a joint then is a crack between its triangles."""
    where = tmp_path_factory.mktemp(request.param.parent.name) / "character"
    shutil.copytree(request.param.parent, where)
    image = Character.load(request.param).image_path
    surface = pygame.image.load(str(image))
    alpha = pygame.surfarray.pixels_alpha(surface)
    alpha[:] = 255
    del alpha
    pygame.image.save(surface, str(where / image.relative_to(request.param.parent)))
    s = Sweep(where / request.param.name)
    yield s
    s.close()


def test_perspective_leaves_no_crack_in_any_bend_of_any_radial_joint(opaque_sweep):
    sweep = opaque_sweep
    ch = sweep.character
    problems, frames = [], 0
    for name, _, _, _ in radial_joints(ch):
        j = ch.joint_names.index(name)
        for angle in angles_within(ch, name):
            mesh = ch.pose({name: angle})
            # the whole circle, less a pixel and a half where it touches the outline
            _, _, holes = sweep.draw_joint("perspective", mesh, j, ch.layout.joint_radius[j] - 1.5)
            frames += 1
            if holes:
                problems.append(f"{ch.name} {name} at {math.degrees(angle):.0f} deg: {holes} background "
                                "pixels inside the inscribed circle")
    assert frames > 100
    assert not problems, "\n".join(problems[:20]) + f"\n({len(problems)} in all)"
