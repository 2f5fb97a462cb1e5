"""A character: a skeleton laid over one still image (the patent's FIG. 10), loaded from
config/characters/NAME/character.toml. The format is documented in the README.

A loaded `Character` is immutable setup data: its `layout` (rig.mesh.MeshLayout: texture
coordinates, quads, triangles, parts, draw order) is what every pose shares and the renderer
uploads once; `pose()` returns a new `Mesh` of only what changes (the vertices, the
drawings the swap sets show, which segments have cusped, the parts' frames), and
`with_tweak()` a new `Character` (the patent's elongated arms, cinched waist, enlarged
feet and detached head) whose texture coordinates are those of the picture.
"""
from __future__ import annotations

import math
import struct
import threading
from pathlib import Path
from typing import Any, Mapping, NamedTuple

import numpy as np

from rig import transforms, user_file
from rig.character_file import CharacterSpec, LimbSpec, Tweak, check_extent, parse_character
from rig.errors import CharacterError
from rig.joints import radial_params
from rig.mesh import Mesh, MeshLayout
from rig.pose_plan import PosePlan
from rig.skeleton import RADIAL, ROD, Part, Skeleton
from rig.swaps import SWAP_KIND, SwapQuads, check_swaps


class PartInfo(NamedTuple):
    name: str
    kind: str        # "rod" | "radial" | "pin"
    parent: int      # index into Character.parts, −1 for the root
    joint: int       # index into joint_names of the nearest joint above the part, −1 if none
    draw: int


Point = tuple[float, float]


def _unit(v: Point) -> Point:
    n = math.hypot(*v)
    return (v[0] / n, v[1] / n)


def _signed_angle(a: Point, b: Point) -> float:
    return math.atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1])


def _model(p: Point) -> Point:
    """Image pixels (y down) to model coordinates (y up), where angles are counter-clockwise."""
    return (float(p[0]), -float(p[1]))


