"""The character's texture, and one call that draws a whole triangle list with it.

pygame-ce exposes SDL_RenderGeometry one triangle at a time (Texture.draw_triangle): about
3 us of Python and argument parsing per triangle before SDL rasterises anything. SDL itself
takes the whole list in one call, SDL_RenderGeometryRaw, straight from numpy arrays. So when
the SDL library pygame loaded can be found, `BatchedTexture` calls it through ctypes on the
very renderer pygame made (found by window id, no private structures); otherwise
`TriangleTexture` falls back to draw_triangle. Both draw the same picture.

A BatchedTexture must be closed before its pygame Renderer (or window) goes: SDL frees a
renderer's textures with it, so closing afterwards would free it twice. It holds a
reference to the renderer so that the renderer cannot go first by accident."""
from __future__ import annotations

import ctypes
import glob
import os
import sys

import numpy as np

BLENDMODE_BLEND = 1
SCALEMODE_LINEAR = 1
TEXTUREACCESS_STATIC = 0
# SDL_PIXELFORMAT_RGBA32: the bytes R, G, B, A in memory, whatever the byte order.
PIXELFORMAT_RGBA32 = 0x16762004 if sys.byteorder == "little" else 0x16462004
_WHITE = np.full(4, 255, np.uint8)       # vertex colour: no modulation (stride 0: one for all)


def _loaded_sdl_paths() -> list[str]:
    """Paths of the SDL2 library this process may have loaded, most likely first."""
    found = []
    try:
        with open("/proc/self/maps") as maps:           # Linux: exactly what is loaded
            for line in maps:
                path = line.rsplit(None, 1)[-1] if "/" in line else ""
                name = os.path.basename(path)
                if name.startswith("libSDL2") and not name.startswith(("libSDL2_", "libSDL2main")):
                    if path not in found:
                        found.append(path)
    except OSError:
        pass
    import pygame
    here = os.path.dirname(pygame.__file__)
    for pattern in ("*SDL2*.dll", "*SDL2-2*.so*", "*SDL2-2*.dylib", "libSDL2*.dylib"):
        for root in (here, os.path.join(here, ".dylibs"), here + "_ce.libs",
                     os.path.join(os.path.dirname(here), "pygame_ce.libs")):
            for path in glob.glob(os.path.join(root, pattern)):
                if "SDL2_" not in os.path.basename(path) and path not in found:
                    found.append(path)
    return found


def _bind(lib: ctypes.CDLL) -> ctypes.CDLL:
    p, i, u32, f = ctypes.c_void_p, ctypes.c_int, ctypes.c_uint32, ctypes.c_int
    sigs = {
        "SDL_GetWindowFromID": (p, [u32]),
        "SDL_GetRenderer": (p, [p]),
        "SDL_CreateTexture": (p, [p, u32, i, i, i]),
        "SDL_UpdateTexture": (i, [p, p, p, i]),
        "SDL_SetTextureBlendMode": (i, [p, i]),
        "SDL_DestroyTexture": (None, [p]),
        "SDL_GetError": (ctypes.c_char_p, []),
        "SDL_RenderGeometryRaw": (i, [p, p, p, i, p, i, p, i, i, p, i, f]),
        "SDL_GetRendererInfo": (i, [p, p]),
        "SDL_GetWindowPixelFormat": (u32, [p]),
        "SDL_ConvertPixels": (i, [i, i, u32, p, i, u32, p, i]),
    }
    for name, (res, args) in sigs.items():
        fn = getattr(lib, name)
        fn.restype, fn.argtypes = res, args
    if hasattr(lib, "SDL_SetTextureScaleMode"):          # SDL >= 2.0.12
        lib.SDL_SetTextureScaleMode.restype, lib.SDL_SetTextureScaleMode.argtypes = i, [p, i]
    return lib


class _RendererInfo(ctypes.Structure):
    _fields_ = [("name", ctypes.c_char_p), ("flags", ctypes.c_uint32),
                ("num_texture_formats", ctypes.c_uint32), ("texture_formats", ctypes.c_uint32 * 16),
                ("max_texture_width", ctypes.c_int), ("max_texture_height", ctypes.c_int)]


RENDERER_SOFTWARE = 0x1


def sdl_renderer_of(window) -> tuple[ctypes.CDLL, int] | None:
    """(the SDL library pygame uses, the SDL_Renderer* of `window`), or None when that
    library cannot be found or offers no SDL_RenderGeometryRaw (SDL < 2.0.18)."""
    for path in _loaded_sdl_paths():
        try:
            lib = _bind(ctypes.CDLL(path))
        except (OSError, AttributeError):
            continue
        win = lib.SDL_GetWindowFromID(window.id)     # NULL from any other copy of SDL
        ren = lib.SDL_GetRenderer(win) if win else None
        if ren:
            return lib, ren
    return None


