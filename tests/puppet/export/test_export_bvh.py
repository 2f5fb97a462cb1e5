"""BVH export, parsed back: the character's hierarchy, three channels a joint (Z, then X
and Y at 0), one motion line a frame; and forward kinematics of the BVH puts every joint
where the character's own pose puts its pivot."""
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from puppet.cli import main
from puppet.export.bvh import DEFAULT_SCALE, bvh_text
from rig.character import Character
from shared import DATA, KID, ROOT
from takes.format import Take
from takes.reader import read_take
from takes.writer import write_take

DEMO = ROOT / "config" / "characters" / "kid" / "demo.take.jsonl"


def parse_bvh(text):
    """A small BVH reader: nodes (name, parent, offset, channels, is_end) and the motion."""
    head, motion = text.split("MOTION\n")
    tokens = head.split()
    assert tokens[0] == "HIERARCHY"
    nodes, stack, k = [], [], 1
    while k < len(tokens):
        tok = tokens[k]
        if tok in ("ROOT", "JOINT") or tok == "End":
            name = tokens[k + 1] if tok != "End" else "End Site"
            assert tokens[k + 2] == "{"
            nodes.append({"name": name, "parent": stack[-1] if stack else None, "offset": None,
                          "channels": [], "end": tok == "End", "root": tok == "ROOT"})
            stack.append(len(nodes) - 1)
            k += 3
        elif tok == "OFFSET":
            nodes[stack[-1]]["offset"] = tuple(float(v) for v in tokens[k + 1:k + 4])
            k += 4
        elif tok == "CHANNELS":
            n = int(tokens[k + 1])
            nodes[stack[-1]]["channels"] = tokens[k + 2:k + 2 + n]
            k += 2 + n
        elif tok == "}":
            stack.pop()
            k += 1
        else:
            raise AssertionError(f"unexpected token {tok!r}")
    assert not stack
    lines = motion.strip().split("\n")
    frames = int(re.fullmatch(r"Frames: (\d+)", lines[0]).group(1))
    frame_time = float(re.fullmatch(r"Frame Time: ([0-9.]+)", lines[1]).group(1))
    data = [[float(v) for v in line.split()] for line in lines[2:]]
    return nodes, frames, frame_time, data


def forward(nodes, row):
    """World positions (x, y) of every node for one motion line (planar: Z rotation only)."""
    pos, angle, k = {}, {}, 0
    for i, n in enumerate(nodes):
        values = dict(zip(n["channels"], row[k:k + len(n["channels"])]))
        k += len(n["channels"])
        if n["parent"] is None:
            base, turn = np.array([values["Xposition"], values["Yposition"]]), 0.0
            pos[i] = base + n["offset"][:2]
        else:
            p = n["parent"]
            c, s = math.cos(angle[p]), math.sin(angle[p])
            ox, oy = n["offset"][:2]
            pos[i] = pos[p] + np.array([c * ox - s * oy, s * ox + c * oy])
            turn = angle[p]
        angle[i] = turn + math.radians(values.get("Zrotation", 0.0))
    return pos


def bvh_coords(kid, points):
    w, h = kid.image_size
    p = np.asarray(points, float)
    return np.stack([(p[:, 0] - w / 2) * DEFAULT_SCALE, (h - p[:, 1]) * DEFAULT_SCALE], axis=1)


def test_the_hierarchy_is_the_characters(kid):
    nodes, frames, frame_time, data = parse_bvh(bvh_text(kid, np.zeros((3, 14)), 30.0))
    joints = [n for n in nodes if not n["end"] and not n["root"]]
    assert [n["name"] for n in nodes if n["root"]] == ["pelvis"]
    assert sorted(n["name"] for n in joints) == sorted(kid.joint_names)
    assert all(n["channels"] == ["Zrotation", "Xrotation", "Yrotation"] for n in joints)
    assert nodes[0]["channels"] == ["Xposition", "Yposition", "Zposition",
                                    "Zrotation", "Xrotation", "Yrotation"]
    parent = {n["name"]: nodes[n["parent"]]["name"] for n in joints}
    assert parent["elbow_l"] == "shoulder_l" and parent["shoulder_l"] == "waist"
    assert parent["waist"] == "pelvis" and parent["hip_r"] == "pelvis"
    leaves = {nodes[n["parent"]]["name"] for n in nodes if n["end"]}
    assert leaves == {"neck", "wrist_l", "wrist_r", "ankle_l", "ankle_r"}
    total = sum(len(n["channels"]) for n in nodes)
    assert frames == len(data) == 3 and all(len(row) == total for row in data)
    assert frame_time == pytest.approx(1 / 30, abs=1e-6)
    assert all(n["offset"][2] == 0.0 for n in nodes)