class _Builder:
    """Turns a CharacterSpec and its tweaks into skeleton parts, with bind frames and angles."""

    def __init__(self, spec: CharacterSpec, tweaks: Mapping[str, Tweak]):
        self.spec, self.tweaks = spec, tweaks
        self.parts: list[dict[str, Any]] = []        # Part fields, before tweaks
        self.bind_frames: list[transforms.Frame] = []
        self.bind_angle: dict[int, float] = {}
        self.limits: dict[int, tuple[float, float]] = {}
        self.index: dict[str, int] = {}
        self.owned: dict[int, list[tuple[int, str]]] = {}   # part -> [(part, "top"|"bottom")] edges it sizes
        self.texture: list[tuple[float, float]] = []        # each part's texture offset (px)
        self.layer: list[str] = []                          # the table that gave it one: "[root]", "limb 'x'"

    def add(self, name: str, kind: str, parent: int, tw: float, bw: float, length: float,
            attach: transforms.Frame, frame: transforms.Frame, draw: int, where: str,
            texture: Point = (0.0, 0.0)) -> int:
        if name in self.index:
            raise CharacterError(f"{where}: part name {name!r} is used twice")
        self.index[name] = len(self.parts)
        self.parts.append(dict(name=name, kind=kind, parent=parent, top_width=tw, bottom_width=bw,
                               length=length, attach=attach, draw=draw))
        self.bind_frames.append(frame)
        self.texture.append(texture)
        self.layer.append(where.split(" joint ")[0])
        return len(self.parts) - 1

    def root(self) -> None:
        r = self.spec.root
        top, bottom = _model(r.top), _model(r.bottom)
        length = math.dist(top, bottom)
        if length <= 0:
            raise CharacterError(f"{r.where}: top and bottom are the same point")
        frame = transforms.axis_frame(top, _unit((top[0] - bottom[0], top[1] - bottom[1])))
        i = self.add(r.name, ROD, -1, r.width[0], r.width[1], length, frame, frame, r.draw, r.where, r.texture)
        self.owned[i] = [(i, "top_width"), (i, "bottom_width")]

    def limb(self, limb: LimbSpec) -> None:
        parent = self.index.get(limb.parent)
        if parent is None or self.parts[parent]["kind"] != ROD:
            raise CharacterError(f"{limb.where}: parent {limb.parent!r} is not a rod defined before this limb")
        nodes = [_model(j.at) for j in limb.joints] + [_model(limb.tip.at)]
        d_prev: Point = (0.0, 0.0)
        prev_rod = -1
        for k, j in enumerate(limb.joints):
            where = f"{limb.where} joint {j.name!r}"
            if nodes[k + 1] == nodes[k]:
                nxt = "the tip" if k == len(limb.joints) - 1 else f"joint {limb.joints[k + 1].name!r}"
                raise CharacterError(f"{where}: at is the same point as {nxt}")
            d_out = _unit((nodes[k + 1][0] - nodes[k][0], nodes[k + 1][1] - nodes[k][1]))
            if k == 0:
                start = _model(limb.start) if limb.start is not None else None
                d_in = _unit((nodes[0][0] - start[0], nodes[0][1] - start[1])) if start and start != nodes[0] else d_out
                top = (nodes[0][0] - d_in[0] * j.length / 2, nodes[0][1] - d_in[1] * j.length / 2)
                frame = transforms.axis_frame(top, (-d_in[0], -d_in[1]))
                attach = transforms.compose(transforms.inverse(self.bind_frames[parent]), frame)
                jparent = parent
            else:
                d_in = d_prev
                attach = transforms.translation(0.0, -self.parts[prev_rod]["length"])
                frame = transforms.compose(self.bind_frames[prev_rod], attach)
                jparent = prev_rod
            ji = self.add(j.name, j.kind, jparent, j.width[0], j.width[1], j.length, attach, frame,
                          limb.draw, where, limb.texture)
            self.bind_angle[ji] = beta = _signed_angle(d_in, d_out)
            self.limits[ji] = j.limits
            last = k == len(limb.joints) - 1
            span = math.dist(nodes[k], nodes[k + 1])
            rod_len = span - j.length / 2 - (0.0 if last else limb.joints[k + 1].length / 2)
            rod_name = limb.rods[k] if k < len(limb.rods) else f"{j.name}.rod"
            if not rod_len > 0:
                raise CharacterError(f"{where}: no room for rod {rod_name!r} after it "
                                     f"(the next point is {span:g} px away; the joints need more)")
            bw = limb.tip.width if last else limb.joints[k + 1].width[0]
            ri = self.add(rod_name, ROD, ji, j.width[1], bw, rod_len, transforms.IDENTITY,
                          transforms.compose(frame, transforms.joint_end(j.length, beta)), limb.draw, where,
                          limb.texture)
            self.owned[ji] = [(ji, "top_width"), (ji, "bottom_width"), (ri, "top_width")]
            if prev_rod >= 0:
                self.owned[ji].append((prev_rod, "bottom_width"))
            if last:
                self.owned[ri] = [(ri, "bottom_width")]
            d_prev, prev_rod = d_out, ri

    def build(self) -> list[Part]:
        self.root()
        for limb in self.spec.limbs:
            self.limb(limb)
        return self.apply_tweaks()

    def apply_tweaks(self) -> list[Part]:
        fields = [dict(p) for p in self.parts]
        for name, tw in self.tweaks.items():
            i = self.index.get(name)
            if i is None:
                raise CharacterError(f"tweak {name!r}: no such part")
            fields[i]["length"] = self.parts[i]["length"] * tw.length
            if tw.width != 1.0:
                if i not in self.owned:
                    raise CharacterError(f"tweak {name!r}: width: this rod takes both its widths from "
                                         "its joints; tweak the joints instead")
                for pi, key in self.owned[i]:
                    fields[pi][key] = self.parts[pi][key] * tw.width
        parts = []
        for i, f in enumerate(fields):
            f["attach"] = self._scaled_attach(i, fields)
            got = self.tweaks.get(f["name"])
            if got and got.offset != (0.0, 0.0):
                tw = got
                c, s = self.bind_frames[i][:2]
                dx, dy = tw.offset[0], -tw.offset[1]
                f["offset"] = (c * dx + s * dy, -s * dx + c * dy)
            parts.append(Part(**f))
        return parts

    def _scaled_attach(self, i: int, fields: list[dict[str, Any]]) -> transforms.Frame:
        """A child hangs at the same place relative to its parent's size."""
        attach: transforms.Frame = fields[i]["attach"]
        parent: int = fields[i]["parent"]
        if parent < 0 or self.parts[parent]["kind"] != ROD:
            return attach
        p0, p1 = self.parts[parent], fields[parent]
        lk = float(p1["length"] / p0["length"])
        wk = float((p1["top_width"] + p1["bottom_width"]) / (p0["top_width"] + p0["bottom_width"]))
        c, s, x, y = attach
        return (c, s, x * wk, y * lk)


