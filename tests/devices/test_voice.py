"""The mouth from the voice: synthesized vowels (no outside recording) read from WAV files,
classified into the kid's mouth shapes, played in beside a headless live show."""
import itertools
import subprocess
import sys
import time
import wave

import numpy as np
import pytest

from devices.voice import HOP_S, VoiceError, read_wav, shapes_of
from devices.voice_input import WavVoice
from devices.voice_synth import sequence, write_wav
from shared import KID, wait_until

SAYING = [("closed", 0.3), ("open", 0.4), ("closed", 0.2), ("wide", 0.4), ("closed", 0.2),
          ("round", 0.4), ("closed", 0.3), ("wide", 0.3), ("open", 0.3), ("round", 0.3), ("closed", 0.2)]


@pytest.fixture(scope="module")
def saying():
    return sequence(SAYING)


@pytest.mark.parametrize("rate", [16000, 44100])
def test_each_vowel_gets_its_mouth_and_silence_closes_it(rate):
    x, onsets = sequence(SAYING, rate)
    shapes = shapes_of(x, rate)
    runs = [k for k, _ in itertools.groupby(shapes)]
    assert runs == [s for s, _ in SAYING]               # every vowel, in order, no chatter
    hop = HOP_S
    for (t, shape), (t_next, _) in zip(onsets, onsets[1:] + [(len(x) / rate, None)]):
        middle = shapes[int((t + t_next) / 2 / hop)]
        assert middle == shape


def test_the_mouth_follows_an_onset_within_30_ms(saying):
    x, onsets = saying
    shapes = shapes_of(x, 16000)
    for t, shape in onsets[1:]:
        k = int(round(t / HOP_S))
        assert shape in shapes[k:k + int(round(0.030 / HOP_S))], (t, shape, shapes[k - 1:k + 8])


def test_a_wav_round_trips_with_its_rate(tmp_path, saying):
    f = tmp_path / "say.wav"
    write_wav(f, saying[0])
    x, rate = read_wav(f)
    assert rate == 16000 and len(x) == len(saying[0])
    assert np.abs(x - saying[0]).max() < 1e-4


def wav_at(path, rate, width=2):
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(width)
        w.setframerate(rate)
        w.writeframes(b"\0" * width * 100)
    return path


def text_file(path):
    path.write_text("not audio")
    return path