def renderer_finisher(window):
    """A function that gets the drawing queued on `window`'s renderer done before present():
    SDL_RenderFlush (on the software renderer that is the rasterising itself) and, on an
    OpenGL renderer, glFinish (Mesa's llvmpipe rasterises there, otherwise inside
    SDL_RenderPresent). Through ctypes, so the interpreter lock is let go meanwhile. None
    when the SDL library pygame uses cannot be found."""
    found = sdl_renderer_of(window)
    if found is None or not hasattr(found[0], "SDL_RenderFlush"):    # SDL >= 2.0.10
        return None
    lib, ren = found
    flush = lib.SDL_RenderFlush
    flush.restype, flush.argtypes = ctypes.c_int, [ctypes.c_void_p]
    info = _RendererInfo()
    name = info.name if lib.SDL_GetRendererInfo(ren, ctypes.byref(info)) == 0 else None
    gl_finish = None
    if name and name.startswith(b"opengl"):
        lib.SDL_GL_GetProcAddress.restype = ctypes.c_void_p
        lib.SDL_GL_GetProcAddress.argtypes = [ctypes.c_char_p]
        address = lib.SDL_GL_GetProcAddress(b"glFinish")
        gl_finish = ctypes.CFUNCTYPE(None)(address) if address else None
    if gl_finish is None:
        return lambda: flush(ren)

    def finish() -> None:
        flush(ren)
        gl_finish()
    return finish


def drop_simulated_vsync(window) -> bool:
    """Where SDL only pretends to vsync — an OpenGL swap interval it could not set (Xvfb,
    VNC and other X servers without one), or its software renderer — it sleeps in
    SDL_RenderPresent until a period after the last present, with the frame already sent
    to the display: no refresh is waited for, the pose only grows older. Turn that off
    (SDL_RenderSetVSync) and say so; the live loop then paces itself and can start a frame
    on a sample's arrival. False (nothing changed) where the vsync is the display's."""
    found = sdl_renderer_of(window)
    if found is None or not hasattr(found[0], "SDL_RenderSetVSync"):    # SDL >= 2.0.18
        return False
    lib, ren = found
    info = _RendererInfo()
    if lib.SDL_GetRendererInfo(ren, ctypes.byref(info)) != 0 or not info.name:
        return False
    if info.name.startswith(b"opengl"):
        # (0 is also what SDL answers with no context current: then nothing is known)
        lib.SDL_GL_GetCurrentContext.restype = ctypes.c_void_p
        lib.SDL_GL_GetSwapInterval.restype = ctypes.c_int
        simulated = bool(lib.SDL_GL_GetCurrentContext()) and lib.SDL_GL_GetSwapInterval() == 0
    else:
        simulated = info.name == b"software"
    if not simulated:
        return False
    set_vsync = lib.SDL_RenderSetVSync
    set_vsync.restype, set_vsync.argtypes = ctypes.c_int, [ctypes.c_void_p, ctypes.c_int]
    return set_vsync(ren, 0) == 0


