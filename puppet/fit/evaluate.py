"""How well `puppet fit --auto` does on a picture: the measures of benchmarks/bench_fit.py and
tests/puppet/fit/test_fit_set.py over the evaluation set in tests/data/fit/ (its SOURCES says where each
picture came from).

- success: the saved character passes `puppet check` and its rest mesh covers at least
  COVER of the figure's pixels;
- joint error: the distance from each fitted joint to the one marked by hand
  (tests/data/fit/joints.toml), as a share of the figure's height;
- rest difference: the character drawn at rest by the project's renderer against the picture,
  the share of the figure's pixels that differ visibly: by more than VISIBLE in some channel
  from the picture's pixel there and from its eight neighbours (SDL's software renderer maps
  small triangles' texels up to a pixel off, which no one sees, while a missing hand, a
  fringe or a copy of the arm on the chest differ over whole areas);
- time: opening the picture, proposing the skeleton and writing the character;
- ghosts: each limb moved away (MOVES), the share of the limb's own pixels (those the fit
  gave it) still seen where the limb no longer is: a painted copy of the limb on the body.
  Found by drawing, with the project's renderer, a copy of the character's image in which
  every texel that is a copy of one of the limb's pixels is red and every other blue; and
  measured on the layered character (`ghosts`) and on the same skeleton over the plain
  picture as it was saved before layers (`ghosts_flat`).

The figure itself (the truth the measures compare with) is the picture's alpha, or for a
picture with no alpha the mask in tests/data/fit/masks/ made when it was put on its colour."""
from __future__ import annotations

import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent.parent
SET = ROOT / "tests" / "data" / "fit"
KID = ROOT / "config" / "characters" / "kid" / "kid.png"
COVER = 0.97               # of the figure's pixels the rest mesh must cover
VISIBLE = 48               # a channel difference (of 255) that anyone would see
GREY = (128, 128, 128)
MARKED = ("neck", "shoulder_r", "elbow_r", "wrist_r", "shoulder_l", "elbow_l", "wrist_l",
          "hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l")


def pictures() -> list[Path]:
    """The evaluation set: every picture in tests/data/fit/ and the kid."""
    found = sorted(p for p in SET.iterdir() if p.suffix in (".png", ".jpg"))
    return found + [KID]


def marks() -> dict[str, dict[str, np.ndarray]]:
    """Hand-marked joint centres by picture file name."""
    data = tomllib.loads((SET / "joints.toml").read_text(encoding="utf-8"))
    return {name: {j: np.array(p, float) for j, p in pts.items()} for name, pts in data.items()}


def truth(picture: Path) -> np.ndarray:
    """(H, W) bool: the figure's pixels, as the picture's author drew them."""
    from PIL import Image

    mask = SET / "masks" / f"{picture.stem}.png"
    if mask.is_file():
        return np.asarray(Image.open(mask).convert("L")) >= 128
    with Image.open(picture) as im:
        figure = np.asarray(im.convert("RGBA"))[..., 3] >= 128
    for x, y, w, h in drawings_aside(picture):
        figure[y:y + h, x:x + w] = False
    return figure


def drawings_aside(picture: Path) -> list[tuple[int, int, int, int]]:
    """Rectangles of a character's picture that hold its swap drawings away from the figure
    (the kid's other mouths and eyes in a corner): drawn, but not part of the figure."""
    toml = picture.parent / "character.toml"
    if not toml.is_file():
        return []
    doc = tomllib.loads(toml.read_text(encoding="utf-8"))
    if doc.get("image") != picture.name:
        return []
    rects = []
    for swap in doc.get("swap", []):
        x0, y0, w, h = (int(v) for v in swap["at"])
        rects += [(int(x), int(y), w, h) for x, y in swap["shapes"].values() if (x, y) != (x0, y0)]
    return rects


def original(picture: Path) -> np.ndarray:
    """(H, W, 3) float: the picture as the user sees it over GREY, figure only (the truth)."""
    from PIL import Image

    with Image.open(picture) as im:
        rgba = np.asarray(im.convert("RGBA")).astype(float)
    a = rgba[..., 3:] / 255.0
    mask = SET / "masks" / f"{picture.stem}.png"
    if mask.is_file():
        a = truth(picture)[..., None].astype(float)
    return rgba[..., :3] * a + np.array(GREY, float) * (1 - a)


