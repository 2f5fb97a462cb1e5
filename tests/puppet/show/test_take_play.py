"""`puppet play`: the live window driven by a take — headless to a screenshot, a player's
keys on the take itself, the joints that do not match named once."""
import time
from pathlib import Path

import numpy as np
import pygame
import pytest
from PIL import Image

from devices.reader import Reader
from devices.replay_source import ReplaySource
from puppet.cli import main
from puppet.draw.window import open_screen
from puppet.show.live import LiveOptions
from puppet.show.play import PlayInput, PlayShow
from rig.character import Character
from shared import KID, ROOT
from takes.format import Take
from takes.writer import write_take

DEMO = ROOT / "config" / "characters" / "kid" / "demo.take.jsonl"


def held(tmp_path, name, **angles):
    """A take that holds one pose for 0.2 s."""
    joints = list(angles) or ["waist"]
    q = [[angles.get(j, 0.0) for j in joints]] * 3
    return write_take(Take.from_arrays(joints, [0.0, 0.1, 0.2], q, character="kid"),
                      tmp_path / f"{name}.take.jsonl")


def shot(tmp_path, take, *extra):
    png = tmp_path / (Path(take).name + ".png")
    assert main(["play", str(take), "--headless", "--size", "640x720", "--screenshot", str(png),
                 *extra]) == 0
    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def test_headless_play_shows_the_takes_pose(tmp_path, capsys):
    rest = shot(tmp_path, held(tmp_path, "rest", elbow_l=0.0))
    bent = shot(tmp_path, held(tmp_path, "bent", elbow_l=90.0))
    out = capsys.readouterr()
    assert "wrote" in out.out and "3 samples of the take" in out.out
    changed = np.any(rest != bent, axis=-1)
    changed[:200] = False                              # the HUD's lines: the take's name, rates
    _, xs = np.nonzero(changed)
    assert changed.sum() > 500 and xs.min() > 320     # only the character's left arm moved


def test_a_looping_take_plays_one_pass_headless(tmp_path, capsys):
    shot(tmp_path, DEMO, "--speed", "8")
    out = capsys.readouterr().out
    assert "samples of the take" in out
    samples = int(out.split("frames headless, ")[1].split()[0])
    assert samples > 400                               # one pass came round: a loop take


def test_joints_that_do_not_match_are_named_once(tmp_path, capsys):
    take = write_take(Take.from_arrays(["elbow_l", "tail"], [0, 0.1], [[1, 2], [3, 4]]),
                      tmp_path / "odd.take.jsonl")
    shot(tmp_path, take, "--frames", "2")
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "tail" in err[0] and "waist" in err[0]


