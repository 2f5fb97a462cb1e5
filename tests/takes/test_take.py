"""The take format: what the writer writes the reader reads back; torn and cut-short takes
still open with a warning; anything else is refused with FILE:LINE: reason."""
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from devices.calibration import Calibration, ChannelCalibration, FilterSettings
from puppet.errors import user_error_types
from shared import DEMO
from takes.errors import TakeError
from takes.format import Marker, Take
from takes.reader import TakeFile, read_take
from takes.writer import TakeWriter, write_take

HEADER = {"format": "puppet-take", "version": 1, "joints": ["a", "b"], "units": "deg"}


def write_lines(path, *objects, tail=""):
    text = "".join((o if isinstance(o, str) else json.dumps(o)) + "\n" for o in objects)
    path.write_text(text + tail, encoding="utf-8")
    return path


def test_the_demo_take_reads_whole():
    take = read_take(DEMO)
    assert take.complete and take.warnings == ()
    assert take.frames == 400 and take.q.shape == (400, 14)
    assert take.joints[0] == "waist" and take.character == "kid"
    assert take.rate_hz == 100 and take.duration == pytest.approx(3.99)
    assert take.loop_period == pytest.approx(4.0)
    assert take.raw is None and take.calibration is None


def test_writer_output_reads_back(tmp_path):
    cal = Calibration((ChannelCalibration("a", 2048, 1, units_per_turn=4096, id=1,
                                          limits=(-90.0, 90.0)),
                       ChannelCalibration("b", 512, -1, raw_range=(0, 1023), angle_range=(-135, 135),
                                          id=2, filter=FilterSettings(1.5, 0.2, 1.0))))
    w = TakeWriter(tmp_path / "x.take.jsonl", ["a", "b"], calibration=cal,
                   header={"character": "kid", "device": {"kind": "dynamixel"}})
    w.sample(100.0, [1.5, -2.25], (2065, None))
    w.marker("jump", t=100.004)
    w.sample(100.01, [1.75, -2.5], (2068, 520))
    w.close()
    take = read_take(w.path)
    assert take.complete and take.warnings == ()
    np.testing.assert_allclose(take.t, [0.0, 0.01])
    np.testing.assert_allclose(take.q, [[1.5, -2.25], [1.75, -2.5]])
    assert take.raw[0, 0] == 2065 and math.isnan(take.raw[0, 1]) and take.raw[1, 1] == 520
    assert take.markers == (Marker(pytest.approx(0.004), "jump"),)
    assert take.calibration == cal
    assert take.header["character"] == "kid" and take.header["device"] == {"kind": "dynamixel"}


def test_a_take_is_never_overwritten(tmp_path):
    path = tmp_path / "x.take.jsonl"
    TakeWriter(path, ["a"]).close()
    with pytest.raises(TakeError, match="already exists"):
        TakeWriter(path, ["a"])


samples = st.lists(st.tuples(st.floats(0, 0.1), st.lists(st.floats(-720, 720), min_size=3,
                                                          max_size=3)), min_size=1, max_size=40)


@settings(max_examples=60)
@given(samples, st.booleans())
def test_round_trip_keeps_every_sample(tmp_path_factory, rows, clean):
    path = tmp_path_factory.mktemp("rt") / "t.take.jsonl"
    w = TakeWriter(path, ["a", "b", "c"])
    t = 0.0
    for dt, q in rows:
        t += dt
        w.sample(t, q)
    if clean:
        w.close()
    else:
        w.flush()
        w.abandon()          # as after a crash: what was written, no end line
    take = read_take(path)
    assert take.frames == len(rows)
    assert take.complete == clean and len(take.warnings) == (0 if clean else 1)
    np.testing.assert_allclose(take.q, [q for _, q in rows], atol=1e-4)
    assert np.all(np.diff(take.t) >= 0)


DEMO_LINES = DEMO.read_bytes().split(b"\n")      # header, 400 samples, end line, ""


@settings(max_examples=60)
@given(st.integers(1, len(DEMO_LINES[-3])))
def test_a_take_torn_anywhere_in_its_last_line_still_opens(tmp_path_factory, cut):
    """A crash while a line is being written leaves part of it: the rest of the take is good."""
    before = b"\n".join(DEMO_LINES[:-3]) + b"\n"          # up to the last sample line
    path = tmp_path_factory.mktemp("torn") / "t.take.jsonl"
    path.write_bytes(before + DEMO_LINES[-3][:cut])
    take = read_take(path)
    whole = cut == len(DEMO_LINES[-3])
    assert take.frames == (400 if whole else 399)
    assert not take.complete and any("no end line" in w for w in take.warnings)
    assert any("torn last line" in w for w in take.warnings) != whole


