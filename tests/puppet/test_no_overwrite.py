"""No command replaces a file that is there unless the user says --force, and none writes
over a file it reads, --force or not: export-csv, export-bvh, render, the screenshots of
live and play, bench --json and a second `puppet fit --auto`. Each refusal is one line and
status 2, and the file is as it was."""
import json
import shutil

import pytest

from puppet.cli import main
from puppet.errors import UserError
from puppet.outputs import fresh_name, write_text
from shared import KID_DIR, STICK_DIR
from takes.format import Take
from takes.writer import write_take


@pytest.fixture
def take(tmp_path):
    """A one-second take of the kid's waist."""
    return write_take(Take.from_arrays(["waist"], [0.0, 0.5, 1.0], [[0.0], [10.0], [0.0]],
                                       character="kid"), tmp_path / "t.take.jsonl")


def refused(capsys, argv, *words) -> str:
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in err if ": warning: " not in line]
    assert len(errors) == 1, err
    for w in words:
        assert w in errors[0]
    return errors[0]


def written(capsys, argv) -> str:
    assert main([str(a) for a in argv]) == 0, capsys.readouterr().err
    return capsys.readouterr().out


@pytest.mark.parametrize("command,suffix", [("export-csv", ".csv"), ("export-bvh", ".bvh")])
def test_an_export_does_not_replace_a_file_unless_forced(tmp_path, take, capsys, command, suffix):
    out = tmp_path / f"mine{suffix}"
    out.write_text("my notes\n")
    refused(capsys, [command, take, out], str(out), "exists", "--force")
    assert out.read_text() == "my notes\n"
    written(capsys, [command, take, out, "--force"])
    assert out.read_text() != "my notes\n"


@pytest.mark.parametrize("command", ["export-csv", "export-bvh"])
def test_an_export_never_writes_over_the_take_it_reads(take, capsys, command):
    before = take.read_bytes()
    for force in ([], ["--force"]):
        refused(capsys, [command, take, take, *force], "which this reads")
        assert take.read_bytes() == before


def test_render_does_not_replace_a_gif_or_frames_unless_forced(tmp_path, take, capsys):
    gif = tmp_path / "show.gif"
    gif.write_bytes(b"mine")
    refused(capsys, ["render", take, "--out", gif, "--size", "64x64"], "exists", "--force")
    assert gif.read_bytes() == b"mine"
    written(capsys, ["render", take, "--out", gif, "--size", "64x64", "--force"])
    assert gif.read_bytes()[:3] == b"GIF"
    frames = tmp_path / "frames"
    frames.mkdir()
    (frames / "frame_00000.png").write_bytes(b"mine")
    refused(capsys, ["render", take, "--out", frames, "--size", "64x64"], "--force")
    assert (frames / "frame_00000.png").read_bytes() == b"mine"
    written(capsys, ["render", take, "--out", frames, "--size", "64x64", "--force"])
    assert (frames / "frame_00000.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("command", ["live", "play"])
def test_a_screenshot_does_not_replace_a_file_unless_forced(tmp_path, take, capsys, command):
    shot = tmp_path / "shot.png"
    shot.write_bytes(b"mine")
    argv = (["live", "--device", "mouse"] if command == "live" else ["play", take]) + \
        ["--headless", "--frames", 2, "--screenshot", shot]
    refused(capsys, argv, "--screenshot", "exists", "--force")
    assert shot.read_bytes() == b"mine"
    written(capsys, argv + ["--force"])
    assert shot.read_bytes()[:4] == b"\x89PNG"
    refused(capsys, argv[:-1] + [tmp_path, "--force"], "is a folder")


def test_a_screenshot_never_writes_over_an_input(tmp_path, take, capsys):
    shutil.copytree(STICK_DIR, tmp_path / "stick")
    character, picture = tmp_path / "stick" / "character.toml", tmp_path / "stick" / "stick.png"
    before = picture.read_bytes()
    for shot in (picture, character):
        refused(capsys, ["live", "--device", "mouse", "--headless", "--frames", 2, "--character",
                         character, "--screenshot", shot, "--force"], "which this reads")
    refused(capsys, ["play", take, "--headless", "--frames", 2, "--screenshot", take, "--force"],
            "which this reads")
    assert picture.read_bytes() == before


def test_bench_json_is_refused_before_measuring(tmp_path, capsys):
    out = tmp_path / "bench.json"
    out.write_text("{}")
    refused(capsys, ["bench", "--quick", "--json", out], "--json", "exists", "--force")
    refused(capsys, ["bench", "--quick", "--json", tmp_path], "--json", "is a folder")
    refused(capsys, ["bench", "--quick", "--json", KID_DIR / "character.toml", "--force"],
            "which this reads")
    assert out.read_text() == "{}"


def test_writing_to_a_full_disk_is_one_line():
    with pytest.raises(UserError, match="/dev/full: cannot write it"):
        write_text("/dev/full", json.dumps({"rows": []}), "--json")


def test_a_second_fit_keeps_the_saved_character_unless_forced(tmp_path, capsys):
    picture = tmp_path / "me.png"
    shutil.copy(KID_DIR / "kid.png", picture)
    out = tmp_path / "me"
    written(capsys, ["fit", picture, "--auto", "--out", out])
    saved = out / "character.toml"
    saved.write_text(saved.read_text() + "# my edits\n")
    refused(capsys, ["fit", picture, "--auto", "--out", out], "character.toml", "--force")
    assert saved.read_text().endswith("# my edits\n")
    written(capsys, ["fit", picture, "--auto", "--out", out, "--force"])
    assert not saved.read_text().endswith("# my edits\n")
    assert picture.read_bytes() == (KID_DIR / "kid.png").read_bytes()     # the input untouched


def test_an_output_puppet_names_itself_takes_a_fresh_name(tmp_path):
    first = tmp_path / "puppet-live.png"
    assert fresh_name(first) == first
    first.write_bytes(b"")
    assert fresh_name(first) == tmp_path / "puppet-live-2.png"
    (tmp_path / "puppet-live-2.png").write_bytes(b"")
    assert fresh_name(first) == tmp_path / "puppet-live-3.png"
