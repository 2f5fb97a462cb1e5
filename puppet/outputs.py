"""Files puppet writes for the user (CSV, BVH, GIF, MP4, frames, screenshots, bench JSON,
a fitted character): never over a file that is there unless the user says --force, and
never over a file the command reads, --force or not. Every refusal is one UserError line
naming the file, checked before the work starts, not after it."""
from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Iterable, Iterator, TextIO

from puppet.errors import UserError

FORCE_HELP = "replace the output if it exists (never one of the inputs)"


def add_force_option(parser) -> None:
    parser.add_argument("--force", action="store_true", help=FORCE_HELP)


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except OSError:
        return False


def check_output(out, force: bool, inputs: Iterable = (), option: str = "",
                 folder: bool = False) -> Path:
    """`out` may be written: its folder exists, it is not one of `inputs` (paths or None),
    and it is not there already unless `force`. `option` names it in messages ("--json");
    `folder`: the output is a folder of files (made if missing)."""
    out = Path(out)
    name = f"{option} {out}" if option else str(out)
    for given in inputs:
        if given is not None and _same_file(out, Path(given)):
            raise UserError(f"{name}: is {Path(given)}, which this reads; write somewhere else")
    parent = out.resolve().parent
    if not parent.is_dir():
        raise UserError(f"{name}: no such folder {parent}")
    if folder:
        if out.exists() and not out.is_dir():
            raise UserError(f"{name}: exists and is not a folder")
        return out            # the writer knows which of its files it would replace
    if out.is_dir():
        raise UserError(f"{name}: is a folder; name the file to write")
    if (out.exists() or out.is_symlink()) and not force:
        raise UserError(f"{name}: exists; give --force to replace it")
    return out


def fresh_name(path) -> Path:
    """`path`, or the first of NAME-2.EXT, NAME-3.EXT, … that is not there: for an output
    puppet names itself (the user asked for no file in particular, so none is refused)."""
    first = candidate = Path(path)
    k = 2
    while candidate.exists() or candidate.is_symlink():
        candidate = first.with_name(f"{first.stem}-{k}{first.suffix}")
        k += 1
    return candidate


def write_text(out, text: str, option: str = "") -> None:
    """Write the text, a failure (a full disk, /dev/full) as one UserError line."""
    try:
        Path(out).write_text(text, encoding="utf-8")
    except OSError as exc:
        name = f"{option} {out}" if option else str(out)
        raise UserError(f"{name}: cannot write it: {exc.strerror or exc}") from None


@contextlib.contextmanager
def writing(out, force: bool, option: str = "") -> Iterator[TextIO]:
    """A text file to write `out` through, written beside it under another name and put in
    its place only when all of it is written: a failure half way (a bad line in a long
    take, a full disk) leaves no half file and an older file as it was. `out` is still
    not replaced unless `force` (check_output has said so; this holds to it)."""
    out = Path(out)
    name = f"{option} {out}" if option else str(out)
    import secrets  # here: hashlib's start is not every command's

    part = out.with_name(f".{out.name}.{secrets.token_hex(4)}.part")
    try:
        fd = os.open(part, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
    except OSError as exc:
        raise UserError(f"{name}: cannot write it: {exc.strerror or exc}") from None
    try:
        with open(fd, "w", newline="", encoding="utf-8") as f:
            yield f
        if not force and (out.exists() or out.is_symlink()):
            raise UserError(f"{name}: exists; give --force to replace it")
        os.replace(part, out)
    except OSError as exc:
        raise UserError(f"{name}: cannot write it: {exc.strerror or exc}") from None
    finally:
        with contextlib.suppress(OSError):
            os.unlink(part)
