"""The fitting window: the picture with the skeleton over it; drag, scroll, toggle, pose, save.

    drag a point        move a joint centre, a limb's tip or an end of the pelvis
    wheel               widen / narrow the joint or end under the mouse (or the selected one)
    shift + wheel       lengthen / shorten a joint
    K                   the selected joint: radial <-> pin
    [  ]                draw the selected part's limb earlier / later (under / over the others)
    Tab                 edit <-> pose; in pose, drag a limb to turn its joint (right-drag: any time)
    R                   back to the picture's pose          M   measure widths from the picture again
    A                   lay the skeleton over the figure afresh          Ctrl+Z   undo
    S                   save character.toml and the picture  Esc   quit (twice if unsaved)

Every change rebuilds the rig's Character from the edit (a few ms), so the pose preview
is always the character that will be saved. `step()` handles the queued events and draws
one frame: tests post events and step, with no display."""
from __future__ import annotations

import math

import numpy as np

from puppet.draw.view import View
from puppet.errors import UserError
from puppet.fit import overlay
from puppet.fit import propose as proposing
from rig.errors import CharacterError

BAR_LINES = 2
PICK = 14              # screen px: how near a point the mouse must be to take it
WHEEL_STEP = 1.06      # width or length factor per wheel notch
UNDO_DEPTH = 200
BACKGROUND = (96, 98, 106, 255)
HELP = ("drag: move  wheel: width  shift+wheel: length  K: radial/pin  [ ]: draw order  "
        "Tab: pose  R: rest  M: measure  A: auto  Ctrl+Z: undo  S: save  Esc: quit")


