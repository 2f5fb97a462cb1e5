"""The README's pictures of `puppet fit`, rendered by the editor itself, headless:

    python -m puppet.fit.pictures [PICTURE] [DIR]     # default: the kid and the outside three, docs/fit/

fit-overlay.png   the picture with the proposed skeleton over it (edit mode)
fit-posed.png     the fitted character tried in a pose (pose mode)
fit-NAME.png      for each of OUTSIDE (pictures of the evaluation set, tests/data/fit/): its
                  proposed skeleton and the character in a pose, side by side"""
from __future__ import annotations

import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent.parent
POSE = {"shoulder_l": 55, "elbow_l": 70, "wrist_l": 20, "shoulder_r": -30, "elbow_r": -60,
        "hip_l": 35, "knee_l": -25, "hip_r": -8, "neck": 12, "waist": 6}
OUTSIDE = ("stick_man_grey.png", "nurse.png", "teddy.png")
GALLERY_POSE = {"shoulder_l": 70, "elbow_l": 60, "shoulder_r": -45, "elbow_r": -50, "hip_l": 30,
                "knee_l": -40, "hip_r": -10, "neck": 10, "waist": 5}


def render(picture: Path, out_dir: Path, size=(960, 560), names=("fit-overlay.png", "fit-posed.png"),
           pose=None) -> list[Path]:
    import tempfile

    import pygame

    from puppet.draw.window import open_screen
    from puppet.fit.editor import Editor
    from puppet.fit.session import open_session

    out_dir.mkdir(parents=True, exist_ok=True)
    screen = open_screen(size, headless=True)
    with tempfile.TemporaryDirectory() as tmp:
        session = open_session(picture, Path(tmp) / picture.stem)
        editor = Editor(screen, session)
        try:
            editor.selected = editor.hovered = next(k for k in session.figure.handles()
                                                    if session.figure.label(k) == "elbow_l")
            editor.message = editor.describe(editor.selected)
            shots = [out_dir / n for n in names]
            pygame.image.save(editor.screenshot(), str(shots[0]))
            editor.mode, editor.selected, editor.hovered = "pose", None, None
            editor.angles = {k: math.radians(v) for k, v in (pose or POSE).items()}
            editor.message = "pose: drag a limb to turn its joint, R for the picture's pose"
            pygame.image.save(editor.screenshot(), str(shots[1]))
        finally:
            editor.close()
            session.close()
            screen.close()
    return shots


def side_by_side(picture: Path, out: Path) -> Path:
    """One picture's proposed skeleton and a pose of its character, side by side."""
    import tempfile

    import pygame

    with tempfile.TemporaryDirectory() as tmp:
        a, b = render(picture, Path(tmp), (480, 520), ("a.png", "b.png"), GALLERY_POSE)
        left, right = pygame.image.load(str(a)), pygame.image.load(str(b))
        both = pygame.Surface((left.get_width() + right.get_width(), left.get_height()))
        both.blit(left, (0, 0))
        both.blit(right, (left.get_width(), 0))
        pygame.image.save(both, str(out))
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    picture = Path(argv[0]) if argv else ROOT / "config" / "characters" / "kid" / "kid.png"
    out_dir = Path(argv[1]) if len(argv) > 1 else ROOT / "docs" / "fit"
    paths = render(picture, out_dir)
    if not argv:
        paths += [side_by_side(ROOT / "tests" / "data" / "fit" / name, out_dir / f"fit-{Path(name).stem}.png")
                  for name in OUTSIDE]
    for path in paths:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