def test_a_torn_line_and_zeros_are_reported_as_warnings(tmp_path):
    path = write_lines(tmp_path / "t.take.jsonl", HEADER, {"t": 0, "q": [1, 2]},
                       tail='{"t": 0.01, "q": [1.5' + "\0" * 64)
    take = read_take(path)
    assert take.frames == 1
    assert len(take.warnings) == 3
    assert any("zero bytes" in w for w in take.warnings)
    assert any(":3: torn last line" in w for w in take.warnings)


def test_unknown_keys_and_events_are_ignored(tmp_path):
    path = write_lines(tmp_path / "t.take.jsonl", dict(HEADER, mood="happy"),
                       {"t": 0, "q": [1, 2], "temp_c": 41},
                       {"event": "camera", "t": 0.5, "shot": 3},
                       {"event": "marker", "t": 0.5, "label": "x", "colour": "red"},
                       {"end": True, "frames": 1, "checksum": "none"})
    take = read_take(path)
    assert take.frames == 1 and take.markers == (Marker(0.5, "x"),) and take.warnings == ()


def test_gaps_in_the_angles_hold_the_last_value(tmp_path):
    path = write_lines(tmp_path / "t.take.jsonl", HEADER, {"t": 0, "q": [None, 2]},
                       {"t": 1, "q": [3, None]}, {"t": 2, "q": [None, 5]}, {"end": True, "frames": 3})
    np.testing.assert_array_equal(read_take(path).q, [[0, 2], [3, 2], [3, 5]])


def test_a_raw_value_written_with_a_point_is_still_a_whole_number(tmp_path):
    """Another program's writer may write 2048 as 2048.0: it is the same count."""
    path = write_lines(tmp_path / "t.take.jsonl", HEADER, {"t": 0, "q": [1, 2], "raw": [2048.0, 7]},
                       {"end": True, "frames": 1})
    np.testing.assert_array_equal(read_take(path).raw, [[2048, 7]])


def test_radians_are_read_as_degrees(tmp_path):
    path = write_lines(tmp_path / "t.take.jsonl", dict(HEADER, units="rad"),
                       {"t": 0, "q": [math.pi, -math.pi / 2]}, {"end": True, "frames": 1})
    np.testing.assert_allclose(read_take(path).q, [[180, -90]])


