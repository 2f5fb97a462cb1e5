"""Layers from one picture: each limb cut out into a texture region of its own, and what the
limbs hid on the body filled in, so a moved arm shows the chest behind it rather than a
painted copy of the arm, and carries none of the chest with it.

The saved image (NAME_layers.png) is the picture with every limb taken out of it and the
body filled in where a limb drawn over it covered it, and beside it, to the right, each limb
alone on a transparent ground, at the rows it has in the picture. Each limb's `texture`
offset in character.toml says where its region is; the rest pose draws the picture again
(every pixel comes from the part that owns it), and `picture` gives the picture's size within
the image.

Which part owns a pixel: of the parts whose rest mesh covers it, the one it is nearest to,
measured along the part's bone in its half-widths (a narrow arm over a broad chest does not
take the chest's pixels next to it). The body (the root and the limbs other limbs hang from,
the spine) stays at the picture's place. Where a limb drawn over a body part owned a pixel,
the body part gets a fill there if the pixel lies inside the body part's own outline (its
convex hull) or in the chin zone above the neck's pivot a turning head opens; elsewhere it is
left transparent (an arm at the side does not make the chest fatter when it moves away).
The fill is the nearest body pixel's colour, smoothed by diffusion (scipy), with the body's
few pixels along the limb's edge not taken as sources (they are mostly the limb's outline)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

from rig.character import MAX_PICTURE_PIXELS, MAX_PICTURE_SIDE

GUTTER = 3              # px of transparent space around each limb's region
BLEED = 2               # px of the picture kept beyond each layer's own pixels
RING = 2                # px of the body next to a fill not used as its source
SMOOTH_ROUNDS = 12      # diffusion rounds over the fill (5x5 box each)


@dataclass
class Layers:
    rgba: np.ndarray                                # (H', W', 4) the image to save
    offsets: dict[str, tuple[int, int]]             # limb name -> its texture offset (px)
    picture: tuple[int, int]                        # the picture's size at the image's top-left
    filled: np.ndarray                              # (H, W) bool: the body's filled-in pixels
    owner: np.ndarray                               # (H, W) int: the part owning each pixel, -1 none
    group: list[str]                                # each part's layer: "" the body, else a limb name
    regions: dict[str, tuple[int, int, int, int]]  # limb name -> x0, y0, x1, y1 of its region


def part_masks(layout, mesh, size) -> list[np.ndarray]:
    """(H, W) bool for each part: the pixels under its quads in `mesh` (a pose of the
    character whose MeshLayout `layout` is)."""
    from PIL import Image, ImageDraw

    tris = np.asarray(mesh.vertices)[np.asarray(layout.triangles)]
    tri_part = np.repeat(np.asarray(layout.quad_part), 2)
    out = []
    for p in range(len(layout.lengths)):
        im = Image.new("L", tuple(size), 0)
        draw = ImageDraw.Draw(im)
        for tri in tris[tri_part == p]:
            draw.polygon([tuple(v) for v in tri], fill=255)
        out.append(np.asarray(im) >= 128)
    return out


def groups(character) -> list[str]:
    """Each part's layer: "" for the body (the root, and the limbs another limb hangs from),
    else its limb's name."""
    spec = character.spec
    names = {p.name: i for i, p in enumerate(character.parts)}
    group, k = [""], 1
    hosts = {lb.parent for lb in spec.limbs}
    for limb in spec.limbs:
        n = 2 * len(limb.joints)
        own = [character.parts[i].name for i in range(k, k + n)]
        trunk = any(name in hosts for name in own)
        group += ["" if trunk else limb.name] * n
        k += n
    assert k == len(names)
    return group


def owners(character, masks, alpha, group, above) -> np.ndarray:
    """(H, W) int: the part owning each of the figure's pixels (-1: background or no mesh)."""
    bones = character.layout.bones(character.pose())
    sk = character.skeleton.parts
    figure = alpha > 0
    body = [g == "" for g in group]
    head_there = np.zeros(alpha.shape, bool)
    for m, b in zip(masks, body):
        if not b:
            head_there |= m
    head_there &= above
    best_d = np.full(alpha.shape, np.inf, np.float32)
    owner = np.full(alpha.shape, -1, np.intp)
    top_draw = np.full(alpha.shape, -np.inf)
    top = np.full(alpha.shape, -1, np.intp)
    for i, (m, part) in enumerate(zip(masks, sk)):
        # the chest reaches on under the chin only to show through a turning head's wedge
        # (propose.chest_under_chin): what lies there is the head's wherever the head covers it
        sel = m & figure & ~head_there if body[i] else m & figure
        ys, xs = np.nonzero(sel)
        if not len(ys):
            continue
        a, d = bones[i, 0], bones[i, 1] - bones[i, 0]
        px, py = xs + 0.5 - a[0], ys + 0.5 - a[1]
        t = np.clip((px * d[0] + py * d[1]) / max(float(d @ d), 1e-9), 0, 1)
        dist = np.hypot(px - t * d[0], py - t * d[1]) / (max(part.top_width, part.bottom_width) / 2)
        nearer = dist < best_d[ys, xs]
        best_d[ys[nearer], xs[nearer]] = dist[nearer]
        owner[ys[nearer], xs[nearer]] = i
        if body[i]:
            higher = part.draw > top_draw[ys, xs]
            top_draw[ys[higher], xs[higher]] = part.draw
            top[ys[higher], xs[higher]] = i
    # a body part drawn over a limb keeps what it covers, as the pelvis over the thighs'
    # tops: the limb turns under it (only limbs drawn over the body give the body a fill)
    draw = np.array([q.draw for q in sk] + [np.inf], float)
    limb = np.array([not b for b in body] + [False])
    takes = (top >= 0) & limb[owner] & (top_draw > draw[owner])
    owner[takes] = top[takes]
    return owner


