"""Reading a file the user named, safely: a regular file only, of a bounded size.

A name can point at anything: a FIFO (open() blocks until a writer comes, for ever), a
device (/dev/zero reads without end), a folder. So every file a user gives puppet (a
character, its picture, an armature, a take) is opened without blocking, checked to be a
regular file, and read up to a cap for its kind, and every failure is one line naming the
file. The standard library only, so rig, devices and puppet all read through it.

Each layer raises its own error class (rig.errors.CharacterError, devices.errors.TakeError,
...): the caller passes it as `error`."""
from __future__ import annotations

import os
import stat
import tomllib
from pathlib import Path
from typing import Any

# A file the user named: a str or a Path (anything os.open takes a name from)
FileName = str | os.PathLike[str]
# Parsed TOML: values are strings, numbers, booleans, dates, arrays and tables, of any
# shape the user wrote; every reader checks each key it takes before it uses it.
TomlTable = dict[str, Any]

MiB = 1 << 20
TOML_LIMIT = 4 * MiB                # a character or armature file is a few kB
PICTURE_LIMIT = 256 * MiB           # a PNG
TAKE_LIMIT = 2048 * MiB             # an hour at 1 kHz with raw values is about 0.7 GiB


def _size(n: int) -> str:
    return f"{n / MiB:.0f} MiB" if n >= MiB else f"{n} bytes"


def open_regular(path: FileName, what: str, error: type[Exception], limit: int) -> tuple[int, int]:
    """(fd, size) of the file opened for reading, or `error('PATH: reason')` when it is
    missing, not a regular file, unreadable or larger than `limit` bytes. `what` names
    the kind in messages ("take"). The caller closes fd."""
    path = Path(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)     # O_NONBLOCK: a FIFO with no writer opens at once
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except IsADirectoryError:
        raise error(f"{path}: is a folder, not {_a(what)} file") from None
    except OSError as exc:
        raise error(f"{path}: cannot open it: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise error(f"{path}: is a folder, not {_a(what)} file")
        if not stat.S_ISREG(st.st_mode):
            raise error(f"{path}: not a regular file (a pipe, socket or device); "
                        f"give the {what} file itself")
        if st.st_size > limit:
            raise error(f"{path}: {_size(st.st_size)}, too big for a {what} file "
                        f"(at most {_size(limit)})")
    except BaseException:
        os.close(fd)
        raise
    return fd, st.st_size


def read_bytes(path: FileName, what: str, error: type[Exception], limit: int) -> bytes:
    """The whole file, or `error('PATH: reason')` (see open_regular)."""
    fd, _ = open_regular(path, what, error, limit)
    try:
        chunks, total = [], 0
        while True:                   # the file may grow while we read: stop at the cap
            chunk = os.read(fd, min(limit + 1 - total, 16 * MiB))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise error(f"{path}: grew past {_size(limit)} while being read, too big "
                            f"for a {what} file")
        return b"".join(chunks)
    except OSError as exc:
        raise error(f"{path}: cannot read it: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


def read_head(path: FileName, n: int, what: str, error: type[Exception], limit: int) -> bytes:
    """The file's first `n` bytes (fewer if it is shorter), checked as read_bytes checks a
    whole file: a picture's header without reading the picture."""
    fd, _ = open_regular(path, what, error, limit)
    try:
        return os.pread(fd, n, 0)
    except OSError as exc:
        raise error(f"{path}: cannot read it: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


def read_text(path: FileName, what: str, error: type[Exception], limit: int = TOML_LIMIT) -> str:
    """read_bytes decoded as UTF-8 (a one-line `error` when it is not)."""
    data = read_bytes(path, what, error, limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (byte {exc.start}); is it a {what} file?") from None


def parse_toml(text: str, path: FileName, error: type[Exception]) -> TomlTable:
    """TOML text to a dict; anything tomllib cannot take is a one-line `error`."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise error(f"{path}: not valid TOML: arrays or tables nested too deeply") from None
    except ValueError as exc:         # an integer of thousands of digits, among others
        raise error(f"{path}: not valid TOML: {_first_line(exc)}") from None


def read_toml(path: FileName, what: str, error: type[Exception], limit: int = TOML_LIMIT) -> TomlTable:
    """A TOML file the user named, parsed: read_text, then parse_toml."""
    return parse_toml(read_text(path, what, error, limit), path, error)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0][:200] if text else type(exc).__name__


def _a(word: str) -> str:
    """"a take", "an armature"."""
    return f"{'an' if word[:1].lower() in 'aeiou' else 'a'} {word}"
