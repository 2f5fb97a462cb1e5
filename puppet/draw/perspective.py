"""The `perspective` texture mapping: each radial-joint segment textured through the
projective map (homography) that takes its rest quad onto its posed quad.

SDL interpolates texture coordinates affinely across each triangle, so every segment is cut
into a grid whose points get, each frame, the texture coordinate the segment's homography
takes to them; between the points the picture is off the exact map by that interpolation's
error. The error is largest where the inverse map's denominator w' is small: a bent segment
is a wedge, and its homography squeezes the picture toward the wedge's short, inner side,
the more the nearer the segment is to a triangle. Along a line on which w' runs linearly
from w'a to w'b, the chord of a cell of extent h misses the map by about h·|w'b − w'a|/(4w'),
so the grid's points on each edge across the limb are placed, each frame, where sqrt(w')
steps evenly (graded_columns): every cell then errs about alike, and the largest error on an
edge W long is below W/C² for C columns, however close to a triangle the segment is
(columns_for picks C from that bound; benchmarks/bench_mappings.py measures it).

An edge across the limb is shared by two quads (two segments, or a segment and a rod): its
cut points are placed once for both (from both segments' w', averaged in log), so both sides
have the same points and no crack opens. Their texture coordinates are each side's own: two
segments' homographies agree along their common edge only at its two ends, and a segment's
homography is not the rod's rigid map, so the texture steps across those edges (a pure
per-quad homography cannot be continuous with its neighbours: README, Texture mappings).

A segment that has become a triangle (past its half's critical angle) has no homography:
the limit of its homography as the inner edge shrinks squeezes the whole picture into the
cusp. It is drawn through its bilinear map instead, which stays defined when two corners
meet (and is what `bilinear` draws there)."""
from __future__ import annotations

import math

import numpy as np

TOLERANCE_PX = 0.5          # the largest error the grid is chosen for, in screen pixels ...
REFERENCE_SIZE = (1280, 720)  # ... with the character fitted into a window this size
SEGMENT_ROWS = 2            # rows of a segment's grid when none were chosen for its joint
MIN_COLUMNS, MAX_COLUMNS = 4, 32
MAX_ROWS = 4
SAFETY = 0.9                # of the tolerance, for the estimate: grid_error bounds the cells'
                            # edges, and inside a triangle the error can be a few % more


def square_to_quad(p: np.ndarray) -> np.ndarray:
    """(..., 3, 3) projective maps taking the unit square's corners (0,0) (1,0) (1,1) (0,1)
    onto the quads p (..., 4, 2), in that order (Heckbert, Fundamentals of Texture Mapping
    and Image Warping, 1989, section 2.2.3): column vectors, (u, v, 1) -> (x w, y w, w)."""
    x, y = p[..., 0], p[..., 1]
    sx = x[..., 0] - x[..., 1] + x[..., 2] - x[..., 3]
    sy = y[..., 0] - y[..., 1] + y[..., 2] - y[..., 3]
    dx1, dx2 = x[..., 1] - x[..., 2], x[..., 3] - x[..., 2]
    dy1, dy2 = y[..., 1] - y[..., 2], y[..., 3] - y[..., 2]
    den = dx1 * dy2 - dx2 * dy1
    with np.errstate(divide="ignore", invalid="ignore"):
        g = (sx * dy2 - dx2 * sy) / den
        h = (dx1 * sy - sx * dy1) / den
    m = np.empty(p.shape[:-2] + (3, 3))
    m[..., 0, 0] = x[..., 1] - x[..., 0] + g * x[..., 1]
    m[..., 0, 1] = x[..., 3] - x[..., 0] + h * x[..., 3]
    m[..., 0, 2] = x[..., 0]
    m[..., 1, 0] = y[..., 1] - y[..., 0] + g * y[..., 1]
    m[..., 1, 1] = y[..., 3] - y[..., 0] + h * y[..., 3]
    m[..., 1, 2] = y[..., 0]
    m[..., 2, 0], m[..., 2, 1], m[..., 2, 2] = g, h, 1.0
    return m


