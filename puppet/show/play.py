"""The window of `puppet play`: the live show (puppet.show.live.LiveShow) with a player's keys —
Space pauses the take itself, Left/Right seek 5 s, Home goes back to the start, Page Down
and Page Up go to the next and the previous marker, [ and ] halve and double the speed —
and the playback's place in the HUD."""
from __future__ import annotations

import threading

from puppet.show.inputs import ReaderInput
from puppet.show.live import LiveShow

SEEK_S = 5.0
SPEEDS = (0.125, 8.0)          # what [ and ] may reach
BACK_TO_PREVIOUS = 1.0         # s: Page Up within this of a marker goes to the one before


class Markers:
    """A take's markers, found in a thread of their own for a take read as it plays (the
    scan reads the file once: a second or so for an hour's take) so the first frame does
    not wait for them. `found` is None until then."""

    def __init__(self, take) -> None:
        from takes.reader import TakeFile

        self.found = None if isinstance(take, TakeFile) else take.markers
        if self.found is None:
            threading.Thread(target=self._scan, args=(take,), name="puppet-markers",
                             daemon=True).start()

    def _scan(self, take) -> None:
        try:
            self.found = take.markers()
        except Exception:             # the file went away: no markers to go to
            self.found = ()

    def after(self, t: float):
        return next((m for m in self.found or () if m.t > t + 1e-6), None)

    def before(self, t: float):
        earlier = [m for m in self.found or () if m.t < t - BACK_TO_PREVIOUS]
        return earlier[-1] if earlier else None


class PlayInput(ReaderInput):
    """The take's reader, named in the HUD with where the playback is."""

    def __init__(self, reader, replay) -> None:
        super().__init__(f"play {replay.take.name()}", reader)
        self.replay = replay

    @property
    def name(self) -> str:
        r = self.replay
        state = " paused" if r.paused else (" end" if r.ended else "")
        return (f"play {r.take.name()}  {r.position:5.1f} / {r.take.duration:.1f} s"
                f"  x{r.speed:g}{' loop' if r.loop else ''}{state}")

    @name.setter
    def name(self, value) -> None:      # ReaderInput sets it; the property says it better
        pass


class PlayShow(LiveShow):
    """LiveShow with the keys of a player: the take itself pauses, seeks and changes speed."""

    def __init__(self, screen, character, drive: PlayInput, options,
                 stop_at_end: bool = False) -> None:
        super().__init__(screen, character, drive, options)
        self.replay = drive.replay
        self.markers = Markers(self.replay.take)
        self.stop_at_end = stop_at_end
        self._said_end = False

    def step(self, paced: bool = False) -> None:
        r = self.replay
        if self.stop_at_end and (r.ended or r.passes > 0):
            self.running = False        # this frame is the last: it shows the take's end
        super().step(paced)
        # Stopping at the end (headless), the last frame shows the take's last pose and
        # nothing else: the reader thread reaches the end at any point of a frame, so a
        # banner would make the same take's screenshot differ from run to run.
        if self.replay.ended and not self._said_end and not self.stop_at_end:
            self._said_end = True
            self.say("end of the take: Home plays it again, Q quits")

    def key(self, key: int, text: str = "") -> None:
        import pygame

        r = self.replay
        if key == pygame.K_SPACE:
            (r.resume if r.paused else r.pause)()
            self.say("paused" if r.paused else "playing")
        elif key in (pygame.K_LEFT, pygame.K_RIGHT):
            r.seek(r.position + (SEEK_S if key == pygame.K_RIGHT else -SEEK_S))
            self._seeked()
        elif key == pygame.K_HOME:
            r.seek(0.0)
            self._seeked()
        elif key in (pygame.K_PAGEDOWN, pygame.K_PAGEUP):
            self.to_marker(forward=key == pygame.K_PAGEDOWN)
        elif key in (pygame.K_LEFTBRACKET, pygame.K_RIGHTBRACKET):
            factor = 2.0 if key == pygame.K_RIGHTBRACKET else 0.5
            r.speed = min(max(r.speed * factor, SPEEDS[0]), SPEEDS[1])
            self.say(f"speed x{r.speed:g}")
        else:
            super().key(key, text)

    def to_marker(self, forward: bool) -> None:
        """To the next marker after where the take is (or the one before)."""
        if self.markers.found is None:
            self.say("finding the markers…")
            return
        pos = self.replay.position
        m = self.markers.after(pos) if forward else self.markers.before(pos)
        if m is None:
            self.say(f"no marker {'after' if forward else 'before'} {pos:.1f} s"
                     if self.markers.found else "the take has no markers")
            return
        self.replay.seek(m.t)
        self._said_end = False
        self.say(f"{m.label} at {m.t:.1f} s")

    def _seeked(self) -> None:
        self._said_end = False
        self.say(f"at {self.replay.position:.1f} s")
