"""Draw the default character, "kid", and write everything puppet needs to show it.

    python tools/make_kid.py            # writes config/characters/kid/{kid.png,character.toml,demo.take.jsonl,demo.wav}

The kid is the patent's example: a child facing us, arms out, legs apart, in a shirt whose
sleeves are striped across, so a viewer sees the stripes run unbroken through a bent elbow.
The skeleton below is the single source of truth: the picture is drawn from it and the
character file is written from it, so the mesh always fits the drawing. What is drawn is
each part's mesh inset by a few pixels, so antialiased edges are never clipped.

The character's right side (`_r`) is on the viewer's left, as on a person facing you.
"""
from __future__ import annotations

import json
import math
import pathlib
import sys

import numpy as np
from PIL import Image, ImageDraw

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))   # devices/, run from anywhere

OUT = pathlib.Path(__file__).resolve().parent.parent / "config" / "characters" / "kid"
SIZE = (640, 720)
SS = 4                 # supersampling factor: draw at 4x, downsample once, smooth edges
OUTLINE = 3            # dark outline around every shape (px)

SKIN, SKIN_SHADE = (244, 201, 163), (226, 170, 134)
INK = (58, 40, 38)
HAIR = (112, 64, 34)
SHIRT, STRIPE = (214, 62, 56), (248, 240, 222)
SHORTS = (58, 96, 178)
SOCK, SHOE = (250, 250, 246), (66, 58, 70)
CHEEK = (240, 150, 140)


def unit(v):
    v = np.asarray(v, float)
    return v / np.hypot(*v)


# --- the skeleton (image px, y down) ---------------------------------------------------------

ARM_DIR = unit((-1.0, 0.15))     # the character's right arm (viewer's left), slightly lowered
LEG_DIR = unit((-0.26, 1.0))     # the right leg, legs apart


def mirror(p):
    return np.array([SIZE[0] - p[0], p[1]])


def arm(side):
    """Pivots of shoulder, elbow, wrist and the hand's tip for one arm."""
    d = ARM_DIR if side == "r" else ARM_DIR * (-1, 1)
    shoulder = np.array([240.0, 240.0]) if side == "r" else mirror((240.0, 240.0))
    elbow = shoulder + 90 * d
    wrist = elbow + 88 * d
    return d, shoulder, elbow, wrist, wrist + 46 * d


def leg(side):
    d = LEG_DIR if side == "r" else LEG_DIR * (-1, 1)
    hip = np.array([290.0, 456.0]) if side == "r" else mirror((290.0, 456.0))
    knee = hip + 104 * d
    ankle = knee + 100 * d
    return d, hip, knee, ankle, ankle + 50 * d


# Mesh widths and joint lengths. Radial joints whose length is close to their width bend to
# about 90 degrees before their segments turn into triangles. What is drawn is the mesh inset by
# INSET on each side (less for nothing), so the mesh always covers the drawing.
SHOULDER = dict(length=56, width=64, limits=(-170, 170))
ELBOW = dict(length=50, width=54, limits=(-150, 150))
WRIST = dict(length=20, width=(46, 52), limits=(-70, 70))
HAND_TIP = 60
HIP = dict(length=56, width=70, limits=(-120, 120))
KNEE = dict(length=56, width=56, limits=(-140, 140))
ANKLE = dict(length=20, width=(44, 58), limits=(-45, 45))
FOOT_TIP = 106

PELVIS_TOP, PELVIS_BOTTOM = np.array([320.0, 392.0]), np.array([320.0, 440.0])
PELVIS_WIDTH = (128, 152)
# A limb's first edge lies a few px inside its parent, so no crack opens where they meet
# when the chain turns (the waist's top edge below the pelvis's, the neck's below the chest's).
WAIST = dict(at=(320.0, 377.0), length=40, width=128, limits=(-35, 35))
# The chest reaches up behind the neck, so the gap a pin joint opens beside the neck shows
# the neck, not the background.
CHEST_TIP = dict(at=(320.0, 196.0), width=160)
NECK = dict(at=(320.0, 199.0), length=38, width=(56, 124), limits=(-40, 40))
HEAD_TIP = dict(at=(320.0, 24.0), width=230)
FACE_C, FACE_R = np.array([320.0, 110.0]), 68
INSET = OUTLINE + 2