def chin_zone(character, size, group=None) -> tuple[np.ndarray, np.ndarray]:
    """(H, W) bool twice: above the neck, and the chin's gap. For each pin joint at the head
    of a limb hung from the body: what lies above its pivot line (the head's wherever the head
    covers it), and within that the two sectors beside the pivot where a turning head opens a
    gap, as wide as the joint there and as steep as its limits let the head turn."""
    mesh, layout = character.pose(), character.layout
    bones, pivots = layout.bones(mesh), layout.joint_pivots(mesh)
    w, h = size
    group = groups(character) if group is None else group
    zone, above = np.zeros((h, w), bool), np.zeros((h, w), bool)
    sk = character.skeleton
    for k, j in enumerate(sk.joints):
        part = sk.parts[j]
        if part.kind != "pin" or part.parent < 0 or group[part.parent] != "" or group[j] == "":
            continue
        (x0, y0), (x1, y1) = bones[j]
        cx, cy = pivots[k]
        n = np.hypot(x1 - x0, y1 - y0) or 1.0
        ux, uy = (x1 - x0) / n, (y1 - y0) / n                 # toward the child
        r = (part.top_width + part.bottom_width) / 4 + 1      # half its width at the pivot
        lo, hi = character.limits[character.joint_names[k]]
        turn = min(max(abs(lo), abs(hi)), np.pi / 2)
        box = (slice(int(np.clip(cy - 3 * r, 0, h)), int(np.clip(cy + 3 * r + 1, 0, h))),
               slice(int(np.clip(cx - 3 * r, 0, w)), int(np.clip(cx + 3 * r + 1, 0, w))))
        yy, xx = np.mgrid[box] + 0.5
        up = (xx - cx) * ux + (yy - cy) * uy                    # above the pivot line
        side = np.abs((xx - cx) * uy - (yy - cy) * ux)          # along it
        zone[box] |= (np.hypot(up, side) <= r) & (up >= 0) & (up <= side * np.tan(turn) + 1)
        above[box] |= (up >= 0) & (np.hypot(up, side) <= 3 * r)
    return above, zone


def fill(rgb: np.ndarray, known: np.ndarray, hole: np.ndarray) -> np.ndarray:
    """`rgb` with `hole` painted from the `known` pixels around it: the nearest one's colour,
    then diffused over the hole (a 5x5 box average of known and filled pixels, rounds).
    Worked in the hole's box, with room around it for the nearest known pixels."""
    out = rgb.copy()
    ys, xs = np.nonzero(hole)
    if not len(ys):
        return out
    m = 24
    box = (slice(max(ys.min() - m, 0), ys.max() + m + 1), slice(max(xs.min() - m, 0), xs.max() + m + 1))
    out[box] = _fill(rgb[box], known[box], hole[box])
    return out


def _fill(rgb: np.ndarray, known: np.ndarray, hole: np.ndarray) -> np.ndarray:
    src = known & ~ndimage.binary_dilation(hole, iterations=RING)
    if not src.any():
        src = known
    if not src.any() or not hole.any():
        return rgb.copy()
    _, (iy, ix) = ndimage.distance_transform_edt(~src, return_indices=True)
    out = rgb.astype(np.float32)
    out[hole] = out[iy[hole], ix[hole]]
    both = (src | hole).astype(np.float32)
    weight = ndimage.uniform_filter(both, 5)
    for _ in range(SMOOTH_ROUNDS):
        avg = np.stack([ndimage.uniform_filter(out[..., c] * both, 5) for c in range(3)], -1)
        out[hole] = (avg[hole] / np.maximum(weight[hole], 1e-9)[:, None])
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def _bleed(own: np.ndarray, rgba: np.ndarray) -> np.ndarray:
    """`own` and the figure's opaque pixels within BLEED px of it: SDL's software renderer
    samples a texel or so beside a triangle's exact footprint, and at rest the pixel beside a
    layer's edge must be the picture's, not a transparent crack. (Not the soft edge: drawn by
    two layers, a half-transparent pixel would show twice as dark.)"""
    return own | (ndimage.binary_dilation(own, iterations=BLEED) & (rgba[..., 3] == 255))


