"""`--vmc-out HOST:PORT` (default port 39539): the pose as the VMC protocol (Virtual Motion
Capture, what VSeeFace, VNyan and Warudo receive), so a 3D avatar follows the armature.

The standard skeleton's joints (the kid's names, what `puppet fit` lays) drive Unity humanoid
bones — each bone's rotation is its joint's angle:

    waist -> Spine        neck -> Neck
    shoulder_r/l -> RightUpperArm/LeftUpperArm    hip_r/l -> RightUpperLeg/LeftUpperLeg
    elbow_r/l    -> RightLowerArm/LeftLowerArm    knee_r/l -> RightLowerLeg/LeftLowerLeg
    wrist_r/l    -> RightHand/LeftHand            ankle_r/l -> RightFoot/LeftFoot

Hips, Chest and Head (no joint of their own) and the bones of joints a character lacks are
sent unrotated. The character's picture is the avatar seen from the front (its right hand on
the viewer's left, as in the picture). Unity is left-handed, y up, z forward (the avatar
faces +z): a rotation in the picture plane is a rotation about z. A puppet angle θ > 0 turns
a part counter-clockwise as one looks at the picture; seen from the front, Unity's +z
rotation is clockwise, so the bone gets −θ about z: the quaternion (x, y, z, w) =
(0, 0, −sin θ/2, cos θ/2). shoulder_l > 0 raises the avatar's left arm; shoulder_r > 0 lowers
its right arm.

The avatar's rest is the T-pose (arms out level, legs and spine straight); the picture's pose
rarely is (the kid's arms hang a little, its legs stand apart; another character may be
drawn arms down). So each bone also gets its rest offset: how far the picture's part, at
rest, is turned from the T-pose's, less what its parent bone already turned — and the avatar
stands in the picture's pose when the puppet is at rest, and in the puppet's pose always.
(Not for the feet and hands' lengthwise roll out of the plane: a Unity foot points forward,
out of the picture, so the foot takes its joint's angle alone.)

Each sample is one bundle: /VMC/Ext/OK 1, /VMC/Ext/T <s>, /VMC/Ext/Root/Pos "root" at the
origin unrotated, and /VMC/Ext/Bone/Pos <bone> px py pz qx qy qz qw for every bone above.
Bone positions are sent as 0: puppet knows the picture, not the avatar's proportions, and
receivers take bone rotations (positions only of the root)."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from puppet.osc import VMC_PORT as DEFAULT_PORT  # noqa: F401  (the port --vmc-out defaults to)
from puppet.osc.bundle import BundleTemplate

JOINT_BONES = {
    "waist": "Spine", "neck": "Neck",
    "shoulder_r": "RightUpperArm", "elbow_r": "RightLowerArm", "wrist_r": "RightHand",
    "shoulder_l": "LeftUpperArm", "elbow_l": "LeftLowerArm", "wrist_l": "LeftHand",
    "hip_r": "RightUpperLeg", "knee_r": "RightLowerLeg", "ankle_r": "RightFoot",
    "hip_l": "LeftUpperLeg", "knee_l": "LeftLowerLeg", "ankle_l": "LeftFoot",
}
BONES = ("Hips", "Spine", "Chest", "Neck", "Head",
         "LeftUpperArm", "LeftLowerArm", "LeftHand", "RightUpperArm", "RightLowerArm", "RightHand",
         "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "RightUpperLeg", "RightLowerLeg", "RightFoot")
POSE_FLOATS = 7              # px py pz qx qy qz qw

# The Unity humanoid tree (the bones sent), and each bone's direction in the T-pose as the
# picture shows it: angle in the picture plane, counter-clockwise from the picture's +x
# (the avatar's left). None: the bone points out of the picture (the feet).
PARENT = {"Spine": "Hips", "Chest": "Spine", "Neck": "Chest", "Head": "Neck",
          "LeftUpperArm": "Chest", "LeftLowerArm": "LeftUpperArm", "LeftHand": "LeftLowerArm",
          "RightUpperArm": "Chest", "RightLowerArm": "RightUpperArm", "RightHand": "RightLowerArm",
          "LeftUpperLeg": "Hips", "LeftLowerLeg": "LeftUpperLeg", "LeftFoot": "LeftLowerLeg",
          "RightUpperLeg": "Hips", "RightLowerLeg": "RightUpperLeg", "RightFoot": "RightLowerLeg"}
UP, LEFT, RIGHT, DOWN = np.pi / 2, 0.0, np.pi, -np.pi / 2
T_POSE = {"Spine": UP, "Neck": UP, "LeftUpperArm": LEFT, "LeftLowerArm": LEFT, "LeftHand": LEFT,
          "RightUpperArm": RIGHT, "RightLowerArm": RIGHT, "RightHand": RIGHT,
          "LeftUpperLeg": DOWN, "LeftLowerLeg": DOWN, "RightUpperLeg": DOWN, "RightLowerLeg": DOWN}


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def moved_parts(character) -> list[int | None]:
    """Per joint the part it turns: the first part hanging from it (a joint part's own
    frame is its parent's side)."""
    parts = character.parts
    first = {}
    for i, p in enumerate(parts):
        first.setdefault(p.parent, i)
    joint_part = {p.name: i for i, p in enumerate(parts)}
    return [first.get(joint_part[j]) for j in character.joint_names]


def rest_offsets(character) -> dict[str, float]:
    """Per bone its local rest offset (radians, puppet's sense): the picture's rest pose
    relative to the T-pose, the parent's share taken out."""
    bones = character.layout.bones(character.pose())
    turned: dict[str, float] = {}                  # each bone's world offset from the T-pose
    for joint, part in zip(character.joint_names, moved_parts(character)):
        bone = JOINT_BONES.get(joint)
        if bone in T_POSE and part is not None:
            (x0, y0), (x1, y1) = bones[part]
            turned[bone] = _wrap(np.arctan2(-(y1 - y0), x1 - x0) - T_POSE[bone])

    def world(bone):                               # a bone without a turn of its own follows its parent
        while bone is not None and bone not in turned:
            bone = PARENT.get(bone)
        return turned.get(bone, 0.0)

    return {b: _wrap(turned[b] - world(PARENT[b])) for b in turned}


def planar_quaternions(theta) -> np.ndarray:
    """(…, 4) Unity quaternions (x, y, z, w) of puppet angles θ (radians) in the picture
    plane: −θ about Unity's z axis."""
    half = np.asarray(theta, dtype=np.float64) / 2
    q = np.zeros(half.shape + (4,))
    q[..., 2] = -np.sin(half)
    q[..., 3] = np.cos(half)
    return q


class VmcOut:
    """VmcOut(targets, joints, character=None): `tap(sample, angles)` a reader tap (radians
    in `joints` order), `pose(angles, t)` the render loop's pose (the same order). `character`: whose
    picture gives the rest offsets (set_character() after a switch); None: no offsets."""

    label = "vmc out"

    def __init__(self, targets, joints: Sequence[str], character=None) -> None:
        self.targets, self.joints = targets, tuple(joints)
        root = ("/VMC/Ext/Root/Pos", [("s", "root")] + [("f", None)] * POSE_FLOATS)
        bones = [("/VMC/Ext/Bone/Pos", [("s", b)] + [("f", None)] * POSE_FLOATS) for b in BONES]
        self.template = BundleTemplate([("/VMC/Ext/OK", [("i", 1)]), ("/VMC/Ext/T", [("f", None)]),
                                        root, *bones])
        # floats: T, then root and each bone, 7 each; w = 1 everywhere at rest
        self._floats = np.zeros(1 + POSE_FLOATS * (1 + len(BONES)))
        self._floats[1 + 6::POSE_FLOATS] = 1.0
        mapped = [(k, BONES.index(JOINT_BONES[j])) for k, j in enumerate(self.joints)
                  if j in JOINT_BONES]
        self._joint_index = np.array([k for k, _ in mapped], dtype=np.intp)
        slot = 1 + POSE_FLOATS * (1 + np.array([b for _, b in mapped], dtype=np.intp))
        self._z, self._w = slot + 5, slot + 6
        self.mapped = tuple((self.joints[k], BONES[b]) for k, b in mapped)
        self._offsets = np.zeros(len(mapped))
        self.character = None
        if character is not None:
            self.set_character(character)
        self._t0: float | None = None

    def set_character(self, character) -> None:
        offsets = rest_offsets(character)
        self._offsets = np.array([offsets.get(bone, 0.0) for _, bone in self.mapped])  # one swap
        self.character = character

    @property
    def counters(self):
        return self.targets.counters

    def renamed(self, joints: Sequence[str]) -> "VmcOut":
        """The same targets, other joints (the mouse's, after a switch of character)."""
        return VmcOut(self.targets, joints, self.character)

    def tap(self, sample, angles: np.ndarray) -> None:
        self.send(angles, sample.t)

    def pose(self, angles: np.ndarray, t: float) -> None:
        self.send(angles, t)

    def send(self, radians, t: float) -> None:
        if self._t0 is None:
            self._t0 = t
        q = planar_quaternions(np.asarray(radians, dtype=np.float64)[self._joint_index]
                               + self._offsets)
        f = self._floats
        f[0] = t - self._t0
        f[self._z] = q[:, 2]
        f[self._w] = q[:, 3]
        self.targets.send(self.template.fill(f))

    def close(self) -> None:
        self.targets.close()
