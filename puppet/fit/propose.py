"""The standard skeleton (the kid's: pelvis, spine, head, two arms, two legs) laid over a
figure, and widths proposed from the figure itself.

Placing (any pose of a figure facing us): landmarks.py reads the figure's medial axis for
its head, hands and feet and the paths from them into the body; the ends of those paths are
the shoulders, hips and the base of the neck, and the joints between them sit at the
proportions of the standard skeleton along each path. A limb not seen apart from the body
is placed at the standard proportions and its joints are reported as unsure.

Measuring: every figure pixel belongs to its nearest bone (territory.py); each rod and joint
is made as wide as its own pixels need where it lies, plus a margin, so the mesh covers the
figure's antialiased edge; `cover` then widens the parts over whatever the rest mesh still
leaves out."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from puppet.fit import landmarks
from puppet.fit.model import Figure, Joint, Limb, Root
from puppet.fit.silhouette import Silhouette
from puppet.fit.territory import Territory
from rig.errors import CharacterError
from rig.joints import validate_radial

# name, parent, draw, [(joint, kind, limits°, length/width, place along the limb)], rods
LIMBS = (
    ("spine", "pelvis", 3, [("waist", "radial", (-35, 35), 0.3, None)], ["chest"]),
    ("head", "chest", 5, [("neck", "pin", (-40, 40), 0.5, None)], ["head"]),
    *[(f"arm_{s}", "chest", 4, [(f"shoulder_{s}", "radial", (-170, 170), 0.9, 0.0),
                                (f"elbow_{s}", "radial", (-150, 150), 0.9, 0.40),
                                (f"wrist_{s}", "pin", (-70, 70), 0.4, 0.795)],
       [f"upper_arm_{s}", f"forearm_{s}", f"hand_{s}"]) for s in "rl"],
    *[(f"leg_{s}", "pelvis", 1, [(f"hip_{s}", "radial", (-120, 120), 0.8, 0.0),
                                 (f"knee_{s}", "radial", (-140, 140), 1.0, 0.41),
                                 (f"ankle_{s}", "pin", (-45, 45), 0.4, 0.80)],
       [f"thigh_{s}", f"shin_{s}", f"foot_{s}"]) for s in "rl"],
)
ROOT_DRAW = 2
# The trunk, as fractions of neck-to-hips (the standard skeleton's proportions).
PELVIS_TOP, PELVIS_BOTTOM, WAIST_LENGTH = 0.246, 0.062, 0.154
MARGIN, PAD = 1.06, 4.0          # proposed width = measured · MARGIN + PAD
MIN_ROD = 2.0                    # px: the shortest rod a joint length may leave
BEND = 0.12                      # of root-to-last-joint: a limb bent farther than this bends at its joint
TIP_NEAR, TIP_MOST = 0.06, 0.1   # of the height: a tip reaches on to pixels this near its bone, this far


class NoFigure(ValueError):
    """The skeleton cannot be placed from the figure (propose then stretches it over the box)."""


def template(name: str, image: str) -> Figure:
    """The standard skeleton, unplaced (every point at the origin)."""
    root = Root("pelvis", [0.0, 0.0], [0.0, 1.0], [1.0, 1.0], ROOT_DRAW)
    limbs = []
    for lname, parent, draw, joints, rods in LIMBS:
        js = [Joint(j, [0.0, 0.0], kind, 1.0, [1.0, 1.0], [float(lo), float(hi)])
              for j, kind, (lo, hi), _, _ in joints]
        limbs.append(Limb(lname, parent, draw, js, list(rods), [0.0, 0.0], 1.0))
    return Figure(name, image, root, limbs)


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    n = math.hypot(*v)
    return v / n if n > 0 else np.array([0.0, 1.0])


def _along(points: np.ndarray, fraction: float) -> np.ndarray:
    """The point `fraction` of the way along a polyline, by arc length."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    target = fraction * s[-1]
    return np.array([np.interp(target, s, points[:, 0]), np.interp(target, s, points[:, 1])])