BAD = [
    ([], "", r"t\.take\.jsonl: empty file"),
    ([{"format": "other"}], "", r":1: not a puppet take"),
    ([dict(HEADER, version=2)], "", r":1: take format version 2"),
    ([dict(HEADER, joints=[])], "", r":1: joints"),
    ([dict(HEADER, joints=["a", "a"])], "", r":1: joints: 'a' is listed twice"),
    ([dict(HEADER, joints=["b", "a", "a"])], "", r":1: joints: 'a' is listed twice$"),
    ([dict(HEADER, joints=["a", "b\x07"])], "", r":1: joints: expected a list of joint names, got \['a', 'b\\x07'\]$"),
    ([dict(HEADER, joints=["a", "  "])], "", r":1: joints: expected a list of joint names, got \['a', '  '\]$"),
    ([dict(HEADER, joints=[f"j{i}" for i in range(1025)])], "", r":1: joints: 1025 of them; a take holds at most 1024$"),
    ([dict(HEADER, units="grad")], "", r":1: units: expected 'deg' or 'rad', got 'grad'$"),
    ([dict(HEADER, version=2 ** 1023)], "", r":1: version: expected a whole number, got 8988"),
    ([HEADER, {"t": 1e308, "q": [1, 2]}], "", r":2: t: 1e\+308 s; a take lasts at most 86400 s \(24 hours\)$"),
    ([dict(HEADER, calibration=[{"joint": "a", "rest": "x", "units_per_turn": 4096},
                                     {"joint": "b", "units_per_turn": 4096}])], "",
     r":1: calibration: channel\[0\] \(a\): rest"),
    ([dict(HEADER, calibration=5)], "", r":1: calibration: expected a list of channel tables$"),
    ([dict(HEADER, calibration=[{"joint": "x", "units_per_turn": 4096}, {"joint": "y", "units_per_turn": 4096}])],
     "", r":1: calibration: its channels drive \['x', 'y'\], the take's joints are \['a', 'b'\]$"),
    (["[" * 100_000], "", r":1: not a take line: arrays or objects nested too deeply$"),
    (["hello"], "", r":1: not a puppet take \(the first line is not JSON\)$"),
    (['{"format": "puppet-take", "version": ' + "9" * 5000 + "}"], "", r":1: a number with thousands of digits$"),
    ([dict(HEADER, calibration={"joint": "a"})], "", r":1: calibration: expected a list of channel tables$"),
    ([dict(HEADER, calibration=[{"joint": "a", "units_per_turn": 4096}, 7])], "",
     r":1: calibration: expected a list of channel tables$"),
    ([HEADER, {"t": 0, "q": [1]}], "", r":2: q: expected a list of 2 values"),
    ([HEADER, {"t": 0, "q": [1, "2"]}], "", r":2: q: expected numbers"),
    ([HEADER, {"t": "now", "q": [1, 2]}], "", r":2: t: expected a time"),
    ([HEADER, {"t": 1, "q": [1, 2]}, {"t": 0.5, "q": [1, 2]}], "", r":3: t: 0.5 is before"),
    ([HEADER, {"t": 0, "q": [1, 2], "raw": [1.5, 2]}], "", r":2: raw: expected whole numbers, got 1.5$"),
    ([HEADER, '{"t": 0, "q": [1, 2], "raw": [Infinity, 2]}'], "", r":2: raw: expected whole"),
    ([HEADER, {"t": 0, "q": [1, True]}], "", r":2: q: expected numbers, got True"),
    ([HEADER, "not json", {"t": 0, "q": [1, 2]}], "", r":2: not JSON"),
    ([HEADER, [1, 2]], "", r":2: expected a JSON object"),
    ([HEADER, {"x": 1}], "", r":2: neither a sample"),
    ([HEADER, {"end": True, "frames": 0}, {"t": 0, "q": [1, 2]}], "", r":3: more lines after"),
    ([HEADER, {"event": "marker", "t": None}], "", r":2: marker t"),
    ([HEADER, {"event": "swap", "t": "soon", "set": "mouth", "shape": "open"}], "",
     r":2: swap t: expected a time in s, got 'soon'$"),
    ([HEADER, {"event": "swap", "t": 1, "set": "", "shape": "open"}], "", r":2: swap set: expected a name, got ''$"),
    ([HEADER, {"event": "swap", "t": 1, "set": "mouth", "shape": 3}], "", r":2: swap shape: expected a name, got 3$"),
]


@pytest.mark.parametrize("objects,tail,message", BAD)
def test_what_is_not_a_take_is_refused_in_one_line(tmp_path, objects, tail, message):
    path = write_lines(tmp_path / "t.take.jsonl", *objects, tail=tail)
    with pytest.raises(TakeError, match=message) as err:
        read_take(path)
    assert "\n" not in str(err.value) and str(path) in str(err.value)
    assert isinstance(err.value, user_error_types())      # so the CLI prints it and exits 2


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(TakeError, match="no such file"):
        read_take(tmp_path / "nope.take.jsonl")


def test_an_end_line_that_miscounts_is_a_warning(tmp_path):
    path = write_lines(tmp_path / "t.take.jsonl", HEADER, {"t": 0, "q": [1, 2]},
                       {"end": True, "frames": 5})
    take = read_take(path)
    assert take.complete and take.warnings == (f"{path}:3: the end line counts 5 samples, "
                                               f"the file holds 1",)


def test_resampling_interpolates_linearly_and_holds_the_ends():
    take = Take.from_arrays(["a"], [0.0, 1.0, 1.0, 2.0], [[0.0], [10.0], [20.0], [40.0]])
    times, q = take.resample(4)
    np.testing.assert_allclose(times, np.arange(9) / 4)
    np.testing.assert_allclose(q[:, 0], [0, 2.5, 5, 7.5, 20, 25, 30, 35, 40])


def test_columns_put_the_take_in_another_joint_order():
    take = Take.from_arrays(["a", "b"], [0, 1], [[1, 2], [3, 4]])
    q, missing = take.columns(["b", "z", "a"])
    np.testing.assert_array_equal(q, [[2, 0, 1], [4, 0, 3]])
    assert missing == ["z"]


