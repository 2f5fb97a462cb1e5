"""The live loop: the newest pose from the device, posed, drawn, presented — at display rate.

Each frame takes the PoseBus's latest (angles, arrival time, seq), takes the angles to the
character's joint order (rig.joint_map, matched once when the drive meets the character),
lays the mouse's joints over them, poses the character, draws it and the overlays, and
presents. The latency shown is from
a sample's arrival to the moment the first frame that shows it has been presented."""
from __future__ import annotations

import sys
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

from puppet.draw import BACKGROUND
from puppet.draw.renderer import CharacterRenderer
from puppet.draw.triangles import MAPPINGS
from puppet.draw.view import View
from puppet.show.blinks import SwapChoice
from puppet.show.hud import HELP_LINES, hud_lines
from puppet.show.meters import Percentiles, Rate
from puppet.show.mouse import MouseRig
from puppet.show.overlays import TextPanel, draw_skeleton
from puppet.show.pacing import FramePacer, frame_priority
from puppet.show.record import LiveRecorder
from puppet.show.tweaks import RodTweaks
from rig.joint_map import JointMap

HUD_EVERY = 0.25            # s between HUD text updates (text rendering is not free)
STATUS_FOR = 2.5            # s a status line stays up
NEWS_SHOWN = 3              # the device's latest messages in the HUD


@dataclass
class LiveOptions:
    mapping: str = "bilinear"
    fps: float | None = None          # None: the display's vsync paces the loop (or its
                                      # refresh rate, where there is no vsync)
    frames: int | None = None         # stop after this many frames
    screenshot: Path | None = None    # the last frame, as PNG
    record: str | None = None         # a take file to record into from the start
    background: tuple = BACKGROUND    # RGB(A) behind the puppet (--background: a key colour)
    hooks: tuple = ()                 # puppet.osc links: before_frame(show), shown(angles), hud_line()


