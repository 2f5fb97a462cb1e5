"""`puppet render`: a take drawn offline by the live renderer into numbered PNGs, a GIF or an
MP4; a progress bar only on a terminal; a clear line when the MP4 extra is missing."""
import os
import subprocess
import sys

import imageio_ffmpeg  # the test extra installs it: never skipped
import numpy as np
import pytest
from PIL import Image

from puppet.cli import main
from puppet.draw import BACKGROUND
from shared import ROOT
from takes.format import Take
from takes.writer import write_take

DEMO = ROOT / "config" / "characters" / "kid" / "demo.take.jsonl"
ENV = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy")


def pixels(path):
    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def test_a_folder_of_numbered_pngs(tmp_path, capsys):
    out = tmp_path / "frames"
    assert main(["render", str(DEMO), "--out", str(out), "--fps", "5", "--size", "320x180"]) == 0
    files = sorted(out.iterdir())
    assert [f.name for f in files] == [f"frame_{k:05d}.png" for k in range(20)]   # 3.99 s at 5 fps
    first, later = pixels(files[0]), pixels(files[3])
    assert first.shape == (180, 320, 3)
    assert (first[0, 0] == BACKGROUND).all() and (first[-1, -1] == BACKGROUND).all()
    kid = np.abs(first - BACKGROUND).max(axis=-1) > 40
    assert 0.05 < kid.mean() < 0.5                        # the character is drawn, and fits
    assert np.any(first != later)                         # and it moves
    assert "20 frames, 320x180 at 5 fps" in capsys.readouterr().out


def test_each_mapping_renders_the_take_its_own_way(tmp_path):
    """--mapping: the same frames, the joints drawn differently (the rods alike)."""
    frames = {}
    for mapping in ("bilinear", "perspective"):
        out = tmp_path / mapping
        assert main(["render", str(DEMO), "--out", str(out), "--fps", "1", "--size", "640x360",
                     "--mapping", mapping]) == 0
        frames[mapping] = [pixels(f) for f in sorted(out.iterdir())]
    assert len(frames["bilinear"]) == len(frames["perspective"]) == 4
    differ = [np.any(a != b, axis=-1).mean() for a, b in zip(frames["bilinear"], frames["perspective"])]
    assert max(differ) > 0.001 and max(differ) < 0.1          # bent joints differ; the most is alike


def test_a_gif_at_25_fps_loops(tmp_path):
    out = tmp_path / "demo.gif"
    assert main(["render", str(DEMO), "--out", str(out), "--size", "160x90"]) == 0
    with Image.open(out) as gif:
        assert gif.size == (160, 90) and gif.n_frames == 100
        assert gif.info["duration"] == 40 and gif.info["loop"] == 0
        gif.seek(0)
        a = np.asarray(gif.convert("RGB")).astype(int)
        gif.seek(12)
        b = np.asarray(gif.convert("RGB")).astype(int)
    assert np.any(a != b)
    assert np.abs(a[0, 0] - BACKGROUND).max() <= 8        # one palette, close to the colours


def luma(rgb):
    return np.asarray(rgb, float) @ (0.299, 0.587, 0.114)


def test_an_mp4_has_every_frame_as_the_pngs_show_it(tmp_path):
    out = tmp_path / "demo.mp4"
    args = ["render", str(DEMO), "--fps", "10", "--size", "320x180"]
    assert main(args + ["--out", str(out)]) == 0
    assert main(args + ["--out", str(tmp_path / "png")]) == 0
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    frames = [luma(np.frombuffer(f, np.uint8).reshape(180, 320, 3)) for f in reader]
    assert tuple(meta["size"]) == (320, 180) and meta["fps"] == 10 and len(frames) == 40
    pngs = [luma(pixels(f)) for f in sorted((tmp_path / "png").iterdir())]
    # frame k of the MP4 is PNG k but for the codec's loss (~0.9 of 255 here), and further
    # from the frames beside it (>= 2): every frame is there, in order, none repeated
    for k, frame in enumerate(frames):
        near = np.abs(frame - pngs[k]).mean()
        beside = min(np.abs(frame - pngs[(k + d) % 40]).mean() for d in (-1, 1))
        assert near < 1.5 and near < beside, (k, near, beside)


def run_cli(args, stderr=subprocess.PIPE, prelude=""):
    code = f"import sys\n{prelude}\nfrom puppet.cli import main\nsys.exit(main({args!r}))"
    return subprocess.run([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=stderr,
                          text=True, env=ENV, cwd=ROOT, timeout=120)


def test_without_the_mp4_extra_it_says_how_to_get_it(tmp_path):
    out = tmp_path / "x.mp4"
    # as if imageio-ffmpeg were not installed: Python refuses to import a module set to None
    done = run_cli(["render", str(DEMO), "--out", str(out)],
                   prelude="sys.modules['imageio_ffmpeg'] = None")
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "pip install 'puppet[mp4]'" in done.stderr
    assert not out.exists()


def test_the_progress_bar_shows_on_a_terminal_only(tmp_path):
    args = ["render", str(DEMO), "--fps", "5", "--size", "64x64"]
    piped = run_cli(args + ["--out", str(tmp_path / "a")])
    assert piped.returncode == 0 and piped.stderr == ""
    master, slave = os.openpty()
    try:
        tty = run_cli(args + ["--out", str(tmp_path / "b")], stderr=slave)
        os.close(slave)
        shown = b""
        while True:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                break
            if not chunk:
                break
            shown += chunk
    finally:
        os.close(master)
    assert tty.returncode == 0
    assert b"100%  20/20" in shown and shown.count(b"\r") >= 2


def test_joints_the_take_lacks_stay_at_rest_with_one_warning(tmp_path, capsys):
    take = Take.from_arrays(["elbow_l"], [0, 1], [[0], [90]], character="kid")
    path = write_take(take, tmp_path / "one.take.jsonl")
    assert main(["render", str(path), "--out", str(tmp_path / "f"), "--fps", "1",
                 "--size", "64x64"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "waist" in err[0] and "at rest" in err[0]


def test_a_take_for_an_unknown_character_falls_back_with_a_warning(tmp_path, capsys):
    take = Take.from_arrays(["elbow_l"], [0], [[0]], character="dragon")
    path = write_take(take, tmp_path / "d.take.jsonl")
    assert main(["render", str(path), "--out", str(tmp_path / "f"), "--size", "64x64"]) == 0
    err = capsys.readouterr().err
    assert "'dragon'" in err and "--character" in err


@pytest.mark.parametrize("out,message", [
    ("frames", "already holds rendered frames"),
    ("nowhere/x.gif", "no such folder"),
])
def test_bad_outputs_are_one_line_and_status_2(tmp_path, capsys, out, message):
    (tmp_path / "frames").mkdir()
    (tmp_path / "frames" / "frame_00000.png").write_bytes(b"")
    assert main(["render", str(DEMO), "--out", str(tmp_path / out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
