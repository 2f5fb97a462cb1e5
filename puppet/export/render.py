"""Offline rendering of a take: each frame posed and drawn by the live renderer (headless,
SDL's software renderer: the same picture as on screen) into a folder of numbered PNGs, a
GIF (Pillow) or an MP4 (imageio-ffmpeg, the optional extra `mp4`)."""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

from puppet.draw import BACKGROUND
from puppet.errors import UserError

DEFAULT_FPS = {"gif": 25.0, "mp4": 30.0, "png": 30.0}    # GIF keeps time in 1/100 s: 25 fits
DEFAULT_SIZE = {"gif": (640, 360), "mp4": (1280, 720), "png": (1280, 720)}
MP4_MISSING = ("MP4 needs imageio-ffmpeg, the optional extra: pip install 'puppet[mp4]' "
               "(or pip install imageio-ffmpeg); .gif and a folder of PNGs work without it")


def output_kind(out) -> str:
    """'gif', 'mp4' or 'png' (a folder of numbered PNGs: any other name)."""
    suffix = Path(out).suffix.lower()
    return {".gif": "gif", ".mp4": "mp4"}.get(suffix, "png")


# -- where the frames go ---------------------------------------------------------------

class PngFolder:
    """frame_00000.png, frame_00001.png, … in a folder (made when missing)."""

    def __init__(self, folder, fps: float, size, force: bool = False) -> None:
        self.folder = Path(folder)
        if self.folder.exists() and not self.folder.is_dir():
            raise UserError(f"{folder}: exists and is not a folder (name a folder, a .gif or an .mp4)")
        if self.folder.is_dir() and any(self.folder.glob("frame_*.png")) and not force:
            raise UserError(f"{folder}: already holds rendered frames; give an empty or new "
                            f"folder, or --force to replace them")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UserError(f"{folder}: cannot make the folder: {exc.strerror or exc}") from None
        self.count = 0

    def add(self, surface) -> None:
        import pygame

        pygame.image.save(surface, str(self.folder / f"frame_{self.count:05d}.png"))
        self.count += 1

    def close(self) -> None:
        pass

    abort = close


class GifFile:
    """One palette for the whole GIF, made from the first frame (the character's colours
    and the background do not change), so every frame maps to it quickly and without
    flicker; Pillow crops each frame to what changed."""

    def __init__(self, path, fps: float, size) -> None:
        self.path, self.fps = Path(path), fps
        self.images: list = []
        self._palette = None

    def add(self, surface) -> None:
        import pygame
        from PIL import Image

        im = Image.frombytes("RGB", surface.get_size(), pygame.image.tobytes(surface, "RGB"))
        if self._palette is None:
            self._palette = im.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
        self.images.append(im.quantize(palette=self._palette, dither=Image.Dither.NONE))

    def close(self) -> None:
        if not self.images:
            return
        first, rest = self.images[0], self.images[1:]
        try:
            first.save(self.path, save_all=True, append_images=rest, loop=0,
                       duration=round(1000.0 / self.fps), disposal=1, optimize=False)
        except OSError as exc:
            raise UserError(f"{self.path}: cannot write it: {exc.strerror or exc}") from None
        self.images.clear()

    def abort(self) -> None:
        self.images.clear()


class Mp4File:
    """H.264 in yuv420p (what players and browsers expect), fed to ffmpeg as it renders;
    with `audio` (a WAV, the take's sound) muxed in as AAC, cut to the frames' length."""

    def __init__(self, path, fps: float, size, audio=None, seconds: float | None = None) -> None:
        try:
            import imageio_ffmpeg
        except ImportError:
            raise UserError(MP4_MISSING) from None
        self.path = Path(path)
        if not self.path.parent.is_dir():
            raise UserError(f"{path}: no such folder {self.path.parent}")
        sound = {}
        if audio is not None:
            sound = dict(audio_path=str(audio), audio_codec="aac",
                         output_params=["-t", f"{seconds:.6f}"] if seconds else None)
        self._gen = imageio_ffmpeg.write_frames(str(self.path), tuple(size), fps=fps, codec="libx264",
                                                pix_fmt_out="yuv420p", macro_block_size=2,
                                                quality=7, ffmpeg_log_level="error", **sound)
        self._gen.send(None)

    def add(self, surface) -> None:
        import pygame

        self._gen.send(pygame.image.tobytes(surface, "RGB"))

    def close(self) -> None:
        self._gen.close()

    def abort(self) -> None:
        self._gen.close()
        self.path.unlink(missing_ok=True)


