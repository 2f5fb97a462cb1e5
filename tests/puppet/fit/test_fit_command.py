"""`puppet fit` from the command line: --auto writes a folder the rig loads; pictures that
are not pictures, too small, empty or shapeless are one line and status 2."""
import shutil

import numpy as np
import pytest
from PIL import Image

from puppet.cli import main
from rig.character import Character
from shared import KID_DIR
from test_fit_figures import save, stick_figure


def run(capsys, *argv):
    rc = main(["fit", *map(str, argv)])
    out, err = capsys.readouterr()
    return rc, out, err


def test_auto_writes_a_character_that_loads_and_poses(tmp_path, capsys):
    rc, out, err = run(capsys, KID_DIR / "kid.png", "--auto", "--out", tmp_path / "mine")
    assert rc == 0 and err == ""
    assert out == f"wrote {tmp_path / 'mine' / 'character.toml'}\n"
    ch = Character.load(tmp_path / "mine" / "character.toml")
    assert ch.name == "mine" and ch.picture_size == (640, 720)
    assert ch.image_path.name == "kid_layers.png" and ch.image_size[0] > 640   # the limbs beside it
    assert len(ch.joint_names) == 14
    assert np.isfinite(ch.pose({n: 2.0 for n in ch.joint_names}).vertices).all()
    same = np.asarray(Image.open(tmp_path / "mine" / "kid.png")) == np.asarray(Image.open(KID_DIR / "kid.png"))
    assert same.all()                                     # the picture, copied as it was


def test_the_default_folder_is_named_for_the_picture(tmp_path, capsys, monkeypatch):
    shutil.copyfile(KID_DIR / "kid.png", tmp_path / "My Kid.png")
    monkeypatch.chdir(tmp_path)
    rc, out, _ = run(capsys, "My Kid.png", "--auto")
    assert rc == 0
    assert Character.load(tmp_path / "config" / "characters" / "my_kid" / "character.toml").name == "my_kid"


def test_a_picture_on_a_coloured_background_is_keyed_out(tmp_path, capsys):
    src = save(stick_figure(background=(20, 180, 40, 255)), tmp_path / "green.jpg", "RGB")
    rc, _, err = run(capsys, src, "--auto", "--out", tmp_path / "green", "--key-colour", "#14B428")
    assert rc == 0, err
    ch = Character.load(tmp_path / "green" / "character.toml")
    alpha = np.asarray(Image.open(tmp_path / "green" / "green.png").convert("RGBA"))[..., 3]
    truth = stick_figure().rgba[..., 3] > 0
    assert ch.image_path.name == "green_layers.png"
    assert ((alpha >= 128) == truth).mean() > 0.99        # background transparent, figure kept


def test_a_saved_folder_is_not_overwritten_by_auto(tmp_path, capsys):
    run(capsys, KID_DIR / "kid.png", "--auto", "--out", tmp_path / "mine")
    before = (tmp_path / "mine" / "character.toml").read_text()
    rc, out, err = run(capsys, tmp_path / "mine", "--auto")
    assert rc == 2 and out == ""
    assert "--auto makes a new character from a picture" in err
    assert (tmp_path / "mine" / "character.toml").read_text() == before


def _blank(path, size=(200, 200), fill=(0, 0, 0, 0)):
    Image.new("RGBA", size, fill).save(path)
    return path


def _blob(path):
    rgba = np.zeros((300, 300, 4), np.uint8)
    yy, xx = np.mgrid[:300, :300]
    rgba[(xx - 150) ** 2 + (yy - 150) ** 2 < 100 ** 2] = (200, 100, 50, 255)
    Image.fromarray(rgba, "RGBA").save(path)
    return path


@pytest.mark.parametrize("make, complaint", [
    (lambda p: (p / "notes.png").write_text("not a picture") and p / "notes.png", "not an image"),
    (lambda p: _blank(p / "tiny.png", (16, 16), (9, 9, 9, 255)), "the image is 16x16 px"),
    (lambda p: _blank(p / "empty.png"), "no figure found"),
    (lambda p: p / "absent.png", "no such file"),
])
def test_a_bad_picture_is_one_line_and_status_2(tmp_path, capsys, make, complaint):
    rc, out, err = run(capsys, make(tmp_path), "--auto", "--out", tmp_path / "out")
    assert rc == 2 and out == ""
    assert err.startswith("puppet fit: ") and err.count("\n") == 1
    assert complaint in err
    assert not (tmp_path / "out").exists()


def test_a_figure_with_no_limbs_apart_still_gets_a_character_with_its_guesses_named(tmp_path, capsys):
    rc, out, err = run(capsys, _blob(tmp_path / "blob.png"), "--auto", "--out", tmp_path / "out")
    assert rc == 0 and out == f"wrote {tmp_path / 'out' / 'character.toml'}\n"
    assert err.startswith("note: unsure of ") and "shoulder_r" in err.splitlines()[0]
    ch = Character.load(tmp_path / "out" / "character.toml")
    assert len(ch.joint_names) == 14


def test_a_bad_key_colour_is_one_line_and_status_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:        # refused by the argument parser, as --background is
        run(capsys, KID_DIR / "kid.png", "--auto", "--out", tmp_path / "o", "--key-colour", "green")
    err = capsys.readouterr().err
    assert stop.value.code == 2 and err.count("\n") == 1
    assert "--key-colour" in err and "expected #RRGGBB, got 'green'" in err


def test_without_a_display_the_editor_says_to_use_auto(tmp_path, capsys, monkeypatch):
    for var in ("SDL_VIDEODRIVER", "DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(var, raising=False)
    rc, _, err = run(capsys, KID_DIR / "kid.png", "--out", tmp_path / "o")
    assert rc == 2 and "no display to open the editor on: use --auto" in err


def test_the_editor_opens_saves_with_s_and_quits_with_escape(tmp_path, capsys, monkeypatch):
    """The whole interactive command, on SDL's dummy display: the user's keys are posted
    as soon as the window is open."""
    import pygame

    import puppet.draw.window

    real = puppet.draw.window.open_screen

    def open_and_type(*args, **kwargs):
        screen = real(*args, **kwargs)
        for k in (pygame.K_s, pygame.K_ESCAPE):
            pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=k, mod=0, unicode="", scancode=0))
        return screen

    monkeypatch.setattr(puppet.draw.window, "open_screen", open_and_type)
    rc, out, err = run(capsys, KID_DIR / "kid.png", "--out", tmp_path / "mine", "--size", "800x600")
    assert rc == 0, err
    assert out == f"saved {tmp_path / 'mine' / 'character.toml'}\n"
    assert Character.load(tmp_path / "mine" / "character.toml").name == "mine"


def test_an_out_folder_that_is_a_file_is_one_line_and_status_2(tmp_path, capsys):
    (tmp_path / "taken").write_text("a file")
    rc, _, err = run(capsys, KID_DIR / "kid.png", "--auto", "--out", tmp_path / "taken")
    assert rc == 2 and "taken: cannot write the character there" in err and err.count("\n") == 1
