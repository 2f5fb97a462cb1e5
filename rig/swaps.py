"""Swap sets: alternative drawings of one area of a part (mouth shapes, eyes open or closed),
each a rectangle of the same picture, one shown at a time.

A set is drawn as one extra rigid quad over its part, right after the part's own quads. The
quad's corners move with the part; choosing a drawing changes only its texture coordinates,
so the picture is still uploaded once and a swap costs no new texture (see Character.pose).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Collection, Iterable, Mapping, Sequence, TypeGuard

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rig.errors import CharacterError
from rig.transforms import Frame

SWAP_KIND = 3        # MeshLayout.quad_kind of a swap set's quad


@dataclass(frozen=True)
class SwapSpec:
    name: str                                  # the set's name, and the channel that chooses
    part: str                                  # the part it is drawn on
    at: tuple[float, float, float, float]      # x, y, w, h in the picture: where it is drawn
    shapes: tuple[tuple[str, tuple[float, float]], ...]   # name, top-left of its drawing
    default: str
    where: str

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.shapes)


def _numbers(v: object, n: int) -> TypeGuard[list[int | float]]:
    return isinstance(v, list) and len(v) == n and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)


def parse_swaps(tables: object, path: Path) -> tuple[SwapSpec, ...]:
    """The [[swap]] tables of a character file, checked on their own (the part and the
    picture's size are checked by check_swaps once the character is built)."""
    if not isinstance(tables, list):
        raise CharacterError(f"{path}: swap: must be an array of tables ([[swap]])")
    out: list[SwapSpec] = []
    seen: set[str] = set()
    for k, t in enumerate(tables):
        where = f"swap #{k + 1}"
        if not isinstance(t, dict):
            raise CharacterError(f"{path}: {where}: must be a table")
        name = t.get("name")
        if not isinstance(name, str) or not name:
            raise CharacterError(f"{path}: {where} name: must be a non-empty string, got {name!r}")
        where = f"swap {name!r}"
        if name in seen:
            raise CharacterError(f"{path}: {where}: the name is used twice")
        seen.add(name)
        part = t.get("part")
        if not isinstance(part, str) or not part:
            raise CharacterError(f"{path}: {where} part: must be a part's name, got {part!r}")
        at = t.get("at")
        if not _numbers(at, 4) or min(at[2:]) <= 0:
            raise CharacterError(f"{path}: {where} at: must be [x, y, width, height] in pixels "
                                 f"with a positive size, got {at!r}")
        shapes = t.get("shapes")
        if not isinstance(shapes, dict) or not shapes:
            raise CharacterError(f"{path}: {where} shapes: must be a table of name = [x, y] "
                                 "(the top-left corner of each drawing)")
        for s, xy in shapes.items():
            if not _numbers(xy, 2):
                raise CharacterError(f"{path}: {where} shapes.{s}: must be [x, y], got {xy!r}")
        default = t.get("default", next(iter(shapes)))
        if default not in shapes:
            raise CharacterError(f"{path}: {where} default: no shape named {default!r} "
                                 f"(shapes: {', '.join(shapes)})")
        out.append(SwapSpec(name, part, (float(at[0]), float(at[1]), float(at[2]), float(at[3])),
                            tuple((s, (float(xy[0]), float(xy[1]))) for s, xy in shapes.items()),
                            default, where))
    return tuple(out)


def check_swaps(swaps: Iterable[SwapSpec], part_names: Collection[str], image_size: tuple[int, int],
                path: object) -> None:
    """Each set on a part that exists, each drawing inside the picture."""
    w, h = image_size
    for s in swaps:
        if s.part not in part_names:
            raise CharacterError(f"{path}: {s.where} part: no such part {s.part!r}")
        x, y, sw, sh = s.at
        for name, (sx, sy) in (("at", (x, y)),) + s.shapes:
            label = "at" if name == "at" else f"shapes.{name}"
            if sx < 0 or sy < 0 or sx + sw > w or sy + sh > h:
                raise CharacterError(f"{path}: {s.where} {label}: the {sw:g}x{sh:g} region at "
                                     f"[{sx:g}, {sy:g}] is outside the {w}x{h} picture")


class SwapQuads:
    """The swap sets' quads of one character: built once, placed per pose.

    `local` (S, 4, 2) are each quad's corners in its part's frame at the bind pose;
    `uv_for(choice)` the full texture coordinate array for a choice of drawings (cached:
    a character has few combinations in use, and the renderer recomputes its own only
    when the array it is given changes)."""

    def __init__(self, swaps: Iterable[SwapSpec], part_index: Mapping[str, int],
                 bind_frames: Sequence[Frame] | NDArray[np.float64],
                 base_uv: ArrayLike, n_vertices: int, image_size: tuple[int, int]) -> None:
        self.swaps = tuple(swaps)
        self.names = tuple(s.name for s in self.swaps)
        self.part = np.array([part_index[s.part] for s in self.swaps], np.intp)
        self.first_vertex = n_vertices
        self._size = np.array(image_size, float)
        corners = np.array([_corners(*s.at) for s in self.swaps], float).reshape(-1, 4, 2)
        model = corners * (1.0, -1.0)                      # image pixels (y down) to model (y up)
        c, s, x, y = (np.asarray(bind_frames, float)[self.part].T[..., None]
                      if len(self.swaps) else np.zeros((4, 0, 1)))
        dx, dy = model[..., 0] - x, model[..., 1] - y
        self.local = np.stack((c * dx + s * dy, -s * dx + c * dy), axis=-1)   # inverse rotation
        self._base = np.asarray(base_uv, float)
        self._index = [{n: k for k, n in enumerate(s.names)} for s in self.swaps]
        self.default = tuple(self._index[k][s.default] for k, s in enumerate(self.swaps))
        self._uv: dict[tuple[int, ...], NDArray[np.float64]] = {}

    def choice(self, chosen: Mapping[str, str | int] | None) -> tuple[int, ...]:
        """Shape indices for {set: shape name or index}; sets not named show their default."""
        if not chosen:
            return self.default
        out = list(self.default)
        for k, name in enumerate(self.names):
            v = chosen.get(name)
            if v is None:
                continue
            if isinstance(v, str):
                v = self._index[k].get(v)
                if v is None:
                    continue
            out[k] = min(max(int(v), 0), len(self.swaps[k].shapes) - 1)
        return tuple(out)

    def uv_for(self, choice: tuple[int, ...]) -> NDArray[np.float64]:
        uv = self._uv.get(choice)
        if uv is None:
            rects = [_corners(*self.swaps[k].shapes[i][1], *self.swaps[k].at[2:])
                     for k, i in enumerate(choice)]
            extra = np.array(rects, float).reshape(-1, 2) / self._size
            uv = np.concatenate((self._base, extra))
            uv.setflags(write=False)
            self._uv[choice] = uv
        return uv

    def place(self, fr: NDArray[np.float64]) -> NDArray[np.float64]:
        """(4S, 2) model-space corners of the quads for the parts' frames fr (P, 4)."""
        c, s, x, y = fr[self.part].T[..., None]
        lx, ly = self.local[..., 0], self.local[..., 1]
        return np.stack((x + c * lx - s * ly, y + s * lx + c * ly), axis=-1).reshape(-1, 2)


def _corners(x: float, y: float, w: float, h: float) -> list[tuple[float, float]]:
    """Corners in the mesh's quad order (l0, r0, r1, l1): the top edge, then the bottom."""
    return [(x, y), (x + w, y), (x + w, y + h), (x, y + h)]