def limbs():
    """Every limb as the character file describes it: name, parent, draw order, joints, rods, tip."""
    out = [dict(name="spine", parent="pelvis", draw=3, rods=["chest"],
                joints=[dict(name="waist", kind="radial", **WAIST)], tip=CHEST_TIP),
           dict(name="head", parent="chest", draw=5, rods=["head"],
                joints=[dict(name="neck", kind="pin", **NECK)], tip=HEAD_TIP)]
    for s in ("r", "l"):
        _, sh, el, wr, tip = arm(s)
        out.append(dict(name=f"arm_{s}", parent="chest", draw=4,
                        rods=[f"upper_arm_{s}", f"forearm_{s}", f"hand_{s}"],
                        joints=[dict(name=f"shoulder_{s}", kind="radial", at=sh, **SHOULDER),
                                dict(name=f"elbow_{s}", kind="radial", at=el, **ELBOW),
                                dict(name=f"wrist_{s}", kind="pin", at=wr, **WRIST)],
                        tip=dict(at=tip, width=HAND_TIP)))
    for s in ("r", "l"):
        _, hp, kn, an, tip = leg(s)
        out.append(dict(name=f"leg_{s}", parent="pelvis", draw=1,
                        rods=[f"thigh_{s}", f"shin_{s}", f"foot_{s}"],
                        joints=[dict(name=f"hip_{s}", kind="radial", at=hp, **HIP),
                                dict(name=f"knee_{s}", kind="radial", at=kn, **KNEE),
                                dict(name=f"ankle_{s}", kind="pin", at=an, **ANKLE)],
                        tip=dict(at=tip, width=FOOT_TIP)))
    return out


# --- the character file ------------------------------------------------------------------------

def fmt(v):
    if isinstance(v, (tuple, list, np.ndarray)):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    if isinstance(v, str):
        return json.dumps(v)
    v = round(float(v), 1)
    return str(int(v)) if v == int(v) else str(v)


def character_toml() -> str:
    lines = [
        "# The default character: a child, arms out, legs apart, in a shirt with striped sleeves.",
        "# Written by tools/make_kid.py together with kid.png; edit the skeleton there so the",
        "# picture and the mesh stay in step (or copy this directory to start your own character).",
        "# Coordinates are pixels of kid.png, y down. `_r` is the character's right: the viewer's left.",
        'name = "kid"', 'image = "kid.png"', "segments = 8", "",
        "[root]", 'name = "pelvis"', f"top = {fmt(PELVIS_TOP)}", f"bottom = {fmt(PELVIS_BOTTOM)}",
        f"width = {fmt(PELVIS_WIDTH)}", "draw = 2",
    ]
    for limb in limbs():
        lines += ["", "[[limb]]", f"name = {fmt(limb['name'])}", f"parent = {fmt(limb['parent'])}",
                  f"draw = {limb['draw']}", "joints = ["]
        for j in limb["joints"]:
            lines.append(f"  {{ name = {fmt(j['name'])}, at = {fmt(j['at'])}, kind = {fmt(j['kind'])}, "
                         f"length = {fmt(j['length'])}, width = {fmt(j['width'])}, "
                         f"limits = {fmt(j['limits'])} }},")
        lines += ["]", f"rods = {fmt(limb['rods'])}",
                  f"tip = {{ at = {fmt(limb['tip']['at'])}, width = {fmt(limb['tip']['width'])} }}"]
    lines += ["", "# Swap sets: other drawings of the mouth and the eyes (see the README's character file)."]
    lines += swap_toml()[1:]
    lines += ["", "# Rod parameters can be changed here as well as live (keys in `puppet live`):",
              "# [tweak.forearm_l]", "# length = 1.3", "# [tweak.head]", "# offset = [0, -20]", ""]
    return "\n".join(lines)


# --- drawing -----------------------------------------------------------------------------------