def homographies(rest: np.ndarray, posed: np.ndarray) -> np.ndarray:
    """(..., 3, 3) the projective maps taking quads `rest` onto quads `posed` (..., 4, 2)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return square_to_quad(posed) @ np.linalg.inv(square_to_quad(rest))


def apply_homography(h: np.ndarray, points: np.ndarray) -> np.ndarray:
    """points (..., G, 2) through h (..., 3, 3)."""
    x, y = points[..., 0], points[..., 1]
    m = h[..., None, :, :]                     # (..., 1, 3, 3): one map for G points
    w = m[..., 2, 0] * x + m[..., 2, 1] * y + m[..., 2, 2]
    out = np.empty(points.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        out[..., 0] = (m[..., 0, 0] * x + m[..., 0, 1] * y + m[..., 0, 2]) / w
        out[..., 1] = (m[..., 1, 0] * x + m[..., 1, 1] * y + m[..., 1, 2]) / w
    return out


def graded_columns(even: np.ndarray, ratio: np.ndarray) -> np.ndarray:
    """(E, C+1) cut points along E edges, 0 at the edge's left end and 1 at its right, for
    edges along which w' runs linearly from 1 to ratio (E,): where sqrt(w') steps evenly
    (even: (C+1,) 0 .. 1). A ratio of 1 gives the even cuts; a ratio toward 0 crowds them
    toward the right end. Closed form, exact at both ends and smooth through ratio 1:
    with a = sqrt(ratio) - 1, s = x (2 + a x) / (2 + a)."""
    a = (np.sqrt(ratio) - 1.0)[:, None]
    return even * (2.0 + a * even) / (2.0 + a)


def columns_for(width_px: float, tolerance_px: float = TOLERANCE_PX) -> int:
    """Columns for edges up to width_px screen pixels long: across, the graded grid errs
    less than width/C² (see the module's doc), so C = ceil(sqrt(width / tolerance))."""
    need = math.ceil(math.sqrt(max(width_px, 0.0) / tolerance_px))
    return int(min(max(need, MIN_COLUMNS), MAX_COLUMNS))


def _chord_error(length: np.ndarray, w0: np.ndarray, w1: np.ndarray) -> np.ndarray:
    """How far the chord of a cell misses a projective map along a line: for a cell
    `length` long over which the map's denominator runs from w0 to w1, at most
    length·|sqrt(r) − 1|/(sqrt(r) + 1) with r = w1/w0 (at the point where the map's
    parameter and the chord's differ most)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.abs(w1 / w0))
        return np.nan_to_num(length * np.abs(root - 1.0) / (root + 1.0), nan=0.0, posinf=0.0)


def grid_error(corners: np.ndarray, w: np.ndarray, columns: int, rows: int) -> np.ndarray:
    """(S,) an estimate of the largest error of a columns x rows grid on S posed segments
    (corners (S, 4, 2), and their inverse homographies' denominators w (S, 4) at them): the
    worst cell's chord error across (on the graded cuts of the near and far edges) plus
    along (on the lines from a near cut to its far cut, cut into even rows)."""
    even = np.linspace(0.0, 1.0, columns + 1)
    worst = np.zeros(len(corners))
    ends = []
    for a, b in ((0, 1), (3, 2)):                       # near edge, far edge; left to right
        cuts = graded_columns(even, w[:, b] / w[:, a])                  # (S, C+1)
        wk = (1 - cuts) * w[:, a, None] + cuts * w[:, b, None]
        length = np.hypot(*(corners[:, b] - corners[:, a]).T)[:, None] * np.diff(cuts, axis=1)
        worst = np.maximum(worst, _chord_error(length, wk[:, :-1], wk[:, 1:]).max(axis=1))
        at = (1 - cuts[..., None]) * corners[:, a, None] + cuts[..., None] * corners[:, b, None]
        ends.append((at, wk))
    (pa, wa), (pb, wb) = ends
    t = np.linspace(0.0, 1.0, rows + 1)[:, None, None]
    wt = (1 - t) * wa + t * wb                                          # (R+1, S, C+1)
    pt = (1 - t[..., None]) * pa + t[..., None] * pb                    # (R+1, S, C+1, 2)
    along = _chord_error(np.hypot(*(pt[1:] - pt[:-1]).T).T, wt[:-1], wt[1:]).max(axis=(0, 2))
    # and the diagonal each cell is split along (the triangles' third side)
    diagonal = _chord_error(np.hypot(*(pt[1:, :, 1:] - pt[:-1, :, :-1]).T).T, wt[:-1, :, :-1], wt[1:, :, 1:])
    return np.maximum(worst, diagonal.max(axis=(0, 2))) + along


def choose_grid(character, scale: float, tolerance_px: float = TOLERANCE_PX,
                step_deg: float = 10.0) -> tuple[int, dict[int, int]]:
    """(columns, {radial joint part: rows}): the fewest columns, and for each radial joint
    the fewest rows with them, whose estimated error (grid_error) stays within
    tolerance_px at `scale` screen pixels per picture pixel, for every segment of every
    radial joint bent through its limits in step_deg steps and just short of each half's
    critical angle (where the segments are all but triangles)."""
    corners, w, part = [], [], []
    names = [p.name for p in character.parts]
    for k, p in enumerate(character.parts):
        if p.kind != "radial":
            continue
        lo, hi = character.limits[p.name]
        spec = character.skeleton.parts[k]
        crit = _critical_angles(spec)
        angles = np.concatenate([np.arange(lo, hi, math.radians(step_deg)), [hi],
                                 [c for c in np.concatenate([crit, -crit]) - np.sign(np.concatenate([crit, -crit])) * 1e-3
                                  if lo <= c <= hi]])
        layout = character.layout
        for a in angles:
            mesh = character.pose({p.name: float(a)})
            sel = (np.asarray(layout.quad_part) == names.index(p.name)) & ~np.asarray(mesh.degenerate)
            q = np.asarray(layout.quads)[sel & (np.asarray(layout.quad_kind) == 1)]
            if not len(q):
                continue
            posed = np.asarray(mesh.vertices, float)[q]
            maps = homographies(posed, np.asarray(mesh.uv, float)[q])
            wq = maps[:, 2, None, 0] * posed[..., 0] + maps[:, 2, None, 1] * posed[..., 1] + maps[:, 2, None, 2]
            corners.append(posed)
            w.append(wq)
            part.append(np.full(len(q), k))
    if not corners:
        return MIN_COLUMNS, {}
    corners, w, part = np.concatenate(corners), np.concatenate(w), np.concatenate(part)
    joints = np.unique(part)
    budget = tolerance_px * SAFETY / scale

    def fits(columns, rows):
        err = grid_error(corners, w, columns, rows)
        return np.array([err[part == j].max() <= budget for j in joints])

    # the fewest columns with which the most rows would do (more columns never err more:
    # bisect), then each joint's fewest rows with them
    lo, hi = MIN_COLUMNS, MAX_COLUMNS
    while lo < hi:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if fits(mid, MAX_ROWS).all() else (mid + 1, hi)
    columns = lo
    rows = {}
    for r in range(1, MAX_ROWS + 1):
        for j, ok in zip(joints, fits(columns, r)):
            rows.setdefault(int(j), r) if ok else None
        if len(rows) == len(joints):
            break
    return columns, {int(j): rows.get(int(j), MAX_ROWS) for j in joints}


def _critical_angles(spec) -> np.ndarray:
    from rig.joints import radial_params

    p = radial_params(spec.top_width, spec.bottom_width, spec.length)
    return np.array([float(p["crit_angle1"]), float(p["crit_angle2"])])


def reference_scale(image_size) -> float:
    """Screen pixels per picture pixel with the picture fitted into REFERENCE_SIZE."""
    from puppet.draw.view import View

    return View.fit(image_size, REFERENCE_SIZE).scale


class PerspectiveGrid:
    """The output vertices and triangles of the `perspective` mapping, and their positions
    and texture coordinates frame by frame (update).

    Every quad is cut into `columns` cells across and rows(q) along (a rigid quad is exact
    however it is cut). A point of the grid is
    (near edge, far edge, column j, t along): it lies t of the way from cut j of the quad's
    near edge to cut j of its far edge. Cut points on an edge are one vertex for every
    quad that has the edge, except that a radial segment has its own vertices (its own
    texture coordinates), at the same places."""

    def __init__(self, quads: np.ndarray, rest: np.ndarray, columns: int, rows, radial: np.ndarray) -> None:
        """`quads` a character's (MeshLayout.quads), `rest` its vertices in the pose the grid
        is cut in."""
        from puppet.draw.triangles import _grid_triangles

        quads = np.asarray(quads)
        n_quads = len(quads)
        self._quads = quads
        rest = np.asarray(rest, float)
        self.columns = columns
        self.even = np.linspace(0.0, 1.0, columns + 1)
        # the edges across the limb: each quad's near (l0, r0) and far (l1, r1) one
        pairs, edge = np.unique(np.concatenate([quads[:, [0, 1]], quads[:, [3, 2]]]), axis=0,
                                return_inverse=True)
        edge = edge.ravel()
        self.left, self.right = pairs[:, 0], pairs[:, 1]
        self.near, self.far = edge[:n_quads], edge[n_quads:]
        # Edges at one place at rest (a rod's end and a joint's first edge, the two halves'
        # middle edges) are cut at the same points, so that they stay one where they meet.
        _, group = np.unique(np.round(rest[pairs].reshape(-1, 4), 6), axis=0, return_inverse=True)
        self.group = group.ravel()
        self.n_groups = int(self.group.max()) + 1 if len(pairs) else 0
        self.radial = np.flatnonzero(radial)
        graded = np.zeros(self.n_groups, bool)
        graded[self.group[self.near[self.radial]]] = True
        graded[self.group[self.far[self.radial]]] = True
        c1 = columns + 1
        # vertices: (near edge, far edge, column, t); the edges' cut points first
        vn = [np.repeat(np.arange(len(pairs)), c1)]
        vf, vj, vt = [vn[0]], [np.tile(np.arange(c1), len(pairs))], [np.zeros(len(pairs) * c1)]
        count = len(pairs) * c1
        tris, counts, own = [], [], []
        is_radial = np.zeros(n_quads, bool)
        is_radial[self.radial] = True
        for q in range(n_quads):                 # once per character: order matters, size is small
            r = rows(q)
            t = np.linspace(0.0, 1.0, r + 1)
            ids = np.empty((r + 1, c1), np.intp)
            if is_radial[q]:
                inner = range(r + 1)
            else:
                ids[0] = self.near[q] * c1 + np.arange(c1)
                ids[r] = self.far[q] * c1 + np.arange(c1)
                inner = range(1, r)
            for i in inner:
                ids[i] = count + np.arange(c1)
                vn.append(np.full(c1, self.near[q]))
                vf.append(np.full(c1, self.far[q]))
                vj.append(np.arange(c1))
                vt.append(np.full(c1, t[i]))
                count += c1
            if is_radial[q]:
                own.append(ids.ravel())
            cells = _grid_triangles(columns, r)
            tris.append(ids.ravel()[cells])
            counts.append(len(cells))
        # only the points some triangle uses (an edge between two segments has only their own)
        tris = np.concatenate(tris)
        used = np.unique(tris)
        number = np.full(count, -1, np.intp)
        number[used] = np.arange(len(used))
        self.v_near, self.v_far = np.concatenate(vn)[used], np.concatenate(vf)[used]
        self.v_col, self.v_t = np.concatenate(vj)[used], np.concatenate(vt)[used, None]
        self.n_vertices = len(used)
        self.triangles = number[tris]
        self.counts = counts
        # the segments' own points, and for each the segment (numbered as in self.radial)
        self.own = number[np.concatenate(own)] if own else np.zeros(0, np.intp)
        self.own_segment = np.repeat(np.arange(len(own)), [len(o) for o in own])
        # each point blends the two ends of its near edge and of its far edge
        self._from_near = self.v_near * c1 + self.v_col
        self._from_far = self.v_far * c1 + self.v_col
        self._corners = np.stack([self.left[self.v_near], self.right[self.v_near],
                                  self.left[self.v_far], self.right[self.v_far]], axis=1)
        moving = graded[self.group[self.v_near]] | graded[self.group[self.v_far]]
        moving[self.own] = True
        self.moving_vertices = moving

    def _cuts(self, vertices: np.ndarray, live: np.ndarray, maps: np.ndarray) -> np.ndarray:
        """(E, C+1) each edge's cut points this frame, from the w' of the live segments'
        inverse homographies (maps, posed -> texture) at the edges' two ends."""
        log_sum = np.zeros(self.n_groups)
        n = np.zeros(self.n_groups)
        segs = self.radial[live]
        for edges in (self.near[segs], self.far[segs]):
            ends = np.stack([vertices[self.left[edges]], vertices[self.right[edges]]], axis=1)   # (S, 2, 2)
            w = maps[:, 2, None, 0] * ends[..., 0] + maps[:, 2, None, 1] * ends[..., 1] + maps[:, 2, None, 2]
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = w[:, 1] / w[:, 0]
            good = np.isfinite(ratio) & (ratio > 0)
            g = self.group[edges[good]]
            np.add.at(log_sum, g, np.log(ratio[good]))
            np.add.at(n, g, 1.0)
        ratio = np.exp(np.divide(log_sum, n, out=np.zeros_like(log_sum), where=n > 0))
        return graded_columns(self.even, ratio)[self.group]

    def update(self, vertices, uv, degenerate) -> tuple[np.ndarray, np.ndarray]:
        """(positions (N, 2), texture coordinates (N, 2), both float64) for a posed mesh."""
        vertices = np.asarray(vertices, float)
        uv = np.asarray(uv, float)
        corners = np.asarray(self._quads)[self.radial]
        posed = vertices[corners]                                      # (S, 4, 2)
        lateral = np.minimum(np.hypot(*(posed[:, 3] - posed[:, 0]).T), np.hypot(*(posed[:, 2] - posed[:, 1]).T))
        live = ~np.asarray(degenerate)[self.radial] & (lateral > 1e-9)
        maps = homographies(posed[live], uv[corners[live]])            # posed -> texture
        cuts = self._cuts(vertices, live, maps)
        both = self._place(np.concatenate([vertices, uv], axis=1), cuts)      # x, y, u, v
        xy, tex = both[:, :2], both[:, 2:]
        which = np.cumsum(live) - 1                  # a live segment's row of `maps`
        mine = live[self.own_segment]
        pts = self.own[mine]
        tex[pts] = apply_homography(maps[which[self.own_segment[mine]]], xy[pts][:, None])[:, 0]
        return xy, tex

    def _place(self, per_vertex: np.ndarray, cuts: np.ndarray) -> np.ndarray:
        """(N, D) per-vertex values (positions, texture coordinates) at the grid's points:
        each a blend of its near edge's two ends and its far edge's, by this frame's cuts."""
        flat = cuts.ravel()
        s_near, s_far, t = flat[self._from_near], flat[self._from_far], self.v_t[:, 0]
        w = np.empty((len(t), 4))
        w[:, 0] = (1.0 - t) * (1.0 - s_near)
        w[:, 1] = (1.0 - t) * s_near
        w[:, 2] = t * (1.0 - s_far)
        w[:, 3] = t * s_far
        return np.einsum("nk,nkd->nd", w, per_vertex[self._corners])


def projective_error(layout, mesh, samples: int = 6) -> float:
    """The largest distance (in the mesh's units) between where a texel of a radial-joint
    segment lands, drawn through `layout`'s triangles (texture coordinates interpolated
    affinely in each, as SDL does), and where the segment's exact homography puts it;
    `samples` points a side per triangle, in barycentric steps. Segments that have become
    triangles have no homography and are left out."""
    xy, uv_now = layout.update(mesh.vertices, mesh.uv, mesh.degenerate)
    quads = layout.quads
    tri = layout.indices.reshape(-1, 3)
    quad_of = layout.triangle_quad
    pick = np.flatnonzero((layout.quad_radial & ~np.asarray(mesh.degenerate))[quad_of])
    if not len(pick):
        return 0.0
    i, j = np.meshgrid(np.arange(samples + 1), np.arange(samples + 1))
    keep = i + j <= samples
    b1, b2 = i[keep] / samples, j[keep] / samples
    w = np.stack([1 - b1 - b2, b1, b2], axis=1)                               # (S, 3)
    uv = np.einsum("sk,tkd->tsd", w, uv_now[tri[pick]].astype(float))         # (T, S, 2)
    lands = np.einsum("sk,tkd->tsd", w, xy[tri[pick]])
    q = quad_of[pick]
    exact = apply_homography(homographies(np.asarray(mesh.uv, float)[quads[q]], np.asarray(mesh.vertices)[quads[q]]), uv)
    return float(np.hypot(*(lands - exact).reshape(-1, 2).T).max())