class BatchedTexture:
    """An RGBA texture on pygame's renderer, drawn with one SDL_RenderGeometryRaw a list.

    On SDL's software renderer a blended textured triangle goes through a generic per-pixel
    path (unpack, blend, pack: about 40 ns a pixel here); an unblended one whose texture has
    the screen's pixel format is copied texel by texel, 2-3 times faster. So there it keeps
    a second, opaque copy of the picture in the window's format for the triangles that cover
    only opaque texels (`software`, draw_batches)."""

    batched = True

    def __init__(self, renderer, window, rgba: bytes, size: tuple[int, int], smooth: bool = True):
        found = sdl_renderer_of(window)
        if found is None:
            raise RuntimeError("the SDL library pygame uses was not found")
        self._sdl, self._ren = found
        self._keep = renderer                      # the renderer must outlive the texture
        w, h = size
        tex = self._sdl.SDL_CreateTexture(self._ren, PIXELFORMAT_RGBA32, TEXTUREACCESS_STATIC, w, h)
        if not tex:
            raise RuntimeError(f"SDL_CreateTexture: {self._sdl.SDL_GetError().decode(errors='replace')}")
        self._tex = tex
        pixels = ctypes.create_string_buffer(bytes(rgba), len(rgba))
        self._sdl.SDL_UpdateTexture(tex, None, pixels, w * 4)
        self._sdl.SDL_SetTextureBlendMode(tex, BLENDMODE_BLEND)
        if smooth and hasattr(self._sdl, "SDL_SetTextureScaleMode"):
            self._sdl.SDL_SetTextureScaleMode(tex, SCALEMODE_LINEAR)
        info = _RendererInfo()
        self.software = (self._sdl.SDL_GetRendererInfo(self._ren, ctypes.byref(info)) == 0
                         and bool(info.flags & RENDERER_SOFTWARE))
        self._opaque = self._opaque_copy(window, pixels, size) if self.software else None

    def _opaque_copy(self, window, pixels, size):
        """The picture in the window's pixel format, drawn without blending."""
        sdl, (w, h) = self._sdl, size
        fmt = sdl.SDL_GetWindowPixelFormat(sdl.SDL_GetWindowFromID(window.id))
        converted = ctypes.create_string_buffer(w * h * 4)
        if fmt & 0xFF != 4 or sdl.SDL_ConvertPixels(w, h, PIXELFORMAT_RGBA32, pixels, w * 4, fmt, converted, w * 4):
            return None                  # not 4 bytes a pixel: everything stays blended
        tex = sdl.SDL_CreateTexture(self._ren, fmt, TEXTUREACCESS_STATIC, w, h)
        if not tex:
            return None
        sdl.SDL_UpdateTexture(tex, None, converted, w * 4)
        sdl.SDL_SetTextureBlendMode(tex, 0)
        return tex

    def _geometry(self, tex, xy, uv, indices) -> None:
        rc = self._sdl.SDL_RenderGeometryRaw(
            self._ren, tex, xy.ctypes.data, 8, _WHITE.ctypes.data, 0, uv.ctypes.data, 8,
            len(xy), indices.ctypes.data, len(indices), 4)
        if rc != 0:
            raise RuntimeError(f"SDL_RenderGeometryRaw: {self._sdl.SDL_GetError().decode(errors='replace')}")

    def draw(self, xy: np.ndarray, uv: np.ndarray, indices: np.ndarray) -> None:
        """xy, uv: (N, 2) float32, C-contiguous; indices: (M,) int32, three a triangle."""
        if self._tex is None:
            raise RuntimeError("texture closed")
        self._geometry(self._tex, xy, uv, indices)

    def draw_batches(self, xy: np.ndarray, uv: np.ndarray, batches) -> None:
        """[(opaque?, indices)] in turn: the opaque ones unblended when there is a copy for it."""
        if self._tex is None:
            raise RuntimeError("texture closed")
        for opaque, indices in batches:
            self._geometry(self._opaque if opaque and self._opaque else self._tex, xy, uv, indices)

    def close(self) -> None:
        for tex in (self._tex, self._opaque):
            if tex is not None:
                self._sdl.SDL_DestroyTexture(tex)
        self._tex = self._opaque = None
        self._keep = None


class TriangleTexture:
    """The same through pygame-ce's Texture.draw_triangle, one call a triangle."""

    batched = False
    software = False

    def __init__(self, renderer, window, rgba: bytes, size: tuple[int, int], smooth: bool = True):
        import pygame
        from pygame._sdl2 import video

        surface = pygame.image.frombytes(bytes(rgba), tuple(size), "RGBA")
        self._tex = video.Texture.from_surface(renderer, surface)
        self._tex.blend_mode = BLENDMODE_BLEND
        self._uv_key = None
        self._uv_tris: list = []

    def draw(self, xy: np.ndarray, uv: np.ndarray, indices: np.ndarray) -> None:
        key = self._uv_key
        if key is None or key[0] is not uv or key[1] is not indices:   # fixed: convert once
            self._uv_tris = uv[indices].reshape(-1, 3, 2).tolist()
            self._uv_key = (uv, indices)
        draw = self._tex.draw_triangle
        for (a, b, c), (ua, ub, uc) in zip(xy[indices].reshape(-1, 3, 2).tolist(), self._uv_tris):
            draw(a, b, c, ua, ub, uc)

    def close(self) -> None:
        self._tex = None


def make_texture(renderer, window, rgba: bytes, size, batched: bool | None = None, smooth: bool = True):
    """A BatchedTexture when possible (batched=None) or required (True), else a TriangleTexture."""
    if batched is not False:
        try:
            return BatchedTexture(renderer, window, rgba, size, smooth)
        except (RuntimeError, OSError):
            if batched:
                raise
    return TriangleTexture(renderer, window, rgba, size, smooth)