@pytest.mark.parametrize("make, words", [
    (lambda d: text_file(d / "x.wav"), ["x.wav", "not a PCM WAV file"]),
    (lambda d: wav_at(d / "odd.wav", 12345), ["odd.wav", "sample rate 12345 Hz"]),
    (lambda d: wav_at(d / "deep.wav", 16000, 3), ["deep.wav", "24-bit"]),
    (lambda d: d / "none.wav", ["none.wav", "no such file"]),
])
def test_a_wav_puppet_cannot_use_is_one_line_and_status_2(tmp_path, make, words):
    f = make(tmp_path)
    with pytest.raises(VoiceError):
        read_wav(f)
    r = subprocess.run([sys.executable, "-m", "puppet", "live", "--device", "mouse", "--headless",
                        "--frames", "3", "--voice", str(f)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    for w in words:
        assert w in lines[0]


def test_no_input_device_is_one_line_and_status_2():
    try:
        import sounddevice as sd
        sd.query_devices(kind="input")
        pytest.skip("this machine has an audio input device")
    except Exception:
        pass
    r = subprocess.run([sys.executable, "-m", "puppet", "live", "--device", "mouse", "--headless",
                        "--frames", "3", "--voice"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "--voice" in lines[0] and "input" in lines[0]


def test_a_voice_that_ends_closes_the_mouth_and_says_so(tmp_path):
    x, _ = sequence([("open", 0.15)])
    write_wav(tmp_path / "a.wav", x)
    v = WavVoice(tmp_path / "a.wav", loop=False).start()
    v._thread.join(10.0)
    assert v.changes >= 1                                 # it opened...
    assert v.shape == "closed" and v.fault                # ...and closed when the sound went


def test_the_live_show_mouth_follows_the_voice(tmp_path):
    import pygame

    from puppet.draw.window import open_screen
    from puppet.show.inputs import MouseInput
    from puppet.show.live import LiveOptions, LiveShow
    from puppet.show.voice_link import VoiceLink
    from rig.character import Character

    # the vowel held far longer than the test runs: the HUD line, read after the frame that
    # showed it, is still about that vowel (with a short one coming round, a test thread
    # preempted between the two on a loaded machine read the silence after it)
    x, _ = sequence([("closed", 0.1), ("wide", 30.0)])
    write_wav(tmp_path / "e.wav", x)
    kid = Character.load(KID)
    screen = open_screen((320, 360), headless=True)
    link = VoiceLink(WavVoice(tmp_path / "e.wav").start())
    show = LiveShow(screen, kid, MouseInput(), LiveOptions(mapping="affine", hooks=(link,)))
    show.swaps.blinker.on = False
    wide = kid.pose({}, {"mouth": "wide"}).uv

    def shows_wide() -> bool:
        show.step()
        return np.array_equal(show.mesh.uv, wide)

    try:
        wait_until(shows_wide, limit=20.0)            # frame after frame until the vowel comes
        assert "mouth wide" in link.hud_line()
    finally:
        link.close()
        screen.close()
        pygame.event.clear()


def test_a_microphone_lost_mid_show_closes_the_mouth_and_the_show_goes_on():
    """No microphone can come and go here (PortAudio and a device are absent), so this drives
    the boundary puppet owns: a live input fed blocks as PortAudio's callback feeds them, with
    the microphone's own stall time, then fed nothing (an unplugged USB microphone stops
    calling back), then fed again; and the stream's finished callback, as PortAudio calls it."""
    import threading

    import pygame

    from devices.voice_input import MicrophoneVoice, VoiceInput
    from puppet.draw.window import open_screen
    from puppet.show.hud import hud_lines
    from puppet.show.inputs import MouseInput
    from puppet.show.live import LiveOptions, LiveShow
    from puppet.show.voice_link import VoiceLink
    from rig.character import Character

    x, _ = sequence([("open", 2.0)])
    mic = VoiceInput(16000)
    mic.stall_s, mic.name = MicrophoneVoice.stall_s, "voice: microphone"
    talking = threading.Event()
    talking.set()
    done = threading.Event()

    def callbacks():                      # what PortAudio's thread does while a device is there
        at, block = 0, 80
        while not done.is_set():
            if talking.is_set():
                mic.feed(x[at:at + block], time.monotonic())
                at = (at + block) % (len(x) - block)
            time.sleep(block / 16000)

    feeder = threading.Thread(target=callbacks, daemon=True)
    feeder.start()
    kid = Character.load(KID)
    screen = open_screen((320, 360), headless=True)
    link = VoiceLink(mic)
    show = LiveShow(screen, kid, MouseInput(), LiveOptions(mapping="affine", hooks=(link,)))
    show.swaps.blinker.on = False
    opened, closed = kid.pose({}, {"mouth": "open"}).uv, kid.pose().uv

    def until(pred, limit=10.0):
        deadline = time.monotonic() + limit
        while time.monotonic() < deadline:
            show.step()
            if pred():
                return True
            time.sleep(0.01)
        return False

    try:
        assert until(lambda: show.mesh.uv is opened)
        talking.clear()                                   # unplugged
        assert until(lambda: show.mesh.uv is closed)
        assert mic.fault and "nothing heard for 0.5 s" in " ".join(hud_lines(show))
        assert "swaps: mouth closed, eyes open" in hud_lines(show)
        frames = show.frames
        assert until(lambda: show.frames > frames + 10)   # the show goes on
        talking.set()                                     # plugged back in
        assert until(lambda: show.mesh.uv is opened) and mic.fault is None
        mic.ended()                                       # PortAudio: the stream is finished
        talking.clear()
        assert until(lambda: show.mesh.uv is closed)
        assert "the input device went away: mouth closed" in link.hud_line()
    finally:
        done.set()
        feeder.join(2)
        show.close()
        screen.close()
        pygame.event.clear()
