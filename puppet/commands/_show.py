"""What `puppet live` and `puppet play` share around their show: the screen, the input (the
`drive`) and the links the options ask for, each opened when the caller says, in the order it
needs, and everything closed in order whatever happens (a user error, a port in use, Ctrl-C):
the show (its take closed and named), the links, the input (its reader stops and the port is
released), the screen."""
from __future__ import annotations

import contextlib
from dataclasses import dataclass, field


@dataclass
class Stage:
    """What a show runs on; the caller sets `show` once it has made it."""
    args: object
    screen: object = None
    drive: object = None
    links: list = field(default_factory=list)
    show: object = None
    fps: float | None = None
    abandon: object = None       # called at the end instead when `drive` never came (an opening)

    def open_screen(self, title: str, headless: bool, fps: float | None):
        """The window (or headless screen) of the window options; None `fps`: the display's vsync."""
        from puppet.draw.window import open_screen

        a, self.fps = self.args, fps
        self.screen = open_screen(a.size, title=title, headless=headless, fullscreen=a.fullscreen,
                                  vsync=fps is None, borderless=a.borderless)
        return self.screen

    def open_links(self, character) -> list:
        """The links the options ask for, of `drive` (set by the caller as soon as it is open:
        the stage closes it from then on)."""
        from puppet.osc.links import open_links

        self.links = open_links(self.args, self.drive, character)
        return self.links

    def options(self, **given):
        """The show's LiveOptions: the window options, the links as hooks, and `given`."""
        from puppet.show.live import LiveOptions

        return LiveOptions(mapping=self.args.mapping, fps=self.fps, background=self.args.background,
                           hooks=tuple(self.links), **given)

    def close(self, command: str) -> None:
        from puppet.osc.links import close_links

        if self.show is not None:
            recorded = self.show.close()
            if recorded:
                print(f"puppet {command}: {recorded}")
        close_links(self.links)
        if self.drive is not None:
            self.drive.close()
        elif self.abandon is not None:
            self.abandon()
        if self.screen is not None:
            self.screen.close()


@contextlib.contextmanager
def staged(command: str, args, abandon=None):
    """A Stage, closed whatever happens; `command` names what it prints (a take written)."""
    stage = Stage(args, abandon=abandon)
    try:
        yield stage
    finally:
        stage.close(command)
