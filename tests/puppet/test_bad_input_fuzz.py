"""Whatever a user feeds puppet — character files, armature files, takes, pictures, option
values — it answers with success, or with status 2 and one line naming what is wrong: never
a traceback, never a hang, never without bound in memory. Each example runs the real CLI
in a subprocess under a memory limit (RLIMIT_AS) and a time limit; `puppet check` is given
several generated files at once (one line each), so a run tries many inputs.

The generators start from the real files (the stick figure, the simulated armature, a
short take) and break them the way people and programs do: a number replaced by 1e308,
10**400, nan or a string, a key dropped, a table turned into a list, the text cut short,
thousands of nested brackets, a pipe or /dev/zero where a file should be."""
from __future__ import annotations

import copy
import json
import os
import resource
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from shared import SIM, STICK_DIR

MEMORY = 1536 << 20          # bytes of address space: puppet with pygame needs about 0.6 GiB
TIMEOUT = 60                 # s for one run, on a loaded machine (a hang is caught by this)
# No shrinking: each example is a process or two, and the failing input is printed whole.
# The same examples every run (CI stays quick and repeatable); PUPPET_FUZZ=N runs N times
# as many, new ones each time, for a longer search by hand.
SCALE = int(os.environ.get("PUPPET_FUZZ", "0") or 0)
FUZZ = settings(max_examples=6 * max(SCALE, 1), derandomize=not SCALE, database=None,
                phases=[Phase.explicit, Phase.generate], print_blob=False,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                       HealthCheck.data_too_large])


def _limits() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))
    resource.setrlimit(resource.RLIMIT_CPU, (TIMEOUT, TIMEOUT))


