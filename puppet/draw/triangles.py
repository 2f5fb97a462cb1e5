"""The triangle list the renderer sends for a character: built once, filled per frame.

`affine`: every quad is two triangles, as the mesh gives them. A rod moves rigidly, so two
triangles map its texture exactly; a radial joint's segment is not a parallelogram once
bent, so two triangles show a faint crease along their shared diagonal.

`bilinear`: each radial-joint quad becomes a k x k grid whose points sit on the bilinear
map of the quad's 4 corners, in position and in texture coordinate alike; the crease
shrinks about 4x per doubling of k. Rods and pin halves (rigid, so exact either way) are
cut into k columns, to match the joints' edges, and into rows about RIGID_ROW_PX long, so
that the software renderer can draw the opaque middle of a long part unblended.

`perspective`: each radial-joint segment through the homography of its rest quad onto its
posed quad, on a grid whose cut points and texture coordinates follow that map frame by
frame (puppet.draw.perspective: how the grid is chosen, and what happens at a cusp).

In `affine` and `bilinear`, everything that does not change per frame (which corners each
output vertex blends and with what weights, the index list, the texture coordinates) is
computed here once; a frame is one gather and one weighted sum."""
from __future__ import annotations

import numpy as np

from puppet.draw.perspective import SEGMENT_ROWS, PerspectiveGrid, columns_for

MAPPINGS = ("affine", "bilinear", "perspective")
RADIAL_SEGMENT = 1          # MeshLayout.quad_kind of a radial joint's segment
DEFAULT_GRID = 3          # a k x k grid: the crease left is ~1/k² of the affine one
EDGE = 0.2                  # width of a grid's outer columns, of the quad's width
RIGID_ROW_PX = 24.0         # length of the cells a rod is cut into in `bilinear` (texels)
FLAT_AREA = 1e-9            # twice the area (px²) below which a cusp's triangle counts as flat
CREASE_PX = 0.5             # `bilinear`: the largest crease a narrow piece's cells may leave (px)
NARROW_PX = 32.0            # `bilinear`: a piece at most this wide may be drawn in one column


def grid_columns(cols: int) -> np.ndarray:
    """Where the grid's columns are cut across a quad (0 = left edge, 1 = right edge). With
    three or more, the two outer columns are EDGE wide: they hold the limb's outline and its
    transparent margin, and the inner ones only opaque texels, which the software renderer
    then draws unblended (see puppet.draw.sdl_geometry)."""
    if cols < 3:
        return np.linspace(0.0, 1.0, cols + 1)
    return np.concatenate([[0.0], np.linspace(EDGE, 1 - EDGE, cols - 1), [1.0]])


def perspective_columns(layout, mesh, scale: float = 1.0) -> int:
    """The `perspective` grid's columns for a character (its MeshLayout, and a Mesh of it):
    from the error bound of its graded grid (puppet.draw.perspective.columns_for), for the
    longest edge across any radial joint, drawn `scale` screen pixels per picture pixel."""
    q = np.asarray(layout.quads)[np.asarray(layout.quad_kind) == RADIAL_SEGMENT]
    if not len(q):
        return DEFAULT_GRID
    v = np.asarray(mesh.vertices, float)
    width = np.hypot(*(v[q[:, 1]] - v[q[:, 0]]).T).max()
    return columns_for(float(width) * scale)


def rigid_rows(corners: np.ndarray, row_px: float | None) -> int:
    """Rows to cut a rigid quad into along its length: cells about row_px long. A rigid
    quad is exact however it is cut, and its lateral edges touch no neighbour, so rows
    cost nothing in the picture; they let the software renderer draw the opaque middle of
    a long rod (a head, a chest) unblended instead of blending all of it for the
    transparent margin at its ends."""
    if not row_px:
        return 1
    l0, r0, r1, l1 = corners
    length = np.hypot(*((l1 + r1) - (l0 + r0)) / 2)
    return max(1, int(round(length / row_px)))