class Canvas:
    """Pillow drawing in image px, done at SS times the size."""

    def __init__(self):
        self.im = Image.new("RGBA", (SIZE[0] * SS, SIZE[1] * SS), (0, 0, 0, 0))
        self.d = ImageDraw.Draw(self.im)

    @staticmethod
    def _pts(pts):
        return [(float(x) * SS, float(y) * SS) for x, y in pts]

    def polygon(self, pts, fill, outline=True):
        if outline:
            self.d.line(self._pts(list(pts) + [pts[0]]), fill=INK, width=2 * OUTLINE * SS, joint="curve")
            for p in pts:
                self.disc(p, OUTLINE, INK, outline=False)
        self.d.polygon(self._pts(pts), fill=fill)

    def group(self, polys, fill):
        """Several polygons filled as one shape: one outline around their union."""
        for pts in polys:
            self.polygon(pts, INK)
        for pts in polys:
            self.d.polygon(self._pts(pts), fill=fill)

    def disc(self, c, r, fill, outline=True):
        if outline:
            self.disc(c, r + OUTLINE, INK, outline=False)
        x, y = c
        self.d.ellipse([(x - r) * SS, (y - r) * SS, (x + r) * SS, (y + r) * SS], fill=fill)

    def ellipse(self, box, fill, outline=True):
        x0, y0, x1, y1 = box
        if outline:
            self.ellipse((x0 - OUTLINE, y0 - OUTLINE, x1 + OUTLINE, y1 + OUTLINE), INK, outline=False)
        self.d.ellipse([x0 * SS, y0 * SS, x1 * SS, y1 * SS], fill=fill)

    def arc(self, box, start, end, width):
        self.d.arc([v * SS for v in box], start, end, fill=INK, width=int(width * SS))

    def chord(self, box, start, end, fill):
        self.d.chord([v * SS for v in box], start, end, fill=fill)

    def paste_masked(self, layer: Image.Image, mask: Image.Image):
        self.im.paste(layer, (0, 0), mask)

    def result(self) -> Image.Image:
        # Downsample premultiplied so transparent pixels do not darken the edges.
        small = self.im.convert("RGBa").resize(SIZE, Image.LANCZOS).convert("RGBA")
        return small


def tapered(p0, p1, w0, w1):
    """The outline of a band from p0 (width w0) to p1 (width w1)."""
    d = unit(np.subtract(p1, p0))
    n = np.array([-d[1], d[0]])
    return [p0 + n * w0 / 2, p1 + n * w1 / 2, p1 - n * w1 / 2, p0 - n * w0 / 2]


class Straight:
    """A straight limb's mesh profile: width at each distance along it from its first edge."""

    def __init__(self, limb):
        j0 = limb["joints"][0]
        self.d = unit(np.subtract(limb["tip"]["at"], j0["at"]))
        self.n = np.array([-self.d[1], self.d[0]])
        self.origin = np.asarray(j0["at"], float) - self.d * j0["length"] / 2
        self.s, self.w = [], []
        for j in limb["joints"]:
            tw, bw = (j["width"], j["width"]) if np.isscalar(j["width"]) else j["width"]
            mid = float(np.dot(np.subtract(j["at"], self.origin), self.d))
            self.s += [mid - j["length"] / 2, mid + j["length"] / 2]
            self.w += [tw, bw]
        self.s.append(float(np.dot(np.subtract(limb["tip"]["at"], self.origin), self.d)))
        self.w.append(limb["tip"]["width"])

    def at(self, s, across=0.0):
        return self.origin + self.d * s + self.n * across

    def along(self, p):
        return float(np.dot(np.subtract(p, self.origin), self.d))

    def band(self, s0, s1, shrink=0.0):
        """What is drawn between distances s0 and s1: the mesh inset by INSET + shrink each side."""
        ss = [s0] + [s for s in self.s if s0 < s < s1] + [s1]
        half = (np.interp(ss, self.s, self.w) - 2 * (INSET + shrink)) / 2
        left = [self.at(s, h) for s, h in zip(ss, half)]
        right = [self.at(s, -h) for s, h in zip(ss, half)]
        return left + right[::-1]

    def ellipse(self, s, across, ra, rn, k=48):
        """An ellipse aligned with the limb: semi-axes ra along it, rn across."""
        t = np.linspace(0, 2 * np.pi, k, endpoint=False)
        return [self.at(s + ra * np.cos(a), across + rn * np.sin(a)) for a in t]


