"""The 1€ filter against the authors' ground truth, and per-joint behaviour."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from devices.calibration import FilterSettings
from devices.oneeuro import OneEuroFilter
from shared import DATA

GROUND_TRUTH = DATA / "oneeuro_groundtruth.csv"


def load_truth():
    d = np.genfromtxt(GROUND_TRUTH, delimiter=",", names=True)
    assert len(d) == 1200
    return d["timestamp"], d["noisy"], d["filtered"]


def test_reproduces_the_reference_ground_truth_within_1e_4():
    # casiez/OneEuroFilter groundTruth.csv: freq=120, mincutoff=1, beta=0.1, dcutoff=1
    t, noisy, filtered = load_truth()
    f = OneEuroFilter(1, mincutoff=1.0, beta=0.1, dcutoff=1.0, freq=120)
    out = np.array([f([x], ti)[0] for ti, x in zip(t, noisy)])
    assert np.max(np.abs(out - filtered)) < 1e-4


def test_joints_are_filtered_independently_with_their_own_settings():
    t, noisy, filtered = load_truth()
    f = OneEuroFilter.from_settings([FilterSettings(1.0, 0.1, 1.0), None, FilterSettings(1.0, 0.1, 1.0)])
    for i, (ti, x) in enumerate(zip(t, noisy)):
        out = f([x, x, -x], ti)
        assert abs(out[0] - filtered[i]) < 1e-4
        assert out[1] == x                          # no settings: passes through
        assert abs(out[2] + filtered[i]) < 1e-4     # the filter is odd-symmetric


@given(st.floats(-10, 10), st.lists(st.floats(0.001, 0.1), min_size=1, max_size=30))
def test_a_still_joint_stays_put_and_output_stays_within_the_input_range(value, dts):
    f = OneEuroFilter(2)
    t = 0.0
    first = f([value, 0.0], t)
    assert first.tolist() == [value, 0.0]
    for k, dt in enumerate(dts):
        t += dt
        x = np.array([value, float(k % 2)])          # joint 1 jitters between 0 and 1
        out = f(x, t)
        assert abs(out[0] - value) < 1e-9
        assert -1e-12 <= out[1] <= 1 + 1e-12


def test_samples_sharing_a_timestamp_keep_the_last_rate_estimate():
    f = OneEuroFilter(1, freq=120)
    f([0.0], 1.0)
    f([1.0], 1.01)
    assert abs(f.freq - 100) < 1e-6
    f([1.0], 1.01)            # two frames in one chunk arrive with one timestamp
    assert abs(f.freq - 100) < 1e-6
