"""Automatic blinks: every 2-6 s at random, briefly, switchable, and never over a channel."""

import numpy as np

from puppet.show.blinks import Blinker, SwapChoice
from rig.character import Character
from shared import KID


def blink_starts(blinker, seconds, dt=0.01):
    t = np.arange(0.0, seconds, dt)
    shut = np.array([blinker.shape(x) == "closed" for x in t])
    starts = t[1:][shut[1:] & ~shut[:-1]]
    return t, shut, starts


def test_blinks_come_every_two_to_six_seconds_and_are_brief():
    t, shut, starts = blink_starts(Blinker(seed=3), 120.0)
    gaps = np.diff(starts)
    assert len(starts) >= 120 / 6 - 1
    assert gaps.min() >= 2.0 and gaps.max() <= 6.0 + 0.15 + 0.02
    assert gaps.std() > 0.3                               # not a metronome
    assert 0.01 < shut.mean() < 0.15 / 2.0 + 0.01


def test_blinks_can_be_switched_off_and_on():
    b = Blinker(seed=1)
    b.toggle()
    _, shut, _ = blink_starts(b, 20.0)
    assert not shut.any()
    b.toggle()
    assert b.on


def test_a_channel_on_the_eyes_wins_over_the_blink():
    kid = Character.load(KID)
    choice = SwapChoice(kid, seed=2)
    t = np.arange(0.0, 30.0, 0.01)
    assert any(choice.choice(x).get("eyes") == "closed" for x in t)
    choice.board.set("eyes", "open", device=True)       # an armature's button, a take
    assert all(choice.choice(x)["eyes"] == "open" for x in t)
    assert kid.pose({}, choice.choice(1.0)).uv is kid.pose().uv


def test_the_live_show_blinks_and_b_switches_it_off():
    import pygame

    from puppet.draw.window import open_screen
    from puppet.show.inputs import MouseInput
    from puppet.show.live import LiveOptions, LiveShow

    kid = Character.load(KID)
    screen = open_screen((320, 360), headless=True)
    source = MouseInput()
    try:
        show = LiveShow(screen, kid, source, LiveOptions(mapping="affine"))
        import time
        show.swaps.blinker._next = time.monotonic()     # due now: the next frame blinks
        show.step()
        np.testing.assert_array_equal(show.mesh.uv, kid.pose({}, {"eyes": "closed"}).uv)
        pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_b, unicode="b", mod=0))
        show.step()
        assert not show.swaps.blinker.on
        np.testing.assert_array_equal(show.mesh.uv, kid.pose().uv)
    finally:
        source.close()
        screen.close()
