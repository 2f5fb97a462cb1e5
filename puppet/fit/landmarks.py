"""Where the figure's head, hands and feet are, and the paths from them into its body: read
from the figure's medial axis (scikit-image's skeletonize), so any pose in which a limb shows
apart from the body is found — arms out, down, bent, hands on hips, legs apart or together.

The axis is a graph of pixels. Its short twigs (a thumb, a lock of hair, a jagged outline)
are pruned; the trunk's centre is the axis point deepest inside the figure in its middle
band; every end of the axis is then a candidate extremity, named by where it lies: the head
above the centre, the feet the lowest two (one each side), the hands the farthest along the
axis of those left, one each side. A limb that does not show apart from the body (an arm
held against the side, legs drawn as one shape) has no end of its own; it is placed at the
standard proportions instead and reported as unsure."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

TWIG = 0.04             # of the figure's height: an end branch reaching less far out of the
                        # body it grows from is a twig (a thumb, a lock of hair, a jag)
CENTRE_BAND = (0.3, 0.62)   # of the height from the top: where the trunk's centre is looked for
FEET_BAND = 0.8         # feet end below this share of the height
NECK_SEARCH = 0.75      # of the head path from the centre: where its narrowest point may lie
WORK = 200              # px: the height the axis is found at (a larger figure is scaled down)


@dataclass
class Axis:
    """The medial axis as a graph: pixel points (x, y), their depth (distance to the
    background) and shortest paths along it from the trunk's centre."""
    points: np.ndarray                  # (N, 2) image px, pixel centres
    depth: np.ndarray                   # (N,) px
    centre: int                         # index of the trunk's centre
    dist: np.ndarray                    # (N,) px along the axis from the centre
    pred: np.ndarray                    # (N,) predecessor toward the centre, −9999 at it
    ends: list[int] = field(default_factory=list)

    def path(self, i: int) -> np.ndarray:
        """Indices from point i to the centre."""
        out = [i]
        while self.pred[out[-1]] >= 0:
            out.append(int(self.pred[out[-1]]))
        return np.array(out)


def _graph(skel: np.ndarray):
    """(points (N, 2) as x, y; sparse symmetric adjacency with lengths 1 or √2). A diagonal
    step is an edge only where no side step joins the same two pixels, so a path's pixels
    have two neighbours each and only real forks have three or more."""
    ys, xs = np.nonzero(skel)
    index = -np.ones((skel.shape[0] + 2, skel.shape[1] + 2), np.int64)
    index[ys + 1, xs + 1] = np.arange(len(ys))
    rows, cols, lens = [], [], []
    for dy, dx in ((0, 1), (1, 0), (1, -1), (1, 1)):
        j = index[ys + 1 + dy, xs + 1 + dx]
        hit = j >= 0
        if dy and dx:           # diagonal: not when a side step already links the two
            hit &= (index[ys + 1, xs + 1 + dx] < 0) & (index[ys + 1 + dy, xs + 1] < 0)
        rows.append(np.flatnonzero(hit))
        cols.append(j[hit])
        lens.append(np.full(int(hit.sum()), np.hypot(dy, dx)))
    r, c, ln = (np.concatenate(v) for v in (rows, cols, lens))
    n = len(ys)
    adj = coo_matrix((np.concatenate([ln, ln]), (np.concatenate([r, c]), np.concatenate([c, r]))), (n, n)).tocsr()
    return np.stack([xs + 0.5, ys + 0.5], 1), adj


def _neighbours(adj, i: int) -> np.ndarray:
    return adj.indices[adj.indptr[i]:adj.indptr[i + 1]]