class LiveShow:
    def __init__(self, screen, character, drive, options: LiveOptions, drawer=None) -> None:
        """`drawer`: the character's CharacterRenderer on this screen, when it was made
        beforehand (while the device opened)."""
        self.screen, self.drive, self.options = screen, drive, options
        self.tweaks = RodTweaks(character)
        self.drawer = drawer or CharacterRenderer(screen.renderer, screen.window, character, options.mapping)
        self.mouse = MouseRig(character, self.drawer.alpha, virtual=drive.virtual)
        self.joints = JointMap(drive.bus.joints, character.joint_names)
        self.hud = TextPanel(screen.renderer, 18)
        self.help = TextPanel(screen.renderer, 20)
        self.status = TextPanel(screen.renderer, 22, (255, 236, 150))
        self.help.set(HELP_LINES)
        self.show_hud, self.show_skeleton, self.show_help, self.paused = True, False, False, False
        self.running = True
        self._fullscreen = screen.fullscreen
        self.latency, self.frame_ms = Percentiles(), Percentiles(240)
        self.fps = Rate()
        self.frames = 0
        self.news: deque[str] = deque(maxlen=NEWS_SHOWN)     # what the device said, newest last
        self.mesh = character.pose()
        self.swaps = SwapChoice(character, drive.swaps)   # the device's swaps, the voice, blinks
        voice = next((h.voice for h in options.hooks if hasattr(h, "voice")), None)
        self.recorder = LiveRecorder(drive, character, options.record, voice)
        if options.record:
            self.recorder.start()                     # TakeError: the file cannot be made
        self.hooks = tuple(options.hooks)
        self._held = self.drive.bus.latest()
        self._last_seq = self._held[2]
        self._status_until = 0.0
        self._hud_due = 0.0
        self.pacer = self.make_pacer()
        self.relayout()

    @property
    def character(self):
        return self.tweaks.character

    # -- the loop ---------------------------------------------------------------------------

    def run(self) -> int:
        # The device's reader thread runs Python too: hand the interpreter lock back and
        # forth every 1 ms rather than every 5, so neither the frame nor a sample waits long.
        sys.setswitchinterval(0.001)
        with frame_priority():
            while self.running:
                self.step(paced=True)
                if self.options.frames is not None and self.frames >= self.options.frames:
                    break
        return 0

    def make_pacer(self) -> FramePacer:
        """The display's vsync paces present(); --fps (or no vsync) the loop's own deadlines."""
        fps = self.options.fps or (None if self.screen.vsync else self.screen.refresh_rate())
        return FramePacer(1.0 / (fps or self.screen.refresh_rate()), vsync=fps is None)

    def step(self, paced: bool = False) -> None:
        """One frame; `paced`: started as late as it can be and still make the next refresh
        (puppet.show.pacing), so the pose, the mouth and the mouse it shows are the newest."""
        import pygame

        self.prepare_overlays()          # text is slow to draw: before the frame's clock starts
        if paced:
            bus = self.drive.bus
            self.pacer.wait(None if self.paused else lambda t: bus.wait_newer(bus.latest()[2], t))
        t0 = time.monotonic()
        for event in pygame.event.get():
            self.handle(event)
        for hook in self.hooks:
            hook.before_frame(self)
        ren = self.screen.renderer
        ren.draw_color = self.options.background
        ren.clear()
        if not self.paused:
            self._held = self.drive.bus.latest()      # as late as possible: the newest pose
        device_angles, t_arrival, seq = self._held
        angles = self.mouse.apply(self.joints.map(device_angles))
        self.mesh = self.character.pose(angles, self.swaps.choice(time.monotonic()))
        self.recorder.frame(angles)                   # only when no device thread records
        for hook in self.hooks:
            hook.shown(angles)
        self.drawer.draw(self.mesh, self.view)
        self.draw_overlays()
        last = not self.running or (self.options.frames is not None
                                    and self.frames + 1 >= self.options.frames)
        if last and self.options.screenshot is not None:
            self.save_screenshot(self.options.screenshot)
        self.screen.finish()           # the drawing done: present() then only waits and shows
        t_call = time.monotonic()
        self.screen.present()          # the reader thread runs while it waits for vsync
        now = time.monotonic()
        if paced:
            self.pacer.done(t0, t_call, now)
        if seq != self._last_seq and t_arrival > 0:
            self.latency.add(now - t_arrival)
            self._last_seq = seq
        self.frame_ms.add((now - t0) * 1e3)
        self.fps.tick()
        self.frames += 1

    def take_news(self) -> None:
        """The device's messages: each once on the terminal, the latest few in the HUD."""
        for line in self.drive.take_news():
            print(f"puppet live: {self.drive.name}: {line}", file=sys.stderr, flush=True)
            self.news.append(line)

    def prepare_overlays(self) -> None:
        self.take_news()
        now = time.monotonic()
        if self.show_hud and now >= self._hud_due:
            self.hud.set(hud_lines(self))
            self._hud_due = now + HUD_EVERY

    def draw_overlays(self) -> None:
        ren = self.screen.renderer
        if self.show_skeleton:
            draw_skeleton(ren, self.character.layout, self.mesh, self.view)
        if self.show_hud:
            self.hud.draw(8, 8)
        w, h = self.screen.output_size()
        if self.show_help:
            self.help.draw(w // 2, h // 2, "center")
        if time.monotonic() < self._status_until:
            self.status.draw(w // 2, h - 12, "midbottom")

    def save_screenshot(self, path) -> None:
        import pygame

        pygame.image.save(self.screen.renderer.to_surface(), str(path))

    def say(self, text: str) -> None:
        self.status.set([text])
        self._status_until = time.monotonic() + STATUS_FOR

    def relayout(self) -> None:
        self.view = View.fit(self.character.picture_size, self.screen.output_size())
        win, out = self.screen.size, self.screen.output_size()
        self._px = (out[0] / max(win[0], 1), out[1] / max(win[1], 1))   # high-DPI screens

    def close(self) -> str | None:
        """Release the texture; finish a recording (returns what became of it)."""
        self.drawer.close()
        return self.recorder.close()

    # -- input ----------------------------------------------------------------------------

    def handle(self, event) -> None:
        import pygame

        if event.type == pygame.QUIT:
            self.running = False
        elif event.type == pygame.KEYDOWN:
            self.key(event.key, getattr(event, "unicode", ""))
        elif event.type == pygame.MOUSEBUTTONDOWN and event.button == 1:
            self.mouse.press(self._image_point(event.pos), self.mesh)
        elif event.type == pygame.MOUSEMOTION and self.mouse.dragging:
            self.mouse.move(self._image_point(event.pos), self.mesh)
        elif event.type == pygame.MOUSEBUTTONUP and event.button == 1:
            self.mouse.release()
        elif event.type in (pygame.WINDOWRESIZED, pygame.WINDOWSIZECHANGED):
            self.relayout()

    def _image_point(self, pos):
        return self.view.to_image((pos[0] * self._px[0], pos[1] * self._px[1]))

    def key(self, key: int, text: str = "") -> None:
        import pygame

        if key in (pygame.K_ESCAPE, pygame.K_q):
            self.running = False
        elif text == "?" or key == pygame.K_F1:
            self.show_help = not self.show_help
        elif key == pygame.K_h:
            self.show_hud = not self.show_hud
        elif key == pygame.K_k:
            self.show_skeleton = not self.show_skeleton
        elif key == pygame.K_SPACE:
            self.paused = not self.paused
            self.say("paused: the puppet holds its pose" if self.paused else "live")
        elif key == pygame.K_f:
            self.toggle_fullscreen()
        elif key == pygame.K_r:
            self.say(self.recorder.toggle())
        elif key == pygame.K_n:
            self.say(self.recorder.marker())
        elif key == pygame.K_m:
            mapping = MAPPINGS[(MAPPINGS.index(self.drawer.mapping) + 1) % len(MAPPINGS)]
            self.drawer.set_mapping(mapping)
            self.say(f"texture mapping: {mapping}")
        elif key == pygame.K_b:
            self.say(self.swaps.blinker.toggle())
        elif key == pygame.K_0:
            self.mouse.reset()
            self.on_tweak(self.tweaks.reset())
        elif text and text.isalpha():
            line = self.tweaks.press(text.lower())
            if line is not None:
                self.on_tweak(line)

    def set_character(self, character) -> None:
        """Another character, without restarting (show control): its texture, rods, mouse."""
        mapping = self.drawer.mapping
        self.drawer.close()
        self.tweaks = RodTweaks(character)
        self.drawer = CharacterRenderer(self.screen.renderer, self.screen.window, character, mapping)
        self.mouse = MouseRig(character, self.drawer.alpha, virtual=self.drive.virtual)
        self.joints = JointMap(self.drive.bus.joints, character.joint_names)
        self.recorder.character = character           # names the takes started from now on
        self.mesh = character.pose()
        blinking = self.swaps.blinker.on
        self.swaps = SwapChoice(character, self.drive.swaps)
        self.swaps.blinker.on = blinking
        self.relayout()

    def on_tweak(self, line: str) -> None:
        """After a tweak (or a reset): the new character wherever it is used."""
        self.mouse.set_character(self.character)
        self.say(line)

    def toggle_fullscreen(self) -> None:
        win = self.screen.window
        if self._fullscreen:
            win.set_windowed()
        else:
            win.set_fullscreen(desktop=True)
        self._fullscreen = not self._fullscreen
        self.relayout()