def test_write_take_copies_a_take_with_its_markers(tmp_path):
    take = Take.from_arrays(["a"], [0, 0.5, 1], [[0], [1], [2]], markers=[(0.7, "m"), (0.0, "s")],
                            character="kid")
    copy = read_take(write_take(take, tmp_path / "c.take.jsonl"))
    np.testing.assert_allclose(copy.q, take.q)
    assert copy.markers == (Marker(0.0, "s"), Marker(0.7, "m")) and copy.character == "kid"


json_values = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
                           lambda kids: st.lists(kids, max_size=4)
                           | st.dictionaries(st.sampled_from(["t", "q", "raw", "end", "event",
                                                              "frames", "label", "x"]), kids,
                                             max_size=4), max_leaves=12)
lines = st.one_of(json_values.map(lambda v: json.dumps(v)), st.text(max_size=30),
                  st.just('{"t": 0, "q": [1, 2]}'), st.just('{"end": true, "frames": 1}'))


@settings(max_examples=300)
@given(st.lists(lines, max_size=6), st.binary(max_size=20))
def test_any_file_is_a_take_or_one_clear_error(tmp_path_factory, body, tail):
    """Whatever follows a good header, the reader answers with a Take or a TakeError."""
    path = tmp_path_factory.mktemp("fuzz") / "f.take.jsonl"
    path.write_bytes(("\n".join([json.dumps(HEADER), *body]) + "\n").encode("utf-8", "surrogatepass")
                     + tail)
    try:
        take = read_take(path)
    except TakeError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(str(path))
    else:
        assert take.q.shape == (take.frames, 2) and np.all(np.diff(take.t) >= 0)


def test_a_take_made_in_memory_counts_its_time_from_its_first_sample():
    take = Take.from_arrays(["a"], [100.0, 100.5], [[1.0], [2.0]])
    np.testing.assert_array_equal(take.t, [0.0, 0.5])
    assert take.duration == 0.5


def test_an_empty_take_resamples_to_no_frames():
    take = Take.from_arrays(["a", "b"], [], np.zeros((0, 2)))
    times, q = take.resample(30.0)
    assert take.frames == 0 and times.shape == (0,) and q.shape == (0, 2)


def test_a_take_copied_keeps_its_gaps_raw_values_calibration_and_late_markers(tmp_path):
    """write_take of a device's take: a channel that gave no value stays a gap (null) in the
    copy, the calibration comes along, and a marker after the last sample is kept."""
    cal = Calibration((ChannelCalibration("a", 2048, 1, units_per_turn=4096, id=1),
                       ChannelCalibration("b", 2048, -1, units_per_turn=4096, id=2)))
    take = Take.from_arrays(["a", "b"], [0.0, 0.5, 1.0], [[1.5, None], [None, 2.5], [3.0, 4.0]],
                            raw=[[2065, None], [None, 2076], [2082, 2094]], calibration=cal,
                            markers=[(0.2, "in"), (1.5, "after")])
    path = write_take(take, tmp_path / "copy.take.jsonl")
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    samples = [line for line in lines if "q" in line]
    assert samples == [{"t": 0.0, "q": [1.5, None], "raw": [2065, None]},
                       {"t": 0.5, "q": [None, 2.5], "raw": [None, 2076]},
                       {"t": 1.0, "q": [3.0, 4.0], "raw": [2082, 2094]}]
    copy = read_take(path)
    assert copy.calibration == cal and copy.complete and copy.warnings == ()
    np.testing.assert_array_equal(copy.q, [[1.5, 0.0], [1.5, 2.5], [3.0, 4.0]])   # gaps held
    np.testing.assert_array_equal(copy.raw, take.raw)
    assert copy.markers == (Marker(0.2, "in"), Marker(1.5, "after"))


def test_a_gap_in_the_angles_beside_whole_raw_values_keeps_them(tmp_path):
    w = TakeWriter(tmp_path / "t.take.jsonl", ["a", "b"])
    w.sample(0.0, [math.nan, 1.0], (10, 20))
    w.close()
    assert json.loads(w.path.read_text().splitlines()[1]) == {"t": 0.0, "q": [None, 1.0], "raw": [10, 20]}


@pytest.mark.parametrize("name", [7, "", None, ["kid"]])
def test_a_header_that_names_no_character_by_name_has_none(tmp_path, name):
    path = write_lines(tmp_path / "t.take.jsonl", dict(HEADER, character=name), {"t": 0, "q": [1, 2]})
    assert read_take(path).character is None
    assert Take.from_arrays(["a"], [0], [[1]], character=name).character is None