def _prune(skel: np.ndarray, depth: np.ndarray, height: float, rounds: int = 3) -> np.ndarray:
    """The axis without its twigs: end branches whose outline reaches less than TWIG of the
    height out of the inscribed circle at their fork (branch length + depth at its end −
    depth at the fork), removed a few times over (a twig's removal can leave another twig
    behind it)."""
    skel = skel.copy()
    for _ in range(rounds):
        points, adj = _graph(skel)
        degree = np.diff(adj.indptr)
        twigs: dict[int, list] = {}               # fork -> [(reach, branch)]
        for end in np.flatnonzero(degree == 1):
            branch, prev, cur = [int(end)], -1, int(end)
            while True:
                nxt = [int(k) for k in _neighbours(adj, cur) if k != prev]
                if len(nxt) != 1:
                    break
                prev, cur = cur, nxt[0]
                if degree[cur] >= 3:           # the fork the twig grows from
                    (fx, fy), (ex, ey) = (points[[cur, int(end)]] - 0.5).astype(int)
                    reach = len(branch) + depth[ey, ex] - depth[fy, fx]
                    if reach < TWIG * height:
                        twigs.setdefault(cur, []).append((reach, branch))
                    break
                branch.append(cur)
        cut = []
        for fork, found in twigs.items():
            found.sort(key=lambda rb: rb[0])
            if len(found) >= degree[fork] - 1:      # all but one way on are twigs: the longest
                found = found[:-1]                  # is the limb's own end, not a twig
            cut += [i for _, branch in found for i in branch]
        if not cut:
            break
        xy = (points[cut] - 0.5).astype(int)
        skel[xy[:, 1], xy[:, 0]] = False
    return skel


def bridge(mask: np.ndarray) -> np.ndarray:
    """The mask with each separate piece joined to the largest by a line between their
    nearest pixels, so the axis is one graph (a pictogram's head floats above its body)."""
    labels, n = ndimage.label(mask, np.ones((3, 3), bool))
    if n <= 1:
        return mask
    area = np.bincount(labels.ravel())
    area[0] = 0
    main = int(area.argmax())
    out = mask.copy()
    dist, (iy, ix) = ndimage.distance_transform_edt(labels != main, return_indices=True)
    for k in range(1, n + 1):
        if k == main:
            continue
        ys, xs = np.nonzero(labels == k)
        i = int(np.argmin(dist[ys, xs]))
        a, b = np.array([xs[i], ys[i]], float), np.array([ix[ys[i], xs[i]], iy[ys[i], xs[i]]], float)
        steps = int(np.ceil(np.hypot(*(b - a)))) * 2 + 1
        for t in np.linspace(0.0, 1.0, steps):
            x, y = np.rint(a + (b - a) * t).astype(int)
            out[max(y - 1, 0):y + 2, max(x - 1, 0):x + 2] = True
    return out


def _work(mask: np.ndarray, height: float) -> tuple[np.ndarray, float]:
    """The mask at the working scale (WORK px tall at most, the outline's jags averaged
    away) and that scale."""
    from PIL import Image

    k = min(1.0, WORK / height)
    if k == 1.0:
        return mask, 1.0
    h, w = mask.shape
    im = Image.fromarray(mask.astype(np.uint8) * 255).resize((max(1, round(w * k)), max(1, round(h * k))), Image.BOX)
    return np.asarray(im) >= 128, k


def axis(mask: np.ndarray) -> Axis | None:
    """The figure's medial axis, pruned, with paths from the trunk's centre (None if the
    figure has no axis to speak of). Found at the working scale, given in image px."""
    from skimage.morphology import skeletonize

    ys = np.flatnonzero(mask.any(axis=1))
    small, k = _work(bridge(mask), float(ys[-1] - ys[0] + 1))
    ys = np.flatnonzero(small.any(axis=1))
    if not len(ys):
        return None
    y0, height = ys[0], float(ys[-1] - ys[0] + 1)
    solid = ndimage.binary_closing(small, np.ones((3, 3), bool), iterations=1) | small
    depth = ndimage.distance_transform_edt(solid)
    skel = _prune(skeletonize(solid), depth, height)
    if skel.sum() < 3:
        return None
    points, adj = _graph(skel)
    d = depth[(points[:, 1] - 0.5).astype(int), (points[:, 0] - 0.5).astype(int)]
    band = (points[:, 1] >= y0 + CENTRE_BAND[0] * height) & (points[:, 1] <= y0 + CENTRE_BAND[1] * height)
    pool = np.flatnonzero(band) if band.any() else np.arange(len(points))
    centre = int(pool[np.argmax(d[pool])])
    dist, pred = dijkstra(adj, indices=centre, return_predecessors=True)
    degree = np.diff(adj.indptr)
    ends = [int(i) for i in np.flatnonzero((degree == 1) & np.isfinite(dist))]
    return Axis(points / k, d / k, centre, dist / k, pred, ends)