def pieces(quads: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """(Q,) a number per quad, the same for quads joined through shared edges or corners
    (vertices at the same place: a joint's edge is its rod's, a vertex of each) in the
    rest pose `vertices`: a limb drawn as one strip, a swap drawing apart from the rest."""
    _, place = np.unique(np.round(np.asarray(vertices, float), 6), axis=0, return_inverse=True)
    place = place.ravel()
    up = np.arange(place.max() + 1)

    def root(v: int) -> int:
        while up[v] != v:
            up[v] = up[up[v]]
            v = up[v]
        return v

    corners = place[np.asarray(quads)].tolist()
    for quad in corners:                              # once per character
        r = [root(v) for v in quad]
        up[r] = min(r)
    return np.array([root(q[0]) for q in corners], np.intp)


def narrow_pieces(character, scale: float = 1.0, tolerance_px: float = CREASE_PX,
                  steps: int = 24) -> np.ndarray:
    """(Q,) for `bilinear`: 0 for a quad drawn on the k x k grid, else the rows of a quad of
    a narrow piece (see `pieces`) drawn in one column: at most NARROW_PX wide, with radial
    joints that crease by at most tolerance_px at `scale` screen pixels per picture pixel
    in one column and at most DEFAULT_GRID rows, whatever its joint's angle within its
    limits (sampled in `steps`, every joint at once: a segment's shape depends on its own
    joint's angle only). A rigid quad there gets rigid_rows, a radial segment the rows its
    own crease asks for.

    A cell's two triangles lay the bilinear map of a quad (l0, r0, r1, l1) down with an
    error of at most |l0 − r0 + r1 − l1| / 4 (the quad's twist, at its middle), in its posed
    place and in its texture alike, and a cell of a ds x dt grid has ds·dt of its quad's
    twist. The columns are what lets the software renderer draw a wide part's opaque middle
    unblended (grid_columns); a narrow limb gains little there, and small joints — a
    200-joint character's tentacles, 10 px long and cut into 16 segments — crease by a
    fraction of a pixel, so a grid there multiplied the triangles SDL rasterises for
    nothing. The kid's joints are wide and crease by pixels: they keep the grid."""
    rest, layout = character.pose(), character.layout
    quads = np.asarray(layout.quads)
    v = np.asarray(rest.vertices, float)
    radial = np.asarray(layout.quad_kind) == RADIAL_SEGMENT
    q = quads[radial]

    def twist(v):
        v = np.asarray(v, float)
        return np.hypot(*(v[q[:, 0]] - v[q[:, 1]] + v[q[:, 2]] - v[q[:, 3]]).T)

    texture = twist(np.asarray(rest.uv) * character.image_size)
    names = character.joint_names
    lo = np.array([character.limits[n][0] for n in names])
    hi = np.array([character.limits[n][1] for n in names])
    bent = np.zeros(len(q))
    for f in np.linspace(0.0, 1.0, steps + 1):
        pose = character.pose(dict(zip(names, (lo + f * (hi - lo)).tolist())))
        bent = np.maximum(bent, twist(pose.vertices))
    rows = np.zeros(len(quads), np.intp)
    rows[radial] = np.maximum(np.ceil((texture + bent) * scale / (4 * tolerance_px)), 1)
    across = np.maximum(np.hypot(*(v[quads[:, 1]] - v[quads[:, 0]]).T), np.hypot(*(v[quads[:, 2]] - v[quads[:, 3]]).T))
    piece = pieces(quads, v)
    wide = np.zeros(piece.max() + 1, bool)
    wide[piece[(rows > DEFAULT_GRID) | (across * scale > NARROW_PX)]] = True
    has_joint = np.zeros_like(wide)
    has_joint[piece[radial]] = True
    narrow = (has_joint & ~wide)[piece]
    rigid = narrow & ~radial
    rows[rigid] = [rigid_rows(corner, RIGID_ROW_PX) for corner in v[quads[rigid]]]
    return np.where(narrow, rows, 0)


def _grid_weights(cols: int, rows: int) -> np.ndarray:
    """((cols+1)(rows+1), 4) weights of the quad corners (l0, r0, r1, l1) at the grid points,
    row-major, with s across the limb (left -> right) and t along it (edge k -> edge k+1)."""
    s, t = np.meshgrid(grid_columns(cols), np.linspace(0.0, 1.0, rows + 1))
    s, t = s.ravel(), t.ravel()
    return np.stack([(1 - s) * (1 - t), s * (1 - t), s * t, (1 - s) * t], axis=1)


def _grid_triangles(cols: int, rows: int) -> np.ndarray:
    """(2·cols·rows, 3) triangles of the grid in its own point numbering, wound like the
    mesh's (l0, r0, r1), (l0, r1, l1)."""
    i, j = np.meshgrid(np.arange(cols), np.arange(rows))    # i across, j along
    a = (j * (cols + 1) + i).ravel()                        # (s, t) corner
    b, c, d = a + 1, a + cols + 2, a + cols + 1             # (s+1, t), (s+1, t+1), (s, t+1)
    return np.stack([np.stack([a, b, c], 1), np.stack([a, c, d], 1)], 1).reshape(-1, 3)


def shared_grids(quads: np.ndarray, shapes: list[tuple[int, int]], n_vertices: int):
    """Each quad cut into its (columns, rows) grid of points on its bilinear map, a point
    that neighbouring quads share (the same corners, the same weights) made one vertex, so
    that shared edges stay shared exactly; a grid corner is the mesh's vertex itself.

    -> (corners (G, 4), weights (G, 4)) of the G new vertices, numbered from n_vertices in
    the order the quads first reach them; the triangles (M, 3) in the quads' order, and
    (Q,) how many each quad has."""
    grids = {shape: (_grid_weights(*shape), _grid_triangles(*shape)) for shape in set(shapes)}
    points = np.array([len(grids[s][0]) for s in shapes])
    start = np.cumsum(points) - points
    corner = np.repeat(np.asarray(quads, np.intp), points, axis=0)              # (P, 4)
    weight = np.concatenate([grids[s][0] for s in shapes])                       # (P, 4)
    # a point's key: its (corner, weight) pairs of weight > 0, sorted
    used = weight > 0
    key_c = np.where(used, corner, -1)
    key_w = np.where(used, np.round(weight, 12), 0.0)
    order = np.lexsort((key_w, key_c), axis=-1)
    key = np.concatenate([np.take_along_axis(key_c, order, 1), np.take_along_axis(key_w, order, 1)], 1)
    alone = used.sum(axis=1) == 1
    ids = np.empty(len(corner), np.intp)
    ids[alone] = key_c[alone].max(axis=1)            # a grid corner: the mesh's vertex
    mixed = np.flatnonzero(~alone)
    _, first, inverse = np.unique(key[mixed], axis=0, return_index=True, return_inverse=True)
    rank = np.empty(len(first), np.intp)
    rank[np.argsort(first)] = np.arange(len(first))
    ids[mixed] = n_vertices + rank[inverse.ravel()]
    made = mixed[np.sort(first)]
    tris = np.concatenate([grids[s][1] + at for s, at in zip(shapes, start)])
    counts = np.array([len(grids[s][1]) for s in shapes])
    return corner[made], weight[made], ids[tris], counts


class TriangleLayout:
    """TriangleLayout(layout, mesh, mapping="affine", grid=None) for a character's
    MeshLayout, its grid cut on a Mesh of it (any pose: the renderer's is the rest pose).

    update(vertices, uv, degenerate) -> output vertex positions (N, 2) and texture
    coordinates `uv` (N, 2) float32 for a posed mesh; `indices` (M,) int32 are fixed:
    triangle m is indices[3m:3m+3], in the mesh's draw order. grid: the columns of a
    segment's grid (default: DEFAULT_GRID, or in `perspective` what the bound on its edges
    asks for at `scale` screen pixels per picture pixel); segment_rows: in `perspective`,
    the rows of each radial joint's segments, by part (puppet.draw.perspective.choose_grid);
    narrow: in `bilinear`, (Q,) the rows of the quads drawn in one column (0: on the grid;
    whole pieces: see narrow_pieces).

    In `bilinear`, the rigid quads are cut into `grid` columns too (one row: still exact),
    so that every edge two quads share carries the same points on both sides: a T-junction
    (a grid point on an edge the neighbour draws straight) opens pixel cracks."""

    def __init__(self, layout, mesh, mapping: str = "affine", grid: int | None = None,
                 row_px: float | None = RIGID_ROW_PX, scale: float = 1.0,
                 segment_rows: dict[int, int] | None = None, narrow: np.ndarray | None = None) -> None:
        if mapping not in MAPPINGS:
            raise ValueError(f"mapping must be one of {', '.join(MAPPINGS)}, not {mapping!r}")
        if grid is None:
            grid = perspective_columns(layout, mesh, scale) if mapping == "perspective" else DEFAULT_GRID
        if grid < 1:
            raise ValueError("grid must be at least 1")
        self.mapping, self.grid = mapping, grid
        quads = np.asarray(layout.quads)
        kinds = np.asarray(layout.quad_kind)
        self.quads = quads                        # the mesh's, which its triangles cut
        self.quad_radial = kinds == RADIAL_SEGMENT
        self._perspective = None
        self._uv_of = mesh.uv
        if mapping == "perspective":
            self._build_perspective(layout, mesh, grid, row_px, segment_rows or {})
            return
        if mapping == "affine":
            corners, weights = np.zeros((0, 4), np.intp), np.zeros((0, 4))
            tris, counts = np.asarray(layout.triangles), np.full(len(quads), 2)
        else:
            one = np.zeros(len(quads), np.intp) if narrow is None else np.asarray(narrow)
            shapes = [(1, int(rows)) if rows else (grid, grid) if kind == RADIAL_SEGMENT
                      else (grid, rigid_rows(corner, row_px))
                      for kind, rows, corner in zip(kinds, one, np.asarray(mesh.vertices, float)[quads])]
            corners, weights, tris, counts = shared_grids(quads, shapes, len(mesh.vertices))
        g = len(mesh.vertices) + len(corners)
        self._corners = corners
        self._weights = weights[:, :, None]
        self.indices = np.ascontiguousarray(tris.ravel(), dtype=np.int32)
        self.triangle_quad = np.repeat(np.arange(len(quads)), counts)
        self.quad_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.intp)   # (Q+1,)
        self.n_vertices = g
        self.n_triangles = len(self.indices) // 3
        self.fixed_uv = True
        self.moving_triangles = np.zeros(self.n_triangles, bool)
        # SDL refuses texture coordinates outside [0, 1]: a mesh reaching past the picture's
        # edge shows the edge's (transparent) texels there instead.
        self.uv = self.texture_coords(mesh.uv)

    def _build_perspective(self, layout, mesh, columns: int, row_px: float | None,
                           segment_rows: dict[int, int]) -> None:
        rest = np.asarray(mesh.vertices, float)
        quads = np.asarray(layout.quads)
        part = np.asarray(layout.quad_part)

        def rows(q):
            if self.quad_radial[q]:
                return segment_rows.get(int(part[q]), SEGMENT_ROWS)
            return rigid_rows(rest[quads[q]], row_px)

        p = PerspectiveGrid(quads, rest, columns, rows, self.quad_radial)
        self.segment_rows = dict(segment_rows)
        self._perspective = p
        self.indices = np.ascontiguousarray(p.triangles.ravel(), dtype=np.int32)
        self.triangle_quad = np.repeat(np.arange(len(quads)), p.counts)
        self.quad_start = np.concatenate([[0], np.cumsum(p.counts)]).astype(np.intp)
        self.n_vertices = p.n_vertices
        self.n_triangles = len(self.indices) // 3
        self.fixed_uv = False
        # the triangles whose texture coordinates change frame by frame
        self.moving_triangles = p.moving_vertices[self.indices.reshape(-1, 3)].any(axis=1)
        self._degenerate = np.asarray(mesh.degenerate)
        self.uv = np.empty((self.n_vertices, 2), np.float32)
        self.update(mesh.vertices, mesh.uv, mesh.degenerate)

    def texture_coords(self, mesh_uv: np.ndarray) -> np.ndarray:
        """(N, 2) float32 texture coordinates of the output vertices for a mesh's uv (a
        swap set's choice of drawing changes the mesh's uv, nothing else)."""
        uv = np.clip(self._blend(np.asarray(mesh_uv, float)), 0.0, 1.0)
        return np.ascontiguousarray(uv, dtype=np.float32)

    def _blend(self, per_vertex: np.ndarray) -> np.ndarray:
        if not len(self._corners):
            return per_vertex
        extra = np.einsum("gk,gkd->gd", self._weights[:, :, 0], per_vertex[self._corners])
        return np.concatenate([per_vertex, extra])

    def positions(self, vertices: np.ndarray, degenerate=None) -> np.ndarray:
        """(N, 2) float64 positions of every output vertex for a posed mesh's vertices (in
        `perspective` they depend on which segments have become triangles, `degenerate`:
        by default those last given to update)."""
        if self._perspective is not None:
            cusps = self._degenerate if degenerate is None else np.asarray(degenerate)
            return self._perspective.update(vertices, self._uv_of, cusps)[0]
        return self._blend(vertices)

    def update(self, vertices: np.ndarray, mesh_uv: np.ndarray, degenerate=None) -> tuple[np.ndarray, np.ndarray]:
        """(positions (N, 2) float64, texture coordinates (N, 2) float32) for a posed mesh.
        The texture coordinates are `self.uv`: in `affine` and `bilinear` new only when the
        mesh's uv are (a swap set's choice), in `perspective` rewritten every frame."""
        if self._perspective is None:
            if mesh_uv is not self._uv_of:
                self._uv_of, self.uv = mesh_uv, self.texture_coords(mesh_uv)
            return self._blend(vertices), self.uv
        self._uv_of = mesh_uv
        if degenerate is not None:
            self._degenerate = np.asarray(degenerate)
        xy, tex = self._perspective.update(vertices, mesh_uv, self._degenerate)
        np.clip(tex, 0.0, 1.0, out=self.uv, casting="unsafe")
        return xy, self.uv

    def flat_triangles(self, xy: np.ndarray, degenerate: np.ndarray) -> np.ndarray:
        """Triangles (numbered as in `indices`) of the segments that have become triangles
        (the mesh's `degenerate`) whose area at positions xy is zero: two of their corners
        coincide at the cusp. They cover nothing, but SDL's software renderer, which looks
        for pairs of triangles forming an upright rectangle, takes such a triangle and the
        one before it for a rectangle of size zero and draws neither: the bent joint tears
        open (see CharacterRenderer, which hands them over collapsed to a point)."""
        quads = np.flatnonzero(np.asarray(degenerate) & self.quad_radial)
        if not len(quads):
            return quads
        start, stop = self.quad_start[quads], self.quad_start[quads + 1]
        per = int((stop - start).max())              # every segment of a mapping: the same count
        ids = (start[:, None] + np.arange(per)).ravel()
        p = np.asarray(xy, float)[self.indices.reshape(-1, 3)[ids]]     # (n, 3, 2)
        d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        area2 = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
        return ids[np.abs(area2) <= FLAT_AREA]