def test_resampling_two_samples_interpolates_between_them():
    times, q = Take.from_arrays(["a"], [0.0, 1.0], [[0.0], [40.0]]).resample(4)
    np.testing.assert_allclose(q[:, 0], [0, 10, 20, 30, 40])


@pytest.mark.parametrize("first", [[], [{"t": 0.5, "q": [5, 5]}]])
def test_a_take_that_starts_late_holds_its_first_sample_from_0(tmp_path, first):
    """A take file's first sample need not be at 0 (a take cut from a longer one): frames
    before it show it (the later of two at the same time, as everywhere)."""
    path = write_lines(tmp_path / "t.take.jsonl", HEADER, *first, {"t": 0.5, "q": [10, 20]},
                       {"t": 1.0, "q": [30, 40]}, {"end": True, "frames": 2 + len(first)})
    times, q = read_take(path).resample(4)
    np.testing.assert_allclose(times, [0, 0.25, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(q, [[10, 20], [10, 20], [10, 20], [20, 30], [30, 40]])


def test_samples_at_the_same_time_show_the_later_one_even_at_the_end():
    take = Take.from_arrays(["a"], [0.0, 0.0, 1.0, 2.0, 2.0], [[5.0], [10.0], [20.0], [30.0], [40.0]])
    times, q = take.resample(1)
    np.testing.assert_array_equal(q[:, 0], [10.0, 20.0, 40.0])


def test_a_frame_just_past_the_last_sample_holds_it():
    """The frame count allows a last frame up to 1e-9 s past the last sample; it shows the
    last sample, not a step beyond it."""
    take = Take.from_arrays(["a"], [0.0, 2.999999, 2.9999999995], [[0.0], [0.0], [100.0]])
    times, q = take.resample(1)
    assert times[-1] == 3.0 and q[-1, 0] == 100.0


def test_resampling_to_too_many_frames_is_refused_naming_the_take(tmp_path):
    day = Take.from_arrays(["a"], [0.0, 9999.999], [[0.0], [1.0]])
    assert day.resampled_frames(1000) == 10_000_000             # the most there may be
    with pytest.raises(TakeError) as err:
        Take.from_arrays(["a"], [0.0, 10_000.0], [[0.0], [1.0]]).resample(1000)
    assert str(err.value) == ("10000 s at 1000 frames a second is 1e+07 frames; "
                              "at most 10,000,000 (lower the fps)")
    path = write_take(day, tmp_path / "day.take.jsonl")
    with pytest.raises(TakeError) as err:
        read_take(path).resample(2000)
    assert str(err.value).startswith(f"{path}: 10000 s at 2000 frames a second is 2e+07 frames")


@pytest.mark.parametrize("fps", [0.0, -1.0, math.inf, math.nan])
def test_a_frame_rate_that_is_not_a_rate_is_refused(fps):
    with pytest.raises(TakeError, match="frames a second"):
        Take.from_arrays(["a"], [0.0, 1.0], [[0.0], [1.0]]).resample(fps)


def test_a_slow_frame_rate_is_a_rate():
    times, q = Take.from_arrays(["a"], [0.0, 4.0], [[0.0], [40.0]]).resample(0.5)
    np.testing.assert_allclose(times, [0, 2, 4])
    np.testing.assert_allclose(q[:, 0], [0, 20, 40])


@pytest.mark.parametrize("length,shown", [(58, "'" + "x" * 58 + "'"),
                                          (59, "'" + "x" * 49 + "… (61 characters)")])
def test_a_long_bad_value_is_quoted_cut_to_fit_the_line(tmp_path, length, shown):
    path = write_lines(tmp_path / "t.take.jsonl", dict(HEADER, version="x" * length))
    with pytest.raises(TakeError) as err:
        read_take(path)
    assert str(err.value) == f"{path}:1: version: expected a whole number, got {shown}"


@pytest.mark.parametrize("file,name", [("show.take.jsonl", "show"), ("show.jsonl", "show"),
                                       ("take.jsonl.take.jsonl", "take.jsonl")])
def test_a_take_is_called_by_its_file_name_without_the_suffix(tmp_path, file, name):
    """The name puppet play shows in its window's title and status line."""
    from takes.reader import TakeFile

    path = write_lines(tmp_path / file, HEADER, {"t": 0, "q": [1, 2]})
    assert read_take(path).name() == name
    with TakeFile(path) as f:
        assert f.name() == name
    assert Take.from_arrays(["a"], [0], [[1]]).name() == "take"


def test_a_sample_of_the_wrong_size_is_refused_saying_so(tmp_path):
    w = TakeWriter(tmp_path / "t.take.jsonl", ["a", "b"])
    with pytest.raises(TakeError) as err:
        w.sample(0.0, [1.0])
    assert str(err.value) == f"{w.path}: a sample of 1 angles and no raw values for 2 joints"
    with pytest.raises(TakeError) as err:
        w.sample(0.0, [1.0, 2.0], [1, 2, 3])
    assert str(err.value) == f"{w.path}: a sample of 2 angles and 3 raw values for 2 joints"


def test_marker_and_swap_lines_are_written_as_the_format_shows_them(tmp_path):
    """Readable in an editor: the event first, its time, then what it says, in UTF-8; a
    marker without a time is put at now on the writer's clock; once closed, nothing more."""
    now = [10.0]
    path = tmp_path / "t.take.jsonl"
    w = TakeWriter(path, ["a"], clock=lambda: now[0])
    w.sample(10.0, [1.0])
    now[0] = 10.25
    assert w.marker("café") is True
    assert w.swap("mouth", "open", t=10.5) is True
    w.close()
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[2:4] == ['{"event": "marker", "t": 0.25, "label": "café"}',
                          '{"event": "swap", "t": 0.5, "set": "mouth", "shape": "open"}']
    before = path.read_bytes()
    assert w.marker("late") is False and w.swap("mouth", "shut") is False and w.sample(11.0, [2.0]) is False
    assert path.read_bytes() == before


def test_a_sample_a_hair_before_the_first_is_written_at_0(tmp_path):
    w = TakeWriter(tmp_path / "t.take.jsonl", ["a"])
    w.sample(5.0, [1.0])
    w.sample(5.0 - 1e-9, [2.0])        # a clock read twice in the same microsecond, backwards
    w.close()
    assert [json.loads(line)["t"] for line in w.path.read_text().splitlines()[1:3]] == [0.0, 0.0]
    assert '"t": -0.0' not in w.path.read_text()


def test_a_takes_header_says_when_it_started_in_utc(tmp_path):
    import datetime as dt
    import re

    w = TakeWriter(tmp_path / "t.take.jsonl", ["a"])
    w.close()
    started = read_take(w.path).header["started_utc"]
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", started), started
    when = dt.datetime.fromisoformat(started.replace("Z", "+00:00"))
    assert abs((dt.datetime.now(dt.timezone.utc) - when).total_seconds()) < 120


def test_a_take_file_is_readable_by_all_and_not_executable(tmp_path):
    umask = os.umask(0o022)
    try:
        w = TakeWriter(tmp_path / "t.take.jsonl", ["a"])
    finally:
        os.umask(umask)
    w.close()
    assert w.path.stat().st_mode & 0o777 == 0o644


def test_a_take_that_cannot_be_created_says_why(tmp_path):
    path = tmp_path / "no such folder" / "t.take.jsonl"
    with pytest.raises(TakeError) as err:
        TakeWriter(path, ["a"])
    assert str(err.value) == f"{path}: cannot create it: No such file or directory"


def test_a_recording_has_lasted_0_s_before_its_first_sample(tmp_path):
    from takes.recorder import Recorder

    recorder = Recorder(tmp_path / "r.take.jsonl", ["a"])
    assert recorder.recording and recorder.frames == 0 and recorder.duration == 0.0
    recorder.close()


@pytest.mark.parametrize("scale", [180 / math.pi, 2.0, 0.5])
def test_angles_in_any_unit_are_written_in_degrees(tmp_path, scale):
    """angle_scale: degrees per unit of the angles given (the recorder gives radians)."""
    w = TakeWriter(tmp_path / "t.take.jsonl", ["a", "b"], angle_scale=scale)
    w.sample(0.0, [1.0, -0.5])
    w.sample(0.1, [math.nan, 0.25])
    w.close()
    np.testing.assert_allclose(read_take(w.path).q, [[scale, -0.5 * scale], [scale, 0.25 * scale]],
                               atol=1e-4)


def test_a_take_file_begins_with_its_format_whatever_header_it_is_given(tmp_path):
    """The first bytes say what the file is (a reader can tell a take by its first line's
    start); a header passed in adds keys after those and cannot change them."""
    path = tmp_path / "t.take.jsonl"
    w = TakeWriter(path, ["a"], header={"units": "rad", "format": "x", "version": 7, "joints": ["z"],
                                        "character": "kid"})
    w.close()
    first = path.read_bytes().split(b"\n")[0]
    assert first.startswith(b'{"format": "puppet-take", "version": 1, "joints": ["a"], "units": "deg", '
                            b'"started_utc": ')
    assert list(json.loads(first)) == ["format", "version", "joints", "units", "started_utc", "character"]


def test_a_calibration_for_other_joints_is_refused_naming_both(tmp_path):
    cal = Calibration((ChannelCalibration("x", 2048, 1, units_per_turn=4096, id=1),))
    path = tmp_path / "t.take.jsonl"
    with pytest.raises(TakeError) as err:
        TakeWriter(path, ["a"], calibration=cal)
    assert str(err.value) == f"{path}: the calibration drives ['x'], not the take's joints ['a']"
    assert not path.exists()


def test_a_header_value_json_cannot_hold_is_written_as_its_text(tmp_path):
    w = TakeWriter(tmp_path / "t.take.jsonl", ["a"], header={"source": Path("shows") / "a.take.jsonl"})
    w.close()
    assert read_take(w.path).header["source"] == str(Path("shows") / "a.take.jsonl")


def test_a_take_may_name_1024_joints_and_leave_out_its_units(tmp_path):
    """As many joints as a take holds at most, and a header without "units": degrees."""
    many = [f"j{i}" for i in range(1024)]
    path = write_lines(tmp_path / "many.take.jsonl", dict(HEADER, joints=many), {"end": True, "frames": 0})
    assert read_take(path).joints == tuple(many)
    plain = {k: v for k, v in HEADER.items() if k != "units"}
    path = write_lines(tmp_path / "plain.take.jsonl", plain, {"t": 0, "q": [90, 1.5]}, {"end": True, "frames": 1})
    assert np.array_equal(read_take(path).q, [[90.0, 1.5]])


def test_a_take_file_cut_short_says_so_in_its_warnings(tmp_path):
    """Opened lazily (play, replay), a take without its end line warns once, naming the
    file and where the recording stopped."""
    path = write_lines(tmp_path / "cut.take.jsonl", HEADER, {"t": 0, "q": [1, 2]}, {"t": 0.25, "q": [1, 2]})
    with TakeFile(path) as f:
        assert not f.complete
        assert f.warnings == [f"{path}: no end line: the recording was cut short at 0.250 s"]


def test_a_recordings_lines_reach_the_file_once_the_first_queued_is_flush_interval_old(tmp_path):
    """What a crash of puppet can lose is bounded by flush_interval (the samples' clock):
    the queued lines are written as soon as the oldest is that old, and not before (writing
    a few at a time is what keeps the device thread's cost down); at most MAX_PENDING wait."""
    from takes.writer import MAX_PENDING

    path = tmp_path / "flush.take.jsonl"
    w = TakeWriter(path, ["a"], flush_interval=0.5, fsync_interval=math.inf)
    on_disk = []
    for k in range(13):                       # 1.5 s, a sample every 0.125 s (exact in binary)
        w.sample(100.0 + k * 0.125, [k])
        on_disk.append(path.read_text().count("\n") - 1)      # sample lines, not the header
    assert on_disk == [0, 0, 0, 0, 5, 5, 5, 5, 5, 10, 10, 10, 10]
    w.close()
    path = tmp_path / "many.take.jsonl"
    w = TakeWriter(path, ["a"], flush_interval=math.inf, fsync_interval=math.inf)
    for k in range(MAX_PENDING):
        w.sample(k * 1e-3, [k])
    assert path.read_text().count("\n") - 1 == MAX_PENDING
    w.sample(1.0, [0])
    assert path.read_text().count("\n") - 1 == MAX_PENDING
    w.close()


def test_a_write_cut_short_writes_the_rest_or_stops_saying_why(tmp_path):
    """os.write may write only part of a block (a nearly full disk, a signal, a file size
    limit): the writer writes the rest, and when that fails stops the recording in one line
    naming the take; what reached the file stays readable. Made here with the process's
    own file size limit (RLIMIT_FSIZE, no root): the kernel writes up to it, then refuses."""
    import resource
    import signal

    from takes.writer import MAX_PENDING

    path = tmp_path / "limited.take.jsonl"
    w = TakeWriter(path, ["a"], flush_interval=math.inf, fsync_interval=math.inf)
    limit = path.stat().st_size + 1000                 # the header and 1000 bytes of samples
    for k in range(MAX_PENDING - 1):                   # queued: the next one writes them all
        assert w.sample(k * 1e-3, [k]) is True
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)    # EFBIG, not the signal's kill
    try:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))
        with pytest.raises(TakeError) as err:
            w.sample(1.0, [0])
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, handler)
    assert str(err.value) == f"{path}: cannot write: File too large; recording stopped"
    assert w.closed and w.sample(1.1, [0]) is False
    assert path.stat().st_size == limit
    take = read_take(path)
    assert 0 < take.frames < MAX_PENDING and not take.complete and take.warnings