MAX_PICTURE_SIDE = 16384              # px: the largest texture SDL's renderers take
MAX_PICTURE_PIXELS = 64 * 1024 * 1024    # 256 MiB of RGBA once decoded


def _png_size(path: Path) -> tuple[int, int]:
    """The picture's size from its PNG header: its first 24 bytes, not the whole file (the
    renderer decodes the picture later, and a picture may be hundreds of MB)."""
    head = user_file.read_head(path, 24, "picture", CharacterError, user_file.PICTURE_LIMIT)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise CharacterError(f"{path}: not a PNG image")
    w, h = struct.unpack(">II", head[16:24])
    if not (0 < w <= MAX_PICTURE_SIDE and 0 < h <= MAX_PICTURE_SIDE) or w * h > MAX_PICTURE_PIXELS:
        raise CharacterError(f"{path}: a picture of {w}x{h} pixels: it must be 1 to "
                             f"{MAX_PICTURE_SIDE} a side and at most {MAX_PICTURE_PIXELS // 2**20} "
                             f"megapixels")
    return w, h


class Character:
    def __init__(self, spec: CharacterSpec, image_size: tuple[int, int],
                 tweaks: Mapping[str, Tweak] | None = None, _uv: np.ndarray | None = None):
        self.spec = spec
        self.name = spec.name
        self.image_path = spec.image
        self.image_size: tuple[int, int] = (int(image_size[0]), int(image_size[1]))
        self.tweaks = dict(spec.tweaks if tweaks is None else tweaks)
        # the area of the image the coordinates and the rest pose are in: all of it, unless the
        # image also holds layers (parts' own texels, see _texture_coords) beside the picture
        picture = spec.picture or image_size
        self.picture_size: tuple[int, int] = (int(picture[0]), int(picture[1]))
        b = _Builder(spec, self.tweaks)
        try:
            self.skeleton = Skeleton(b.build(), spec.segments)
        except ValueError as exc:   # CharacterError included: name the file once
            raise CharacterError(f"{spec.source}: {exc}") from None
        sk = self.skeleton
        self.joint_names = tuple(sk.parts[i].name for i in sk.joints)
        self._joint_index = {n: k for k, n in enumerate(self.joint_names)}
        self._bind = np.array([b.bind_angle[i] for i in sk.joints])
        lim = np.array([b.limits[i] for i in sk.joints]).reshape(-1, 2)
        self.limits = {n: (float(lo), float(hi)) for n, (lo, hi) in zip(self.joint_names, lim)}
        self._lo, self._hi = lim[:, 0].copy(), lim[:, 1].copy()
        self._half_turn = np.full(len(self._bind), math.pi)
        self._less_half_turn = -self._half_turn
        self._past_half_turn = bool(np.any(self._bind + self._lo < -math.pi)
                                    or np.any(self._bind + self._hi > math.pi))
        self.parts = self._part_infos()
        if _uv is None:
            _uv = self._texture_coords(b)
        self.uv = _uv
        self._setup_swaps(spec)
        self._radius = np.array([float(radial_params(p.top_width, p.bottom_width, p.length)["inner_radius"])
                                 if p.kind == RADIAL else 0.0 for p in (sk.parts[i] for i in sk.joints)])
        self._joints = np.array(sk.joints, dtype=np.intp)
        corners = self.swaps.local.reshape(-1, 2)
        self._plan_of = (sk, corners[:, 0] + 1j * corners[:, 1], np.repeat(self.swaps.part, 4),
                         np.insert(sk._quad_half, self._swap_at, -1))
        # a plan works in scratch arrays of its own, so each thread that poses the character
        # has its own plan: a script exporting while a window shows the character gets its
        # poses right in both, and the live loop pays an attribute's look-up, not a lock
        self._plans = threading.local()
        self._plans.plan = PosePlan(*self._plan_of)
        self._n_parts = len(sk.parts)
        self.layout = MeshLayout(self.uv, self._quads, self._triangles, self._quad_part, self._quad_kind,
                                 self._radius, sk.lengths, self._joints)

    def _texture_coords(self, b: _Builder) -> np.ndarray:
        """(V, 2) uv's: each vertex's place in the untweaked rest pose, moved by its part's
        texture offset (a layer: a limb cut out of the picture and drawn beside it, so that
        moving it never shows what it covered), over the image's size."""
        untweaked = self if not self.tweaks else Character(self.spec, self.image_size, {})
        verts, _, _ = untweaked.skeleton.place(untweaked._bind)
        verts = verts * (1.0, -1.0)
        offsets = np.array(b.texture, dtype=float).reshape(-1, 2)
        if offsets.any():
            sk = self.skeleton
            vertex_part = np.zeros(len(verts), dtype=np.intp)
            vertex_part[np.asarray(sk.quads)] = np.asarray(sk.quad_part)[:, None]
            verts = verts + offsets[vertex_part]
            self._check_layers(verts, vertex_part, offsets, b.layer)
        uv: np.ndarray = verts / np.array(self.image_size, dtype=float)
        uv.setflags(write=False)
        return uv

    def _check_layers(self, texels: np.ndarray, vertex_part: np.ndarray, offsets: np.ndarray,
                      layer: list[str]) -> None:
        """A part moved to a layer must find all its texels in the image (the renderer would
        stretch the image's edge over what lies past it)."""
        w, h = self.image_size
        off = (texels < -0.5) | (texels > (w + 0.5, h + 0.5))
        bad = [p for p in np.unique(vertex_part[off.any(axis=1)]).tolist() if offsets[p].any()]
        if bad:
            dx, dy = offsets[bad[0]]
            raise CharacterError(f"{self.spec.source}: {layer[bad[0]]} texture: [{dx:g}, {dy:g}] puts "
                                 f"the texels of part {self.skeleton.parts[bad[0]].name!r} outside the "
                                 f"{w}x{h} image")

    def _setup_swaps(self, spec: CharacterSpec) -> None:
        """The swap sets' quads, each drawn right after its part's own quads."""
        sk = self.skeleton
        names = {p.name: i for i, p in enumerate(sk.parts)}
        check_swaps(spec.swaps, names, self.image_size, spec.source)
        untweaked = self if not self.tweaks else Character(spec, self.image_size, {})
        _, bind_fr, _ = untweaked.skeleton.place(untweaked._bind)
        self.swaps = SwapQuads(spec.swaps, names, bind_fr, self.uv, len(self.uv), self.image_size)
        n = len(spec.swaps)
        qp = np.asarray(sk.quad_part)
        self._swap_at = np.array([np.flatnonzero(qp == p).max() + 1 for p in self.swaps.part], np.intp)
        quads = (self.swaps.first_vertex + np.arange(4 * n, dtype=np.int32)).reshape(-1, 4)
        tris = np.stack((quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]), axis=1)
        self._quads = np.insert(sk.quads, self._swap_at, quads, axis=0)
        self._triangles = np.insert(sk.triangles.reshape(-1, 2, 3), self._swap_at, tris, axis=0).reshape(-1, 3)
        self._quad_part = np.insert(sk.quad_part, self._swap_at, self.swaps.part)
        self._quad_kind = np.insert(sk.quad_kind, self._swap_at, SWAP_KIND)

    @classmethod
    def load(cls, path: str | Path) -> "Character":
        path = Path(path)
        spec = parse_character(user_file.read_toml(path, "character", CharacterError), path)
        if not spec.image.exists():      # a folder or a pipe: _png_size says which
            raise CharacterError(f"{path}: image: no such file {spec.image}")
        size = _png_size(spec.image)
        check_extent(spec, size)
        character = cls(spec, size)
        character._check_drawable()
        return character

    def _check_drawable(self) -> None:
        """The mesh in the picture's pose is finite and near the picture: what the renderer
        can draw (check_extent bounds the file's numbers; this, what they build)."""
        verts = self.pose().vertices
        side = max(self.image_size)
        if not np.isfinite(verts).all() or np.abs(verts).max(initial=0.0) > 8 * side:
            raise CharacterError(f"{self.spec.source}: the skeleton it describes does not fit "
                                 f"the {self.image_size[0]}x{self.image_size[1]} picture")

    def _part_infos(self) -> tuple[PartInfo, ...]:
        sk = self.skeleton
        jpos = {j: k for k, j in enumerate(sk.joints)}
        infos = []
        for i, p in enumerate(sk.parts):
            up = p.parent
            while up >= 0 and not sk.parts[up].is_joint:
                up = sk.parts[up].parent
            infos.append(PartInfo(p.name, p.kind, p.parent, jpos.get(up, -1), p.draw))
        return tuple(infos)

    def with_tweak(self, part: str, length: float | None = None, width: float | None = None,
                   offset: tuple[float, float] | None = None) -> "Character":
        """A new character with `part` resized or detached (scales relative to the picture)."""
        old = self.tweaks.get(part, Tweak())
        new = Tweak(old.length if length is None else float(length),
                    old.width if width is None else float(width),
                    old.offset if offset is None else (float(offset[0]), float(offset[1])))
        tweaks = dict(self.tweaks)
        tweaks[part] = new
        return Character(self.spec, self.image_size, tweaks, _uv=self.uv)

    def angle_array(self, angles: Mapping[str, float]) -> np.ndarray:
        """Pose angles by joint name in joint order, limits applied; unknown names are ignored."""
        theta = np.zeros(len(self.joint_names))
        index = self._joint_index
        for name, value in angles.items():
            k = index.get(name)
            if k is not None:
                theta[k] = value
        np.maximum(theta, self._lo, out=theta)          # np.clip, at a third of its cost
        np.minimum(theta, self._hi, out=theta)
        return theta

    def pose(self, angles: np.ndarray | Mapping[str, float] | None = None,
             swaps: Mapping[str, str | int] | None = None) -> Mesh:
        """The mesh in a pose — what changes from pose to pose; the rest is `layout`:
        `angles` in radians, an array in joint_names order (what the live loop hands on from
        its drive, rig.joint_map) or by joint name (unknown names are ignored; joints not
        named are at rest); `swaps` chooses each swap set's drawing by name or index (sets
        not named show their default)."""
        if isinstance(angles, np.ndarray):
            theta = np.maximum(angles, self._lo)
            np.minimum(theta, self._hi, out=theta)
        else:
            theta = self.angle_array(angles or {})
        geo = np.add(self._bind, theta)
        if self._past_half_turn:               # a geometric angle is at most half a turn
            np.maximum(geo, self._less_half_turn, out=geo)
            np.minimum(geo, self._half_turn, out=geo)
        try:
            plan: PosePlan = self._plans.plan      # this thread's
        except AttributeError:                     # a thread's first pose
            plan = self._plans.plan = PosePlan(*self._plan_of)
        verts, world, degenerate = plan.place(geo)
        uv = self.uv if not self.swaps.swaps else self.swaps.uv_for(self.swaps.choice(swaps))
        return Mesh(verts, uv, degenerate, theta, world[:, : self._n_parts])
