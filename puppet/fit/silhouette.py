"""Measuring the figure in a picture: which pixels are the character, and how wide it is
across a line through any point.

The figure is the picture's opaque pixels (its alpha channel), or else everything but the
background (background.py: a chosen colour, `--key-colour`, or the colour filling the
picture's border, keyed out where it is reached from the picture's edge). Specks are
dropped and an outline's inside filled (`main_figure`). Everything here is numpy (and
scipy.ndimage) over whole arrays or whole lines of samples."""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from scipy import ndimage

from puppet.errors import UserError
from puppet.fit.background import EIGHT, cut_out

MIN_SIDE = 32            # px: a smaller picture cannot hold a figure worth fitting
MIN_FIGURE = 48          # px: the figure's height and width must reach this
SPECK = 0.02             # of the largest piece's area: a smaller piece is a speck, not figure
HOLE = 0.05              # of the figure's area: a hole at least this big is an outline's inside
STEP = 0.5               # px between samples along a measuring line


def load_rgba(path) -> tuple[np.ndarray, bool]:
    """(H, W, 4) uint8 pixels of the picture, and whether it had an alpha channel."""
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    try:
        with Image.open(path) as im:
            has_alpha = im.mode in ("RGBA", "LA", "PA") or "transparency" in im.info
            rgba = np.asarray(im.convert("RGBA"))
    except FileNotFoundError:
        raise UserError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise UserError(f"{path}: is a folder with no character.toml in it") from None
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise UserError(f"{path}: not an image this can read ({exc.__class__.__name__})") from None
    h, w = rgba.shape[:2]
    if min(w, h) < MIN_SIDE:
        raise UserError(f"{path}: the image is {w}x{h} px; it needs at least {MIN_SIDE} px a side")
    return rgba, has_alpha


def main_figure(mask: np.ndarray) -> np.ndarray:
    """The figure without specks: every piece of at least SPECK of the largest one's area,
    counting pieces a few pixels apart as one (a drawn figure's parts are often separate
    shapes with a hairline gap between; a pictogram's head floats above its body); and the
    large holes filled: the inside of a figure drawn as an outline only is figure too."""
    r = max(3, round(0.005 * max(mask.shape)))
    grown, n = ndimage.label(ndimage.binary_dilation(mask, EIGHT, iterations=r), EIGHT)
    if n == 0:
        return mask
    area = np.bincount(grown[mask], minlength=n + 1)
    area[0] = 0
    keep = area >= SPECK * area.max()
    out = mask & keep[grown]
    filled = ndimage.binary_fill_holes(out)
    holes, m = ndimage.label(filled & ~out)
    if m:
        big = np.bincount(holes.ravel(), minlength=m + 1) >= HOLE * filled.sum()
        big[0] = False
        out |= big[holes]
    return out


@dataclass(frozen=True)
class Section:
    """A cut across the figure: the run of figure pixels around a point on a line."""
    width: float                 # px
    centre: np.ndarray           # (2,) image px: the middle of the run
    inside: bool                 # the point itself was on the figure
    reach: float = 0.0           # px: the run's farther end from the point (its half-width
                                 # if it were centred there)

    @property
    def span(self) -> float:
        """The width of a strip centred on the point that holds the whole run."""
        return 2.0 * self.reach