def part_at(layout, mesh, point) -> int:
    """The index of the topmost part of a posed mesh (of the character whose MeshLayout
    `layout` is) under an image point, or −1."""
    tri = np.asarray(mesh.vertices)[np.asarray(layout.triangles)]          # (T, 3, 2)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    p = np.asarray(point, float)

    def side(u, v):
        return (v[:, 0] - u[:, 0]) * (p[1] - u[:, 1]) - (v[:, 1] - u[:, 1]) * (p[0] - u[:, 0])

    s1, s2, s3 = side(a, b), side(b, c), side(c, a)
    hit = ((s1 >= 0) & (s2 >= 0) & (s3 >= 0)) | ((s1 <= 0) & (s2 <= 0) & (s3 <= 0))
    hit &= np.abs(s1 + s2 + s3) > 1e-9            # not a collapsed triangle
    idx = np.flatnonzero(hit)
    return int(np.asarray(layout.quad_part)[idx[-1] // 2]) if len(idx) else -1   # drawn last = on top


def _short(exc: Exception) -> str:
    """A rig error without the file name (the editor's file is not written yet)."""
    text = str(exc)
    head, sep, rest = text.partition("character.toml: ")
    return rest if sep else text


def _screen_angle(v) -> float:
    """Counter-clockwise as seen on screen (y down)."""
    return math.atan2(-v[1], v[0])


class Editor:
    def __init__(self, screen, session, font_size: int = 18):
        import pygame

        self.pg = pygame
        self.screen, self.session = screen, session
        self.renderer = screen.renderer
        self.text = overlay.Text(self.renderer, font_size)
        self.mode = "edit"
        self.selected = self.hovered = None
        self.angles: dict[str, float] = {}
        self.message = "; ".join(session.notes) or f"fitting {session.out}: drag the points onto the picture"
        self.error: str | None = None
        self.running = True
        self.saved = True                     # nothing changed since opening or saving
        self._undo: list = []
        self._drag = None                     # ("point", key) | ("turn", joint, pivot, start, base)
        self._shift = False
        self._quit_armed = False
        self._drawer = None                   # CharacterRenderer of self.character, made on demand
        self._picture = self._picture_texture()
        self.character = None
        self._layered = None                  # self.character with its layers, made on demand
        self._rebuild()
        if self.character is None:
            raise UserError(f"{session.out}: the skeleton cannot be built: {self.error}")
        self.resize()

    @property
    def fig(self):
        return self.session.figure

    # -- setup ------------------------------------------------------------------------------
    def _picture_texture(self):
        from pygame._sdl2 import video

        rgba = np.ascontiguousarray(self.session.rgba)
        surf = self.pg.image.frombytes(rgba.tobytes(), self.session.image_size, "RGBA")
        tex = video.Texture.from_surface(self.renderer, surf)
        tex.blend_mode = 1
        return tex

    def resize(self) -> None:
        w, h = self.screen.output_size()
        self.bar = self.text.height * BAR_LINES + 8
        self.view = View.fit(self.session.image_size, (w, max(h - self.bar, 1)), fill=0.96)

    # -- the edit -----------------------------------------------------------------------------
    def _remember(self) -> None:
        self._undo.append(self.fig.copy())
        del self._undo[:-UNDO_DEPTH]

    def _changed(self) -> None:
        self.saved = False
        self._quit_armed = False
        self._rebuild()

    def _rebuild(self) -> None:
        try:
            character = self.session.build()
        except CharacterError as exc:
            self.error = _short(exc)
            return
        self.error = None
        if self._drawer is not None and character is not self.character:
            self._drawer.close()
            self._drawer = None
        self.character = character
        self._layered = None

    def layered(self):
        """The character as it will be saved, each limb on its own layer (made when a pose is
        first tried after an edit: it takes a fraction of a second)."""
        if self._layered is None:
            try:
                self._layered = self.session.layered()
            except CharacterError:
                self._layered = self.character
        return self._layered

    def drawer(self):
        if self._drawer is None:
            from puppet.draw.renderer import CharacterRenderer

            self._drawer = CharacterRenderer(self.renderer, self.screen.window, self.layered())
        return self._drawer

    def pick(self, pos):
        """The handle nearest the screen position, within PICK px, or None."""
        keys = self.fig.handles()
        pts = self.view.to_screen([self.fig.point(k) for k in keys])
        d = np.hypot(*(pts - np.asarray(pos, float)).T)
        k = int(np.argmin(d))
        return keys[k] if d[k] <= PICK else None

    def scale_width(self, key, factor: float) -> None:
        fig = self.fig
        a, b = key
        if a == "root":
            fig.root.width[0 if b == "top" else 1] *= factor
        elif b == "tip":
            fig.limbs[a].tip_width *= factor
        else:
            limb, k = fig.limbs[a], b
            limb.joints[k].width = [w * factor for w in limb.joints[k].width]
            self._keep_radial(limb, k)

    def scale_length(self, key, factor: float) -> None:
        j = self.fig.joint(key)
        if j is None:
            self.message = "shift+wheel lengthens a joint: point at a joint"
            return
        j.length *= factor
        self._keep_radial(self.fig.limbs[key[0]], key[1])

    def _keep_radial(self, limb, k) -> None:
        """A radial joint made too steep by a change is lengthened if its room allows."""
        j = limb.joints[k]
        if j.kind == "radial" and not proposing.radial_ok(j.width, j.length):
            proposing.make_radial(self.fig, limb, k)

    def toggle_kind(self, key) -> bool:
        j = self.fig.joint(key) if key else None
        if j is None:
            self.message = "K toggles a joint between radial and pin: select a joint first"
            return False
        if j.kind == "radial":
            j.kind = "pin"
        elif not proposing.make_radial(self.fig, self.fig.limbs[key[0]], key[1]):
            self.message = (f"{j.name}: widths {j.width[0]:.0f} and {j.width[1]:.0f} taper too steeply "
                            "for a radial joint of any length that fits: it stays a pin")
            return False
        self.message = f"{j.name} is now a {j.kind} joint"
        return True

    def shift_draw(self, key, step: int) -> bool:
        if key is None:
            self.message = "[ and ] change the draw order of the selected part: select one first"
            return False
        self.fig.set_draw(key, self.fig.draw_of(key) + step)
        who = self.fig.root.name if key[0] == "root" else self.fig.limbs[key[0]].name
        self.message = f"{who} draws at {self.fig.draw_of(key)} (higher is on top)"
        return True

    def save(self) -> None:
        if self.error:
            self.message = f"not saved: {self.error}"
            return
        try:
            path = self.session.save()
        except (UserError, CharacterError, OSError) as exc:
            self.message = f"not saved: {_short(exc)}"
            return
        self.saved = True
        self.message = f"saved {path}"
        print(self.message, flush=True)

    def undo(self) -> None:
        if not self._undo:
            self.message = "nothing to undo"
            return
        self.session.figure = self._undo.pop()
        self._changed()
        self.message = "undone"

    def measure(self, afresh: bool) -> bool:
        try:
            if afresh:
                notes = self.session.propose(strict=False)
            else:
                notes = proposing.measure(self.fig, self.session.need_silhouette(), lengths=False)
        except UserError as exc:
            self.message = str(exc)
            return False
        self.message = "; ".join(notes) or ("skeleton laid over the figure afresh" if afresh
                                           else "widths measured from the picture")
        return True

    # -- events -------------------------------------------------------------------------------
    def _pixels(self, pos) -> tuple[float, float]:
        """Window coordinates (events) to the renderer's pixels (drawing): they differ on
        high-DPI screens."""
        (w, h), (ow, oh) = self.screen.size, self.screen.output_size()
        return (pos[0] * ow / max(w, 1), pos[1] * oh / max(h, 1))

    def handle(self, e) -> None:
        pg = self.pg
        if e.type == pg.QUIT:
            self.running = False
        elif e.type in (pg.WINDOWRESIZED, pg.WINDOWSIZECHANGED):
            self.resize()
        elif e.type == pg.KEYDOWN:
            self._key(e)
        elif e.type == pg.KEYUP and e.key in (pg.K_LSHIFT, pg.K_RSHIFT):
            self._shift = False
        elif e.type == pg.MOUSEBUTTONDOWN and e.button in (1, 3):
            self._press(self._pixels(e.pos), e.button)
        elif e.type == pg.MOUSEMOTION:
            self._motion(self._pixels(e.pos))
        elif e.type == pg.MOUSEBUTTONUP and e.button in (1, 3):
            self._release()
        elif e.type == pg.MOUSEWHEEL and e.y:
            self._wheel(e.y)

    def _key(self, e) -> None:
        pg = self.pg
        ctrl = getattr(e, "mod", 0) & (pg.KMOD_CTRL | pg.KMOD_META)
        if e.key in (pg.K_LSHIFT, pg.K_RSHIFT):
            self._shift = True
            return
        if e.key == pg.K_ESCAPE:
            if self._drag is not None:
                self._drag = None
            elif self.saved or self._quit_armed:
                self.running = False
            else:
                self._quit_armed = True
                self.message = "not saved: Esc again to quit without saving, S to save"
            return
        if e.key == pg.K_s and not ctrl:
            self.save()
        elif e.key == pg.K_z and ctrl:
            self.undo()
        elif e.key == pg.K_TAB:
            self.mode = "pose" if self.mode == "edit" else "edit"
            self.message = ("pose: drag a limb to turn its joint, R for the picture's pose"
                            if self.mode == "pose" else "edit: drag the points onto the picture")
        elif e.key == pg.K_r:
            self.angles.clear()
            self.message = "the picture's pose"
        elif e.key in (pg.K_k, pg.K_LEFTBRACKET, pg.K_RIGHTBRACKET, pg.K_m, pg.K_a):
            self._remember()
            if e.key == pg.K_k:
                done = self.toggle_kind(self.selected)
            elif e.key == pg.K_m or e.key == pg.K_a:
                done = self.measure(afresh=e.key == pg.K_a)
            else:
                done = self.shift_draw(self.selected, 1 if e.key == pg.K_RIGHTBRACKET else -1)
            if done:
                self._changed()
            else:
                self._undo.pop()

    def _press(self, pos, button) -> None:
        if self.mode == "edit" and button == 1:
            key = self.pick(pos)
            self.selected = key
            if key is not None:
                self._remember()
                self._drag = ("point", key)
                self.message = self.describe(key)
            return
        if self.character is None:
            return
        mesh = self.character.pose(self.angles)
        part = part_at(self.character.layout, mesh, self.view.to_image(pos))
        joint = self.character.parts[part].joint if part >= 0 else -1
        if joint < 0:
            return
        self.mode = "pose"
        name = self.character.joint_names[joint]
        pivot = self.view.to_screen(self.character.layout.joint_pivots(mesh)[joint])
        self._drag = ("turn", name, pivot, _screen_angle(np.asarray(pos) - pivot), self.angles.get(name, 0.0))
        self.message = f"turning {name}"

    def _motion(self, pos) -> None:
        if self._drag is None:
            self.hovered = self.pick(pos) if self.mode == "edit" else None
            return
        if self._drag[0] == "point":
            self.fig.move(self._drag[1], self.view.to_image(pos))
            j = self.fig.joint(self._drag[1])
            if j is not None:
                self.fig.unsure.discard(j.name)      # placed by the user now
            self._changed()
            return
        _, name, pivot, start, base = self._drag
        turn = _screen_angle(np.asarray(pos) - pivot) - start
        turn = (turn + math.pi) % (2 * math.pi) - math.pi
        lo, hi = self.character.limits.get(name, (-math.pi, math.pi))
        self.angles[name] = float(np.clip(base + turn, lo, hi))
        self.message = f"{name} {math.degrees(self.angles[name]):+.0f}°"

    def _release(self) -> None:
        if self._drag is not None and self._drag[0] == "point":
            self.message = self.describe(self._drag[1])
        self._drag = None

    def _wheel(self, notches: int) -> None:
        key = self.hovered or self.selected
        if key is None:
            self.message = "the wheel widens the point under the mouse: point at a joint, tip or pelvis end"
            return
        self._remember()
        factor = WHEEL_STEP ** notches
        if self._shift:
            self.scale_length(key, factor)
        else:
            self.scale_width(key, factor)
        self._changed()
        self.message = self.describe(key)

    # -- drawing ------------------------------------------------------------------------------
    def describe(self, key) -> str:
        fig = self.fig
        a, b = key
        if a == "root":
            w = fig.root.width[0 if b == "top" else 1]
            return f"{fig.root.name} {b}: width {w:.0f}, draw {fig.root.draw}"
        limb = fig.limbs[a]
        if b == "tip":
            return f"{limb.name} tip: width {limb.tip_width:.0f}, draw {limb.draw}"
        j = limb.joints[b]
        guess = " (a guess at the standard proportions: drag it where the joint is)" if j.name in fig.unsure else ""
        return (f"{j.name}: {j.kind}, width {j.width[0]:.0f}/{j.width[1]:.0f}, length {j.length:.0f}, "
                f"draw {limb.draw}{guess}")

    def draw(self) -> None:
        r = self.renderer
        r.draw_blend_mode = 1
        r.draw_color = BACKGROUND
        r.clear()
        posed = self.layered() if self.mode == "pose" else self.character
        mesh = posed.pose(self.angles if self.mode == "pose" else None)
        if self.mode == "edit":
            (w, h), s = self.session.image_size, self.view.scale
            self._picture.draw(dstrect=(self.view.offset[0], self.view.offset[1], w * s, h * s))
            overlay.mesh_outline(r, self.view, posed.layout, mesh)
            overlay.skeleton(r, self.view, self.fig, self.selected, self.hovered)
        else:
            self.drawer().draw(mesh, self.view)
            turning = self._drag[1] if self._drag and self._drag[0] == "turn" else None
            j = self.character.joint_names.index(turning) if turning in self.character.joint_names else -1
            overlay.posed_bones(r, self.view, posed.layout, mesh, j)
        self._draw_bar()

    def _draw_bar(self) -> None:
        from pygame import Rect

        w, h = self.screen.output_size()
        r = self.renderer
        r.draw_color = (30, 30, 34, 255)
        r.fill_rect(Rect(0, h - self.bar, w, self.bar))
        state = "EDIT" if self.mode == "edit" else "POSE"
        unsaved = "" if self.saved else " *"
        line = f"{state}{unsaved}  {self.message}"
        colour = (240, 240, 240)
        if self.error:
            line, colour = f"{state}{unsaved}  cannot build: {self.error}", (255, 140, 120)
        self.text.draw(line, (8, h - self.bar + 4), colour)
        self.text.draw(HELP, (8, h - self.bar + 4 + self.text.height), (170, 170, 180))

    def step(self) -> bool:
        """Handle the queued events, draw a frame; False once the user has quit."""
        for e in self.pg.event.get():
            self.handle(e)
            if not self.running:
                return False
        self.draw()
        self.renderer.present()
        return self.running

    def run(self) -> None:
        clock = self.pg.time.Clock()
        try:
            while self.step():
                clock.tick(60)
        finally:
            self.close()
        if not self.saved:
            print("left without saving", flush=True)

    def screenshot(self):
        """The frame as a pygame Surface (drawn now)."""
        self.draw()
        return self.renderer.to_surface()

    def close(self) -> None:
        if self._drawer is not None:
            self._drawer.close()
            self._drawer = None
