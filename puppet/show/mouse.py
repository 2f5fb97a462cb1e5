"""Mouse puppeteering: drag any limb to turn the joint that moves it, about that joint's
pivot — a virtual armature with no hardware. While the button is held the dragged joint
overrides whatever the device says; on release the device has it again, or, with no
device (--device mouse), the joint stays where it was left."""
from __future__ import annotations

import math

import numpy as np

ALPHA_HIT = 32          # texels fainter than this are not "on the limb"


def _angle(v) -> float:
    """Counter-clockwise on screen (image y points down)."""
    return math.atan2(-v[1], v[0])


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class MouseRig:
    def __init__(self, character, alpha: np.ndarray, virtual: bool) -> None:
        """`alpha`: (h, w) the picture's alpha, to ignore clicks on transparent texels."""
        self.virtual = virtual
        self.alpha = alpha
        self.set_character(character)
        self.held: dict[str, float] = {}      # the joint being dragged -> its angle
        self.kept: dict[str, float] = {}      # virtual armature: joints left where dropped
        self.dragging: str | None = None
        self._last_angle = 0.0

    def set_character(self, character) -> None:
        """The character shown (a tweak or a switch makes another); the joints held and
        kept stay theirs by name."""
        self.character = character
        self._names = [p.name for p in character.parts]
        self._index = {name: k for k, name in enumerate(character.joint_names)}

    # -- what the mouse is on ------------------------------------------------------------

    def joint_at(self, point, mesh) -> int | None:
        """Index of the joint that moves the topmost opaque part under `point` (image px)."""
        layout = self.character.layout
        tri = np.asarray(layout.triangles)
        v = mesh.vertices
        a, b, c = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
        p = np.asarray(point, float)
        cross = lambda u, w: u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]  # noqa: E731
        area = cross(b - a, c - a)
        with np.errstate(divide="ignore", invalid="ignore"):
            w1 = cross(p - a, c - a) / area
            w2 = cross(b - a, p - a) / area
        w0 = 1 - w1 - w2
        hit = (area != 0) & (w0 >= 0) & (w1 >= 0) & (w2 >= 0)
        h, w = self.alpha.shape
        for t in np.nonzero(hit)[0][::-1]:                 # drawn last = on top
            uv = w0[t] * mesh.uv[tri[t, 0]] + w1[t] * mesh.uv[tri[t, 1]] + w2[t] * mesh.uv[tri[t, 2]]
            x, y = min(int(uv[0] * w), w - 1), min(int(uv[1] * h), h - 1)
            if self.alpha[y, x] < ALPHA_HIT:
                continue
            return self._joint_of(int(layout.quad_part[t // 2]), p, mesh)
        return None

    def _joint_of(self, part: int, p, mesh) -> int | None:
        """A rod turns with the joint above it; a joint's lower half turns with the joint."""
        info = self.character.parts[part]
        if info.kind != "rod":
            top, bottom = self.character.layout.bones(mesh)[part]
            axis = bottom - top
            if np.dot(p - top, axis) > 0.5 * np.dot(axis, axis):
                return self.character.joint_names.index(info.name)
        return info.joint if info.joint >= 0 else None

    # -- dragging ---------------------------------------------------------------------------

    def press(self, point, mesh) -> bool:
        j = self.joint_at(point, mesh)
        if j is None:
            return False
        name = self.character.joint_names[j]
        self.dragging = name
        self.held = {name: float(mesh.joint_angles[j])}
        self._last_angle = _angle(np.asarray(point, float) - self.character.layout.joint_pivots(mesh)[j])
        return True

    def move(self, point, mesh) -> None:
        if self.dragging is None:
            return
        j = self.character.joint_names.index(self.dragging)
        a = _angle(np.asarray(point, float) - self.character.layout.joint_pivots(mesh)[j])
        lo, hi = self.character.limits[self.dragging]
        turned = self.held[self.dragging] + _wrap(a - self._last_angle)
        self.held[self.dragging] = min(max(turned, lo), hi)    # no wind-up past a limit
        self._last_angle = a

    def release(self) -> None:
        if self.dragging is not None and self.virtual:
            self.kept.update(self.held)
        self.dragging = None
        self.held = {}

    def reset(self) -> None:
        self.release()
        self.kept.clear()

    def apply(self, angles: np.ndarray) -> np.ndarray:
        """The device's angles (in the character's joint order) with the mouse's joints over
        them: `angles` itself when the mouse holds none, else a new array."""
        if not self.kept and not self.held:
            return angles
        out = angles.copy()
        index = self._index
        for joints in (self.kept, self.held):
            for name, value in joints.items():
                k = index.get(name)
                if k is not None:
                    out[k] = value
        return out