LIMBS = {limb["name"]: limb for limb in limbs()}


def draw_leg(c: Canvas, side):
    g = Straight(LIMBS[f"leg_{side}"])
    _, hip, knee, ankle, _ = leg(side)
    s_hip, s_ankle = g.along(hip), g.along(ankle)
    c.polygon(g.band(s_hip - 10, s_ankle, shrink=3), SKIN)
    c.polygon(g.band(s_ankle - 24, s_ankle + 6, shrink=2), SOCK)
    c.polygon(g.ellipse(s_ankle + 28, 0, 16, 32 - OUTLINE), SHOE)


def shorts_leg(side):
    g = Straight(LIMBS[f"leg_{side}"])
    return g.band(OUTLINE, g.along(leg(side)[1]) + 50)


def draw_arm(c: Canvas, side):
    g = Straight(LIMBS[f"arm_{side}"])
    _, shoulder, elbow, wrist, _ = arm(side)
    s_wrist = g.along(wrist)
    hand = g.at(s_wrist + 23)
    c.disc(g.at(s_wrist + 22, 15 if side == "r" else -15), 7, SKIN)     # the thumb, on top
    c.disc(hand, 18, SKIN)
    sleeve = g.band(OUTLINE + 2, s_wrist - 3)
    c.polygon(sleeve, SHIRT)
    # Stripes across the sleeve: bands perpendicular to the arm, cut to the sleeve's shape.
    mask = Image.new("L", c.im.size, 0)
    ImageDraw.Draw(mask).polygon(Canvas._pts(sleeve), fill=255)
    stripes = Image.new("RGBA", c.im.size, SHIRT + (255,))
    sd = ImageDraw.Draw(stripes)
    for k in range(6, int(s_wrist) - 8, 20):
        sd.polygon(Canvas._pts(tapered(g.at(k), g.at(k + 10), 90, 90)), fill=STRIPE + (255,))
    c.paste_masked(stripes, mask)


def draw_torso(c: Canvas):
    """The shirt: the spine's mesh inset, with rounded shoulders and a collar."""
    top, waist, hem = 216, 352, 398
    bottom_edge = WAIST["at"][1] - WAIST["length"] / 2
    half = lambda y: (np.interp(y, [CHEST_TIP["at"][1], bottom_edge, PELVIS_TOP[1]],  # noqa: E731
                                [CHEST_TIP["width"], WAIST["width"], WAIST["width"]]) / 2 - INSET)
    c.polygon([(300, 170), (340, 170), (340, 226), (300, 226)], SKIN)           # neck
    r = 14
    body = [(320 - half(top + r), top + r), (320 - half(top) + r, top), (320 + half(top) - r, top),
            (320 + half(top + r), top + r), (320 + half(waist), waist), (320 + half(hem), hem),
            (320 - half(hem), hem), (320 - half(waist), waist)]
    c.polygon(body, SHIRT)
    c.chord((296, top - 16, 344, top + 14), 0, 180, SKIN)                     # the collar's opening
    c.polygon([(300, top - 8), (340, top - 8), (340, top + 1), (300, top + 1)], SKIN, outline=False)
    c.arc((296, top - 16, 344, top + 14), 0, 180, OUTLINE)


def draw_pelvis(c: Canvas):
    """The shorts: the pelvis mesh inset; the waistband hides the shirt's hem."""
    (t0, t1), b = PELVIS_WIDTH, PELVIS_BOTTOM[1] - INSET
    y0 = PELVIS_TOP[1] + 1
    half = lambda y: np.interp(y, [PELVIS_TOP[1], PELVIS_BOTTOM[1]], [t0, t1]) / 2 - INSET  # noqa: E731
    pelvis = [(320 - half(y0), y0), (320 + half(y0), y0), (320 + half(b), b), (320 - half(b), b)]
    c.group([pelvis, shorts_leg("r"), shorts_leg("l")], SHORTS)
    c.polygon([(320 - half(y0), y0), (320 + half(y0), y0), (320 + half(y0 + 9), y0 + 9),
               (320 - half(y0 + 9), y0 + 9)], (44, 74, 140))