def test_a_takes_header_is_utf8_text_a_grep_finds(tmp_path):
    """Names outside ASCII are written as themselves, not as JSON escapes."""
    path = tmp_path / "zoë.take.jsonl"
    w = TakeWriter(path, ["épaule"], header={"character": "Zoë", "notes": "répétition 2"})
    w.sample(0.0, [1.0])
    w.close()
    first = path.read_bytes().split(b"\n", 1)[0]
    assert "Zoë".encode() in first and "épaule".encode() in first and b"\\u" not in first
    assert read_take(path).character == "Zoë"


def test_a_header_json_cannot_write_is_refused_naming_the_take(tmp_path):
    notes: dict = {}
    notes["self"] = notes                         # a tool's header that holds itself
    path = tmp_path / "loop.take.jsonl"
    with pytest.raises(TakeError) as err:
        TakeWriter(path, ["a"], header={"notes": notes})
    assert str(err.value) == f"{path}: header: Circular reference detected"
    assert not path.exists()                      # nothing left behind to refuse a retry


@pytest.mark.parametrize("zeros", [1, 65_536, 100_000])
def test_the_zeros_a_crash_leaves_after_a_take_are_counted_and_ignored(tmp_path, zeros):
    """A machine that lost power while recording can leave the file's last blocks zeroed
    (here after 80 KB of samples: more than one of the reads back from the end)."""
    samples = [{"t": k / 1000, "q": [k % 90, 2.5]} for k in range(3000)]
    path = write_lines(tmp_path / "z.take.jsonl", HEADER, *samples, tail="\0" * zeros)
    said = f"{path}: {zeros} zero bytes at the end ignored (the recording was cut off)"
    take = read_take(path)
    assert take.frames == 3000 and said in take.warnings
    with TakeFile(path) as f:
        assert f.last_t == 2.999 and said in f.warnings
        assert any("no end line: the recording was cut short at 2.999 s" in w for w in f.warnings)


