"""Draws the README's picture of the three texture mappings: the kid's striped elbow, bent
the same, in `affine`, `bilinear` and `perspective`, side by side, by puppet's own renderer
(headless: SDL's software renderer, the picture `puppet render` would give).

    python tools/mappings_picture.py [--angle 60] [--out docs/mappings.png] [--force]
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ["SDL_AUDIODRIVER"] = "dummy"

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import pygame  # noqa: E402

from puppet.draw.renderer import CharacterRenderer  # noqa: E402
from puppet.draw.triangles import MAPPINGS  # noqa: E402
from puppet.draw.view import View  # noqa: E402
from puppet.draw.window import open_screen  # noqa: E402
from rig.character import Character  # noqa: E402

JOINT, CROP, ZOOM = "elbow_l", (150, 110), 2   # px of the picture around the pivot; enlarged
BACKGROUND = (236, 240, 244, 255)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--angle", type=float, default=60.0, help="the elbow's bend, degrees")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "mappings.png")
    ap.add_argument("--force", action="store_true", help="replace --out if it exists")
    args = ap.parse_args()
    if args.out.exists() and not args.force:
        print(f"{args.out}: exists (--force to replace it)", file=sys.stderr)
        return 2
    kid = Character.load(ROOT / "config" / "characters" / "kid" / "character.toml")
    mesh = kid.pose({JOINT: math.radians(args.angle)})
    cx, cy = kid.layout.joint_pivots(mesh)[kid.joint_names.index(JOINT)]
    side, high = CROP[0] * ZOOM, CROP[1] * ZOOM
    screen = open_screen((side, high), headless=True)
    view = View(ZOOM, (side / 2 - cx * ZOOM, 0.62 * high - cy * ZOOM))
    font = pygame.font.SysFont(None, 30)
    sheet = pygame.Surface((side * len(MAPPINGS), high + 36))
    sheet.fill(BACKGROUND[:3])
    for k, mapping in enumerate(MAPPINGS):
        drawer = CharacterRenderer(screen.renderer, screen.window, kid, mapping)
        screen.renderer.draw_color = BACKGROUND
        screen.renderer.clear()
        drawer.draw(mesh, view)
        sheet.blit(screen.renderer.to_surface(), (k * side, 36))
        drawer.close()
        label = font.render(f"{mapping}", True, (30, 30, 30))
        sheet.blit(label, (k * side + (side - label.get_width()) // 2, 8))
    screen.close()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    pygame.image.save(sheet, str(args.out))
    print(f"{args.out}: {JOINT} at {args.angle:g} deg in {', '.join(MAPPINGS)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
