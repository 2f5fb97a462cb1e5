"""Long takes: the block reader gives what a line-by-line reading gives (the same arrays, the
same warnings, the same one-line errors) whatever the blocks' size; a take file opened
lazily (TakeFile) knows its duration, end and markers from its header and last lines, finds
any time by bisection, and plays and exports the same samples as the take read whole."""
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import takes.lines as take_lines
from devices.replay_source import ReplaySource
from puppet.bench.long_take import JOINTS, motion, sample_lines, write_long_take
from takes.chunks import chunks
from takes.errors import TakeError
from takes.feed import open_take
from takes.format import MAX_T, Marker, Take
from takes.reader import TakeFile, read_take
from takes.writer import TakeWriter

HEADER = {"format": "puppet-take", "version": 1, "joints": ["a", "b", "c"], "units": "deg"}
SETTINGS = settings(max_examples=60,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


# take_text's pieces, built once: hypothesis builds and checks a strategy when it is made,
# and made afresh for each of a take's hundreds of numbers that was most of the test's time
NUMBER = st.one_of(st.floats(-720, 720).map(lambda v: round(v, 4)),
                   st.integers(-4096, 4096), st.just(None), st.floats(-1e-3, 1e-3))
KIND = st.sampled_from(["writer"] * 6 + ["dumps", "compact", "marker", "event"])
STEP = st.sampled_from([0.0, 1e-5, 0.001, 0.25])
RAW = st.one_of(st.none(), st.lists(st.one_of(st.integers(0, 4095), st.none()), min_size=3, max_size=3))
ONE_IN_SIX = st.integers(0, 5)


def _number(draw):
    return draw(NUMBER)


@st.composite
def take_text(draw) -> str:
    """A take's text: samples in several shapes (the writer's, json.dumps', compact, with
    nulls, tiny times written with exponents, a later puppet's extra key), markers, other
    events; with or without its end line, sometimes torn."""
    lines = [json.dumps(HEADER)]
    t, frames = 0.0, 0
    for _ in range(draw(st.integers(0, 120))):
        kind = draw(KIND)
        if kind == "marker":
            lines.append(json.dumps({"event": "marker", "t": t, "label": draw(st.text(max_size=4))}))
            continue
        if kind == "event":
            lines.append(json.dumps(draw(st.sampled_from([
                {"event": "swap", "t": t, "set": "mouth", "shape": draw(st.sampled_from(["a", "o"]))},
                {"event": "cue-light", "t": t, "level": 3}]))))
            continue
        t = round(t + draw(STEP), 6)
        q = [_number(draw) for _ in range(3)]
        raw = draw(RAW)
        if kind == "writer":
            qs = ", ".join("null" if v is None else f"{v:.4f}" for v in q)
            line = f'{{"t": {t!r}, "q": [{qs}]'
            if raw is not None:
                line += ', "raw": [' + ", ".join("null" if v is None else str(v) for v in raw) + "]"
            if draw(ONE_IN_SIX) == 0:
                line += ', "swaps": [0, 2]'
            lines.append(line + "}")
        else:
            obj = {"t": t, "q": q} if raw is None else {"t": t, "q": q, "raw": raw}
            lines.append(json.dumps(obj, separators=(",", ":") if kind == "compact" else None))
        frames += 1
    text = "\n".join(lines) + "\n"
    ending = draw(st.sampled_from(["end", "none", "torn", "zeros", "blank"]))
    if ending == "end":
        text += json.dumps({"end": True, "frames": frames}) + "\n"
    elif ending == "torn":
        text += '{"t": 99, "q": [1, 2'
    elif ending == "zeros":
        text += "\0" * 37
    elif ending == "blank":
        text += "\n  \n\n"
    return text


def _same(a: Take, b: Take) -> None:
    assert np.array_equal(a.t, b.t)
    assert np.array_equal(a.q, b.q)
    assert (a.raw is None) == (b.raw is None)
    if a.raw is not None:
        assert np.array_equal(a.raw, b.raw, equal_nan=True)
    assert a.markers == b.markers and a.warnings == b.warnings and a.complete == b.complete
    assert a.swaps == b.swaps


def _line_by_line(path, monkeypatch) -> Take:
    with monkeypatch.context() as m:
        m.setattr(take_lines, "MIN_RUN", 10 ** 9)        # no fast runs at all
        return read_take(path)


def _small_blocks(path, monkeypatch, size: int) -> Take:
    with monkeypatch.context() as m:
        m.setattr(take_lines, "MIN_RUN", 2)
        m.setattr("takes.reader.READ_BLOCK", size)
        return read_take(path)


@SETTINGS
@given(text=take_text(), size=st.integers(40, 4000))
def test_blocks_of_any_size_read_what_line_by_line_reads(tmp_path, monkeypatch, text, size):
    path = tmp_path / "t.take.jsonl"
    path.write_text(text)
    slow = _line_by_line(path, monkeypatch)
    _same(read_take(path), slow)
    _same(_small_blocks(path, monkeypatch, size), slow)
    with monkeypatch.context() as m, TakeFile(path) as f:
        m.setattr("takes.reader.MARKER_WINDOW", 65536)
        assert f.markers() == slow.markers and f.duration == slow.duration
        assert f.swaps == slow.swaps
        assert f.complete == slow.complete


BAD = ["[" * 100_000, '{"t": 0, "q": [' + "9" * 5000 + ", 0, 1]}", '{"end": true, "frames": 1e400}',
       '{"t": ' + "9" * 400 + ', "q": [1, 2, 3]}', '{"t": 0, "q": [' + "9" * 400 + ", 1, 2]}",
       '{"t": 1e400, "q": [1, 2, 3]}', '{"t": 1e7, "q": [1, 2, 3]}', '{"t": -1, "q": [1, 2, 3]}',
       '{"t": 2, "q": [1, 2, 3], "raw": [1.5, 1e300, 0]}', '{"t": 2, "q": [1]}', '{"t": 2, "q": "ab"}',
       '{"t": 2, "q": [true, {}, 1]}', "[]", "null", "", '{"t": 0', "{}", "\xff\xfe",
       '{"t": 2, "q": [+1, 2, 3]}', '{"t": 2, "q": [.5, 2, 3]}', '{"t": 2, "q": [5., 2, 3]}',
       '{"t": 2, "q": [01, 2, 3]}', '{"t": 2, "q": [1 2, 3]}', '{"te": 2, "q": [1, 2, 3]}',
       '{"t": 2, "q": [1, 2, 3], "raw": [' + "9" * 400 + ", 1, 2]}", '{"t":  2, "q": [1,2,3]}',
       '{"t": 2, "q": [1.0, 2.0, 3.0e]}', '{"t": 2, "q": [1.0, 2.0, 3-1]}',
       '{"event": "swap", "t": 1, "set": "mouth"}', '{"event": "swap", "t": null, "set": "a", "shape": "b"}']


@SETTINGS
@given(text=take_text(), bad=st.sampled_from(BAD), where=st.floats(0, 1), size=st.integers(40, 4000))
def test_a_bad_line_anywhere_is_the_same_one_line_error(tmp_path, monkeypatch, text, bad, where, size):
    """Wherever a broken line is, in a run of good ones or not, the block reader says what
    the line-by-line reader says about it (or both read the take the same way)."""
    lines = text.split("\n")
    at = 1 + int(where * max(len(lines) - 2, 0))
    lines.insert(at, bad)
    path = tmp_path / "t.take.jsonl"
    path.write_text("\n".join(lines), encoding="utf-8", errors="surrogateescape")
    outcomes = []
    for read in (lambda: _line_by_line(path, monkeypatch), lambda: read_take(path),
                 lambda: _small_blocks(path, monkeypatch, size)):
        try:
            outcomes.append(read())
        except TakeError as exc:
            assert "\n" not in str(exc)
            outcomes.append(str(exc))
    if isinstance(outcomes[0], str):
        assert outcomes[1] == outcomes[0] and outcomes[2] == outcomes[0]
    else:
        _same(outcomes[1], outcomes[0])
        _same(outcomes[2], outcomes[0])


def test_a_sample_past_a_day_is_one_line(tmp_path):
    path = tmp_path / "t.take.jsonl"
    path.write_text(json.dumps(HEADER) + '\n{"t": 0, "q": [1, 2, 3]}\n{"t": 1e7, "q": [1, 2, 3]}\n')
    with pytest.raises(TakeError, match=rf":3: t: 10000000.0 s; a take lasts at most {MAX_T:.0f} s"):
        read_take(path)
    with pytest.raises(TakeError, match=":3: t: 10000000.0 s"):
        TakeFile(path)                # found in the last lines, before anything plays


# -- the take file opened lazily ---------------------------------------------------------

@pytest.fixture(scope="module")
def long_take(tmp_path_factory):
    """20 s at 1 kHz, 14 joints with raw values, a marker every 3 s: 5 MB in 300-odd blocks."""
    return write_long_take(tmp_path_factory.mktemp("long") / "show.take.jsonl", 20.0,
                           marker_every=3.0)


def test_the_generated_take_is_what_the_writer_writes(tmp_path):
    rng = np.random.default_rng(5)
    us, q, raw = motion(0, 3000, len(JOINTS), 1000.0, rng)
    path = tmp_path / "w.take.jsonl"
    w = TakeWriter(path, JOINTS, flush_interval=0.0)
    for i in range(len(us)):
        w.sample(us[i] / 1e6, q[i], raw[i].tolist())
    w.close()
    assert path.read_bytes().split(b"\n")[1:-2] == sample_lines(us, q, raw).split(b"\n")[:-1]


def test_open_knows_the_end_and_the_markers_without_reading_the_samples(long_take):
    whole = read_take(long_take)
    with TakeFile(long_take) as f:
        assert f.duration == whole.duration and f.complete and f.warnings == []
        assert f.markers() == whole.markers and len(whole.markers) == 6
        assert f.joints == whole.joints and f.calibration == whole.calibration


@pytest.mark.parametrize("target", [0.0, 1e-4, 2.5, 3.0, 9.9995, 19.99, 20.0, 1e6, -3.0])
def test_any_time_is_found_by_bisection(long_take, target):
    whole = read_take(long_take)
    first = int(np.searchsorted(whole.t, target, side="left"))
    with TakeFile(long_take) as f:
        t = np.concatenate([b.t for b in f.blocks(f.offset_at(target), 4096)])
    start = len(whole.t) - len(t)
    assert np.array_equal(t, whole.t[start:])           # every sample from there, in order
    assert start <= first and first - start < 2000        # at most a block's samples early


@settings(max_examples=30,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.floats(0.0, 1.0))
def test_a_take_cut_anywhere_opens_at_its_last_whole_sample(long_take, tmp_path, cut):
    """As SIGKILL leaves it: part of the file, the last line torn or not."""
    data = long_take.read_bytes()
    path = tmp_path / "cut.take.jsonl"
    path.write_bytes(data[:len(data.split(b"\n", 1)[0]) + 1 + int(cut * (len(data) - 2000))])
    whole = read_take(path)
    with TakeFile(path) as f:
        assert f.duration == whole.duration and not f.complete
        assert f.empty == (whole.frames == 0)


def _played(source: ReplaySource, n: int) -> list:
    source.open()
    out = []
    for _ in range(n):
        sample = source.read(1.0)
        if sample is None:
            break
        out.append(sample.values)
    return out


def test_a_take_file_replays_the_samples_of_the_take_read_whole(long_take):
    whole, lazy = ReplaySource(read_take(long_take), speed=1e6), ReplaySource(TakeFile(long_take), speed=1e6)
    assert lazy.uses_raw and lazy.calibration == whole.calibration
    assert lazy.loop_period == pytest.approx(whole.loop_period)
    assert _played(lazy, 30_000) == _played(whole, 30_000)     # all 20,001, then the end
    assert lazy.ended and whole.ended
    for source in (whole, lazy):
        source.pause()
        source.seek(12.3456)
    assert _played(lazy, 1500) == _played(whole, 1500)


def test_a_bad_line_met_while_playing_ends_the_take_there_and_says_so(tmp_path, long_take):
    lines = long_take.read_bytes().split(b"\n")
    broken = json.loads(lines[15000])
    broken["q"] = "broken"
    lines[15000] = json.dumps(broken).encode()
    path = tmp_path / "bad.take.jsonl"
    path.write_bytes(b"\n".join(lines))
    source = ReplaySource(open_take(path, check_whole=0), speed=1e6)
    played = _played(source, 30_000)
    assert 14_000 < len(played) < 15_000 and source.ended
    assert source.error == f"{path}:15001: q: expected a list of 14 values (one a joint), got str"
    assert source.take_news() == [source.error + "; the take stops there"] and source.take_news() == []


@pytest.mark.parametrize("fps", [None, 30.0, 1000.0, 7.3])
def test_exported_chunks_are_the_take_resampled_whole(long_take, monkeypatch, fps):
    monkeypatch.setattr("takes.reader.READ_BLOCK", 50_000)    # a hundred blocks
    whole = read_take(long_take)
    names = ["neck", "nobody", "waist"]
    got = list(chunks(TakeFile(long_take), fps, names))
    times = np.concatenate([c[0] for c in got])
    q = np.concatenate([c[1] for c in got])
    columns, _ = whole.columns(names)
    want_t, want_q = (whole.t, columns) if fps is None else whole.resample(fps, columns)
    assert np.array_equal(times, want_t) and np.array_equal(q, want_q)
    assert len(got) > 20 and not q[:, 1].any()


def test_a_take_with_one_sample_resamples_as_the_whole_one(tmp_path):
    path = tmp_path / "one.take.jsonl"
    path.write_text(json.dumps(HEADER) + '\n{"t": 0.5, "q": [1, 2, null]}\n')
    whole = read_take(path)
    got = list(chunks(TakeFile(path), 4.0))
    assert np.array_equal(np.concatenate([c[1] for c in got]), whole.resample(4.0)[1])
    assert not math.isnan(got[0][1][0, 2])


def test_a_bad_line_met_after_a_seek_names_its_line(tmp_path, long_take, monkeypatch):
    """Reading from the middle of a take (a seek, a loop), a bad line's message still gives
    its line number in the file."""
    monkeypatch.setattr("takes.reader.READ_BLOCK", 50_000)    # counted in many reads
    lines = long_take.read_bytes().split(b"\n")
    lines[15000] = lines[15000].replace(b'"q": [', b'"q": ["broken", ')
    path = tmp_path / "bad.take.jsonl"
    path.write_bytes(b"\n".join(lines))
    with TakeFile(path) as f, pytest.raises(TakeError) as err:
        for _ in f.blocks(f.offset_at(12.0)):
            pass
    assert str(err.value) == f"{path}:15001: q: expected a list of 14 values (one a joint), got 15"


def _padded_sample(t, width):
    head, tail = f'{{"t": {t:.2f}, "q": [1, 2, 3], "pad": "', '"}\n'
    return head + "x" * (width - len(head) - len(tail)) + tail


def test_every_marker_and_swap_is_found_whatever_window_boundary_it_crosses(tmp_path, monkeypatch):
    """The markers and swap lines of a long take are found a window of the file at a time;
    one whose '"event"' key crosses from one window into the next is found too.
    Two in a row in one window are both found."""
    window = 4096
    monkeypatch.setattr("takes.reader.MARKER_WINDOW", window)
    text, t = json.dumps(HEADER) + "\n", 0.0
    for n, shift in enumerate(range(-8, 9)):          # the key's quote from 8 before a boundary to 8 after
        start = window * (n + 1) + shift - 1           # where the event line must begin
        while start - len(text) > 400:
            t += 0.01
            text += _padded_sample(t, 200)
        t += 0.01
        text += _padded_sample(t, start - len(text))
        event = ({"event": "marker", "t": t, "label": f"vivid {n}"} if n % 2 else
                 {"event": "swap", "t": t, "set": "mouth", "shape": f"s{n}"})
        text += json.dumps(event) + "\n"
        assert text.index('"event"', start) == start + 1
        text += json.dumps({"event": "marker", "t": t, "label": f"right after {n}"}) + "\n"
    path = tmp_path / "events.take.jsonl"
    path.write_text(text + _padded_sample(t + 0.01, 60))
    whole = read_take(path)
    assert len(whole.markers) == 8 + 17 and len(whole.swaps) == 9
    with TakeFile(path) as f:
        assert f.markers() == whole.markers and f.swaps == whole.swaps


def test_a_take_files_markers_are_read_takes_whatever_their_lines_hold(tmp_path):
    """The scan for markers agrees with the line reader on markers without a label, with a
    label that is a number, and on lines far longer than a read (labels of 4 KB, the event
    key before or after them)."""
    events = [{"event": "marker", "t": 0.1}, {"event": "marker", "t": 0.2, "label": 5}]
    # (a read of 4096 bytes back from the key, or on from it, ends right on the line's
    # newline for some of these lengths: 4057 key first, 4069 key last)
    for n in range(4050, 4101):
        events.append({"event": "marker", "t": 0.3, "label": "x" * n})
        events.append({"t": 0.4, "label": "y" * n, "event": "marker"})
    path = tmp_path / "labels.take.jsonl"
    path.write_text("\n".join(json.dumps(o) for o in [HEADER, {"t": 0.0, "q": [1, 2, 3]}, *events,
                                                      {"t": 0.5, "q": [1, 2, 3]}]) + "\n")
    whole = read_take(path)
    assert len(whole.markers) == 2 + 2 * 51 and whole.markers[:2] == (Marker(0.1, ""), Marker(0.2, "5"))
    with TakeFile(path) as f:
        assert f.markers() == whole.markers


def _marked_take(path, samples: int, label: int):
    """Samples 1 ms apart, each followed by a marker of a `label`-character label (the
    markers a show's cues leave, some of them long notes)."""
    lines = [json.dumps({"format": "puppet-take", "version": 1, "joints": ["a", "b"], "units": "deg"})]
    for i in range(samples):
        lines.append(json.dumps({"t": i / 1000, "q": [i % 90, 1.5]}))
        lines.append(json.dumps({"event": "marker", "t": i / 1000, "label": f"cue {i} " + "x" * label}))
    lines.append(json.dumps({"end": True, "frames": samples}))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


@pytest.mark.parametrize("label", [10, 5000])
@pytest.mark.parametrize("target", [0.0, 0.0375, 0.1, 0.2994, 0.3995, 5.0])
def test_a_time_is_found_among_marker_lines_and_lines_longer_than_a_read(tmp_path, label, target):
    """The bisection lands on marker lines (a sample's time is what it looks for) and on
    lines longer than its 4 KiB reads: the offset it finds is a line start at most a
    quarter of a play block before the first sample at or after t (4 KiB of the file when
    the markers are short), whatever it landed on."""
    path = _marked_take(tmp_path / f"m{label}.take.jsonl", 400, label)
    whole = read_take(path)
    first = int(np.searchsorted(whole.t, target, side="left"))
    data = path.read_bytes()
    with TakeFile(path) as f:
        at = f.offset_at(target)
        t = np.concatenate([b.t for b in f.blocks(at, 4096)] or [np.zeros(0)])
    assert at == f.body or data[at - 1:at] == b"\n"                 # a line start
    start = len(whole.t) - len(t)
    assert np.array_equal(t, whole.t[start:]) and start <= first
    # how far before the first sample at t it starts: under a quarter of a play block, and
    # a line of its own (the one it landed on) past it
    if first < len(whole.t):
        first_at = data.index(json.dumps({"t": whole.t[first] , "q": [first % 90, 1.5]}).encode())
        assert first_at - at <= (64 << 10) // 4 + 2 * (label + 40)


@pytest.mark.parametrize("label", [20_000, 300_000])
@pytest.mark.parametrize("kind", ["marker", "sample"])
def test_a_seek_past_a_line_longer_than_a_block_ends_and_lands_before_its_sample(tmp_path, label, kind):
    """A marker whose label is a long note (tens of KB, more than the bisection's halves),
    or a sample carrying one (a later puppet's extra key): a seek used to go round for ever
    where no line started in the upper half."""
    import threading

    lines = [json.dumps(HEADER)] + [json.dumps({"t": i / 1000, "q": [i % 90, 1, 2]}) for i in range(20_000)]
    lines.append(json.dumps({"event": "marker", "t": 20.0, "label": "note " + "x" * label} if kind == "marker"
                            else {"t": 19.9995, "q": [0, 1, 2], "note": "x" * label}))
    lines += [json.dumps({"t": i / 1000, "q": [i % 90, 1, 2]}) for i in range(20_000, 40_000)]
    path = tmp_path / "note.take.jsonl"
    path.write_text("\n".join(lines) + "\n")
    whole, data, found = read_take(path), path.read_bytes(), {}
    targets = (0.5, 19.99, 19.9996, 20.0, 20.001, 25.0, 39.999)

    def seek():
        with TakeFile(path) as f:
            for target in targets:
                at = f.offset_at(target)
                found[target] = (at, np.concatenate([b.t for b in f.blocks(at)])[0])
    worker = threading.Thread(target=seek, daemon=True)
    worker.start()
    worker.join(30)
    assert not worker.is_alive(), "the seek does not end"
    for target in targets:
        at, first_t = found[target]
        assert data[at - 1:at] == b"\n"                        # a line start
        assert first_t <= whole.t[np.searchsorted(whole.t, target)]


def _take_with_late_markers(path, samples: int):
    """Samples 1 ms apart, each followed by a marker of another time, the last sample's
    first: a take whose markers were placed after the performance, by hand or by another
    tool, and so are not in the file in time order (the reader sorts them)."""
    lines = [json.dumps({"format": "puppet-take", "version": 1, "joints": ["a", "b"], "units": "deg"})]
    for i in range(samples):
        lines.append(json.dumps({"t": i / 1000, "q": [i % 90, 1.5]}))
        lines.append(json.dumps({"event": "marker", "t": (samples - 1 - i) / 1000, "label": f"cue {i}"}))
    lines.append(json.dumps({"end": True, "frames": samples}))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


@pytest.mark.parametrize("target", [0.0, 0.5, 1.2345, 2.5, 3.9, 3.999])
def test_a_seek_goes_by_the_samples_times_not_the_markers(tmp_path, target):
    """Markers out of time order do not mislead the bisection: it starts reading at a line
    start before the first sample at or after t, and no more than a quarter of a play
    block (plus the line it landed on) before it."""
    path = _take_with_late_markers(tmp_path / "late.take.jsonl", 4000)
    whole = read_take(path)
    first = int(np.searchsorted(whole.t, target, side="left"))
    data = path.read_bytes()
    with TakeFile(path) as f:
        at = f.offset_at(target)
        t = np.concatenate([b.t for b in f.blocks(at, 4096)])
    start = len(whole.t) - len(t)
    assert np.array_equal(t, whole.t[start:]) and start <= first
    first_at = data.index(json.dumps({"t": whole.t[first], "q": [first % 90, 1.5]}).encode())
    assert first_at - at <= (64 << 10) // 4 + 200


@pytest.mark.parametrize("bad", ['"soon"', "true", "NaN", "null"])
@pytest.mark.parametrize("target", [0.5, 2.5])
def test_a_seek_steps_over_lines_whose_time_is_not_a_number(tmp_path, bad, target):
    """A take edited by hand or written by another tool, with a line whose t is a string, a
    bool, NaN or null after each of its first 4000 samples: the bisection skips them (playing
    reports such a line when it is met) and lands where it would without them."""
    lines = [json.dumps({"format": "puppet-take", "version": 1, "joints": ["a", "b"], "units": "deg"})]
    for i in range(8000):
        lines.append(json.dumps({"t": i / 1000, "q": [i % 90, 1.5]}))
        if i < 4000:                     # the end clean: opening a take checks its last 64 KiB
            lines.append('{"t": %s, "q": [0, 0]}' % bad)
    lines.append(json.dumps({"end": True, "frames": 8000}))
    path = tmp_path / "bad.take.jsonl"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    data = path.read_bytes()
    first_at = data.index(json.dumps({"t": target, "q": [int(target * 1000) % 90, 1.5]}).encode())
    with TakeFile(path) as f:
        at = f.offset_at(target)
    assert (at == f.body or data[at - 1:at] == b"\n") and at <= first_at
    assert first_at - at <= (64 << 10) // 4 + 200


BAD_EVENTS = ['{"event": "marker", "t": %s, "label": "bad"}' % t
              for t in ("true", '"soon"', "NaN", "Infinity", "-Infinity", "1e999", "null")] + [
    '{"event": "swap", "t": 0.5, %s}' % f
    for f in ('"set": "", "shape": "o"', '"shape": "o"', '"set": 5, "shape": "o"',
              '"set": "mouth", "shape": ""', '"set": "mouth"', '"set": "mouth", "shape": 5')]


def test_a_long_takes_marker_and_swap_lines_that_are_not_ones_are_not_listed(tmp_path):
    """Opening a long take lists its markers and swaps from a scan of the file, not a reading
    of every line: a marker whose time is not a finite number, or a swap without a set or a
    shape, is none (reading through it says what is wrong with it, at its line)."""
    lines = [json.dumps(HEADER), '{"t": 0.0, "q": [1, 2, 3]}', *BAD_EVENTS,
             '{"event": "marker", "t": 0.25, "label": "cue"}',
             '{"event": "swap", "t": 0.75, "set": "mouth", "shape": "o"}']
    lines += [json.dumps({"t": 1.0 + k / 1000, "q": [k % 90, 2, 3], "pad": "x" * 40}) for k in range(2000)]
    path = tmp_path / "events.take.jsonl"
    path.write_text("\n".join(lines) + "\n")
    with TakeFile(path) as f:
        assert f.markers() == (Marker(0.25, "cue"),)
        assert [(e.t, e.set, e.shape) for e in f.swaps] == [(0.75, "mouth", "o")]
        with pytest.raises(TakeError, match=f"^{path}:3: marker t: "):
            for _ in f.blocks(f.offset_at(0.0)):
                pass


def test_a_headers_own_keys_are_never_taken_for_a_marker(tmp_path):
    """A header may carry any key a tool adds; one called "event" is not an event line."""
    head = dict(HEADER, event="marker", t=0.5, label="not a marker")
    lines = [json.dumps(head)] + [json.dumps({"t": k / 100, "q": [k, 2, 3]}) for k in range(100)]
    path = tmp_path / "header.take.jsonl"
    path.write_text("\n".join(lines) + "\n")
    with TakeFile(path) as f:
        assert f.markers() == () and f.swaps == ()
