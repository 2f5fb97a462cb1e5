"""Rigid 2-D transforms as plain tuples (cos, sin, x, y), the frames a character's parts hang
from: a transform maps local points p to R·p + (x, y). Composition runs a few dozen times a
pose, once a part, so it stays in Python floats, which beat numpy at this size."""
from __future__ import annotations

import math

Frame = tuple[float, float, float, float]

IDENTITY: Frame = (1.0, 0.0, 0.0, 0.0)


def compose(a: Frame, b: Frame) -> Frame:
    """a ∘ b: first b, then a."""
    c1, s1, x1, y1 = a
    c2, s2, x2, y2 = b
    return (c1 * c2 - s1 * s2, s1 * c2 + c1 * s2, x1 + c1 * x2 - s1 * y2, y1 + s1 * x2 + c1 * y2)


def inverse(a: Frame) -> Frame:
    c, s, x, y = a
    return (c, -s, -(c * x + s * y), s * x - c * y)


def translation(x: float, y: float) -> Frame:
    return (1.0, 0.0, x, y)


def joint_end(length: float, angle: float) -> Frame:
    """From a joint's top-edge frame to its child's: down to the pivot, turn, down again."""
    h = length / 2
    c, s = math.cos(angle), math.sin(angle)
    return (c, s, h * s, -h - h * c)


def apply(a: Frame, x: float, y: float) -> tuple[float, float]:
    c, s, tx, ty = a
    return (tx + c * x - s * y, ty + s * x + c * y)


def axis_frame(origin: tuple[float, float], up: tuple[float, float]) -> Frame:
    """The frame at `origin` whose local +y points along the unit vector `up`."""
    return (up[1], -up[0], origin[0], origin[1])