def draw_head(c: Canvas):
    fx, fy = FACE_C
    for s in (-1, 1):
        c.ellipse((fx + s * 66 - 10, fy - 4 - 14, fx + s * 66 + 10, fy - 4 + 14), SKIN)
    c.ellipse((fx - 74, fy - 76, fx + 74, fy + 36), HAIR)
    c.ellipse((fx - FACE_R, fy - FACE_R, fx + FACE_R, fy + FACE_R), SKIN)
    c.chord((fx - 70, fy - 74, fx + 70, fy + 10), 180, 360, HAIR)              # the fringe
    draw_eyes(c, fx, fy, shut=False)
    for s in (-1, 1):
        c.ellipse((fx + s * 40 - 11, fy + 18, fx + s * 40 + 11, fy + 30), CHEEK, outline=False)
    draw_nose(c, fx, fy)
    draw_mouth(c, fx, fy + 32, "closed")


# --- swap sets: the mouth shapes and closed eyes, drawn on tiles of face in a spare corner ------

MOUTH = (-24, 18, 48, 28)      # the mouth's region, from the face's centre: x, y, w, h
EYES = (-40, -19, 80, 36)      # both eyes
MOUTHS = ("closed", "open", "wide", "round")     # M/B/P, A, E, O/U
TILE_X, TILE_Y, TILE_GAP = 8, 8, 20              # where the other drawings are (a free corner)
TILE_MARGIN = 3                                  # plain face around each, for the resampling's ringing


def region(rel):
    x, y, w, h = rel
    return (FACE_C[0] + x, FACE_C[1] + y, w, h)


def tiles():
    """{(set, shape): top-left corner} of every drawing not in place, a column of them."""
    out, y = {}, TILE_Y
    for key, rel in [(("mouth", m), MOUTH) for m in MOUTHS[1:]] + [(("eyes", "closed"), EYES)]:
        out[key] = (TILE_X, y)
        y += rel[3] + TILE_GAP
    return out


def draw_mouth(c: Canvas, cx, cy, shape):
    dark, tongue = (120, 36, 48), (214, 96, 104)
    if shape == "closed":
        c.arc((cx - 22, cy - 24, cx + 22, cy + 10), 25, 155, 4)
    elif shape == "open":
        c.ellipse((cx - 13, cy - 8, cx + 13, cy + 9), dark)
        c.chord((cx - 8, cy, cx + 8, cy + 9), 0, 180, tongue)
    elif shape == "wide":
        c.ellipse((cx - 19, cy - 6, cx + 19, cy + 6), dark)
        c.chord((cx - 15, cy - 6, cx + 15, cy), 0, 180, (255, 255, 255))
    else:                                                         # round
        c.ellipse((cx - 8, cy - 8, cx + 8, cy + 9), dark)


def draw_nose(c: Canvas, fx, fy):
    c.arc((fx - 6, fy + 4, fx + 6, fy + 16), 20, 160, 3)


def draw_eyes(c: Canvas, fx, fy, shut):
    for s in (-1, 1):
        ex = fx + s * 24
        if shut:
            c.arc((ex - 10, fy - 10, ex + 10, fy + 6), 20, 160, 3)
            continue
        c.ellipse((ex - 9, fy - 12, ex + 9, fy + 10), (255, 255, 255))
        c.ellipse((ex - 4 + s, fy - 5, ex + 5 + s, fy + 6), INK, outline=False)