@pytest.mark.parametrize("zeros", [1, 4096])
def test_a_file_of_zeros_only_is_an_empty_file(tmp_path, zeros):
    path = tmp_path / "zeros.take.jsonl"
    path.write_bytes(b"\0" * zeros)
    with pytest.raises(TakeError) as err:
        read_take(path)
    assert str(err.value) == f"{path}: empty file, not a take"


def test_a_take_is_opened_only_as_a_file(tmp_path):
    fifo = tmp_path / "pipe.take.jsonl"
    os.mkfifo(fifo)
    for path, said in [(tmp_path, "is a folder, not a take file"),
                       (fifo, "not a regular file (a pipe, socket or device); give the take file itself")]:
        with pytest.raises(TakeError) as err:
            read_take(path)
        assert str(err.value) == f"{path}: {said}"


def test_the_largest_finite_angle_is_an_angle(tmp_path):
    path = write_lines(tmp_path / "big.take.jsonl", HEADER, {"t": 0, "q": [1e308, -1e308]})
    assert read_take(path).q.tolist() == [[1e308, -1e308]]


def test_a_take_opened_where_standard_input_is_closed_is_closed_with_it():
    """A show started by a service manager may have no standard input: the take then gets
    descriptor 0, and closing the take must close that too."""
    saved = os.dup(0)
    os.close(0)
    try:
        f = TakeFile(DEMO)
        os.fstat(0)                                   # the take's
        f.close()
        with pytest.raises(OSError):
            os.fstat(0)
    finally:
        os.dup2(saved, 0)
        os.close(saved)