def puppet(*args, cwd) -> subprocess.CompletedProcess:
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy",
               PYGAME_HIDE_SUPPORT_PROMPT="1")
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    return subprocess.run([sys.executable, "-m", "puppet", *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=TIMEOUT, preexec_fn=_limits,
                          stdin=subprocess.DEVNULL)


def errors(r: subprocess.CompletedProcess, command: str) -> list[str]:
    """The error lines of a run that ended as a user's error should: status 0 or 2, no
    traceback, every stderr line puppet's own; warnings apart, what is left is the errors."""
    assert r.returncode in (0, 2), f"status {r.returncode}\n{r.stderr[-3000:]}"
    assert "Traceback" not in r.stderr, r.stderr[-3000:]
    lines = r.stderr.splitlines()
    assert all(line.startswith(f"puppet {command}") for line in lines), r.stderr[-3000:]
    return [line for line in lines if not line.startswith(f"puppet {command}: warning:")]


def one_line_or_success(r: subprocess.CompletedProcess, command: str) -> None:
    errs = errors(r, command)
    assert len(errs) == (1 if r.returncode == 2 else 0), r.stderr[-3000:]


def check_each(files: list[Path], cwd: Path) -> list[bool]:
    """`puppet check` on all the files at once: one line each, on stdout when it is fine
    and on stderr when not; which were fine."""
    r = puppet("check", *files, cwd=cwd)
    errs = errors(r, "check")
    ok_lines = [line for line in r.stdout.splitlines() if ": ok: " in line]
    assert len(ok_lines) + len(errs) == len(files), r.stdout + r.stderr
    assert (r.returncode == 2) == bool(errs)
    fine = [any(line.startswith(f"{f}: ok: ") for line in ok_lines) for f in files]
    for f, good in zip(files, fine):
        assert good or any(line.startswith(f"puppet check: {f}") for line in errs), (f, r.stderr)
    return fine


# -- values people and programs put where a number belongs ---------------------------------

NASTY = st.sampled_from([
    0, -1, 1e308, -1e308, 1e12, -1e12, 1e-300, 2 ** 63, 10 ** 400, -(10 ** 400),
    float("nan"), float("inf"), float("-inf"), True, "", "12", "é\x00", [], [1e308, 1e308],
    [10 ** 400, 0], [[[]]], {}, {"a": 1},
])


def _places(doc, path=()):
    """Every key path in a parsed document (tables, arrays, values)."""
    out = [path] if path else []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _places(v, path + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _places(v, path + (i,))
    return out


def _set(doc, path, value):
    for k in path[:-1]:
        doc = doc[k]
    if value is _DROP:
        del doc[path[-1]]
    else:
        doc[path[-1]] = value


_DROP = object()


@st.composite
def broken_toml(draw, base: dict) -> str:
    """The document with one to three values replaced or dropped, as TOML text; sometimes
    the text is then cut short, or given a line of deeply nested arrays."""
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        places = _places(doc)
        if not places:
            break
        path = draw(st.sampled_from(places))
        _set(doc, path, draw(st.one_of(NASTY, st.just(_DROP))))
    try:
        text = tomli_w.dumps(doc)
    except (TypeError, ValueError):        # a value TOML cannot hold (NUL in a key …)
        text = tomli_w.dumps(base)
    tail = draw(st.sampled_from(["", "cut", "nest", "bytes"]))
    if tail == "cut":
        text = text[:draw(st.integers(0, len(text)))]
    elif tail == "nest":
        text += "deep = " + "[" * 50_000 + "\n"
    elif tail == "bytes":
        text += "\udcff\n"               # written as bytes that are not UTF-8
    return text


CHARACTER = tomllib.loads((STICK_DIR / "character.toml").read_text())
ARMATURE = tomllib.loads(SIM.read_text())


@pytest.fixture
def room(tmp_path):
    """A folder with the stick figure's picture, a FIFO and a sub-folder in it."""
    shutil.copy(STICK_DIR / "stick.png", tmp_path / "stick.png")
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "folder").mkdir()
    return tmp_path


def _files(room: Path, texts: list[str], suffix: str) -> list[Path]:
    files = []
    for k, text in enumerate(texts):
        f = room / f"f{k}{suffix}"
        f.write_text(text, encoding="utf-8", errors="surrogatepass")
        files.append(f)
    return files


# -- character files ------------------------------------------------------------------------

@FUZZ
@given(texts=st.lists(broken_toml(CHARACTER), min_size=8, max_size=8))
def test_broken_character_files_are_one_line_each(room, texts):
    check_each(_files(room, texts, ".toml") + [room / "fifo", Path("/dev/zero"), room / "folder"],
               room)


@settings(FUZZ, max_examples=4 * max(SCALE, 1))
@given(text=broken_toml(CHARACTER))
def test_what_check_accepts_live_draws(room, text):
    """`puppet check` passes only what `puppet live` can then draw."""
    (f,) = _files(room, [text], ".toml")
    (fine,) = check_each([f], room)
    r = puppet("live", "--headless", "--frames", 2, "--device", "mouse", "--character", f,
               "--screenshot", room / "shot.png", "--force", cwd=room)
    one_line_or_success(r, "live")
    assert (r.returncode == 0) == fine, r.stderr


# -- armature files -------------------------------------------------------------------------

@FUZZ
@given(texts=st.lists(broken_toml(ARMATURE), min_size=8, max_size=8))
def test_broken_armature_files_are_one_line_each(room, texts):
    check_each(_files(room, texts, ".toml"), room)


# -- takes ----------------------------------------------------------------------------------

HEADER = {"format": "puppet-take", "version": 1, "joints": ["waist", "neck"], "units": "deg"}
GOOD_LINES = [{"t": 0.0, "q": [1.0, 2.0]}, {"t": 0.5, "q": [3.0, None], "raw": [1, 2]},
              {"event": "marker", "t": 0.2, "label": "cue"}, {"t": 1.0, "q": [0, 0]}]
BAD_LINES = st.sampled_from([
    "[" * 100_000, '{"t": 0, "q": [' + "9" * 5000 + ", 0]}", '{"end": true, "frames": 1e400}',
    '{"t": ' + "9" * 400 + ', "q": [1, 2]}', '{"t": 0, "q": [' + "9" * 400 + ", 1]}",
    '{"t": 1e400, "q": [1, 2]}', '{"t": 1e7, "q": [1, 2]}', '{"t": -1, "q": [1, 2]}',
    '{"t": 2, "q": [1e400, -1e400]}', '{"t": 2, "q": [1, 2], "raw": [1.5, 1e300]}',
    '{"t": 2, "q": [1]}', '{"t": 2, "q": "ab"}', '{"t": 2, "q": [true, {}]}', "[]", "null",
    '{"event": "marker", "t": ' + "9" * 400 + "}", '{"end": true, "frames": -1}',
    '{"end": true, "frames": 2}', "\x00" * 10, "\xff\xfe", '{"t": 0', "{}",
])


@st.composite
def broken_take(draw) -> str:
    header = copy.deepcopy(HEADER)
    if draw(st.booleans()):
        path = draw(st.sampled_from(_places(header)))
        _set(header, path, draw(st.one_of(NASTY, st.just(_DROP))))
    lines = [json.dumps(header) if draw(st.integers(0, 9)) else draw(BAD_LINES)]
    for _ in range(draw(st.integers(0, 5))):
        lines.append(draw(st.one_of(st.sampled_from(GOOD_LINES).map(json.dumps), BAD_LINES)))
    return "\n".join(lines) + draw(st.sampled_from(["\n", "", "\n\n"]))


@FUZZ
@given(texts=st.lists(broken_take(), min_size=10, max_size=10))
def test_broken_takes_are_one_line_each_in_check(room, texts):
    check_each(_files(room, texts, ".take.jsonl") + [room / "fifo"], room)


READERS = st.sampled_from([
    ["export-csv", "{take}", "{out}.csv", "--fps", "1000"],
    ["export-bvh", "{take}", "{out}.bvh", "--character", str(STICK_DIR / "character.toml")],
    ["render", "{take}", "--out", "{out}.gif", "--size", "64x64", "--fps", "5",
     "--character", str(STICK_DIR / "character.toml")],
    ["play", "{take}", "--headless", "--frames", "2", "--character", str(STICK_DIR / "character.toml")],
    ["live", "--headless", "--frames", "2", "--device", "replay:{take}",
     "--character", str(STICK_DIR / "character.toml")],
])


@settings(FUZZ, max_examples=8 * max(SCALE, 1))
@given(text=broken_take(), argv=READERS)
def test_broken_takes_in_every_reader(room, text, argv):
    (take,) = _files(room, [text], ".take.jsonl")
    r = puppet(*[a.format(take=take, out=room / "out") for a in argv], cwd=room)
    one_line_or_success(r, argv[0])


# -- pictures -------------------------------------------------------------------------------

def _png(width: int, height: int, body: bytes) -> bytes:
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", body) + chunk(b"IEND", b"")


@st.composite
def broken_picture(draw) -> bytes:
    good = (STICK_DIR / "stick.png").read_bytes()
    kind = draw(st.sampled_from(["cut", "flip", "header", "random"]))
    if kind == "cut":
        return good[:draw(st.integers(0, len(good) - 1))]
    if kind == "flip":
        data = bytearray(good)
        for _ in range(draw(st.integers(1, 8))):
            data[draw(st.integers(0, len(data) - 1))] ^= 1 << draw(st.integers(0, 7))
        return bytes(data)
    if kind == "header":
        w, h = (draw(st.sampled_from([0, 1, 400, 20000, 2 ** 31 - 1, 2 ** 32 - 1])) for _ in "wh")
        import zlib
        return _png(w, h, zlib.compress(b"\0" * draw(st.integers(0, 4096))))
    return draw(st.binary(max_size=256))


@FUZZ
@given(pictures=st.lists(broken_picture(), min_size=8, max_size=8))
def test_broken_pictures_are_one_line_each(room, pictures):
    files = []
    for k, data in enumerate(pictures + [None, None]):
        name = f"p{k}.png"
        if data is not None:
            (room / name).write_bytes(data)
        else:                        # the picture a FIFO, or a folder
            name = "fifo" if k == len(pictures) else "folder"
        doc = dict(CHARACTER, image=name)
        f = room / f"c{k}.toml"
        f.write_text(tomli_w.dumps(doc))
        files.append(f)
    fine = check_each(files, room)
    assert not any(fine[len(pictures):])


@settings(FUZZ, max_examples=4 * max(SCALE, 1))
@given(picture=broken_picture())
def test_broken_pictures_in_fit(room, picture):
    (room / "me.png").write_bytes(picture)
    r = puppet("fit", room / "me.png", "--auto", "--out", room / "me", cwd=room)
    one_line_or_success(r, "fit")


# -- option values --------------------------------------------------------------------------

VALUES = st.sampled_from([
    "", "0", "-1", "1e-300", "1e300", "nan", "inf", "9" * 5000, "x", "0x0", "64x64",
    "99999x99999", "é", "{fifo}", "/dev/zero", "{folder}", "{missing}", "{take}",
    "serial:socket://127.0.0.1:99999", "serial:socket://localhost", "replay:{fifo}",
    "replay:/dev/zero", "dynamixel:{missing}", "loop://?x=y", "socket://localhost",
    "localhost:99999", "127.0.0.1:0", "[::1]:x", ":9000", "#00FF00", "#GGGGGG",
])
COMMANDS = st.sampled_from([
    ("live", ["--headless", "--frames", "2", "--device", "mouse"],
     ["--fps", "--size", "--frames", "--screenshot", "--character", "--device", "--armature",
      "--mapping", "--record", "--background", "--osc-out", "--vmc-out", "--control"]),
    ("play", ["{take}", "--headless", "--frames", "2"],
     ["--fps", "--speed", "--size", "--frames", "--screenshot", "--character"]),
    ("render", ["{take}", "--out", "{out}.gif", "--size", "64x64"],
     ["--fps", "--size", "--out", "--character", "--background", "--mapping"]),
    ("export-csv", ["{take}", "{out}.csv"], ["--fps"]),
    ("export-bvh", ["{take}", "{out}.bvh"], ["--fps", "--scale", "--character"]),
    ("check", ["{take}"], []),
    ("fit", ["{missing}", "--auto"], ["--out", "--key-colour", "--size"]),
    ("calibrate", ["{pots}"], ["--port"]),
])


@settings(FUZZ, max_examples=10 * max(SCALE, 1))
@given(command=COMMANDS, data=st.data())
def test_any_option_value_is_success_or_one_line(room, command, data):
    name, base, options = command
    (room / "ok.take.jsonl").write_text(json.dumps(HEADER) + "\n" + "\n".join(
        json.dumps(line) for line in GOOD_LINES) + '\n{"end": true, "frames": 3}\n')
    (room / "pots.toml").write_text('name = "pots"\n[device]\nkind = "serial"\n[[channel]]\n'
                                    'joint = "waist"\nraw_range = [0, 1023]\n'
                                    'angle_range = [-135.0, 135.0]\n')
    names = dict(take=room / "ok.take.jsonl", fifo=room / "fifo", folder=room / "folder",
                 missing=room / "missing" / "x", out=room / "out", pots=room / "pots.toml")
    argv = [name] + base
    if options:
        for option in data.draw(st.lists(st.sampled_from(options), min_size=1, max_size=3,
                                         unique=True)):
            argv += [option, data.draw(VALUES)]
    argv = [a.format(**names) for a in argv]
    if name == "fit" and argv[1] == str(names["missing"]):
        argv[1] = str(data.draw(st.sampled_from([names["fifo"], "/dev/zero", names["folder"],
                                                 names["missing"]])))
    one_line_or_success(puppet(*argv, cwd=room), name)
