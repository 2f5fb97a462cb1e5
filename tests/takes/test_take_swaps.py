"""Swap states in takes: recorded from the show's swap board as swap lines, read back into a
timeline, played back through the reader, rendered; the voice's sound kept beside the take
and muxed into an MP4."""
from __future__ import annotations

import json
import subprocess
import sys
import time
import wave
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from devices.reader import Reader
from devices.replay_source import ReplaySource
from devices.source import Sample
from devices.swap_channels import SwapBoard
from devices.voice_synth import sequence, write_wav
from shared import KID
from takes.audio import take_audio
from takes.format import Take
from takes.reader import read_take
from takes.recorder import Recorder
from takes.swap_track import SwapTrack
from takes.writer import TakeWriter, write_take


def lines(path):
    return [json.loads(x) for x in Path(path).read_text().splitlines()]


def test_a_recorder_writes_each_set_at_the_start_and_then_each_change(tmp_path):
    board = SwapBoard()
    board.set("eyes", "open")
    rec = Recorder(tmp_path / "a.take.jsonl", ["neck"], swaps=board)
    t0 = 100.0
    for k in range(10):
        if k == 4:
            board.set("mouth", "open")
        if k == 7:
            board.set("mouth", "closed")
            board.set("eyes", "closed")
        rec.on_sample(Sample(t0 + k / 100, k, ()), np.zeros(1))
    rec.close()
    events = [(o["t"], o["set"], o["shape"]) for o in lines(rec.path) if o.get("event") == "swap"]
    assert sorted(events) == [(0.0, "eyes", "open"), (0.04, "mouth", "open"), (0.07, "eyes", "closed"),
                              (0.07, "mouth", "closed")]
    take = read_take(rec.path)
    assert [(e.t, e.set, e.shape) for e in take.swaps] == events
    assert take.frames == 10 and not take.warnings


def test_a_take_without_swap_lines_reads_as_before(tmp_path):
    w = TakeWriter(tmp_path / "old.take.jsonl", ["neck"])
    w.sample(0.0, [1.0])
    w.marker("cue", 0.0)
    w.sample(0.01, [2.0])
    w.close()
    take = read_take(w.path)
    assert take.swaps == () and [m.label for m in take.markers] == ["cue"]
    assert SwapTrack(take.swaps).at(5.0) == {}


@pytest.mark.parametrize("line, words", [
    ('{"event": "swap", "t": "soon", "set": "mouth", "shape": "open"}', ["swap t"]),
    ('{"event": "swap", "t": 0.0, "set": 3, "shape": "open"}', ["swap set"]),
    ('{"event": "swap", "t": 0.0, "set": "mouth"}', ["swap shape"]),
])
def test_a_bad_swap_line_is_one_line_naming_file_and_line(tmp_path, line, words):
    from takes.errors import TakeError

    path = tmp_path / "bad.take.jsonl"
    path.write_text('{"format": "puppet-take", "version": 1, "joints": ["neck"], "units": "deg"}\n'
                    '{"t": 0.0, "q": [0.0]}\n' + line + "\n")
    with pytest.raises(TakeError, match=rf"{path.name}:3: {words[0]}"):
        read_take(path)


events = st.lists(st.tuples(st.floats(0, 10, allow_nan=False).map(lambda x: round(x, 4)),
                            st.sampled_from(["mouth", "eyes", "hand"]),
                            st.sampled_from(["a", "b", "c"])), max_size=30)


@settings(max_examples=40)
@given(events, st.lists(st.floats(-1, 11, allow_nan=False), min_size=1, max_size=20))
def test_the_timeline_gives_each_sets_last_shape_at_or_before_t(tmp_path_factory, evs, times):
    take = Take.from_arrays(["neck"], [0.0, 10.0], [[0.0], [1.0]], swaps=evs)
    path = tmp_path_factory.mktemp("t") / "x.take.jsonl"
    back = read_take(write_take(take, path))          # written and read, in order
    for track in (SwapTrack(take.swaps), SwapTrack(back.swaps)):
        at = track.at_times(times)
        for t, got in zip(times, at):
            want = {}
            for et, name, shape in sorted(evs, key=lambda e: e[0]):   # stable: file order at a tie
                if et <= t:
                    want[name] = shape
            assert got == want == track.at(t)


def test_a_replayed_take_puts_its_swaps_on_the_readers_board(tmp_path):
    t = np.arange(0, 0.6, 0.01)
    take = Take.from_arrays(["neck"], t, np.zeros((len(t), 1)),
                            swaps=[(0.0, "mouth", "closed"), (0.2, "mouth", "open"), (0.4, "mouth", "round")])
    replay = ReplaySource(take)
    reader = Reader(replay, replay.calibration)
    seen = []
    reader.taps.append(lambda s, a: seen.append(dict(reader.swaps.state)))
    with reader:
        deadline = time.monotonic() + 10
        while not replay.ended and time.monotonic() < deadline:
            time.sleep(0.02)
    shapes = [s.get("mouth") for s in seen]
    runs = [s for k, s in enumerate(shapes) if k == 0 or shapes[k - 1] != s]
    assert runs == ["closed", "open", "round"]
    assert shapes.index("open") == 20 and shapes.index("round") == 40   # at its sample, exactly
    assert reader.swaps.device_sets == {"mouth"}       # blinks and the voice leave it alone