def _crop(img: np.ndarray, x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
    """img[y0:y1, x0:x1], zeros where that reaches past its edges."""
    h, w = img.shape[:2]
    out = np.zeros((y1 - y0, x1 - x0) + img.shape[2:], img.dtype)
    sy, sx = slice(max(y0, 0), min(y1, h)), slice(max(x0, 0), min(x1, w))
    if sy.start < sy.stop and sx.start < sx.stop:
        out[sy.start - y0:sy.stop - y0, sx.start - x0:sx.stop - x0] = img[sy, sx]
    return out


def build(fig, rgba: np.ndarray) -> Layers:
    """The layered image and each limb's texture offset for `fig` over the picture `rgba`."""
    h, w = rgba.shape[:2]
    character = fig.character(Path("."), (w, h))
    mesh = character.pose()
    masks = part_masks(character.layout, mesh, (w, h))
    group = groups(character)
    above, zone = chin_zone(character, (w, h), group)
    owner = owners(character, masks, rgba[..., 3], group, above)
    base, hole = _body(character, masks, owner, group, zone, rgba, _swap_drawings(fig, (w, h)))
    regions, offsets, boxes, x = [], {}, {}, w + GUTTER
    for limb in fig.limbs:
        sel = [i for i, g in enumerate(group) if g == limb.name]
        quads = np.asarray(character.layout.quads)[np.isin(np.asarray(character.layout.quad_part), sel)]
        if not len(quads):
            continue
        v = np.asarray(mesh.vertices)[quads.reshape(-1)]          # the whole rest mesh, even
        x0, y0 = (int(c) - GUTTER for c in np.floor(v.min(0)))     # past the picture's edge
        x1, y1 = (int(c) + GUTTER for c in np.ceil(v.max(0)))
        pixels = _crop(rgba, x0, y0, x1, y1)
        own = _bleed(_crop(np.isin(owner, sel), x0, y0, x1, y1), pixels)
        ay = max(y0, 0)
        regions.append((x, ay, np.where(own[..., None], pixels, 0).astype(np.uint8)))
        offsets[limb.name] = (x - x0, ay - y0)
        boxes[limb.name] = (x, ay, x + (x1 - x0), ay + (y1 - y0))
        x += (x1 - x0) + GUTTER
    height = max([h] + [b[3] for b in boxes.values()])
    if max(x, height) > MAX_PICTURE_SIDE or x * height > MAX_PICTURE_PIXELS:
        # too large to hold its limbs beside it: one flat picture, as before layers
        return Layers(rgba.copy(), {}, (w, h), np.zeros((h, w), bool), owner, group, {})
    atlas = np.zeros((height, x, 4), np.uint8)
    atlas[:h, :w] = base
    for ax, ay, region in regions:
        atlas[ay:ay + region.shape[0], ax:ax + region.shape[1]] = region
    return Layers(atlas, offsets, (w, h), hole, owner, group, boxes)


def _swap_drawings(fig, size) -> np.ndarray:
    """(H, W) bool: where the swap sets' drawings are, in place and in their corners (their
    quads take their texels from the picture's area, whichever part they are on)."""
    w, h = size
    keep = np.zeros((h, w), bool)
    for t in fig.extra.get("swap", []) if isinstance(fig.extra.get("swap"), list) else []:
        try:
            x, y, sw, sh = (float(v) for v in t["at"])
            corners = [(x, y)] + [tuple(float(v) for v in xy) for xy in t.get("shapes", {}).values()]
        except (KeyError, TypeError, ValueError):
            continue
        for cx, cy in corners:
            keep[max(int(cy), 0):max(int(np.ceil(cy + sh)) + 1, 0),
                 max(int(cx), 0):max(int(np.ceil(cx + sw)) + 1, 0)] = True
    return keep


def _body(character, masks, owner, group, zone, rgba, keep) -> tuple[np.ndarray, np.ndarray]:
    """The body's layer (the picture's size): its own pixels, the pixels no part holds (a
    swap set's drawings in a corner) and those under `keep` as they are, and painted in where
    a limb drawn over a body part hid it, inside the part's outline or the chin's gap; and
    where it was painted in."""
    from skimage.morphology import convex_hull_image

    h, w = rgba.shape[:2]
    parts = character.skeleton.parts
    gof = np.array(group + [""], object)[owner]              # owner -1 -> the body
    body_own = ((gof == "") & (rgba[..., 3] > 0)) | keep
    draw = np.array([p.draw for p in parts] + [-(10 ** 9)])[owner]
    hole = np.zeros((h, w), bool)
    for i, p in enumerate(parts):
        mine = owner == i
        if group[i] != "" or not mine.any():
            continue
        inside = convex_hull_image(mine) | zone
        hole |= masks[i] & (owner >= 0) & (gof != "") & (draw > p.draw) & inside
    # not under a limb's soft edge: at rest it must blend over what the picture had there
    hole &= ~keep & (rgba[..., 3] == 255)
    base = np.zeros_like(rgba)
    shown = _bleed(body_own, rgba) & ~hole
    base[..., :3] = fill(rgba[..., :3], body_own & (rgba[..., 3] >= 128), hole)
    base[..., 3] = np.where(shown, rgba[..., 3], np.where(hole, 255, 0))
    base[~(shown | hole)] = 0
    return base, hole
