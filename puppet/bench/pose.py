"""Character.pose for the default character, every joint moving, and for big characters:
the cost of a pose against the number of joints (docs/architecture.md §6: ≤ 50 µs fixed + 1.5 µs a
joint), measured on made-up characters of 1, 50, 100 and 200 radial joints over the kid's
picture (many_joints): the fixed cost is the 1-joint character's pose, the cost a joint
the slope from it to the 200-joint one."""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from puppet.bench import Row
from puppet.bench.stats import times_ms
from rig.character import Character
from rig.character_file import parse_character

FIXED_US, PER_JOINT_US = 50.0, 1.5
SIZES = (1, 50, 100, 200)     # joints of the made-up characters


def target_ms(joints: int) -> float:
    return (FIXED_US + PER_JOINT_US * joints) / 1000.0


def many_joints(picture: Path, joints: int = 200, per_limb: int = 10) -> Character:
    """joints // per_limb tentacles of per_limb radial joints each, round a body in the
    middle of `picture` (a character file's PNG, 640×720 like the kid's): a big character
    whose every joint bends, for measuring only."""
    per_limb = min(per_limb, joints)
    limbs, (cx, cy, body) = joints // per_limb, (320.0, 360.0, 60.0)
    data = {"name": f"{joints} joints", "image": picture.name, "segments": 8,
            "root": {"name": "body", "top": [cx, cy - body], "bottom": [cx, cy + body], "width": 2 * body},
            "limb": []}
    for k in range(limbs):
        dx, dy = math.cos(2 * math.pi * k / limbs), math.sin(2 * math.pi * k / limbs)
        at = lambda d: [cx + dx * (0.8 * body + d), cy + dy * (0.8 * body + d)]   # noqa: E731
        data["limb"].append({
            "name": f"tentacle{k}", "parent": "body", "start": [cx, cy],
            "joints": [{"name": f"t{k}j{j}", "at": at(26.0 * (j + 0.5)), "kind": "radial", "length": 10,
                        "width": 18 - j * 8 / per_limb} for j in range(per_limb)],
            "tip": {"at": at(26.0 * (per_limb + 0.3)), "width": 6}})
    spec = parse_character(data, picture.parent / "many-joints.toml")
    return Character(spec, (640, 720))


def random_poses(ch: Character, n: int = 64) -> list[np.ndarray]:
    """Angles in joint order, as the live loop hands them on from its drive (rig.joint_map)."""
    rng = np.random.default_rng(1)
    return [rng.uniform(-1.2, 1.2, len(ch.joint_names)) for _ in range(n)]


def pose_times(ch: Character, frames: int = 3000, warm: int = 200) -> list[float]:
    poses = random_poses(ch)
    for k in range(warm):                     # warm caches before timing
        ch.pose(poses[k % 64])
    out = []
    for k in range(frames):
        t0 = time.perf_counter()
        ch.pose(poses[k % 64])
        out.append(time.perf_counter() - t0)
    return out


def measure(ch: Character, frames: int = 3000, picture: Path | None = None) -> list[Row]:
    med, p95 = times_ms(pose_times(ch, frames))
    joints = len(ch.joint_names)
    rows = [Row("Character.pose", med, p95, "ms", target_ms(joints),
                note=f"{ch.name}: {joints} joints, {ch.skeleton.segments} segments a half, "
                     f"{len(ch.skeleton.quads)} quads, random poses; target 50 µs + 1.5 µs a joint")]
    if picture is None:
        return rows
    # the sizes interleaved batch by batch, so the machine's ups and downs fall on all alike
    big = {n: many_joints(picture, n) for n in SIZES}
    times: dict[int, list[float]] = {n: [] for n in SIZES}
    for k in range(5 if frames >= 1000 else 2):
        for n in SIZES:
            times[n] += pose_times(big[n], max(frames // 10, 60), warm=50 if k == 0 else 5)
    medians = {n: times_ms(times[n]) for n in SIZES}
    med, p95 = medians[SIZES[-1]]
    rows.append(Row(f"Character.pose, {SIZES[-1]} joints", med, p95, "ms", target_ms(SIZES[-1]),
                    note=f"{len(big[SIZES[-1]].skeleton.quads)} quads: tentacles of 10 radial joints "
                         "over the kid's picture, random poses"))
    one, one95 = medians[SIZES[0]]
    span = SIZES[-1] - SIZES[0]
    # frame k of the biggest against frame k of the smallest, timed in the same batch: a
    # difference of the two p95s was one machine hiccup in the smallest's short tail away
    # from nothing or less than nothing on a loaded machine
    extra = np.subtract(times[SIZES[-1]], times[SIZES[0]]) / span
    per_joint, per_joint95 = times_ms(extra)
    rows.append(Row("pose cost a joint", per_joint * 1e3, per_joint95 * 1e3, "µs",
                    PER_JOINT_US, note=f"from {SIZES[0]} to {SIZES[-1]} joints, frame by frame; medians at "
                                       f"{', '.join(f'{n}: {medians[n][0]:.3f}' for n in SIZES)} ms"))
    rows.append(Row("pose fixed cost", one * 1e3, one95 * 1e3, "µs", FIXED_US,
                    note=f"the pose of a {SIZES[0]}-joint character"))
    return rows