@settings(max_examples=25)
@given(st.lists(st.floats(-60, 60), min_size=14, max_size=14))
def test_the_bvh_poses_every_joint_where_the_character_does(kid, degrees):
    mesh = kid.pose(dict(zip(kid.joint_names, np.radians(degrees))))
    want = bvh_coords(kid, kid.layout.joint_pivots(mesh))
    angles = np.degrees(mesh.joint_angles)          # after the character's limits
    nodes, _, _, (row,) = parse_bvh(bvh_text(kid, angles[None, :], 30.0))
    pos = forward(nodes, row)
    index = {n["name"]: i for i, n in enumerate(nodes)}
    got = np.array([pos[index[j]] for j in kid.joint_names])
    np.testing.assert_allclose(got, want, atol=1e-4)


def test_the_hierarchy_reads_as_a_tree_a_tab_a_level(kid):
    """Opened in an editor, each JOINT, End Site and OFFSET sits one tab deeper than the
    node it hangs from, and each closing brace under its opening one."""
    head = bvh_text(kid, np.zeros((1, 14)), 30.0).split("MOTION\n")[0].splitlines()
    depth = 0
    for line in head[1:]:
        body = line.lstrip("\t")
        depth -= body == "}"
        assert len(line) - len(body) == depth, line
        depth += body == "{"
    assert depth == 0 and head[1] == "ROOT pelvis"


def test_end_sites_sit_at_the_hands_feet_and_head(kid):
    nodes, _, _, (row,) = parse_bvh(bvh_text(kid, np.zeros((1, 14)), 30.0))
    pos = forward(nodes, row)
    mesh = kid.pose({})
    tips = {nodes[n["parent"]]["name"]: pos[i] for i, n in enumerate(nodes) if n["end"]}
    part = {p.name: i for i, p in enumerate(kid.parts)}
    for joint, end in (("wrist_l", "hand_l"), ("ankle_r", "foot_r"), ("neck", "head")):
        np.testing.assert_allclose(tips[joint], bvh_coords(kid, kid.layout.bones(mesh)[part[end]][1:2])[0],
                                   atol=1e-4)


def test_the_command_resamples_the_take_to_the_frame_rate(tmp_path, capsys):
    out = tmp_path / "demo.bvh"
    assert main(["export-bvh", str(DEMO), str(out), "--fps", "10"]) == 0
    nodes, frames, frame_time, data = parse_bvh(out.read_text())
    assert frames == len(data) == 40 and frame_time == pytest.approx(0.1)
    zcol = {}
    k = 0
    for n in nodes:
        if n["channels"]:
            zcol[n["name"]] = k + n["channels"].index("Zrotation")
            k += len(n["channels"])
    demo = read_take(DEMO)                                # 100 Hz: every 10th sample a frame
    elbow = [row[zcol["elbow_l"]] for row in data]
    np.testing.assert_allclose(elbow, demo.q[::10, demo.joints.index("elbow_l")], atol=1e-4)
    assert "wrote" in capsys.readouterr().out