TIE = 1e-7      # a texel centre this near a triangle's edge (in texels) counts as inside


def eroded_solid(alpha: np.ndarray, margin: int) -> np.ndarray:
    """(h, w) bool: texels fully opaque together with every texel within `margin` of them
    (a 3x3 erosion, margin times)."""
    solid = alpha == 255
    for _ in range(margin):
        s = solid.copy()
        s[1:, :] &= solid[:-1, :]
        s[:-1, :] &= solid[1:, :]
        s[:, 1:] &= solid[:, :-1]
        s[:, :-1] &= solid[:, 1:]
        solid = s
    return solid


def opaque_triangles(layout: TriangleLayout, alpha: np.ndarray, margin: int = 4) -> np.ndarray:
    """(T,) bool: the triangles whose every texel is fully opaque, with `margin` texels to
    spare (SDL's software renderer rounds each vertex to whole pixels and whole texels, so
    it samples up to a few texels beside the exact footprint). They look the same drawn
    without blending, which that renderer does 2-3 times faster. A texel is inside when its
    centre is; a triangle covering no texel centre is not opaque."""
    h, w = alpha.shape
    return triangles_over(texel_triangles(layout, (w, h)), eroded_solid(alpha, margin))


def texel_triangles(layout: TriangleLayout, size: tuple[int, int]) -> np.ndarray:
    """(T, 3, 2) each triangle's corners in the picture, in texels (x, y)."""
    return layout.uv[layout.indices.reshape(-1, 3)].astype(float) * size