def draw_tiles(c: Canvas):
    """Each drawing on a patch of plain face a little larger than it, so that it covers the
    drawing in place where the face is plain. The closed eyes are two patches, one an eye,
    with the face between them left transparent (the nose shows through): every patch stays
    a small separate piece, which `puppet fit` takes for a speck, not for part of the figure."""
    m = TILE_MARGIN
    for (kind, shape), (x, y) in tiles().items():
        rel = MOUTH if kind == "mouth" else EYES
        fx, fy = x - rel[0], y - rel[1]                 # the face centre this tile belongs to
        spans = [(x, x + rel[2])] if kind == "mouth" else [(fx + s * 24 - 13, fx + s * 24 + 13) for s in (-1, 1)]
        for x0, x1 in spans:
            c.d.rectangle([(x0 - m) * SS, (y - m) * SS, (x1 + m) * SS, (y + rel[3] + m) * SS], fill=SKIN)
        if kind == "mouth":
            draw_mouth(c, fx, fy + 32, shape)
        else:
            draw_eyes(c, fx, fy, shut=True)


def swap_toml() -> list[str]:
    lines = []
    t = tiles()
    for name, rel, shapes, default in (("mouth", MOUTH, MOUTHS, "closed"), ("eyes", EYES, ("open", "closed"), "open")):
        at = region(rel)
        corners = {s: t.get((name, s), at[:2]) for s in shapes}
        lines += ["", "[[swap]]", f"name = {fmt(name)}", 'part = "head"', f"at = {fmt(at)}",
                  f"default = {fmt(default)}",
                  "shapes = { " + ", ".join(f"{s} = {fmt(xy)}" for s, xy in corners.items()) + " }"]
    return lines


def draw() -> Image.Image:
    c = Canvas()
    for s in ("r", "l"):
        draw_leg(c, s)
    draw_torso(c)
    draw_pelvis(c)
    for s in ("r", "l"):
        draw_arm(c, s)
    draw_head(c)
    draw_tiles(c)
    return c.result()


# --- self-check: the mesh covers the drawing ----------------------------------------------------

def rest_outlines():
    """Each part's outline in the bind pose (straight limbs), for the coverage check."""
    yield tapered(PELVIS_TOP, PELVIS_BOTTOM, *PELVIS_WIDTH)
    for limb in limbs():
        pts = [j["at"] for j in limb["joints"]] + [limb["tip"]["at"]]
        prev = None
        for i, j in enumerate(limb["joints"]):
            at = np.asarray(j["at"], float)
            ahead = unit(np.subtract(pts[i + 1], at))
            back = unit(at - np.asarray(pts[i - 1], float)) if i else ahead
            tw, bw = (j["width"], j["width"]) if np.isscalar(j["width"]) else j["width"]
            top, bottom = at - back * j["length"] / 2, at + ahead * j["length"] / 2
            yield tapered(top, at, tw, (tw + bw) / 2)
            yield tapered(at, bottom, (tw + bw) / 2, bw)
            if prev is not None:
                yield tapered(prev[0], top, prev[1], tw)
            prev = (bottom, bw)
        yield tapered(prev[0], np.asarray(limb["tip"]["at"], float), prev[1], limb["tip"]["width"])


def uncovered(img: Image.Image) -> int:
    mask = Image.new("L", SIZE, 0)
    md = ImageDraw.Draw(mask)
    for poly in rest_outlines():
        md.polygon([tuple(map(float, p)) for p in poly], fill=255)
    for (kind, _), (x, y) in tiles().items():           # the swap drawings' tiles
        w, h = (MOUTH if kind == "mouth" else EYES)[2:]
        md.rectangle([x - TILE_GAP, y - TILE_GAP, x + w + TILE_GAP, y + h + TILE_GAP], fill=255)
    alpha = np.asarray(img)[..., 3]
    return int(((alpha > 8) & (np.asarray(mask) == 0)).sum())


# --- the demo take -------------------------------------------------------------------------------

JOINTS = ["waist", "neck", "shoulder_r", "elbow_r", "wrist_r", "shoulder_l", "elbow_l", "wrist_l",
          "hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l"]
LOOP_S, RATE_HZ = 4.0, 100


