"""Pictures of figures with a known skeleton, drawn here for the fitting tests (arms out,
legs apart, as `puppet fit` expects), and checks that they are drawn as described."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw


@dataclass
class Drawn:
    rgba: np.ndarray             # (H, W, 4) uint8
    points: dict                 # name -> (x, y): where the skeleton's points truly are
    height: float                # the figure's height, px


def _unit(deg_from, base):
    a = math.radians(deg_from)
    c, s = math.cos(a), math.sin(a)
    return np.array([base[0] * c - base[1] * s, base[0] * s + base[1] * c])


def stick_figure(arm_deg=10.0, leg_deg=14.0, arm_len=0.36, leg_len=0.42, torso=0.3, scale=1.0,
                 background=(0, 0, 0, 0), colour=(200, 90, 60, 255)) -> Drawn:
    """A child-like figure: round head, neck, box torso, arms out `arm_deg` below the
    horizontal, legs apart `leg_deg` off the vertical, round hands and feet. Sizes are
    fractions of the figure's height (500 px × scale)."""
    H = 500.0 * scale
    head_r, neck_len, half_torso = 0.08 * H, 0.05 * H, 0.085 * H
    arm_t, leg_t, hand_r = 0.055 * H, 0.07 * H, 0.035 * H
    top = 0.04 * H
    arm_reach = arm_len * H + hand_r
    w = int(2 * (half_torso + arm_reach * math.cos(math.radians(arm_deg))) + 0.12 * H)
    cx = w / 2
    shoulder_y = top + 2 * head_r + neck_len
    hip_y = shoulder_y + torso * H
    leg_total = top + H - hip_y                  # the feet end at the figure's bottom
    h = int(top + H + 0.05 * H)
    img = Image.new("RGBA", (w, h), background)
    d = ImageDraw.Draw(img)
    pts = {}
    d.ellipse([cx - head_r, top, cx + head_r, top + 2 * head_r], fill=colour)
    d.rectangle([cx - 0.025 * H, top + 2 * head_r - 4, cx + 0.025 * H, shoulder_y + 4], fill=colour)
    d.rectangle([cx - half_torso, shoulder_y, cx + half_torso, hip_y], fill=colour)
    pts["top"] = (cx, top)
    pts["neck"] = (cx, top + 2 * head_r + neck_len / 2)
    for side, sx in (("r", -1), ("l", 1)):
        out = np.array([sx * math.cos(math.radians(arm_deg)), math.sin(math.radians(arm_deg))])
        start = np.array([cx + sx * half_torso, shoulder_y + arm_t / 2 + 1])
        end = start + out * arm_len * H
        d.line([tuple(start - out * arm_t), tuple(end)], fill=colour, width=int(arm_t))
        d.ellipse([end[0] - hand_r, end[1] - hand_r, end[0] + hand_r, end[1] + hand_r], fill=colour)
        tip = end + out * hand_r
        pts[f"shoulder_{side}"] = tuple(start)
        pts[f"elbow_{side}"] = tuple(start + (tip - start) * 0.40)
        pts[f"wrist_{side}"] = tuple(start + (tip - start) * 0.795)
        pts[f"arm_{side}.tip"] = tuple(tip)
        down = np.array([sx * math.sin(math.radians(leg_deg)), math.cos(math.radians(leg_deg))])
        hip = np.array([cx + sx * 0.06 * H, hip_y - 0.02 * H])
        foot = hip + down * (leg_total / down[1])
        d.line([tuple(hip), tuple(foot - down * leg_t / 2)], fill=colour, width=int(leg_t))
        fr = leg_t * 0.55
        d.ellipse([foot[0] - 1.4 * fr, foot[1] - 2 * fr, foot[0] + 1.4 * fr, foot[1]], fill=colour)
        pts[f"hip_{side}"] = tuple(hip)
        pts[f"knee_{side}"] = tuple(hip + (foot - hip) * 0.41)
        pts[f"ankle_{side}"] = tuple(hip + (foot - hip) * 0.80)
        pts[f"leg_{side}.tip"] = tuple(foot)
    return Drawn(np.asarray(img).copy(), pts, H)


def save(drawn: Drawn, path, mode="RGBA"):
    img = Image.fromarray(drawn.rgba, "RGBA")
    (img if mode == "RGBA" else img.convert(mode)).save(path)
    return path


def test_the_figure_is_drawn_where_its_points_say():
    f = stick_figure()
    alpha = f.rgba[..., 3] > 0
    for name in ("shoulder_r", "elbow_l", "knee_r", "ankle_l", "neck"):
        x, y = (int(round(v)) for v in f.points[name])
        assert alpha[y, x], name
    ys = np.flatnonzero(alpha.any(axis=1))
    assert abs((ys[-1] - ys[0]) - f.height) < 0.03 * f.height