def test_a_file_that_is_not_a_take_is_one_line_and_status_2(tmp_path, capsys):
    bad = tmp_path / "notes.take.jsonl"
    bad.write_text("shopping list\n")
    assert main(["play", str(bad), "--headless"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{bad}:1: not a puppet take" in err


@pytest.fixture
def player():
    # the take plays from the reader's start, while the screen and the character are still
    # being set up: ten minutes of it, so the test's seeks never meet its end on a loaded
    # machine (a 10 s take was past 5 s by the time Space paused it, and Right stopped short)
    n = 60_000
    take = Take.from_arrays(["elbow_l"], np.arange(n) * 0.01, np.arange(n)[:, None] * 0.001)
    replay = ReplaySource(take)
    source = PlayInput(Reader(replay, replay.calibration).start(), replay)
    screen = open_screen((320, 240), headless=True)
    show = PlayShow(screen, Character.load(KID), source, LiveOptions(fps=60.0, frames=1))
    yield show, replay
    show.close()
    source.close()
    screen.close()


def test_the_keys_steer_the_take(player):
    show, replay = player
    show.key(pygame.K_SPACE)
    assert replay.paused and "paused" in show.drive.name
    here = replay.position                                # paused: it stays there
    show.key(pygame.K_RIGHT)
    assert replay.position == pytest.approx(here + 5.0)
    show.key(pygame.K_LEFT)
    assert replay.position == pytest.approx(here)
    show.key(pygame.K_HOME)
    assert replay.position == 0.0
    show.key(pygame.K_RIGHTBRACKET)
    show.key(pygame.K_RIGHTBRACKET)
    assert replay.speed == 4.0
    for _ in range(10):
        show.key(pygame.K_LEFTBRACKET)
    assert replay.speed == 0.125                          # no slower than that
    show.key(pygame.K_SPACE)
    assert not replay.paused
    show.step()                                           # and the window draws on
    assert show.frames == 1


class LateBus:
    """The pose bus of a take whose end comes while a frame is being drawn: the frame takes
    the pose only once the reader thread has reached the end (how a loaded machine may
    interleave the two threads, made certain)."""

    def __init__(self, bus, replay):
        self.bus, self.replay = bus, replay

    def latest(self):
        while not self.replay.ended:
            time.sleep(0.005)
        return self.bus.latest()


def headless_end(tmp_path, name, end_mid_frame):
    """The screenshot a headless `puppet play` of a short held pose ends on."""
    take = Take.from_arrays(["elbow_l"], [0.0, 0.5, 1.0], [[90.0]] * 3)
    replay = ReplaySource(take)
    source = PlayInput(Reader(replay, replay.calibration).start(), replay)
    screen = open_screen((640, 720), headless=True)
    png = tmp_path / f"{name}.png"
    try:
        show = PlayShow(screen, Character.load(KID), source,
                        LiveOptions(fps=60.0, screenshot=png), stop_at_end=True)
        show.show_hud = False
        replay.seek(0.0)                              # from the start now that the window is up
        while source.bus.latest()[2] == 0:
            time.sleep(0.005)
        if end_mid_frame:
            assert not replay.ended                   # the frame starts before the end
            source.bus = LateBus(source.bus, replay)
        else:
            while not replay.ended:
                time.sleep(0.005)
        show.run()
        show.close()
    finally:
        source.close()
        screen.close()
    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def test_the_last_frame_is_the_same_wherever_the_take_ends(tmp_path):
    # the end reached during a frame or before it: the same picture (no banner in one only)
    mid = headless_end(tmp_path, "mid", end_mid_frame=True)
    before = headless_end(tmp_path, "before", end_mid_frame=False)
    assert np.array_equal(mid, before)


@pytest.fixture
def marked_player(tmp_path):
    """A 20 s take file with a marker every 3 s, read as it plays (a TakeFile)."""
    from puppet.bench.long_take import write_long_take
    from takes.reader import TakeFile

    path = write_long_take(tmp_path / "show.take.jsonl", 20.0, marker_every=3.0)
    replay = ReplaySource(TakeFile(path))
    source = PlayInput(Reader(replay, replay.calibration).start(), replay)
    screen = open_screen((320, 240), headless=True)
    show = PlayShow(screen, Character.load(KID), source, LiveOptions(fps=60.0, frames=1))
    deadline = time.monotonic() + 30
    while show.markers.found is None and time.monotonic() < deadline:
        time.sleep(0.01)                  # found in a thread of their own
    replay.pause()
    replay.seek(0.0)
    yield show, replay, path
    show.close()
    source.close()
    screen.close()


def test_page_down_and_up_go_from_marker_to_marker(marked_player):
    show, replay, _ = marked_player
    assert [m.label for m in show.markers.found] == [f"cue {k}" for k in range(1, 7)]
    show.key(pygame.K_PAGEDOWN)
    assert replay.position == pytest.approx(3.0, abs=1e-3)
    show.key(pygame.K_PAGEDOWN)
    assert replay.position == pytest.approx(6.0, abs=1e-3)
    show.key(pygame.K_PAGEUP)                 # right at one: the one before
    assert replay.position == pytest.approx(3.0, abs=1e-3)
    replay.seek(19.0)
    show.key(pygame.K_PAGEDOWN)               # none after: it stays, and says so
    assert replay.position == pytest.approx(19.0)


def test_play_at_a_marker_starts_there(tmp_path, capsys):
    from puppet.bench.long_take import write_long_take

    take = write_long_take(tmp_path / "show.take.jsonl", 10.0, marker_every=4.0)
    assert main(["play", str(take), "--headless", "--frames", "1", "--at", "cue 2",
                 "--character", str(KID)]) == 0
    assert main(["play", str(take), "--headless", "--frames", "1", "--at", "cue 9"]) == 2
    err = capsys.readouterr().err
    assert f"--at 'cue 9': no such marker in {take}; its markers: cue 1, cue 2" in err


def test_a_long_take_with_a_bad_line_plays_up_to_it_then_says_which(tmp_path, capsys, monkeypatch):
    """A long take is not read whole before it plays: a broken line is met as it plays."""
    import json

    from puppet.bench.long_take import write_long_take

    monkeypatch.setattr("takes.feed.CHECK_WHOLE", 0)
    path = write_long_take(tmp_path / "show.take.jsonl", 2.0, marker_every=0)
    lines = path.read_bytes().split(b"\n")
    broken = json.loads(lines[1001])
    broken["raw"][3] = 1.5
    lines[1001] = json.dumps(broken).encode()
    path.write_bytes(b"\n".join(lines))
    assert main(["play", str(path), "--headless", "--speed", "8", "--character", str(KID)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == f"puppet play: {path}:1002: raw: expected whole numbers, got 1.5"
