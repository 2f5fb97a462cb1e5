"""A take as BVH motion capture, for Blender and friends.

The hierarchy is the character's: the root part (6 channels: its position, and a rotation
that stays 0), then a JOINT a character joint, placed at its pivot in the picture's pose
(OFFSETs from the parent's pivot), with an End Site at the far end of each chain. The
character is planar: each joint turns about Z only, `CHANNELS 3 Zrotation Xrotation
Yrotation` with X and Y written as 0 (Blender's importer wants all three). BVH is y up:
picture pixels become (x − width/2, height − y) × scale, so the picture's bottom edge is
the floor and counter-clockwise on screen stays counter-clockwise (+Z toward the viewer)."""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from puppet.outputs import writing

DEFAULT_SCALE = 0.01          # BVH units per image pixel: 100 px = 1 unit
ROOT_CHANNELS = "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
JOINT_CHANNELS = "CHANNELS 3 Zrotation Xrotation Yrotation"


def _unsigned_zeros(line: str) -> str:
    """A line of %.6f numbers with each that rounds to zero written 0.000000, never
    -0.000000: its sign is a rounding's last bit (a neck straight above the waist lies a
    hair to one side of it or the other), and two exports of a take should not differ by it."""
    return line.replace("-0.000000", "0.000000")


@dataclass(frozen=True)
class Node:
    name: str
    joint: int                     # index into character.joint_names; -1 for the root
    position: tuple[float, float]  # BVH coordinates in the picture's pose
    children: tuple["Node", ...]
    end: tuple[float, float] | None = None     # End Site (BVH coordinates), leaves only


def skeleton(character, scale: float = DEFAULT_SCALE) -> Node:
    """The BVH tree of a character, from its picture pose."""
    mesh = character.pose({})
    bones, pivots = character.layout.bones(mesh), character.layout.joint_pivots(mesh)
    parts, names = character.parts, character.joint_names
    w, h = character.picture_size

    def bvh(p) -> tuple[float, float]:
        return (float(p[0] - w / 2) * scale, float(h - p[1]) * scale)

    part_of = {p.name: i for i, p in enumerate(parts) if p.kind != "rod"}
    parent = [parts[part_of[n]].joint for n in names]          # -1: hangs from the root
    has_child = {p.parent for p in parts if p.parent >= 0}

    def end_of(j: int):
        """The far end of the chain below a joint with no joint below it."""
        leaves = [i for i, p in enumerate(parts) if p.joint == j and i not in has_child]
        part = leaves[0] if leaves else part_of[names[j]]
        return bvh(bones[part][1])

    def node(j: int) -> Node:
        kids = tuple(node(k) for k in range(len(names)) if parent[k] == j)
        return Node(names[j], j, bvh(pivots[j]), kids, None if kids else end_of(j))

    root = next(i for i, p in enumerate(parts) if p.parent < 0)
    centre = bvh(bones[root].mean(axis=0))
    kids = tuple(node(k) for k in range(len(names)) if parent[k] == -1)
    return Node(parts[root].name, -1, centre, kids, None if kids else bvh(bones[root][1]))


def _hierarchy(root: Node) -> tuple[list[str], list[int]]:
    """The HIERARCHY lines and the joints in channel order (depth first, as written)."""
    lines, order = ["HIERARCHY", f"ROOT {root.name}", "{", "\tOFFSET 0.000000 0.000000 0.000000",
                    f"\t{ROOT_CHANNELS}"], []

    def write(n: Node, parent: Node, depth: int) -> None:
        tab = "\t" * depth
        dx, dy = n.position[0] - parent.position[0], n.position[1] - parent.position[1]
        lines.extend([f"{tab}JOINT {n.name}", f"{tab}{{", _unsigned_zeros(f"{tab}\tOFFSET {dx:.6f} {dy:.6f} 0.000000"),
                      f"{tab}\t{JOINT_CHANNELS}"])
        order.append(n.joint)
        children(n, depth + 1)
        lines.append(f"{tab}}}")

    def children(n: Node, depth: int) -> None:
        tab = "\t" * depth
        for k in n.children:
            write(k, n, depth)
        if n.end is not None:
            ex, ey = n.end[0] - n.position[0], n.end[1] - n.position[1]
            lines.extend([f"{tab}End Site", f"{tab}{{", _unsigned_zeros(f"{tab}\tOFFSET {ex:.6f} {ey:.6f} 0.000000"),
                          f"{tab}}}"])

    children(root, 1)
    lines.append("}")
    return lines, order


def _motion(root: Node, order: list[int], angles_deg: np.ndarray) -> list[str]:
    """The MOTION lines of these frames: the root where the picture has it, each joint's
    Z rotation (X and Y stay 0)."""
    table = np.zeros((len(angles_deg), 6 + 3 * len(order)))
    table[:, 0:2] = root.position
    if order:
        table[:, 6::3] = angles_deg[:, order]
    fmt = " ".join(["%.6f"] * table.shape[1])
    return [_unsigned_zeros(fmt % tuple(row)) for row in table.tolist()]


def _head(character, frames: int, fps: float, scale: float) -> tuple[list[str], Node, list[int]]:
    root = skeleton(character, scale)
    lines, order = _hierarchy(root)
    lines += ["MOTION", f"Frames: {frames}", f"Frame Time: {1.0 / fps:.6f}"]
    return lines, root, order


def bvh_text(character, angles_deg: np.ndarray, fps: float, scale: float = DEFAULT_SCALE) -> str:
    """The BVH file: angles_deg (frames, joints) in the character's joint order, one
    frame each 1/fps s."""
    lines, root, order = _head(character, len(angles_deg), fps, scale)
    return "\n".join(lines + _motion(root, order, angles_deg)) + "\n"


def write_bvh(character, take, fps: float, out: str | os.PathLike,
              scale: float = DEFAULT_SCALE, force: bool = False) -> int:
    """Write the take (a Take, or a takes.reader.TakeFile read as it goes) resampled
    at fps as BVH; returns the frames written. The frame count is known from the take's
    last sample before a line is read, so the motion is written as it is resampled."""
    from takes.chunks import chunks, frame_count

    frames = frame_count(take, fps)
    head, root, order = _head(character, frames, fps, scale)
    with writing(out, force) as f:
        f.write("\n".join(head) + "\n")
        for _, q in chunks(take, fps, character.joint_names):
            f.write("\n".join(_motion(root, order, q)) + "\n")
    return frames
