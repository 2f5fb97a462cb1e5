"""Draws a posed character: its picture is the one texture, alpha-blended, mapped onto the
posed mesh's triangles in the mesh's draw order (pygame-ce's SDL renderer, any backend;
headless with SDL_VIDEODRIVER=dummy it is SDL's software renderer, same picture)."""
from __future__ import annotations

import numpy as np

from puppet.draw.perspective import choose_grid, reference_scale
from puppet.draw.sdl_geometry import make_texture
from puppet.draw.triangles import TriangleLayout, draw_batches, narrow_pieces, opaque_triangles, texel_areas
from puppet.draw.view import View
from puppet.errors import UserError
from rig.swaps import SWAP_KIND


def load_rgba(path, expected_size) -> bytes:
    """The picture's pixels, R G B A bytes, row by row."""
    import pygame

    from puppet.draw.picture import check_picture

    check_picture(path)       # broken data: one line, not libpng's message and pygame's
    try:
        surface = pygame.image.load(str(path))
    except (pygame.error, FileNotFoundError, OSError) as exc:
        raise UserError(f"{path}: cannot load the character's image: {exc}") from None
    if surface.get_size() != tuple(expected_size):
        raise UserError(f"{path}: image is {surface.get_size()}, expected {tuple(expected_size)}")
    return pygame.image.tobytes(surface, "RGBA")


GOLDEN = (5 ** 0.5 - 1) / 2


def nudge(xy: np.ndarray) -> np.ndarray:
    """Screen positions moved by less than 1/256 px, so that no quad is exactly axis-aligned.

    SDL's software renderer redraws two consecutive triangles that form an exactly
    axis-aligned rectangle as a rectangle copy, which rounds differently from its triangles
    and leaves one-pixel cracks between a vertical limb's segments. The nudge of x depends
    on y and that of y on x, so such a rectangle's corners move apart; and it depends on the
    position only (snapped to 1/1024 px first), so vertices that coincide, as the two halves
    of a joint do at their middle edge, still coincide and no crack opens between them."""
    q = np.round(xy * 1024.0) / 1024.0
    out = q.copy()
    out[:, 0] += (q[:, 1] * GOLDEN) % 1.0 / 256
    out[:, 1] += (q[:, 0] * GOLDEN) % 1.0 / 256
    return out


