"""Rods: the rigid parts of a character (patent FIG. 3C), trapezoids that only ever move rigidly,
so their texture mapping is exact."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Rod:
    """A trapezoid in its own frame: top edge (toward the parent) at y = 0, bottom edge at y = −length."""

    top_width: float
    bottom_width: float
    length: float

    def __post_init__(self) -> None:
        for name in ("top_width", "bottom_width", "length"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")

    def rows(self) -> NDArray[np.float64]:
        """(2 rows, 2 sides, 2): the top edge and the bottom edge, left (−x) first."""
        t, b = self.top_width / 2, self.bottom_width / 2
        return np.array([[[-t, 0.0], [t, 0.0]], [[-b, -self.length], [b, -self.length]]])