@dataclass
class Result:
    picture: Path
    ok: bool = False                       # a character was written and passes puppet check
    error: str = ""
    coverage: float = 0.0                  # share of the figure's pixels under the rest mesh
    difference: float = 1.0                # share of the figure's pixels that look different at rest
    joint_errors: dict[str, float] = field(default_factory=dict)   # share of the figure's height
    seconds: float = 0.0                   # wall clock, fitting and writing
    cpu: float = 0.0                       # of that, this process's CPU time (a busy machine
                                           # stretches the wall clock, not this)
    notes: list[str] = field(default_factory=list)
    ghosts: float = 0.0                    # share of the moved limbs' pixels left behind, layered
    ghosts_flat: float = 0.0               # the same, one picture for every part (no layers)

    @property
    def success(self) -> bool:
        return self.ok and self.coverage >= COVER


def render_rest(character, screen) -> np.ndarray:
    """(H, W, 3) float: the character at rest over GREY, drawn 1:1 by the project's renderer."""
    from puppet.draw.renderer import CharacterRenderer
    from puppet.draw.view import View

    ren = CharacterRenderer(screen.renderer, screen.window, character, "bilinear")
    try:
        screen.renderer.draw_color = (*GREY, 255)
        screen.renderer.clear()
        ren.draw(character.pose(), View(1.0, (0.0, 0.0)))
        drawn = screen_pixels(screen)
    finally:
        ren.close()
    w, h = character.picture_size
    return drawn[:h, :w].astype(float)


def screen_pixels(screen) -> np.ndarray:
    """(H, W, 3) uint8: what the screen's renderer has drawn, row by row (one copy of the
    bytes; pygame.surfarray.array3d goes pixel by pixel, some 0.1 s for 1024x1024)."""
    import pygame

    surf = screen.renderer.to_surface()
    w, h = surf.get_size()
    return np.frombuffer(pygame.image.tobytes(surf, "RGB"), np.uint8).reshape(h, w, 3)