def _record_with_voice(tmp_path, frames=150):
    """A headless live show (the mouse) with a WAV voice, recording from the start."""
    from devices.voice_input import WavVoice
    from puppet.draw.window import open_screen
    from puppet.show.inputs import MouseInput
    from puppet.show.live import LiveOptions, LiveShow
    from puppet.show.voice_link import VoiceLink
    from rig.character import Character

    x, _ = sequence([("closed", 0.3), ("open", 0.4), ("closed", 0.3), ("round", 0.4), ("closed", 0.3)])
    write_wav(tmp_path / "say.wav", x)
    kid = Character.load(KID)
    screen = open_screen((320, 360), headless=True)
    link = VoiceLink(WavVoice(tmp_path / "say.wav"))
    take = tmp_path / "show.take.jsonl"
    show = LiveShow(screen, kid, MouseInput(), LiveOptions(mapping="affine", fps=60, frames=frames,
                                                           record=str(take), hooks=(link,)))
    show.swaps.blinker.on = False
    try:
        link.voice.start()                # the saying from its start
        show.run()
    finally:
        said = show.close()
        link.close()
        screen.close()
    return take, said


def test_a_take_recorded_with_the_voice_keeps_its_mouth_and_its_sound(tmp_path):
    take_path, said = _record_with_voice(tmp_path)
    assert "show.take.jsonl" in said
    take = read_take(take_path)
    mouths = [e.shape for e in take.swaps if e.set == "mouth"]
    assert mouths[:3] == ["closed", "open", "closed"]          # the voice's shapes, in order
    wav = take_audio(take)
    assert wav == tmp_path / "show.wav" and take.header["audio"] == "show.wav"
    with wave.open(str(wav)) as w:
        seconds = w.getnframes() / w.getframerate()
    assert abs(seconds - take.duration) < 0.1                   # t = 0 is the take's first sample
    # the vowel's onset in the sound is where the take's mouth opens: never after it, and
    # before it by the analysis and at most a frame or so (the mouse's takes are written once
    # a frame, and frames are slow on a loaded machine)
    from devices.voice import read_wav
    x, rate = read_wav(wav)
    opened = next(e.t for e in take.swaps if e.set == "mouth" and e.shape == "open")
    onset = np.flatnonzero(np.abs(x) > 0.05)[0] / rate
    assert onset - 0.02 <= opened <= onset + 0.25, (onset, opened)
    assert np.abs(x[int((onset + 0.02) * rate):int((onset + 0.3) * rate)]).max() > 0.1


def test_render_to_mp4_carries_the_takes_sound_and_its_mouth(tmp_path):
    import imageio_ffmpeg

    take_path, _ = _record_with_voice(tmp_path, frames=90)
    out = tmp_path / "show.mp4"
    r = subprocess.run([sys.executable, "-m", "puppet", "render", str(take_path), "--out", str(out),
                        "--size", "320x180", "--fps", "30"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "with the sound of show.wav" in r.stdout
    probe = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-i", str(out)], capture_output=True, text=True)
    assert "Audio: aac" in probe.stderr and "Video: h264" in probe.stderr
    pngs = tmp_path / "frames"
    r = subprocess.run([sys.executable, "-m", "puppet", "render", str(take_path), "--out", str(pngs),
                        "--size", "320x360", "--fps", "30"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    take = read_take(take_path)
    opened = next(e.t for e in take.swaps if e.set == "mouth" and e.shape == "open")
    closed = next(e.t for e in take.swaps if e.set == "mouth" and e.shape == "closed" and e.t > opened)
    import pygame
    before = pygame.surfarray.array3d(pygame.image.load(str(pngs / f"frame_{int(opened * 30) - 1:05d}.png")))
    during = pygame.surfarray.array3d(pygame.image.load(str(pngs / f"frame_{int((opened + closed) * 15):05d}.png")))
    assert (np.abs(before.astype(int) - during).sum(axis=2) > 30).sum() > 20   # the mouth opened


def test_a_take_whose_sound_is_missing_renders_without_it_and_says_so(tmp_path):
    take_path, _ = _record_with_voice(tmp_path, frames=30)
    (tmp_path / "show.wav").unlink()
    r = subprocess.run([sys.executable, "-m", "puppet", "render", str(take_path), "--out",
                        str(tmp_path / "x.gif"), "--size", "160x90"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "sound 'show.wav' is not beside it" in r.stderr
    r = subprocess.run([sys.executable, "-m", "puppet", "check", str(take_path)], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0 and "swap lines (eyes, mouth), its sound show.wav (missing)" in r.stdout
