"""The window and its SDL renderer, on a screen or headless (SDL's dummy video driver and
software renderer: the same picture, read back with Renderer.to_surface()).

Presenting releases the interpreter lock. pygame-ce's Renderer.present() holds it through
SDL_RenderPresent, and with vsync that call waits for the display's refresh: up to a whole
frame in which no other Python thread runs — the device's reader thread among them (in a
window under Xvfb: 45 samples/s instead of 2,257). So Screen.present() calls
SDL_RenderPresent on the same renderer through ctypes, which lets go of the lock for the
length of the call, and falls back to pygame's present() when that SDL cannot be found.

Where the display has no vsync SDL can set (Xvfb, VNC: an OpenGL swap interval of 0), SDL
stands in for it by sleeping in SDL_RenderPresent until a period after the last present —
with the frame already sent, so the pose shown only grows older. open_screen turns that
off and the screen says it has no vsync: the live loop paces itself (puppet.show.pacing)."""
from __future__ import annotations

import ctypes
import os
from dataclasses import dataclass, field

from puppet.draw.sdl_geometry import drop_simulated_vsync
from puppet.errors import UserError


def display_available() -> bool:
    """Is there any display SDL could open? (SDL_VIDEODRIVER set counts as yes: the user chose.)"""
    if os.environ.get("SDL_VIDEODRIVER"):
        return True
    if os.name == "nt" or os.uname().sysname == "Darwin":
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def use_headless_driver() -> None:
    """Select SDL's dummy video driver; only takes effect before pygame's display starts."""
    os.environ["SDL_VIDEODRIVER"] = "dummy"
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")


@dataclass
class Screen:
    window: object          # pygame.Window
    renderer: object        # pygame._sdl2.video.Renderer
    headless: bool
    vsync: bool = False     # present() waits for the display's refresh
    fullscreen: bool = False
    release_lock: bool = True   # present through ctypes (False: pygame's present(), for A/B)
    _present_fn: object = field(default=None, repr=False)
    _finish_fn: object = field(default=None, repr=False)

    def finish(self) -> None:
        """Get the frame drawn — the pixels rasterised — before present(), so that the time
        present() then takes is the display's, not the drawing's: on SDL's software renderer
        and on Mesa's software OpenGL (a window under Xvfb) present() would rasterise first.
        Other threads run meanwhile."""
        if self._finish_fn is None:
            from puppet.draw.sdl_geometry import renderer_finisher

            self._finish_fn = renderer_finisher(self.window) or False
        if self._finish_fn:
            self._finish_fn()

    def present(self) -> None:
        """Show the frame drawn; other threads run while SDL waits for the display."""
        if self.presents_unlocked:
            self._present_fn()
        else:
            self.renderer.present()

    @property
    def presents_unlocked(self) -> bool:
        """Does present() let other threads run while it waits? (found on first use)"""
        if self._present_fn is None:
            self._present_fn = _ctypes_present(self.window) or False
        return self.release_lock and bool(self._present_fn)

    def refresh_rate(self) -> float:
        """The display's refresh rate (Hz), 60 when it cannot be told."""
        import pygame

        try:
            rates = [r for r in pygame.display.get_desktop_refresh_rates() if r > 0]
        except (pygame.error, AttributeError):
            rates = []
        return float(rates[0]) if rates else 60.0

    @property
    def size(self) -> tuple[int, int]:
        return tuple(self.window.size)

    def output_size(self) -> tuple[int, int]:
        """Pixels drawn into (differs from the window size on high-DPI screens)."""
        vp = self.renderer.get_viewport()
        return (vp.w, vp.h)

    def close(self) -> None:
        self._present_fn = self._finish_fn = None
        self.window.destroy()


def _ctypes_present(window):
    """SDL_RenderPresent(window's renderer) as a ctypes call (the lock released while it
    runs), or None when the SDL library pygame uses cannot be found."""
    from puppet.draw.sdl_geometry import sdl_renderer_of

    found = sdl_renderer_of(window)
    if found is None:
        return None
    lib, ren = found
    fn = lib.SDL_RenderPresent
    fn.restype, fn.argtypes = None, [ctypes.c_void_p]
    return lambda: fn(ren)


def open_screen(size=(1280, 720), title="puppet", headless=False, fullscreen=False,
                vsync=True, borderless=False) -> Screen:
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    if headless:
        use_headless_driver()
    import pygame
    from pygame._sdl2 import video

    try:
        pygame.display.init()
        pygame.font.init()
        window = pygame.Window(title, size=tuple(size), resizable=not headless,
                               borderless=borderless)
    except pygame.error as exc:
        raise UserError(f"cannot open a window: {exc} (try --headless)") from None
    if fullscreen:
        window.set_fullscreen(desktop=True)
    renderer = None
    if not headless and vsync:
        try:
            renderer = video.Renderer(window, vsync=True)
        except pygame.error:
            renderer = None          # no vsync on this driver: the loop paces itself
    # SDL's own stand-in for a vsync the display lacks (Xvfb's) is a sleep: off, and the
    # loop paces itself as where there is no vsync
    synced = renderer is not None and not drop_simulated_vsync(window)
    if renderer is None:
        renderer = video.Renderer(window)
    return Screen(window, renderer, headless, synced, fullscreen)
