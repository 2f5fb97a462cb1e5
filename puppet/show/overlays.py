"""What is drawn over the character, each toggled by a key: the skeleton (bones, joint
pivots, the radial joints' inscribed circles, segments past their critical angle in red)
and text panels (the HUD, the key help, a status line)."""
from __future__ import annotations

import numpy as np

BLEND = 1
BONE, PIVOT, CIRCLE, DEGENERATE = (255, 220, 40, 255), (40, 230, 255, 255), (120, 255, 120, 255), (255, 40, 40, 150)
_CIRCLE = np.stack([np.cos(np.linspace(0, 2 * np.pi, 33)), np.sin(np.linspace(0, 2 * np.pi, 33))], axis=1)


def draw_skeleton(renderer, layout, mesh, view) -> None:
    """`mesh` a pose of the character whose MeshLayout `layout` is."""
    renderer.draw_blend_mode = BLEND
    bad = np.nonzero(mesh.degenerate)[0]
    pivots = view.to_screen(layout.joint_pivots(mesh))
    if len(bad):
        renderer.draw_color = DEGENERATE
        quads = view.to_screen(mesh.vertices[layout.quads[bad]]).tolist()
        for a, b, c, d in quads:
            renderer.fill_triangle(a, b, c)
            renderer.fill_triangle(a, c, d)
    renderer.draw_color = CIRCLE
    for (cx, cy), r in zip(pivots, layout.joint_radius * view.scale):
        if r > 0:
            pts = (_CIRCLE * r + (cx, cy)).tolist()
            for p, q in zip(pts, pts[1:]):
                renderer.draw_line(p, q)
    renderer.draw_color = BONE
    for top, bottom in view.to_screen(layout.bones(mesh)).tolist():
        renderer.draw_line(top, bottom)
    renderer.draw_color = PIVOT
    for x, y in pivots.tolist():
        renderer.fill_rect((x - 3, y - 3, 7, 7))


class TextPanel:
    """Lines of text in one texture on a translucent panel, remade only when they change."""

    def __init__(self, renderer, size: int = 18, colour=(235, 235, 235)) -> None:
        import pygame

        self.renderer = renderer
        self.font = pygame.font.Font(None, size)
        self.colour = colour
        self._lines: tuple[str, ...] = ()
        self._texture = None

    def set(self, lines) -> None:
        lines = tuple(lines)
        if lines == self._lines:
            return
        self._lines = lines
        self._texture = self._make(lines) if lines else None

    def _make(self, lines):
        import pygame
        from pygame._sdl2 import video

        rows = [self.font.render(line, True, self.colour) for line in lines]
        pad = 6
        w = max(r.get_width() for r in rows) + 2 * pad
        h = sum(r.get_height() for r in rows) + 2 * pad
        surface = pygame.Surface((w, h), pygame.SRCALPHA)
        surface.fill((0, 0, 0, 165))
        y = pad
        for r in rows:
            surface.blit(r, (pad, y))
            y += r.get_height()
        texture = video.Texture.from_surface(self.renderer, surface)
        texture.blend_mode = BLEND
        return texture

    def draw(self, x: int, y: int, anchor: str = "topleft") -> None:
        if self._texture is None:
            return
        rect = self._texture.get_rect(**{anchor: (x, y)})
        self.renderer.blit(self._texture, rect)
