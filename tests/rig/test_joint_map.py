"""A source's channels matched to a character's joints once (rig.joint_map): the same angles
as looking each joint up by name, whatever the names, their order and their overlap."""
import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from rig.joint_map import JointMap

names = st.lists(st.sampled_from(["neck", "waist", "elbow_l", "elbow_r", "knee_l", "tail"]), unique=True)


@given(names, names, st.data())
def test_the_map_is_the_lookup_by_name(channels, joints, data):
    angles = np.array(data.draw(st.lists(st.floats(-4, 4), min_size=len(channels), max_size=len(channels))),
                      dtype=float)
    by_name = dict(zip(channels, angles.tolist()))
    m = JointMap(channels, joints)
    assert m.map(angles).tolist() == [by_name.get(j, 0.0) for j in joints]


def test_the_same_order_hands_the_angles_on_and_no_channels_give_the_rest_pose():
    angles = np.array([0.1, 0.2])
    assert JointMap(("a", "b"), ("a", "b")).map(angles) is angles
    rest = JointMap((), ("a", "b")).map(np.zeros(0))
    assert rest.tolist() == [0.0, 0.0] and not rest.flags.writeable


def test_a_nan_channel_reaches_only_its_joint():
    m = JointMap(("b", "a", "x"), ("a", "b", "c"))
    out = m.map(np.array([np.nan, 1.0, 2.0]))
    assert out[0] == 1.0 and np.isnan(out[1]) and out[2] == 0.0
