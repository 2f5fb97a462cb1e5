"""Where the character's picture sits on the screen: a uniform scale and an offset that fit
the picture into the window, and the way back for the mouse."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FILL = 0.92          # of the window's height or width the picture's pose takes up


@dataclass(frozen=True)
class View:
    scale: float
    offset: tuple[float, float]

    @classmethod
    def fit(cls, image_size, screen_size, fill: float = FILL) -> "View":
        (w, h), (sw, sh) = image_size, screen_size
        s = min(sw / w, sh / h) * fill
        return cls(s, ((sw - s * w) / 2, (sh - s * h) / 2))

    def to_screen(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, float) * self.scale + self.offset

    def to_image(self, point) -> np.ndarray:
        return (np.asarray(point, float) - self.offset) / self.scale