# -- naming the ends --------------------------------------------------------------------------
SHOULDER_DROP = 0.16    # of neck-to-hips: the shoulders below the neck (the standard skeleton)
HIP_DROP = 0.45         # of neck-to-soles: the hips below the neck (the kid 0.51, an adult 0.4)
FOOT_OUT = 0.5          # px of height a foot's end loses for each px it lies out from the middle
ARM_WIDTH = 0.07        # of the height: an arm drawn against the body, where none shows
ARM_RISE = 0.45         # of neck-to-hips: an arm's path reaches at least this high (its shoulder)
ARM_REACH = 0.15        # of the height: an end nearer the centre than this is not a hand
HIP_ABOVE_CROTCH = 0.03  # of the height: the hip pivots sit above where the legs part


@dataclass
class Marks:
    """Polylines from each limb's root to its tip (image px), the neck, the head's top, and
    the joints placed at the standard proportions rather than found ("unsure")."""
    limbs: dict[str, np.ndarray]
    neck: np.ndarray
    top: np.ndarray
    unsure: set[str] = field(default_factory=set)


def _tip(mask: np.ndarray, points: np.ndarray, reach: float) -> np.ndarray:
    """The end of a limb's path carried on, in the direction it was going, to the figure's
    outline (at most `reach` px)."""
    end = points[-1]
    back = points[max(len(points) - 8, 0)]
    d = end - back
    n = np.hypot(*d)
    if n == 0:
        return end
    d = d / n
    h, w = mask.shape
    last = end
    for s in np.arange(0.5, reach, 0.5):
        x, y = np.rint(end + d * s - 0.5).astype(int)
        if not (0 <= x < w and 0 <= y < h) or not mask[y, x]:
            break
        last = end + d * s
    return last


