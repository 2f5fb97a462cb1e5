"""A picture the user named (a character's PNG, the image `puppet fit` starts from), checked
before anything decodes it for real: a regular file of bounded size (rig.user_file), a format
Pillow knows, a size within rig.character's bounds (so a 20000x20000 PNG, a decompression
bomb, is refused from its header), and, when asked, data that decodes to the end (a PNG
whose data is broken makes libpng print to stderr and the load fail: Pillow says it in one
exception instead)."""
from __future__ import annotations

import contextlib
import io
import os
import struct
import sys
import tempfile
import zlib

from puppet.errors import UserError
from rig import user_file
from rig.character import MAX_PICTURE_PIXELS, MAX_PICTURE_SIDE

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _check_png_chunks(path, data: bytes) -> None:
    """Every chunk whole and its CRC right, up to IEND. Pillow does not check the CRCs of
    the pixel data (IDAT), and libpng, which `live` loads the picture with, refuses them
    after printing its own message."""
    pos = len(PNG_SIGNATURE)
    while True:
        if pos + 12 > len(data):
            raise UserError(f"{path}: not an image this can read: the PNG is cut short")
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        end = pos + 8 + length
        if end + 4 > len(data):
            raise UserError(f"{path}: not an image this can read: the PNG is cut short "
                            f"(in its {kind!r} chunk)")
        if zlib.crc32(data[pos + 4:end]) != struct.unpack(">I", data[end:end + 4])[0]:
            raise UserError(f"{path}: not an image this can read: the PNG's "
                            f"{kind.decode('latin-1')!r} chunk is damaged (CRC error)")
        if kind == b"IEND":
            return
        pos = end + 4


# bits a pixel for each PNG colour type and the bit depths it allows
_PNG_PIXEL = {0: (1, (1, 2, 4, 8, 16)), 2: (3, (8, 16)), 3: (1, (1, 2, 4, 8)),
              4: (2, (8, 16)), 6: (4, (8, 16))}
_ADAM7 = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2))


def _png_size(path, data: bytes) -> tuple[int, int] | None:
    """A PNG's (width, height) once its pixel data is known to decode whole — every row there
    with a filter libpng knows, nothing missing, nothing after — checked without decoding
    it (zlib only: Pillow's import and decode cost a third of a second of `puppet live`'s
    start, libpng decodes it for real). None: a PNG this cannot vouch for (Pillow does)."""
    _check_png_chunks(path, data)
    pos, idat, kinds, ihdr = len(PNG_SIGNATURE), [], set(), None
    while pos + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        kinds.add(kind)
        if kind == b"IHDR" and length == 13 and pos == len(PNG_SIGNATURE):
            ihdr = struct.unpack(">IIBBBBB", data[pos + 8:pos + 21])
        elif kind == b"IDAT":
            idat.append(data[pos + 8:pos + 8 + length])
        elif kind == b"IEND":
            break
        pos += 12 + length
    if ihdr is None or not idat:
        return None
    w, h, depth, colour, compression, filtering, interlace = ihdr
    channels, depths = _PNG_PIXEL.get(colour, (0, ()))
    if depth not in depths or compression or filtering or interlace > 1 \
            or (colour == 3 and b"PLTE" not in kinds) or not 0 < w <= MAX_PICTURE_SIDE \
            or not 0 < h <= MAX_PICTURE_SIDE or w * h > MAX_PICTURE_PIXELS:
        return None
    passes = _ADAM7 if interlace else ((0, 0, 1, 1),)
    rows = []                              # (bytes of a row, rows) of each pass
    for x0, y0, dx, dy in passes:
        pw, ph = -(-(w - x0) // dx), -(-(h - y0) // dy)
        if pw > 0 and ph > 0:
            rows.append((-(-(pw * channels * depth) // 8), ph))
    expected = sum((1 + n) * m for n, m in rows)
    z = zlib.decompressobj()
    try:
        raw = z.decompress(b"".join(idat), expected + 1)
    except zlib.error:
        raise UserError(f"{path}: not an image this can read: its pixel data does not "
                        f"decompress") from None
    if len(raw) == expected and not z.eof:         # the stream may still end without more
        raw += z.decompress(z.unconsumed_tail, 1)
    if len(raw) < expected or not z.eof and len(raw) == expected:
        raise UserError(f"{path}: not an image this can read: its pixel data is cut short")
    if len(raw) > expected or z.unconsumed_tail or z.unused_data:
        raise UserError(f"{path}: not an image this can read: its pixel data runs on past "
                        f"the picture")
    at = 0
    for n, m in rows:                      # each row starts with its filter: 0 to 4
        filters = raw[at:at + (1 + n) * m:1 + n]
        if max(filters) > 4:
            raise UserError(f"{path}: not an image this can read: a row of its pixel data has "
                            f"filter {max(filters)}")
        at += (1 + n) * m
    return w, h


def check_picture(path, decode: bool = True) -> tuple[int, int]:
    """The picture's (width, height); a one-line UserError naming the file when it cannot be
    used. `decode`: also make sure every pixel decodes (else the header alone is read)."""
    import warnings

    data = user_file.read_bytes(path, "picture", UserError, user_file.PICTURE_LIMIT)
    if data.startswith(PNG_SIGNATURE):
        size = _png_size(path, data) if decode else None
        if size is not None:
            return size
    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data)) as im:
                w, h = im.size
                if not (0 < w <= MAX_PICTURE_SIDE and 0 < h <= MAX_PICTURE_SIDE) \
                        or w * h > MAX_PICTURE_PIXELS:
                    raise UserError(f"{path}: a picture of {w}x{h} pixels: it must be 1 to "
                                    f"{MAX_PICTURE_SIDE} a side and at most "
                                    f"{MAX_PICTURE_PIXELS // 2**20} megapixels")
                if decode:
                    im.load()
    except UserError:
        raise
    except UnidentifiedImageError:
        raise UserError(f"{path}: not an image this can read (no format Pillow knows)") from None
    except Image.DecompressionBombError:
        raise UserError(f"{path}: too many pixels for a picture (at most "
                        f"{MAX_PICTURE_PIXELS // 2**20} megapixels)") from None
    except Exception as exc:          # Pillow's decoders raise OSError, ValueError, SyntaxError …
        text = str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__
        raise UserError(f"{path}: not an image this can read: {text}") from None
    return w, h


@contextlib.contextmanager
def c_stderr(into: list):
    """File descriptor 2 sent to a file while the block runs, its text appended to `into`
    after: libpng prints its complaints there itself, a second line beside puppet's one.
    Only where no other thread may write to stderr meanwhile (`puppet check`)."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as f:
        os.dup2(f.fileno(), 2)
        try:
            yield into
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            f.seek(0)
            into.append(f.read().decode("utf-8", "replace"))