class Silhouette:
    """Silhouette(mask) — the figure's pixels; measures sections and extremities."""

    def __init__(self, mask: np.ndarray):
        self.mask = np.ascontiguousarray(mask, dtype=bool)
        ys, xs = np.nonzero(self.mask)
        if len(ys) == 0:
            raise ValueError("empty silhouette")
        self.bbox = (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1)
        self.gap = max(2.0, 0.012 * self.height)     # px of background a section bridges (outlines)

    @classmethod
    def from_image(cls, path, key=None) -> "Silhouette":
        rgba, has_alpha = load_rgba(path)
        return cls.from_rgba(rgba, has_alpha, key, path)

    @classmethod
    def from_rgba(cls, rgba, has_alpha=True, key=None, path="the image") -> "Silhouette":
        return cls.from_cutout(cut_out(rgba, has_alpha, key)[0], path)

    @classmethod
    def from_cutout(cls, rgba, path="the image") -> "Silhouette":
        """From a picture whose alpha is the figure (background.cut_out's)."""
        mask = rgba[..., 3] >= 128
        if mask.all() or not mask.any():
            raise UserError(f"{path}: no figure found (give it a transparent background "
                            "or name the background with --key-colour #RRGGBB)")
        sil = cls(main_figure(mask))
        x0, y0, x1, y1 = sil.bbox
        if min(x1 - x0, y1 - y0) < MIN_FIGURE:
            raise UserError(f"{path}: the figure is only {x1 - x0}x{y1 - y0} px; "
                            f"it needs at least {MIN_FIGURE} px each way")
        return sil

    @cached_property
    def off_figure(self) -> np.ndarray:
        """(H, W) px from each pixel to the nearest figure pixel (0 on the figure)."""
        return ndimage.distance_transform_edt(~self.mask)

    @property
    def height(self) -> int:
        return self.bbox[3] - self.bbox[1]

    @property
    def size(self) -> tuple[int, int]:
        return (self.mask.shape[1], self.mask.shape[0])

    def inside(self, points) -> np.ndarray:
        """Is each of the (N, 2) image points on the figure? (outside the picture: no)"""
        p = np.rint(np.asarray(points, float)).astype(np.intp)
        h, w = self.mask.shape
        ok = (p[:, 0] >= 0) & (p[:, 0] < w) & (p[:, 1] >= 0) & (p[:, 1] < h)
        out = np.zeros(len(p), bool)
        out[ok] = self.mask[p[ok, 1], p[ok, 0]]
        return out

    def section(self, point, direction, reach: float | None = None) -> Section:
        """The run of figure along the line through `point` along `direction`, bridging gaps
        narrower than `self.gap`; if `point` is off the figure, the nearest run within
        a tenth of the reach."""
        reach = reach or 0.75 * max(self.size)
        d = np.asarray(direction, float)
        d = d / np.hypot(*d)
        s = np.arange(-reach, reach + STEP, STEP)
        hits = np.flatnonzero(self.inside(np.asarray(point, float) + s[:, None] * d))
        i0 = int(np.searchsorted(s, 0.0))
        if len(hits) == 0:
            return Section(0.0, np.asarray(point, float), False)
        k = int(np.argmin(np.abs(hits - i0)))
        on = abs(hits[k] - i0) <= 1
        if not on and abs(hits[k] - i0) * STEP > 0.1 * reach:
            return Section(0.0, np.asarray(point, float), False)
        breaks = np.flatnonzero(np.diff(hits) * STEP - 1.0 > self.gap)     # whole pixels of background
        before, after = breaks[breaks < k], breaks[breaks >= k]
        lo = hits[before[-1] + 1] if len(before) else hits[0]
        hi = hits[after[0]] if len(after) else hits[-1]
        mid = (s[lo] + s[hi]) / 2
        far = max(-s[lo], s[hi]) + 0.5
        return Section(float(s[hi] - s[lo] + 1.0), np.asarray(point, float) + mid * d, bool(on), float(far))

    def across(self, point, along, reach=None) -> Section:
        """The section perpendicular to a bone running along `along`."""
        a = np.asarray(along, float)
        return self.section(point, (-a[1], a[0]), reach)

    def extreme(self, side: str, within: float = 2.0, rows=None) -> np.ndarray:
        """The figure's outermost point on one side ('left', 'right', 'top'): the mean of
        the figure's pixels within `within` px of its farthest one (left and right: among
        `rows`, a (y_lo, y_hi) range, if given)."""
        m = self.mask
        r0 = 0
        if rows is not None and side != "top":
            r0 = max(int(rows[0]), 0)
            m = m[r0:max(int(rows[1]), r0 + 1)]
        ys, xs = np.nonzero(m)
        if not len(xs):
            ys, xs = np.nonzero(self.mask)
            r0 = 0
        key = {"left": xs, "right": -xs, "top": ys}[side]
        near = key <= key.min() + int(within) - 1
        return np.array([xs[near].mean() + 0.5, ys[near].mean() + r0 + 0.5])

    def lowest_in(self, x_lo: float, x_hi: float, within: float = 2.0) -> np.ndarray | None:
        """The figure's lowest point between two columns (a foot), as in `extreme`."""
        sub = self.mask[:, max(int(x_lo), 0):max(int(x_hi), 0)]
        rows = np.flatnonzero(sub.any(axis=1))
        if not len(rows):
            return None
        bottom = rows[-1] + 1
        ys, xs = np.nonzero(sub[max(bottom - int(within), 0):bottom])
        return np.array([xs.mean() + max(int(x_lo), 0) + 0.5, ys.mean() + bottom - int(within) + 0.5])