def _neck(ax: Axis, head_path: np.ndarray) -> int:
    """On the path from the head's end to the centre: the narrowest point below the head's
    widest (the middle of the narrow stretch)."""
    n = len(head_path)
    d = ax.depth[head_path]
    widest = int(np.argmax(d[: max(n // 2, 1)]))
    stop = max(widest + 1, int(NECK_SEARCH * n))
    seg = d[widest:stop]
    narrow = np.flatnonzero(seg <= seg.min() * 1.1 + 0.5) + widest
    return int(head_path[int(narrow[len(narrow) // 2])])


def _edge_x(mask: np.ndarray, y: float, side: int, cx: float) -> float:
    """The figure's outermost column on one side (−1: left, +1: right) at row y."""
    row = mask[int(np.clip(y, 0, mask.shape[0] - 1))]
    xs = np.flatnonzero(row)
    if not len(xs):
        return cx
    return float(xs.max() + 1) if side > 0 else float(xs.min())


def find(mask: np.ndarray) -> Marks:
    """The figure's limbs as paths, from its axis; whatever is not found there, from its box
    at the standard proportions (and marked unsure)."""
    ys, xs = np.nonzero(mask)
    x0, y0, x1, y1 = xs.min(), ys.min(), xs.max() + 1, ys.max() + 1
    height = float(y1 - y0)
    ax = axis(mask)
    unsure: set[str] = set()
    if ax is None:
        centre = np.array([(x0 + x1) / 2, y0 + 0.45 * height])
        ends, pts = [], np.zeros((0, 2))
    else:
        centre, pts = ax.points[ax.centre], ax.points
        ends = [e for e in ax.ends if e != ax.centre]

    # the head: the end most nearly straight above the centre
    top = np.array([xs[ys == y0].mean() + 0.5, y0 + 0.5])
    above = [e for e in ends if pts[e][1] < centre[1] - 0.1 * height]
    head = max(above, key=lambda e: (centre[1] - pts[e][1]) - 1.5 * abs(pts[e][0] - centre[0]), default=None)
    if head is not None:
        head_path = ax.path(head)
        neck = pts[_neck(ax, head_path)]
        trunk = set(head_path.tolist())
    else:
        neck = centre + (top - centre) * 0.55
        unsure.add("neck")
        trunk = {ax.centre} if ax is not None else set()

    # the feet: the lowest end on each side, near the bottom
    limbs: dict[str, np.ndarray] = {}
    low = [e for e in ends if e != head and pts[e][1] >= y0 + FEET_BAND * height]
    legs: set[int] = set()
    feet = {}
    for side, sign in (("r", -1), ("l", 1)):
        mine = [e for e in low if (pts[e][0] - centre[0]) * sign > 0]
        if mine:
            # the lowest, nearer the middle first: a toe, a heel or a drawn shadow on the
            # ground ends lower down too, but farther out
            feet[side] = max(mine, key=lambda e: pts[e][1] - FOOT_OUT * abs(pts[e][0] - centre[0]))
    if len(feet) == 2:
        paths = {s: ax.path(e)[::-1] for s, e in feet.items()}          # centre ... foot
        common = set(paths["r"].tolist()) & set(paths["l"].tolist())
        crotch = max(common, key=lambda i: ax.dist[i])
        up = _unit_vec(neck - pts[crotch])
        for s, p in paths.items():
            k = int(np.flatnonzero(p == crotch)[0])
            p = _without_thin_tail(p[k:], ax.depth, pts)
            leg = pts[p]
            hip = _at_distance(leg, ax.depth[crotch]) + up * HIP_ABOVE_CROTCH * height
            limbs[f"leg_{s}"] = np.vstack([hip, leg[_after(leg, hip):], _tip(mask, leg, 0.2 * height)])
        # the legs proper, below where they part: a hand's path may cross the trunk above it
        # (paws held against the belly), not run down a leg (a skirt's corners do)
        legs = {int(i) for p in paths.values() for i in p[int(np.flatnonzero(p == crotch)[0]) + 1:]}
    else:
        limbs.update(_legs_from_box(mask, neck, centre, y1, height))
        unsure |= {f"{j}_{s}" for j in ("hip", "knee", "ankle") for s in "rl"}

    # the hands: of the other ends, the farthest along the axis on each side, not in the head
    # (its path does not pass the neck) and not in the lower body (nor the legs' paths: a
    # skirt's corners)
    hips_y = (limbs["leg_r"][0][1] + limbs["leg_l"][0][1]) / 2
    used = {head, *feet.values()}
    neck_i = _neck(ax, ax.path(head)) if head is not None else None
    for side, sign in (("r", -1), ("l", 1)):
        mine = [e for e in ends if e not in used and (pts[e][0] - centre[0]) * sign > 0
                and ax.dist[e] >= ARM_REACH * height
                and (neck_i is None or neck_i not in set(ax.path(e).tolist()))
                and not legs & set(ax.path(e).tolist())]
        hand = max(mine, key=lambda e: ax.dist[e], default=None)
        if hand is not None:
            path = ax.path(hand)                                   # hand ... centre
            on_trunk = [k for k, i in enumerate(path) if i in trunk]
            join = int(path[on_trunk[0]]) if on_trunk else ax.centre
            arm = pts[path[: (on_trunk[0] if on_trunk else len(path)) + 1][::-1]]    # join ... hand
            # a hand held against the body low down may be reached from the trunk's middle
            # through the clothes, never passing the arm's upper part: then it is not found
            if arm[:, 1].min() > neck[1] + ARM_RISE * (hips_y - neck[1]):
                hand = None
        if hand is not None:
            reach = min(ax.depth[join], 0.4 * _length(arm))
            shoulder = _at_distance(arm, max(reach, _shoulder_corner(arm, height)))
            limbs[f"arm_{side}"] = np.vstack([shoulder, arm[_after(arm, shoulder):], _tip(mask, arm, 0.15 * height)])
        else:
            limbs[f"arm_{side}"] = _arm_from_box(mask, neck, hips_y, sign, centre[0], height)
            unsure |= {f"{j}_{side}" for j in ("shoulder", "elbow", "wrist")}
    return Marks(limbs, neck, top, unsure)


THIN_TAIL = 0.3          # of a leg's own thickness: a path's end this thin is not the leg (a shadow)


def _without_thin_tail(path: np.ndarray, depth: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """A leg's path (axis indices, hip first) without the thin stretch it may end in: a shadow
    drawn on the ground under the shoes is part of the figure, and the axis runs on along it
    far out to the side. Cut where, past the path's middle, the figure becomes thinner than
    THIN_TAIL of the leg's own thickness and stays so to the end, running sideways farther
    than the leg is thick; a leg as thin as its foot (a stick figure's), thin legs below a
    skirt or a pointed toe are left whole."""
    d = depth[path]
    n = len(path)
    if n < 8:
        return path
    leg = float(np.median(d[: n // 2]))
    thick = np.flatnonzero(d >= THIN_TAIL * leg)
    last = int(thick[-1]) if len(thick) else n - 1
    if last < n // 2 or last == n - 1:
        return path
    dx, dy = np.abs(pts[path[-1]] - pts[path[last]])
    long = _length(pts[path[last:]]) > 1.5 * leg            # not a pointed shoe's toe
    return path[: last + 1] if dx > dy and long else path


def _unit_vec(v) -> np.ndarray:
    n = np.hypot(*v)
    return np.asarray(v, float) / n if n > 0 else np.array([0.0, -1.0])


def _length(points: np.ndarray) -> float:
    return float(np.hypot(*np.diff(points, axis=0).T).sum()) if len(points) > 1 else 0.0


def _at_distance(points: np.ndarray, s: float) -> np.ndarray:
    """The point `s` px along a polyline (its end if it is shorter)."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = min(max(s, 0.0), cum[-1])
    return np.array([np.interp(s, cum, points[:, 0]), np.interp(s, cum, points[:, 1])])


HANGING = 35.0           # degrees off straight down: an arm's path that heads this way hangs
HANG_FOR = 0.3           # of the arm's path: how long it must go on hanging from its shoulder


def _shoulder_corner(arm: np.ndarray, height: float) -> float:
    """How far along an arm's path (from where it leaves the trunk) the arm starts to hang
    down, if it does after first running out or up (0 if not): an arm hanging apart from the
    body is reached across the top of its shoulder, and that corner, not the elbow, is the
    shoulder."""
    seg = np.hypot(*np.diff(arm, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return 0.0
    w = max(3.0, 0.02 * height)                      # px to take a direction over
    ahead = np.array([_at_distance(arm, v + w) for v in s]) - arm
    down = np.degrees(np.arctan2(np.abs(ahead[:, 0]), ahead[:, 1])) <= HANGING   # y grows downward
    for k in np.flatnonzero((s >= w) & (s <= 0.6 * s[-1])):
        stretch = (s >= s[k]) & (s <= s[k] + HANG_FOR * s[-1])
        if down[stretch].all() and not down[s <= s[k] - w].any():
            return float(s[k])
    return 0.0


def _after(points: np.ndarray, p: np.ndarray) -> int:
    """The index of the first polyline point beyond the polyline's point nearest to p."""
    return int(np.argmin(np.hypot(*(points - p).T))) + 1


def _legs_from_box(mask, neck, centre, y1, height) -> dict[str, np.ndarray]:
    """Legs drawn as one shape (or hidden): straight from hips at the standard height to the
    lowest point on each side of the centre."""
    out = {}
    hip_y = neck[1] + HIP_DROP * (y1 - neck[1])
    for s, sign in (("r", -1), ("l", 1)):
        cols = np.arange(mask.shape[1])
        side = (cols - centre[0]) * sign > 0
        sub = mask[:, side]
        rows = np.flatnonzero(sub.any(axis=1))
        bottom = rows[-1] if len(rows) else int(y1) - 1
        xs = cols[side][np.flatnonzero(mask[bottom, side])]
        foot = np.array([xs.mean() + 0.5 if len(xs) else centre[0] + sign * 0.1 * height, bottom + 0.5])
        xs_hip = np.flatnonzero(mask[int(np.clip(hip_y, 0, mask.shape[0] - 1))])
        half = (xs_hip.max() - xs_hip.min() + 1) / 4 if len(xs_hip) else 0.08 * height
        hip = np.array([centre[0] + sign * half, hip_y])
        out[f"leg_{s}"] = np.linspace(hip, foot, 12)
    return out


def _arm_from_box(mask, neck, hips_y, sign, cx, height) -> np.ndarray:
    """An arm that does not show apart from the body: down the body's side from the shoulder
    to a little below the hip."""
    sh_y = neck[1] + SHOULDER_DROP * (hips_y - neck[1])
    ys = np.linspace(sh_y, hips_y + 0.06 * height, 12)
    half = ARM_WIDTH * height / 2
    xs = [_edge_x(mask, y, sign, cx) - sign * half for y in ys]
    return np.stack([xs, ys], 1)