def _cross(tex: np.ndarray) -> np.ndarray:
    """(T,) twice each triangle's signed area, for corners tex (T, 3, 2)."""
    a, b, c = tex[:, 0], tex[:, 1], tex[:, 2]
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def triangles_over(tex: np.ndarray, solid: np.ndarray) -> np.ndarray:
    """(T,) bool: for triangles tex (T, 3, 2) in texel units (x, y), whether they cover at
    least one texel centre and only centres of `solid` (h, w) texels (a centre on an edge,
    to within TIE, is covered: in doubt a triangle is not opaque, and is drawn blended).

    All triangles at once, a texel row at a time: on each row the centres inside a triangle
    are one run of columns (the three edges' half-planes cut the row), and a running count
    of the row's holes says whether that run holds any. A big character's bilinear layout
    has ~60,000 triangles: testing each one's texels in Python took seconds before the first
    frame, this takes milliseconds."""
    h, w = solid.shape
    holes = np.zeros((h, w + 1), np.int32)
    np.cumsum(~solid, axis=1, out=holes[:, 1:])
    a, b, c = tex[:, 0], tex[:, 1], tex[:, 2]
    d = _cross(tex)
    y0 = np.clip(np.floor(tex[:, :, 1].min(axis=1)), 0, h).astype(np.intp)
    y1 = np.clip(np.ceil(tex[:, :, 1].max(axis=1)), 0, h).astype(np.intp)
    x0 = np.clip(np.floor(tex[:, :, 0].min(axis=1)), 0, w)
    x1 = np.clip(np.ceil(tex[:, :, 0].max(axis=1)), 0, w) - 1
    rows = np.where(d != 0, y1 - y0, 0)
    tri = np.repeat(np.arange(len(tex)), rows)               # one entry a (triangle, row)
    y = y0[tri] + np.arange(len(tri)) - np.repeat(np.cumsum(rows) - rows, rows)
    yc = y + 0.5
    lo, hi = x0[tri], x1[tri]
    with np.errstate(divide="ignore", invalid="ignore"):
        for p, q0, qy in _edge_lines(a, b, c, d):
            # the centres x + 0.5 of row y where p (x + 0.5) + q0 + qy (y + 0.5) >= 0
            pt = p[tri]
            at = -(q0[tri] + qy[tri] * yc) / pt - 0.5
            lo = np.where(pt > 0, np.maximum(lo, np.ceil(at - TIE)), lo)
            hi = np.where(pt < 0, np.minimum(hi, np.floor(at + TIE)), hi)
            hi = np.where((pt == 0) & (q0[tri] + qy[tri] * yc < -TIE), -1.0, hi)
    run = hi >= lo
    hit, y = tri[run], y[run]
    covered = np.zeros(len(tex), bool)
    covered[hit] = True
    spoilt = np.zeros(len(tex), bool)
    spoilt[hit[holes[y, hi[run].astype(np.intp) + 1] > holes[y, lo[run].astype(np.intp)]]] = True
    return covered & ~spoilt