def test_joints_the_take_lacks_stay_at_rest_with_one_warning(tmp_path, capsys):
    take = Take.from_arrays(["elbow_l", "tail"], [0, 0.5], [[10, 1], [20, 2]], character="kid")
    path = write_take(take, tmp_path / "t.take.jsonl")
    out = tmp_path / "t.bvh"
    assert main(["export-bvh", str(path), str(out), "--fps", "2"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "warning" in err[0]
    assert "waist" in err[0] and "at rest" in err[0] and "tail" in err[0]
    nodes, _, _, data = parse_bvh(out.read_text())
    names = [n["name"] for n in nodes if n["channels"]]
    waist = 6 + 3 * (names.index("waist") - 1)
    elbow = 6 + 3 * (names.index("elbow_l") - 1)
    assert [row[waist] for row in data] == [0.0, 0.0]
    assert [row[elbow] for row in data] == [10.0, 20.0]


def test_a_bad_take_is_one_line_and_status_2(tmp_path, capsys):
    bad = tmp_path / "bad.take.jsonl"
    bad.write_text('{"format": "puppet-take", "version": 1, "joints": ["a"]}\n{"t": 0}\n')
    assert main(["export-bvh", str(bad), str(tmp_path / "x.bvh")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{bad}:2: q" in err


def test_the_command_line_constants_match_the_modules():
    """--help stays fast: the commands repeat two constants instead of importing numpy."""
    from puppet.commands import _args, export_bvh
    from puppet.draw.triangles import MAPPINGS
    from puppet.export.bvh import DEFAULT_SCALE as scale

    assert export_bvh.DEFAULT_SCALE == scale and _args.MAPPINGS == MAPPINGS


# -- a character whose limbs are listed out of the hierarchy's order, read back by an
#    independent BVH parser (the `bvh` package) -------------------------------------

SHUFFLED = ["leg_l", "spine", "arm_l", "leg_r", "head", "arm_r"]    # each after its parent


@pytest.fixture(scope="module")
def shuffled(tmp_path_factory):
    """The kid's file with its limbs listed legs and arms first: a file that loads fine."""
    text = KID.read_text()
    head, *limbs = text.split("[[limb]]\n")
    limbs[-1], tail = limbs[-1].split("\n# Rod parameters", 1)
    by_name = {re.search(r'name = "(\w+)"', limb).group(1): limb.rstrip("\n") + "\n\n" for limb in limbs}
    d = tmp_path_factory.mktemp("shuffled")
    (d / "kid.png").write_bytes((KID.parent / "kid.png").read_bytes())
    path = d / "character.toml"
    path.write_text(head + "".join("[[limb]]\n" + by_name[n] for n in SHUFFLED))
    return path


def bvh_world(mocap, frame):
    """Joint positions by forward kinematics on what the `bvh` package read (planar, Z only)."""
    pos, turn = {}, {}
    for name in mocap.get_joints_names():
        ox, oy, _ = mocap.joint_offset(name)
        z = math.radians(mocap.frame_joint_channel(frame, name, "Zrotation"))
        parent = mocap.joint_parent(name)
        if parent is None:
            x0 = mocap.frame_joint_channel(frame, name, "Xposition")
            y0 = mocap.frame_joint_channel(frame, name, "Yposition")
            pos[name], turn[name] = np.array([x0 + ox, y0 + oy]), z
            continue
        p = parent.name
        c, s = math.cos(turn[p]), math.sin(turn[p])
        pos[name] = pos[p] + np.array([c * ox - s * oy, s * ox + c * oy])
        turn[name] = turn[p] + z
    return pos


def test_limbs_listed_out_of_order_export_each_joints_angle_to_its_own_joint(shuffled, tmp_path):
    from bvh import Bvh

    character = Character.load(shuffled)
    assert character.joint_names[:3] == ("hip_l", "knee_l", "ankle_l")     # not the hierarchy's order
    pose = {j: 5.0 * (k + 1) * (-1) ** k for k, j in enumerate(character.joint_names)}   # all different
    take = Take.from_arrays(list(pose), [0.0, 1.0], [list(pose.values())] * 2)
    path = write_take(take, tmp_path / "t.take.jsonl")
    out = tmp_path / "t.bvh"
    assert main(["export-bvh", str(path), str(out), "--character", str(shuffled), "--fps", "2"]) == 0
    mocap = Bvh(out.read_text())
    assert mocap.nframes == 3
    assert sorted(mocap.get_joints_names()) == sorted(("pelvis",) + character.joint_names)
    for joint, degrees in pose.items():
        assert mocap.frame_joint_channel(1, joint, "Zrotation") == pytest.approx(degrees, abs=1e-4), joint
    # and forward kinematics puts every joint where the character's own pose does
    mesh = character.pose({j: math.radians(d) for j, d in pose.items()})
    want = bvh_coords(character, character.layout.joint_pivots(mesh))
    got = bvh_world(mocap, 1)
    np.testing.assert_allclose([got[j] for j in character.joint_names], want, atol=1e-4)


def test_the_root_sits_at_the_middle_of_the_pelvis_at_the_scale_asked_for(kid, tmp_path):
    from bvh import Bvh

    take = write_take(Take.from_arrays(["elbow_l"], [0.0, 1.0], [[0.0], [30.0]], character="kid"),
                      tmp_path / "t.take.jsonl")
    files = {}
    for scale in ("0.01", "0.1"):
        files[scale] = tmp_path / f"{scale}.bvh"
        assert main(["export-bvh", str(take), str(files[scale]), "--fps", "1", "--scale", scale]) == 0
    small, big = (Bvh(files[s].read_text()) for s in ("0.01", "0.1"))
    pelvis = kid.layout.bones(kid.pose({}))[[p.name for p in kid.parts].index("pelvis")].mean(axis=0)
    (centre,) = bvh_coords(kid, [pelvis])                          # at 0.01 units a pixel
    for mocap, k in ((small, 1.0), (big, 10.0)):
        got = [mocap.frame_joint_channel(0, "pelvis", c) for c in ("Xposition", "Yposition")]
        np.testing.assert_allclose(got, k * centre, atol=1e-6)
    for joint in ("waist", "elbow_l", "ankle_r"):                  # every offset ten times longer
        np.testing.assert_allclose(big.joint_offset(joint), 10 * np.array(small.joint_offset(joint)),
                                   atol=1e-5)


def test_a_character_that_is_only_its_root_exports_a_root_with_an_end_site(tmp_path):
    from bvh import Bvh

    (tmp_path / "kid.png").write_bytes((KID.parent / "kid.png").read_bytes())
    stump = tmp_path / "stump.toml"
    stump.write_text('name = "stump"\nimage = "kid.png"\n[root]\nname = "pelvis"\n'
                     'top = [320, 392]\nbottom = [320, 440]\nwidth = [128, 152]\n')
    character = Character.load(stump)
    mocap = Bvh(bvh_text(character, np.zeros((2, 0)), 10.0))
    assert mocap.get_joints_names() == ["pelvis"] and mocap.nframes == 2
    (end,) = mocap.search("End")
    offset = [float(v) for v in next(iter(end.filter("OFFSET"))).value[1:]]
    assert offset == pytest.approx([0.0, -0.24, 0.0])              # 24 px down to the bottom edge


def test_an_output_that_cannot_be_written_is_one_line_naming_it(tmp_path, capsys):
    out = tmp_path / "no" / "such" / "folder" / "demo.bvh"
    assert main(["export-bvh", str(DEMO), str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"puppet export-bvh: {out}: ") and "folder" in err


ROBOT_SPINE = '''name = "robot"
image = "robot_boxy.png"
[root]
name = "pelvis"
top = [189, 229.3]
bottom = [189, 251.5]
width = 111.1
[[limb]]
name = "spine"
parent = "pelvis"
joints = [{ name = "waist", at = [189, 220], kind = "radial", length = 27.6, width = 123.9 }]
rods = ["chest"]
tip = { at = [189.6, 57.6], width = 374.5 }
[[limb]]
name = "head"
parent = "chest"
joints = [{ name = "neck", at = [189, 138], kind = "pin", length = 66.1, width = 247.2 }]
rods = ["head"]
tip = { at = [190, 3.5], width = 234.8 }
'''


def test_a_neck_straight_above_the_waist_is_offset_0_not_minus_0(tmp_path):
    # the spine `puppet fit --auto` lays over tests/data/fit/robot_boxy.png: the neck at the
    # waist's x, the chest leaning 0.6 px, so the neck's pivot lands a rounding's hair left
    (tmp_path / "robot_boxy.png").write_bytes((DATA / "fit" / "robot_boxy.png").read_bytes())
    (tmp_path / "robot.toml").write_text(ROBOT_SPINE)
    robot = Character.load(tmp_path / "robot.toml")
    text = bvh_text(robot, np.array([[-0.0, 0.0], [-1e-9, 0.0]]), 10.0)
    assert "\t\tOFFSET 0.000000 0.820000 0.000000\n" in text           # the neck, 82 px up
    assert "-0.000000" not in text                                     # nor in the motion