SINKS = {"png": PngFolder, "gif": GifFile, "mp4": Mp4File}


# -- progress --------------------------------------------------------------------------

class Progress:
    """A one-line bar on stderr, only when stderr is a terminal."""

    WIDTH, EVERY = 30, 0.1

    def __init__(self, label: str, total: int, stream=None) -> None:
        self.stream = stream or sys.stderr
        self.enabled = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.label, self.total = label, max(total, 1)
        self._next = 0.0

    def update(self, done: int) -> None:
        now = time.monotonic()
        if not self.enabled or (now < self._next and done < self.total):
            return
        self._next = now + self.EVERY
        filled = round(self.WIDTH * done / self.total)
        bar = "█" * filled + "·" * (self.WIDTH - filled)
        self.stream.write(f"\r{self.label} {bar} {100 * done // self.total:3d}%  {done}/{self.total}")
        self.stream.flush()

    def finish(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


# -- rendering -------------------------------------------------------------------------

def render_frames(character, angles_deg: np.ndarray, out, fps: float, size=(1280, 720),
                  mapping: str = "bilinear", background=BACKGROUND,
                  progress: Progress | None = None, force: bool = False,
                  swaps=None, audio=None) -> int:
    """Draw one frame per row of angles_deg (the character's joint order, degrees) into
    `out` (a folder, .gif or .mp4). `swaps`: each frame's {set: shape} (a take's swap
    lines); `audio`: a WAV an MP4 carries. Returns the frames written."""
    from puppet.draw.renderer import CharacterRenderer
    from puppet.draw.view import View
    from puppet.draw.window import open_screen

    kind = output_kind(out)
    if kind == "png":
        sink = PngFolder(out, fps, size, force)
    elif kind == "mp4":
        sink = Mp4File(out, fps, size, audio, len(angles_deg) / fps)
    else:
        sink = SINKS[kind](out, fps, size)
    names = character.joint_names
    screen = drawer = None
    done = False
    try:
        screen = open_screen(tuple(size), title=f"puppet render: {character.name}", headless=True)
        drawer = CharacterRenderer(screen.renderer, screen.window, character, mapping)
        view = View.fit(character.picture_size, screen.output_size())
        ren = screen.renderer
        for k, row in enumerate(np.radians(angles_deg).tolist()):
            ren.draw_color = (*background, 255)
            ren.clear()
            drawer.draw(character.pose(dict(zip(names, row)), swaps[k] if swaps else None), view)
            sink.add(ren.to_surface())
            ren.present()
            if progress is not None:
                progress.update(k + 1)
        sink.close()
        done = True
    finally:
        if not done:
            sink.abort()
        if progress is not None:
            progress.finish()
        if drawer is not None:
            drawer.close()               # before the renderer: SDL frees its textures with it
        if screen is not None:
            screen.close()
    return len(angles_deg)


def out_path_ok(out, force: bool = False, inputs=()) -> None:
    """An output in a folder that exists (a PNG folder may be made, its parent must exist),
    not one of the inputs, and a GIF or MP4 not there already unless `force`."""
    from puppet.outputs import check_output

    if os.path.isdir(out) and output_kind(out) != "png":
        raise UserError(f"{out}: is a folder; name the {output_kind(out).upper()} file to write")
    check_output(out, force, inputs, folder=output_kind(out) == "png")