def _edge_lines(a, b, c, d):
    """Per triangle, its barycentric weights w1, w2 and 1 - w1 - w2 at a point (x, y) as
    p x + q0 + qy y: [(p, q0, qy)] for the three. Inside is where all three are >= 0."""
    ex, ey = c[:, 0] - a[:, 0], c[:, 1] - a[:, 1]          # a -> c
    fx, fy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]          # a -> b
    p1, q1, r1 = ey / d, (a[:, 1] * ex - a[:, 0] * ey) / d, -ex / d
    p2, q2, r2 = -fy / d, (a[:, 0] * fy - a[:, 1] * fx) / d, fx / d
    return [(p1, q1, r1), (p2, q2, r2), (-p1 - p2, 1.0 - q1 - q2, -r1 - r2)]


def ladder_groups(quads: np.ndarray) -> np.ndarray:
    """(Q,) a number per quad, the same along each run of quads that follow one another up
    one ladder (a rod, a pin half, a radial joint's half): each quad starts where the one
    before it ends. A ladder's own quads never overlap in any pose, while two ladders may:
    a joint's lower half lies over its upper half past the critical angle, a folded limb
    over its parent."""
    q = np.asarray(quads)
    follows = (q[1:, 0] == q[:-1, 3]) & (q[1:, 1] == q[:-1, 2])
    return np.concatenate([[0], np.cumsum(~follows)])