class CharacterRenderer:
    """CharacterRenderer(renderer, window, character, mapping="affine") — draw(mesh, view).

    The texture, the triangle layout (from the character's MeshLayout: its texture
    coordinates, quads and draw order) and the output buffers are made once here; a frame
    is numpy on a pose's vertices and one draw call (see puppet.draw.sdl_geometry)."""

    def __init__(self, renderer, window, character, mapping: str = "affine",
                 grid: int | None = None, batched: bool | None = None,
                 unblended_opaque: bool = True) -> None:
        self.character = character
        rgba = load_rgba(character.image_path, character.image_size)
        w, h = character.image_size
        self.alpha = np.ascontiguousarray(np.frombuffer(rgba, np.uint8).reshape(h, w, 4)[..., 3])
        self.texture = make_texture(renderer, window, rgba, character.image_size, batched)
        self._target = renderer, window
        self._mesh_layout = character.layout
        self._rest = character.pose()
        self._swap_quad = np.asarray(self._mesh_layout.quad_kind) == SWAP_KIND
        self.grid = grid
        self._perspective_grid = None
        self._narrow = None
        self.unblended_opaque = unblended_opaque
        self.set_mapping(mapping)

    @property
    def batched(self) -> bool:
        return self.texture.batched

    def set_mapping(self, mapping: str) -> None:
        """`affine`, `bilinear` or `perspective` (a character's mesh topology never changes:
        built once). The grid is the one given, else the mapping's own: in `perspective`,
        the one its error bound asks for with the character fitted into 1280x720; in
        `bilinear`, narrow limbs whose joints crease by at most half a pixel there in one
        column are drawn in one (narrow_pieces)."""
        rows = None
        if mapping == "perspective" and self.grid is None:
            if self._perspective_grid is None:
                self._perspective_grid = choose_grid(self.character, reference_scale(self.character.image_size))
            columns, rows = self._perspective_grid
            self.layout = TriangleLayout(self._mesh_layout, self._rest, mapping, columns, segment_rows=rows)
        elif mapping == "bilinear" and self.grid is None:
            if self._narrow is None:
                self._narrow = narrow_pieces(self.character, reference_scale(self.character.image_size))
            self.layout = TriangleLayout(self._mesh_layout, self._rest, mapping, narrow=self._narrow)
        else:
            self.layout = TriangleLayout(self._mesh_layout, self._rest, mapping, self.grid)
        self.mapping = mapping
        self._xy = np.empty((self.layout.n_vertices, 2), np.float32)
        order, runs = np.arange(self.layout.n_triangles), None
        if self.texture.software and self.unblended_opaque:   # see BatchedTexture
            # A swap set's quad is never drawn unblended: its other drawings may not be opaque.
            # Nor is a triangle whose texture coordinates move (`perspective`'s joints).
            opaque = (opaque_triangles(self.layout, self.alpha) & ~self._swap_quad[self.layout.triangle_quad]
                      & ~self.layout.moving_triangles)
            order, runs = draw_batches(self.layout, opaque, self._mesh_layout.quads,
                                       texel_areas(self.layout, self.character.image_size))
        # The triangles as drawn, in one array the batches are views of; a frame rewrites
        # only the few flat ones (see _collapse_flat).
        self._tris = np.ascontiguousarray(self.layout.indices.reshape(-1, 3)[order])
        self._given = self._tris.copy()
        self._slot = np.empty(len(order), np.intp)
        self._slot[order] = np.arange(len(order))
        self._flat = np.zeros(0, np.intp)
        self._indices = self._tris.reshape(-1)
        self.batches = None if runs is None else [(flag, self._indices[3 * a:3 * b]) for flag, a, b in runs]

    def _collapse_flat(self, degenerate) -> None:
        """Hand the cusp's flat triangles over as one vertex three times: they draw nothing
        either way, but SDL's software renderer would merge a flat one with the triangle
        before it into a rectangle of size zero and drop both (TriangleLayout.flat_triangles).
        A triangle of one repeated vertex shares one or three corners with its neighbours,
        never the two that rectangle needs."""
        if len(self._flat):
            self._tris[self._flat] = self._given[self._flat]
        flat = self.layout.flat_triangles(self._xy, degenerate)
        self._flat = self._slot[flat]
        if len(self._flat):
            self._tris[self._flat] = self._tris[self._flat, :1]

    def draw(self, mesh, view: View) -> None:
        # new texture coordinates when a swap set's choice changes them, or every frame in
        # `perspective`; the texture stays the same
        xy, uv = self.layout.update(mesh.vertices, mesh.uv, mesh.degenerate)
        self._xy[:] = nudge(view.to_screen(xy))
        if not self.texture.batched:               # one call a triangle: nothing is merged
            # (it keeps the texture coordinates it was last handed unless handed new ones)
            self.texture.draw(self._xy, uv if self.layout.fixed_uv else uv.copy(), self.layout.indices)
            return
        self._collapse_flat(mesh.degenerate)
        if self.batches is not None:
            self.texture.draw_batches(self._xy, uv, self.batches)
        else:
            self.texture.draw(self._xy, uv, self._indices)

    def set_picture(self, rgba: bytes) -> None:
        """Draw from other R G B A bytes of the picture's size (fit's ghost measure tints one
        limb's pixels at a time): a new texture, and the layout made again only if the alpha,
        which decides the opaque triangles, is not the same."""
        w, h = self.character.image_size
        alpha = np.frombuffer(rgba, np.uint8).reshape(h, w, 4)[..., 3]
        texture = make_texture(*self._target, rgba, (w, h), self.batched)
        self.texture.close()
        self.texture = texture
        if not np.array_equal(alpha, self.alpha):
            self.alpha = np.ascontiguousarray(alpha)
            self.set_mapping(self.mapping)

    def close(self) -> None:
        self.texture.close()
