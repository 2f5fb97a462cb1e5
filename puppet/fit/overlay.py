"""What the fitting editor draws over the picture: the skeleton being fitted (the patent's
FIG. 10), the mesh it makes, the posed bones, and lines of text. Drawn with the SDL
renderer's lines and filled rectangles, in screen pixels through a View."""
from __future__ import annotations

import math

import numpy as np

BONE = (255, 255, 255, 230)
RADIAL = (80, 200, 255, 255)
PIN = (255, 170, 60, 255)
TIP = (200, 255, 120, 255)
ROOT = (255, 120, 200, 255)
SELECTED = (255, 240, 40, 255)
UNSURE = (255, 60, 60, 255)      # a joint the fit placed by proportion, not found in the figure
HOVER = (255, 255, 255, 255)
MESH = (255, 255, 255, 70)
SHADOW = (0, 0, 0, 160)
HANDLE = 6              # screen px: half the size of a handle's square


def _line(renderer, a, b, colour) -> None:
    renderer.draw_color = colour
    renderer.draw_line((float(a[0]), float(a[1])), (float(b[0]), float(b[1])))


def polyline(renderer, points, colour, closed=False) -> None:
    pts = np.asarray(points, float)
    if closed:
        pts = np.vstack([pts, pts[:1]])
    renderer.draw_color = colour
    for a, b in zip(pts[:-1].tolist(), pts[1:].tolist()):
        renderer.draw_line(a, b)


def circle(renderer, centre, radius, colour, n=28) -> None:
    t = np.linspace(0, 2 * math.pi, n, endpoint=False)
    polyline(renderer, np.asarray(centre) + radius * np.stack([np.cos(t), np.sin(t)], 1), colour, True)


def square(renderer, centre, half, colour, filled=True) -> None:
    from pygame import Rect

    x, y = float(centre[0]), float(centre[1])
    rect = Rect(round(x - half), round(y - half), round(2 * half), round(2 * half))
    renderer.draw_color = colour
    (renderer.fill_rect if filled else renderer.draw_rect)(rect)


def mesh_outline(renderer, view, layout, mesh) -> None:
    """Every quad's edges, faint: the widths the character will have."""
    quads = view.to_screen(np.asarray(mesh.vertices))[np.asarray(layout.quads)]
    renderer.draw_color = MESH
    for q in quads.tolist():
        for k in range(4):
            renderer.draw_line(q[k], q[(k + 1) % 4])


def _across(a, b, width, scale):
    """The two ends of a width bar across the bone a→b at a (screen px)."""
    d = np.asarray(b, float) - np.asarray(a, float)
    n = math.hypot(*d) or 1.0
    perp = np.array([-d[1], d[0]]) / n * width * scale / 2
    return np.asarray(a) - perp, np.asarray(a) + perp


def skeleton(renderer, view, fig, selected=None, hovered=None) -> None:
    """Bones, joint pivots (radial: circle of its width; pin: square), tips and the root's
    ends; the selected handle in yellow; the joints the fit is unsure of ringed in red."""
    s = view.scale
    r = fig.root
    top, bottom = view.to_screen([r.top, r.bottom])
    _bone(renderer, top, bottom)
    for end, p, other, w in (("top", top, bottom, r.width[0]), ("bottom", bottom, top, r.width[1])):
        a, b = _across(p, other, w, s)
        _line(renderer, a, b, ROOT)
        _handle(renderer, p, ROOT, ("root", end), selected, hovered)
    for i, limb in enumerate(fig.limbs):
        nodes = view.to_screen(fig.nodes(limb))
        for a, b in zip(nodes[:-1], nodes[1:]):
            _bone(renderer, a, b)
        for k, j in enumerate(limb.joints):
            colour = RADIAL if j.kind == "radial" else PIN
            if j.kind == "radial":
                circle(renderer, nodes[k], max(j.width) * s / 2, colour[:3] + (150,))
            else:
                a, b = _across(nodes[k], nodes[k + 1], max(j.width), s)
                _line(renderer, a, b, colour)
            _handle(renderer, nodes[k], colour, (i, k), selected, hovered)
            if j.name in fig.unsure:
                circle(renderer, nodes[k], HANDLE + 5, UNSURE, 16)
                circle(renderer, nodes[k], HANDLE + 6, UNSURE, 16)
        a, b = _across(nodes[-1], nodes[-2], limb.tip_width, s)
        _line(renderer, a, b, TIP)
        _handle(renderer, nodes[-1], TIP, (i, "tip"), selected, hovered)


def _bone(renderer, a, b) -> None:
    _line(renderer, np.asarray(a) + 1, np.asarray(b) + 1, SHADOW)
    _line(renderer, a, b, BONE)


def _handle(renderer, p, colour, key, selected, hovered) -> None:
    square(renderer, p, HANDLE + 1, SHADOW)
    square(renderer, p, HANDLE, SELECTED if key == selected else colour)
    if key == hovered:
        square(renderer, p, HANDLE + 3, HOVER, filled=False)


def posed_bones(renderer, view, layout, mesh, highlight: int = -1) -> None:
    """The posed skeleton: each part's bone, and the pivots (the joint being turned in yellow)."""
    bones = view.to_screen(layout.bones(mesh).reshape(-1, 2)).reshape(-1, 2, 2)
    for a, b in bones:
        _bone(renderer, a, b)
    for j, p in enumerate(view.to_screen(layout.joint_pivots(mesh))):
        square(renderer, p, 3, SELECTED if j == highlight else BONE)


class Text:
    """Lines of text drawn as textures (pygame's default font)."""

    def __init__(self, renderer, size: int = 18):
        import pygame

        self.renderer = renderer
        self.font = pygame.font.Font(None, size)
        self.height = self.font.get_linesize()

    def draw(self, text: str, pos, colour=(240, 240, 240)) -> None:
        from pygame._sdl2 import video

        if not text:
            return
        surf = self.font.render(text, True, colour)
        tex = video.Texture.from_surface(self.renderer, surf)
        tex.draw(dstrect=(int(pos[0]), int(pos[1]), surf.get_width(), surf.get_height()))