def demo_pose(t: float) -> list[float]:
    """A little dance, degrees. Every term's period divides LOOP_S, so the take loops cleanly.
    Positive is counter-clockwise on screen: the viewer's-right arm rises with a positive angle."""
    w = 2 * math.pi / LOOP_S
    s = lambda k, phase=0.0: math.sin(k * w * t + phase)  # noqa: E731
    bounce = 0.5 - 0.5 * math.cos(4 * w * t)               # knees dip four times a loop
    q = {
        "waist": 8 * s(2), "neck": -10 * s(2) + 4 * s(4),
        # the character's left arm (viewer's right) waves above the head
        "shoulder_l": 62 + 8 * s(2), "elbow_l": 35 + 30 * s(4), "wrist_l": 20 * s(4, 0.6),
        # the other arm swings low and easy
        "shoulder_r": 28 + 18 * s(2, math.pi), "elbow_r": -25 - 15 * s(2), "wrist_r": 10 * s(2),
        "hip_r": -6 * bounce + 6 * s(2), "knee_r": 18 * bounce, "ankle_r": -10 * bounce,
        "hip_l": 6 * bounce + 6 * s(2), "knee_l": -18 * bounce, "ankle_l": 10 * bounce,
    }
    return [round(q[j], 3) + 0.0 for j in JOINTS]      # + 0.0: no "-0.0" in the file


# What the kid says as it dances: synthesized vowels and pauses (no outside recording), one
# loop long. The take's mouth is what puppet's voice analysis makes of this sound, so the
# demo talks as a take recorded with `puppet live --voice demo.wav --record` would.
SAYING = [("closed", 0.4), ("open", 0.35), ("closed", 0.15), ("wide", 0.3), ("round", 0.35),
          ("closed", 0.45), ("round", 0.3), ("open", 0.4), ("closed", 0.2), ("wide", 0.45),
          ("closed", 0.35), ("open", 0.3)]
VOICE_RATE = 16000


def demo_voice():
    """(samples, [(t, mouth shape)] at each change, from t = 0)."""
    from devices.voice import HOP_S, shapes_of
    from devices.voice_synth import sequence

    x, _ = sequence(SAYING, VOICE_RATE)
    x = np.concatenate((x, np.zeros(int(LOOP_S * VOICE_RATE) - len(x), np.float32)))[:int(LOOP_S * VOICE_RATE)]
    changes, last = [], None
    for k, shape in enumerate(shapes_of(x, VOICE_RATE)):
        if shape != last:
            changes.append((0.0 if last is None else round((k + 1) * HOP_S, 4), shape))
            last = shape
    return x, changes


def demo_take_lines(mouth=()) -> list[str]:
    n = int(LOOP_S * RATE_HZ)
    header = {"format": "puppet-take", "version": 1, "joints": JOINTS, "units": "deg",
              "rate_hz": RATE_HZ, "started_utc": "2000-09-12T00:00:00Z", "character": "kid",
              "device": {"kind": "generated", "by": "tools/make_kid.py"}, "loop": True}
    if mouth:
        header["audio"] = "demo.wav"
    lines = [json.dumps(header)]
    events = list(mouth)
    for i in range(n):
        t = round(i / RATE_HZ, 4)
        while events and events[0][0] <= t:
            et, shape = events.pop(0)
            lines.append(json.dumps({"event": "swap", "t": et, "set": "mouth", "shape": shape}))
        lines.append(json.dumps({"t": t, "q": demo_pose(i / RATE_HZ)}))
    lines.append(json.dumps({"end": True, "frames": n}))
    return lines


def main() -> int:
    OUT.mkdir(parents=True, exist_ok=True)
    img = draw()
    missing = uncovered(img)
    if missing:
        print(f"make_kid: {missing} drawn pixels lie outside the mesh; widen the parts", file=sys.stderr)
        return 1
    img.save(OUT / "kid.png", optimize=True)
    (OUT / "character.toml").write_text(character_toml(), encoding="utf-8")
    from devices.voice_synth import write_wav

    voice, mouth = demo_voice()
    write_wav(OUT / "demo.wav", voice, VOICE_RATE)
    (OUT / "demo.take.jsonl").write_text("\n".join(demo_take_lines(mouth)) + "\n", encoding="utf-8")
    print(f"wrote {OUT}/kid.png, character.toml, demo.take.jsonl, demo.wav")
    return 0


if __name__ == "__main__":
    sys.exit(main())
