"""`puppet fit` over the evaluation set (tests/data/fit/, its SOURCES says where each picture
came from), and how responsive the editor is on one picture.

    python benchmarks/bench_fit.py                 # the evaluation set: one line a picture
    python benchmarks/bench_fit.py --keep DIR      # ... and keep each fitted character in DIR
    python benchmarks/bench_fit.py PICTURE.png     # the editor's timings on one picture

The set: per picture, whether `--auto` gave a character that `puppet check` accepts, the share
of the figure's pixels its rest mesh covers (success: >= 97 %), the share that look different
when the rest pose is drawn by the renderer, the joint error against the hand marks (share of
the figure's height), the ghosts (each limb moved away, the share of its pixels still seen
where it was: with layers, and with one flat picture as before) and the time. Then the totals against the design's targets: >= 90 % of the
set a success, joints median <= 4 % and worst <= 12 %, rest difference <= 1 %, <= 2 s a picture.

One picture: medians (ms) of: measuring the silhouette, proposing the skeleton (place + widths),
rebuilding the Character from the edit (done on every drag step, wheel notch or key), and
one editor frame at 1280x720 in edit mode (picture + mesh outline + skeleton) and in pose
mode (the app's renderer). Also how far the proposal is from the kid's hand-made skeleton.
"""
from __future__ import annotations

import os
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

ROOT = Path(__file__).resolve().parent.parent
KID = ROOT / "config" / "characters" / "kid"


def median_ms(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3)


def evaluate_set(keep: Path | None) -> int:
    import tempfile

    from puppet.draw.window import open_screen
    from puppet.fit import evaluate as ev

    screen = open_screen((1024, 1024), headless=True)      # holds every picture 1:1
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base = keep or Path(tmp)
        for pic in ev.pictures():
            r = ev.evaluate(pic, base / pic.stem.replace(".", "_"), screen)
            rows.append(r)
            je = list(r.joint_errors.values())
            joints = f"{np.median(je):6.1%} {max(je):6.1%}" if je else "     -      -"
            status = "ok  " if r.success else ("thin" if r.ok else "FAIL")
            print(f"{pic.name:28s} {status} cover {r.coverage:6.1%}  differ {r.difference:6.1%}  "
                  f"joints {joints}  ghosts {r.ghosts:5.1%} (flat {r.ghosts_flat:5.1%})  "
                  f"{r.seconds:5.2f} s ({r.cpu:4.2f} CPU)  {r.error[:70]}")
    screen.close()
    ok = [r for r in rows if r.success]
    errs = [e for r in rows for e in r.joint_errors.values()]
    diffs = [r.difference for r in rows if r.ok]
    print(f"\nsuccess          {len(ok)}/{len(rows)} = {len(ok) / len(rows):.0%}    (target >= 90 %)")
    if errs:
        print(f"joint error      median {np.median(errs):.1%}, worst {max(errs):.1%} of the figure's height "
              f"over {len(errs)} joints of {sum(bool(r.joint_errors) for r in rows)} pictures "
              "(target median <= 4 %, worst <= 12 %)")
    if diffs:
        print(f"rest difference  median {np.median(diffs):.2%}, worst {max(diffs):.2%}  (target <= 1 %)")
        made = [r for r in rows if r.ok]
        print(f"ghosts           median {np.median([r.ghosts for r in made]):.1%}, worst "
              f"{max(r.ghosts for r in made):.1%} of a moved limb's pixels left behind on the body "
              f"with layers; one flat picture: median {np.median([r.ghosts_flat for r in made]):.1%}, "
              f"worst {max(r.ghosts_flat for r in made):.1%}")
    print(f"time             median {np.median([r.seconds for r in rows]):.2f} s, "
          f"worst {max(r.seconds for r in rows):.2f} s a picture (target <= 2 s); CPU time median "
          f"{np.median([r.cpu for r in rows]):.2f} s, worst {max(r.cpu for r in rows):.2f} s")
    return 0


def main() -> None:
    if len(sys.argv) == 1 or sys.argv[1] == "--keep":
        keep = Path(sys.argv[2]) if len(sys.argv) > 2 else None
        sys.exit(evaluate_set(keep))
    import pygame

    from puppet.draw.window import open_screen
    from puppet.fit.editor import Editor
    from puppet.fit.model import Figure
    from puppet.fit.propose import propose
    from puppet.fit.session import open_session
    from puppet.fit.silhouette import Silhouette

    picture = Path(sys.argv[1])
    sil = Silhouette.from_image(picture)
    print(f"silhouette            {median_ms(lambda: Silhouette.from_image(picture), 10):7.1f} ms")
    print(f"propose               {median_ms(lambda: propose(sil, 'b', 'b.png'), 10):7.1f} ms")
    fig, _ = propose(sil, "b", "b.png")
    size = (sil.mask.shape[1], sil.mask.shape[0])
    print(f"rebuild after an edit {median_ms(lambda: fig.character(picture.parent, size), 50):7.2f} ms")

    screen = open_screen((1280, 720), headless=True)
    session = open_session(picture, Path("/tmp/puppet-bench-fit"))
    ed = Editor(screen, session)
    for mode in ("edit", "pose"):
        ed.mode = mode
        ed.angles = {"elbow_l": 1.0, "knee_r": 0.6} if mode == "pose" else {}
        print(f"frame, {mode} mode      {median_ms(lambda: (ed.draw(), ed.renderer.present()), 60):7.2f} ms")
    ed.close()
    session.close()
    screen.close()
    pygame.quit()

    if picture == KID / "kid.png":
        made = Figure.from_data(tomllib.loads((KID / "character.toml").read_text()))
        pairs = [(j.at, k.at) for a, b in zip(fig.limbs, made.limbs) for j, k in zip(a.joints, b.joints)]
        err = [np.hypot(*(np.subtract(p, q))) / sil.height for p, q in pairs]
        print(f"joint centres vs the hand-made kid: median {np.median(err):.1%}, worst {max(err):.1%} "
              "of the figure's height")


if __name__ == "__main__":
    main()