def _bend(path: np.ndarray, last: float) -> np.ndarray | None:
    """Where a limb's path bends, between its root and its last joint (at `last` of the
    way): the point farthest from the straight line between them, if it lies farther from
    it than BEND of that line's length; None for a straight limb."""
    end = _along(path, last)
    seg = np.hypot(*np.diff(path, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    inner = path[(s > 0.2 * s[-1] * last) & (s < 0.8 * s[-1] * last)]
    chord = end - path[0]
    n = math.hypot(*chord)
    if not len(inner) or n == 0:
        return None
    off = np.abs((inner[:, 0] - path[0][0]) * chord[1] - (inner[:, 1] - path[0][1]) * chord[0]) / n
    k = int(np.argmax(off))
    return inner[k] if off[k] > BEND * n else None


def place(fig: Figure, sil: Silhouette) -> Figure:
    """Put the skeleton's points on the figure (lengths and widths come from `measure`)."""
    m = landmarks.find(sil.mask)
    fig.unsure = set(m.unsure)
    limbs = {limb.name: limb for limb in fig.limbs}
    for lname, _, _, joints, _ in LIMBS:
        if lname in ("spine", "head"):
            continue
        path, limb = m.limbs[lname], limbs[lname]
        for joint, (_, _, _, _, frac) in zip(limb.joints, joints):
            joint.at = [float(v) for v in _along(path, frac)]
        bend = _bend(path, joints[2][4])
        if bend is not None:                    # a bent limb: its middle joint where it bends
            limb.joints[1].at = [float(v) for v in bend]
        limb.tip = [float(v) for v in path[-1]]
    hips = (np.array(limbs["leg_r"].joints[0].at) + np.array(limbs["leg_l"].joints[0].at)) / 2
    neck = m.neck
    trunk = hips - neck                     # neck to hips
    root = fig.root
    root.top = [float(v) for v in hips - PELVIS_TOP * trunk]
    root.bottom = [float(v) for v in hips - PELVIS_BOTTOM * trunk]
    waist = limbs["spine"].joints[0]
    waist.length = WAIST_LENGTH * math.hypot(*trunk)
    waist.at = [float(v) for v in np.array(root.top) - _unit(trunk) * waist.length / 2]
    neck_joint = limbs["head"].joints[0]
    neck_joint.at = [float(v) for v in neck]
    head = limbs["head"]
    head.tip = [float(v) for v in m.top - _unit(trunk) * PAD]
    limbs["spine"].tip = list(neck_joint.at)      # until the neck has a length: chest_to_neck
    return fig


# -- widths -------------------------------------------------------------------------------------
def _cut(terr: Territory, point, along) -> float:
    """The width a part centred on its bone needs to hold its own pixels there."""
    return terr.span(point, along)


def segments(fig: Figure) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """(S, 2, 2) the skeleton's bones: the pelvis, then each limb's stretches between its
    points; and for each bone (limb index, stretch index), the pelvis as (−1, 0)."""
    segs, keys = [[fig.root.top, fig.root.bottom]], [(-1, 0)]
    for i, limb in enumerate(fig.limbs):
        nodes = fig.nodes(limb)
        for k in range(len(nodes) - 1):
            segs.append([nodes[k], nodes[k + 1]])
            keys.append((i, k))
    return np.asarray(segs, float), keys


def territory(fig: Figure, sil: Silhouette) -> Territory:
    return Territory(sil.mask, segments(fig)[0], sil.height)


def reach_tips(fig: Figure, sil: Silhouette) -> None:
    """Carry each limb's tip on to the farthest of its last bone's own pixels (a hand's
    fingers, a shoe's toe, the top of a head)."""
    terr = territory(fig, sil)
    _, keys = segments(fig)
    for s, (i, k) in enumerate(keys):
        if i < 0 or k != len(fig.limbs[i].joints) - 1:
            continue
        limb = fig.limbs[i]
        far = min(terr.beyond(s, near=TIP_NEAR * sil.height), TIP_MOST * sil.height)
        if far > 0:
            d = _unit(np.subtract(limb.tip, limb.joints[-1].at))
            limb.tip = [float(v) for v in np.asarray(limb.tip) + d * (far + PAD / 2)]
        limb.tip = [float(v) for v in _within(sil, limb.joints[-1].at, limb.tip)]


def _within(sil: Silhouette, a, b) -> np.ndarray:
    """b, or the point nearest to it on the way from a that is within PAD of the figure."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    for t in np.linspace(1.0, 0.0, 41):
        p = a + (b - a) * t
        x, y = np.clip(np.rint(p - 0.5).astype(int), 0, np.array(sil.size) - 1)
        if sil.off_figure[y, x] <= PAD:
            return p
    return b


def _rod_cuts(sil: Territory, a, b, fractions=(0.2, 0.35, 0.5, 0.65, 0.8)) -> tuple[np.ndarray, np.ndarray]:
    """(fractions, widths) of the widths the rod from a to b needs along it, where it has
    pixels of its own."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    t = np.asarray(fractions)
    w = np.array([_cut(sil, a + (b - a) * f, b - a) for f in t])
    ok = w > 0
    return t[ok], w[ok]


def _limb_geometry(fig: Figure, limb: Limb):
    """Per joint: (pivot, direction in, direction out) as the rig builds them."""
    nodes = fig.nodes(limb)
    outs = [_unit(nodes[k + 1] - nodes[k]) for k in range(len(limb.joints))]
    first = outs[0]
    if limb.start is not None and np.hypot(*(nodes[0] - limb.start)) > 0:
        first = _unit(nodes[0] - np.asarray(limb.start, float))
    return nodes, [first] + outs[:-1], outs


def _proposed(w: float) -> float:
    return w * MARGIN + PAD


def measure(fig: Figure, sil: Silhouette, lengths: bool = True) -> list[str]:
    """Set every width (and, with `lengths`, every joint's length) from cuts across the
    figure; then make sure every radial joint can be built. Returns notes for the user."""
    fallback = 0.06 * sil.height
    passes = 2 if lengths else 1
    terr = territory(fig, sil)
    for _ in range(passes):    # the joints' edges move with their lengths: measure twice
        for limb in fig.limbs:
            _measure_limb(fig, terr, limb, fallback, lengths)
        _measure_root(fig, terr, fallback)
    return settle(fig)


def _measure_root(fig: Figure, sil: Territory, fallback: float) -> None:
    r = fig.root
    top, bottom = np.array(r.top), np.array(r.bottom)
    _, w = _rod_cuts(sil, top, bottom)
    mid = np.median(w) if len(w) else fallback
    ends = [_cut(sil, top, bottom - top), _cut(sil, bottom, bottom - top)]
    r.width = [_proposed(e if e > 0 else mid) for e in ends]


def _measure_limb(fig: Figure, sil: Territory, limb: Limb, fallback: float, lengths: bool) -> None:
    nodes, ins, outs = _limb_geometry(fig, limb)
    n = len(limb.joints)
    # The widths along each rod (after joint k): where a joint has no pixels of its own, it
    # takes the rod's.
    rods = []
    for k, j in enumerate(limb.joints):
        a = nodes[k] + outs[k] * j.length / 2
        b = nodes[k + 1] - (outs[k] * limb.joints[k + 1].length / 2 if k + 1 < n else 0)
        rods.append(_rod_cuts(sil, a, b))
    mids = [float(np.median(w)) if len(w) else fallback for _, w in rods]
    for k, j in enumerate(limb.joints):
        centre = _cut(sil, nodes[k], ins[k] + outs[k])
        centre = centre if centre > 0 else mids[k]
        edges = []
        top_edge, bottom_edge = nodes[k] - ins[k] * j.length / 2, nodes[k] + outs[k] * j.length / 2
        for point, d in ((top_edge, ins[k]), (bottom_edge, outs[k])):
            w = _cut(sil, point, d)
            edges.append(w if w > 0 else centre)
        if k == 0:       # the first joint's top half lies over its parent: its cut is the parent's
            edges[0] = centre
        j.width = [_proposed(w) for w in edges]
        if j.kind == "radial" and abs(j.width[0] - j.width[1]) < 0.05 * max(j.width):
            j.width = [max(j.width)] * 2        # near enough a rectangle: make it one
        factor = _length_factor(j)
        if lengths and factor is not None:
            j.length = max(4.0, factor * float(np.mean(j.width)))
    _fit_lengths(fig, limb)
    _cover_rods(limb, rods, nodes, outs)


# length / mean width of each joint of the standard skeleton; None: the length is placed
_FACTORS = {j: f for _, _, _, joints, _ in LIMBS for j, _, _, f, _ in joints}
_FACTORS["waist"] = None


def _length_factor(j: Joint) -> float | None:
    return _FACTORS.get(j.name, 0.9 if j.kind == "radial" else 0.4)


def chest_to_neck(fig: Figure) -> None:
    """End the spine where the head's first joint begins (the standard skeleton's chest)."""
    spine = next((lb for lb in fig.limbs if lb.name == "spine"), None)
    head = next((lb for lb in fig.limbs if spine and spine.rods and lb.parent == spine.rods[-1]), None)
    if spine is None or head is None:
        return
    nj = head.joints[0]
    _, ins, _ = _limb_geometry(fig, head)
    spine.tip = [float(v) for v in np.array(nj.at) - ins[0] * (nj.length / 2 + 1)]


def chest_under_chin(fig: Figure) -> None:
    """Reach the chest on under the head, past the neck's pivot as far as the wedge a turning
    head's pin joint opens beside its pivot (half the neck's width there, as steep as its
    limits): the chest's texture there, filled in by puppet.fit.layers, shows through it
    instead of the background."""
    spine = next((lb for lb in fig.limbs if lb.name == "spine"), None)
    head = next((lb for lb in fig.limbs if spine and spine.rods and lb.parent == spine.rods[-1]), None)
    if spine is None or head is None or head.joints[0].kind != "pin":
        return
    nj = head.joints[0]
    _, ins, _ = _limb_geometry(fig, head)
    turn = math.radians(min(max(abs(v) for v in nj.limits), 90))
    half = (nj.width[0] + nj.width[1]) / 4                 # half the neck's width at its pivot
    reach = half * math.sin(turn) + 1
    spine.tip = [float(v) for v in np.array(nj.at) + ins[0] * reach]
    # the chest as wide as the neck already at the pivot (it narrows or widens linearly to its tip)
    length = math.dist(fig.nodes(spine)[-2], spine.tip) - spine.joints[-1].length / 2
    e = min(reach / max(length, 1e-9), 0.5)
    low = spine.joints[-1].width[1]
    spine.tip_width = max(spine.tip_width, 2 * half + 2, (2 * half + 2 - low * e) / (1 - e))


def _cover_rods(limb: Limb, rods, nodes, outs) -> None:
    """Widen a rod's ends where the picture is wider than the rod between them; the last
    rod's far end (the tip) is sized so the rod covers its whole part (a head, a hand)."""
    n = len(limb.joints)
    for k, (t, w) in enumerate(rods):
        if not len(t):
            continue
        need = _proposed(w)
        a = limb.joints[k].width[1]
        if k == n - 1:
            if limb.joints[k].kind == "pin":
                a, b = _cover_pair(t, need, a)
                limb.joints[k].width[1] = a
            else:
                b = max(float(np.max((need - a * (1 - t)) / t)), a * 0.5)
            limb.tip_width = max(b, 1.0)
            continue
        b = limb.joints[k + 1].width[0]
        have = a * (1 - t) + b * t
        f = float(np.max(need / have))
        if f > 1:
            limb.joints[k].width[1] *= f
            limb.joints[k + 1].width[0] *= f


def _cover_pair(t: np.ndarray, need: np.ndarray, a_min: float) -> tuple[float, float]:
    """The end widths (a ≥ a_min, b > 0) of smallest sum whose trapezoid covers `need` at
    every fraction t: a small linear programme, solved at the corners of its constraints."""
    # constraints: a(1−t) + b·t ≥ need, a ≥ a_min, b ≥ 1 — as rows (ca, cb, rhs)
    rows = np.vstack([np.stack([1 - t, t, need], 1), [[1.0, 0.0, a_min], [0.0, 1.0, 1.0]]])
    best = (a_min, max(float(np.max((need - a_min * (1 - t)) / t)), 1.0))
    for i in range(len(rows)):
        for k in range(i + 1, len(rows)):
            m = rows[[i, k], :2]
            if abs(np.linalg.det(m)) < 1e-9:
                continue
            a, b = np.linalg.solve(m, rows[[i, k], 2])
            if np.all(rows[:, 0] * a + rows[:, 1] * b >= rows[:, 2] - 1e-6) and a + b < sum(best):
                best = (float(a), float(b))
    return best


def _room(limb: Limb, k: int, nodes: np.ndarray) -> float:
    """The longest joint k can be and still leave MIN_ROD of rod on each side."""
    js = limb.joints
    nxt = math.dist(nodes[k], nodes[k + 1]) - (js[k + 1].length / 2 if k + 1 < len(js) else 0.0)
    room = nxt
    if k > 0:
        room = min(room, math.dist(nodes[k - 1], nodes[k]) - js[k - 1].length / 2)
    return 2 * (room - MIN_ROD)


def _fit_lengths(fig: Figure, limb: Limb) -> None:
    """Shorten joints that leave no room for the rods between them."""
    nodes = fig.nodes(limb)
    for k, j in enumerate(limb.joints):
        j.length = max(1.0, min(j.length, _room(limb, k, nodes)))


def radial_ok(width, length) -> bool:
    """Can the joint be built, also as written to the file (a tenth of a pixel)?"""
    try:
        validate_radial(width[0], width[1], length)
        validate_radial(round(width[0], 1), round(width[1], 1), round(length, 1))
        return True
    except ValueError:
        return False


def make_radial(fig: Figure, limb: Limb, k: int) -> bool:
    """Make joint k radial if its taper allows, lengthening it within its room if needed.
    Returns False (and leaves it alone) when no length will do."""
    j = limb.joints[k]
    room = _room(limb, k, fig.nodes(limb))
    for length in [j.length] + list(np.geomspace(max(j.length, 1.0), max(room, j.length), 12)):
        # a little slack: the file keeps a tenth of a pixel
        if length <= room + 1e-9 and radial_ok(j.width, length * 0.99) and radial_ok(j.width, length):
            j.kind, j.length = "radial", float(length)
            return True
    return False


def settle(fig: Figure) -> list[str]:
    """Every radial joint valid: lengthened where that helps, else made a pin joint."""
    notes = []
    for limb in fig.limbs:
        for k, j in enumerate(limb.joints):
            if j.kind == "radial" and not make_radial(fig, limb, k):
                j.kind = "pin"
                notes.append(f"{j.name}: widths {j.width[0]:.0f} and {j.width[1]:.0f} taper too steeply "
                             "for a radial joint: made it a pin joint")
    return notes


# The standard skeleton's points as fractions of the figure's box (x0..x1, y0..y1): where
# the skeleton goes when the figure's limbs cannot be followed; the user drags it into place.
BOX = {
    "pelvis": ((0.5, 0.539), (0.5, 0.61)),
    "spine": ([(0.5, 0.516)], (0.5, 0.27)),
    "head": ([(0.5, 0.251)], (0.5, -0.01)),
    "arm_r": ([(0.367, 0.312), (0.218, 0.332), (0.073, 0.351)], (-0.003, 0.361)),
    "arm_l": ([(0.633, 0.312), (0.782, 0.332), (0.927, 0.351)], (1.002, 0.361)),
    "leg_r": ([(0.45, 0.634), (0.406, 0.785), (0.364, 0.929)], (0.343, 1.001)),
    "leg_l": ([(0.55, 0.634), (0.594, 0.785), (0.636, 0.929)], (0.656, 1.001)),
}


def place_in_box(fig: Figure, sil: Silhouette) -> Figure:
    """The standard skeleton stretched over the figure's box."""
    x0, y0, x1, y1 = sil.bbox

    def at(uv):
        return [x0 + uv[0] * (x1 - x0), y0 + uv[1] * (y1 - y0)]

    fig.root.top, fig.root.bottom = (at(uv) for uv in BOX["pelvis"])
    for limb in fig.limbs:
        joints, tip = BOX[limb.name]
        for j, uv in zip(limb.joints, joints):
            j.at = at(uv)
        limb.tip = at(tip)
    waist = next(lb for lb in fig.limbs if lb.name == "spine").joints[0]
    waist.length = max(4.0, 2 * math.dist(fig.root.top, waist.at))     # its top edge on the pelvis
    return fig


def propose(sil: Silhouette, name: str, image: str, strict: bool = True) -> tuple[Figure, list[str]]:
    """The standard skeleton placed on the figure and measured: (figure, notes). Any figure
    gets one: what cannot be found in it is placed at the standard proportions, and the
    notes (and `figure.unsure`) name those joints. `strict` is kept for callers' sake."""
    fig = template(name, image)
    try:
        place(fig, sil)
        first = []
    except (NoFigure, ValueError, IndexError) as exc:      # an axis too odd to read
        place_in_box(fig, sil)
        fig.unsure = {j.name for limb in fig.limbs for j in limb.joints}
        first = [f"the skeleton could not be placed from the figure ({exc}): drag it into place"]
    reach_tips(fig, sil)
    measure(fig, sil)
    chest_to_neck(fig)
    notes = first + measure(fig, sil, lengths=False)
    cover(fig, sil)
    notes += settle(fig)
    chest_under_chin(fig)
    if fig.unsure and not first:
        notes.insert(0, "unsure of " + ", ".join(sorted(fig.unsure)) + ": not seen apart from the body, "
                     "placed at the standard proportions (marked ? in the editor)")
    return fig, notes


# -- covering -----------------------------------------------------------------------------------
COVER_ROUNDS = 3
COVER_MOST = 0.25        # of the height: the widest a part is made to cover pixels it was not given


def _width_of(edge) -> float:
    _, holder, idx = edge
    return holder.tip_width if idx < 0 else holder[idx]


def _edges(fig: Figure, key) -> list[tuple[float, list, int]]:
    """The width edges along one bone: (px along it, the list holding the width, index)."""
    i, k = key
    if i < 0:
        r = fig.root
        return [(0.0, r.width, 0), (math.dist(r.top, r.bottom), r.width, 1)]
    limb = fig.limbs[i]
    js = limb.joints
    span = math.dist(fig.nodes(limb)[k], fig.nodes(limb)[k + 1])
    out = [(-js[k].length / 2, js[k].width, 0)] if k == 0 else []
    out.append((js[k].length / 2, js[k].width, 1))
    if k + 1 < len(js):
        out.append((span - js[k + 1].length / 2, js[k + 1].width, 0))
    else:
        out.append((span, limb, -1))                         # the tip
    return out


def cover(fig: Figure, sil: Silhouette) -> None:
    """Widen the parts over any of the figure's pixels the rest mesh leaves uncovered: each
    such pixel raises the two width edges around it on its nearest bone."""
    size = sil.size
    for _ in range(COVER_ROUNDS):
        try:
            character = fig.character(Path("."), size)
        except CharacterError:
            return
        missing = sil.mask & ~mesh_mask(character.pose().vertices, character.layout.triangles, size)
        if missing.sum() <= 0.002 * sil.mask.sum():
            return
        segs, keys = segments(fig)
        spans = [_edges(fig, key) for key in keys]
        # a bone's stretch: from its first joint's top edge (a limb's first bone) or its
        # start, to its end: the next joint's top half is drawn along it
        reach = [(min(e[0][0], 0.0), float(np.hypot(*(seg[1] - seg[0])))) for e, seg in zip(spans, segs)]
        terr = Territory(missing, segs, sil.height, reach)
        for s, key in enumerate(keys):
            along, across = terr.own[s]
            edges = spans[s]
            most = max(COVER_MOST * sil.height, max(_width_of(e) for e in edges))
            fits = across <= most / 2                  # farther off: another part's, not this one's
            along, across = along[fits], across[fits]
            if not len(along):
                continue
            pos = np.array([e[0] for e in edges])
            slot = np.clip(np.searchsorted(pos, along), 1, len(pos) - 1)
            for j in np.unique(slot):
                need = _proposed(2.0 * float(across[slot == j].max()) + 2.0)
                for _, holder, idx in (edges[j - 1], edges[j]):
                    if idx < 0:
                        holder.tip_width = max(holder.tip_width, need)
                    else:
                        holder[idx] = max(holder[idx], need)
        settle(fig)


def mesh_mask(vertices, triangles, size) -> np.ndarray:
    """(H, W) bool: the pixels under a posed mesh's triangles (a pose's vertices, its
    character's MeshLayout.triangles or some of them)."""
    from PIL import Image, ImageDraw

    im = Image.new("L", tuple(size), 0)
    draw = ImageDraw.Draw(im)
    for tri in np.asarray(vertices)[np.asarray(triangles)]:
        draw.polygon([tuple(p) for p in tri], fill=255)
    return np.asarray(im) >= 128