# A draw call costs SDL's software renderer 10-20 us of its own, whatever it draws; drawing a
# texel unblended instead of blended saves it about 25 ns. So a ladder's opaque triangles get
# a call of their own only when they cover at least this many texels; otherwise the ladder is
# drawn blended whole, which looks the same (a blended opaque texel is that texel).
MIN_OPAQUE_TEXELS = 1000.0


def draw_batches(layout: TriangleLayout, opaque: np.ndarray, quads: np.ndarray,
                 area: np.ndarray | None = None, min_area: float = MIN_OPAQUE_TEXELS):
    """(order, [(opaque?, start, stop)]): the triangles in the order they are drawn, and the
    batches as ranges of it: for each ladder (ladder_groups), its opaque triangles, then the
    rest, then the next ladder, so that the picture is the one drawn in the mesh's order. A
    ladder's triangles never overlap, so drawing its opaque ones first changes nothing;
    across ladders it would (an outline drawn over the folded limb that should cover it).
    `area`: each triangle's in texels; a ladder whose opaque ones cover less than `min_area`
    is drawn blended, in its own order. Batches of one kind in a row are merged."""
    group = ladder_groups(quads)[layout.triangle_quad]
    cuts = np.flatnonzero(np.diff(group)) + 1
    order, batches, at = [], [], 0
    for run in np.split(np.arange(layout.n_triangles), cuts):
        kinds = opaque[run]
        if area is not None and area[run][kinds].sum() < min_area:
            kinds = np.zeros(len(run), bool)
        for flag in (True, False):
            pick = run[kinds == flag]
            if not len(pick):
                continue
            order.append(pick)
            if batches and batches[-1][0] == flag:
                batches[-1] = (flag, batches[-1][1], at + len(pick))
            else:
                batches.append((flag, at, at + len(pick)))
            at += len(pick)
    order = np.concatenate(order) if order else np.zeros(0, np.intp)
    return order, batches


def texel_areas(layout: TriangleLayout, size: tuple[int, int]) -> np.ndarray:
    """(T,) each triangle's area in the picture, in texels."""
    return 0.5 * np.abs(_cross(texel_triangles(layout, size)))


def texture_step(layout: TriangleLayout, mesh) -> np.ndarray:
    """(n, 2) for each place where output vertices coincide in a posed mesh: how far apart,
    in texture coordinates (u, v), the texture coordinates they carry are — where two quads
    meet, how far their textures step (0 where the texture is continuous). A cusp, where a
    segment's whole inner edge has shrunk to one point, is no seam and is left out."""
    xy, uv = layout.update(mesh.vertices, mesh.uv, mesh.degenerate)
    keep = np.ones(len(xy), bool)
    keep[layout.indices.reshape(-1, 3)[np.asarray(mesh.degenerate)[layout.triangle_quad]].ravel()] = False
    _, at = np.unique(np.round(xy[keep], 9), axis=0, return_inverse=True)
    at = at.ravel()
    lo = np.full((at.max() + 1, 2), np.inf)
    hi = np.full((at.max() + 1, 2), -np.inf)
    np.minimum.at(lo, at, uv[keep])
    np.maximum.at(hi, at, uv[keep])
    return hi - lo