def differs(drawn: np.ndarray, picture: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels of `drawn` unlike the picture's pixel there and all its neighbours."""
    h, w = picture.shape[:2]
    padded = np.pad(picture, ((1, 1), (1, 1), (0, 0)), mode="edge")
    best = np.full((h, w), np.inf)
    for dy in range(3):
        for dx in range(3):
            best = np.minimum(best, np.abs(drawn - padded[dy:dy + h, dx:dx + w]).max(axis=-1))
    return best > VISIBLE


def evaluate(picture: Path, out: Path, screen=None) -> Result:
    """Fit `picture` as `puppet fit PICTURE --auto --out OUT` does, and measure the result."""
    from puppet.commands.check import check
    from puppet.errors import user_error_types
    from puppet.fit.propose import mesh_mask
    from puppet.fit.session import open_session
    from rig.character import Character

    res = Result(picture)
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        session = open_session(picture, out, None, strict=True)
        try:
            path = session.save()
            res.notes = list(session.notes)
            fig, offset, made = session.figure, session.offset, session.layers
        finally:
            session.close()
        res.seconds, res.cpu = time.perf_counter() - t0, time.process_time() - c0
        check(path)
        res.ok = True
    except user_error_types() as exc:
        res.seconds, res.cpu = time.perf_counter() - t0, time.process_time() - c0
        res.error = str(exc)
        return res
    character = Character.load(path)
    fig_px = truth(picture)
    (dx, dy), (h, w) = offset, fig_px.shape        # the saved picture may have a margin added
    inside = (slice(dy, dy + h), slice(dx, dx + w))
    covered = mesh_mask(character.pose().vertices, character.layout.triangles, character.image_size)[inside]
    res.coverage = float((covered & fig_px).sum() / max(fig_px.sum(), 1))
    if screen is not None:
        drawn = render_rest(character, screen)
        outside = np.abs(drawn - GREY).max(axis=-1) > VISIBLE
        outside[inside] = False                     # drawn in the margin: nothing is there
        seen = differs(drawn[inside], original(picture)).sum() + outside.sum()
        res.difference = float(seen / max(fig_px.sum(), 1))
        flat = fig.character(path.parent, made.picture)
        res.ghosts = ghost_share(character, made, screen, path.parent)
        res.ghosts_flat = ghost_share(flat, made, screen, path.parent)
    res.joint_errors = joint_errors(fig, picture, fig_px, offset)
    return res


def joint_errors(fig, picture: Path, fig_px: np.ndarray, offset=(0, 0)) -> dict[str, float]:
    """Distance of each fitted joint from its hand mark, as a share of the figure's height."""
    marked = marks().get(picture.name)
    if not marked:
        return {}
    ys = np.flatnonzero(fig_px.any(axis=1))
    height = float(ys[-1] - ys[0] + 1)
    fitted = {j.name: np.array(j.at, float) - offset for limb in fig.limbs for j in limb.joints}
    return {name: float(np.hypot(*(fitted[name] - p)) / height)
            for name, p in marked.items() if name in fitted}


# each limb moved away from where it is drawn: (joint, degrees) poses, one after the other
MOVES = {"arm_r": (("shoulder_r", 60), ("shoulder_r", -60)), "arm_l": (("shoulder_l", 60), ("shoulder_l", -60)),
         "leg_r": (("hip_r", 35), ("hip_r", -35)), "leg_l": (("hip_l", 35), ("hip_l", -35)),
         "head": (("neck", 35), ("neck", -35))}


def copies(character, made, limb: str) -> np.ndarray:
    """(H', W') bool over the character's image: the texels that copy one of `limb`'s pixels
    (the base area copies the picture in place, except where it was filled in; each layer
    copies it at its texture offset)."""
    w, h = character.image_size
    pw, ph = made.picture
    mine = np.isin(made.owner, [i for i, g in enumerate(made.group) if g == limb])
    out = np.zeros((h, w), bool)
    layered = character.spec.picture is not None
    out[:ph, :pw] = mine & ~made.filled if layered else mine
    if layered:
        for name, (x0, y0, x1, y1) in made.regions.items():
            dx, dy = made.offsets[name]
            src = np.zeros((y1 - y0, x1 - x0), bool)          # the picture's pixels it copies
            sy0, sx0 = y0 - dy, x0 - dx
            ys, xs = slice(max(sy0, 0), min(sy0 + y1 - y0, ph)), slice(max(sx0, 0), min(sx0 + x1 - x0, pw))
            src[ys.start - sy0:ys.stop - sy0, xs.start - sx0:xs.stop - sx0] = mine[ys, xs]
            out[y0:y1, x0:x1] |= src
    return out


def ghost_share(character, made, screen, folder: Path) -> float:
    """Of the moved limbs' pixels, the share seen where the limb no longer is (MOVES)."""
    import math

    from PIL import Image

    from puppet.draw.renderer import CharacterRenderer
    from puppet.draw.view import View
    from puppet.fit.propose import mesh_mask

    with Image.open(character.image_path) as im:
        alpha = np.asarray(im.convert("RGBA"))[..., 3]
    w, h = character.picture_size
    seen = total = 0
    # one renderer for every limb: a tinted picture has the character's alpha, so only the
    # texture changes between limbs (making the layout again took most of the time)
    ren = CharacterRenderer(screen.renderer, screen.window, character, "bilinear")
    try:
        for limb, poses in MOVES.items():
            parts = [i for i, g in enumerate(made.group) if g == limb]
            if not parts or made.group[parts[0]] != limb:
                continue
            red = copies(character, made, limb)
            label = np.zeros(alpha.shape + (4,), np.uint8)
            label[..., 0], label[..., 2], label[..., 3] = red * 255, ~red * 255, alpha
            ren.set_picture(label.tobytes())
            keep = np.isin(np.asarray(character.layout.quad_part), parts)
            kept = np.asarray(character.layout.triangles).reshape(-1, 2, 3)[keep].reshape(-1, 3)
            for joint, degrees in poses:
                if joint not in character.joint_names:
                    continue
                mesh = character.pose({joint: math.radians(degrees)})
                screen.renderer.draw_color = (0, 0, 0, 255)
                screen.renderer.clear()
                ren.draw(mesh, View(1.0, (0.0, 0.0)))
                red = screen_pixels(screen)[:h, :w, 0]
                moved = mesh_mask(mesh.vertices, kept, (w, h))
                seen += int(((red > 128) & ~moved).sum())
                total += int(np.isin(made.owner, parts).sum())
    finally:
        ren.close()
    return seen / max(total, 1)


