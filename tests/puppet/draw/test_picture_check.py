"""puppet.picture checks a PNG's pixel data without decoding it (zlib only): every PNG Pillow
writes — each colour type and bit depth, interlaced or not — passes with its size, and a PNG
whose data is cut, runs on or has a row with an unknown filter is one line."""
from __future__ import annotations

import io
import struct
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from puppet.draw.picture import _png_size, check_picture
from puppet.errors import UserError
from shared import CHARACTERS

MODES = ["1", "L", "P", "RGB", "RGBA", "LA", "I;16"]


def png_of(mode, w, h, seed, interlace=False) -> bytes:
    rng = np.random.default_rng(seed)
    rgba = Image.fromarray(rng.integers(0, 256, (h, w, 4), np.uint8), "RGBA")
    im = rgba.convert("RGB").convert(mode) if mode not in ("RGBA", "LA") else rgba.convert(mode)
    out = io.BytesIO()
    im.save(out, "PNG", interlace=interlace) if interlace else im.save(out, "PNG")
    return out.getvalue()


def chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def png_with(w, h, raw: bytes, colour=6, depth=8, interlace=0) -> bytes:
    ihdr = struct.pack(">IIBBBBB", w, h, depth, colour, 0, 0, interlace)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw))
            + chunk(b"IEND", b""))


@settings(max_examples=60)
@given(mode=st.sampled_from(MODES), w=st.integers(1, 40), h=st.integers(1, 40),
       seed=st.integers(0, 2**16))
def test_every_png_pillow_writes_passes_with_its_size(tmp_path_factory, mode, w, h, seed):
    f = tmp_path_factory.mktemp("png") / "p.png"
    data = png_of(mode, w, h, seed)
    f.write_bytes(data)
    assert _png_size(f, data) == (w, h)
    assert check_picture(f) == (w, h)


@settings(max_examples=25)
@given(w=st.integers(1, 30), h=st.integers(1, 30), depth=st.sampled_from([1, 2, 4, 8]))
def test_interlaced_pngs_pass_with_their_size(tmp_path_factory, w, h, depth):
    # Adam7's seven passes, each row with its filter byte (grey, any depth)
    raw = b""
    for x0, y0, dx, dy in ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4),
                           (1, 0, 2, 2), (0, 1, 1, 2)):
        pw, ph = -(-(w - x0) // dx), -(-(h - y0) // dy)
        if pw > 0 and ph > 0:
            raw += (b"\0" + b"\x55" * -(-(pw * depth) // 8)) * ph
    data = png_with(w, h, raw, colour=0, depth=depth, interlace=1)
    with Image.open(io.BytesIO(data)) as im:
        im.load()                                         # Pillow reads it whole too
    assert _png_size("p.png", data) == (w, h)


def test_the_characters_pictures_pass():
    for png in CHARACTERS.rglob("*.png"):
        with Image.open(png) as im:
            assert check_picture(png) == im.size


@pytest.mark.parametrize("raw, words", [
    ((b"\0" + b"\x10" * 16) * 3, "cut short"),            # 3 rows of 4 RGBA pixels, not 4
    ((b"\0" + b"\x10" * 16) * 5, "runs on"),
    ((b"\0" + b"\x10" * 16) * 3 + b"\x07" + b"\x10" * 16, "filter 7"),
])
def test_broken_pixel_data_is_one_line_naming_the_file(tmp_path, raw, words):
    f = tmp_path / "bad.png"
    f.write_bytes(png_with(4, 4, raw))
    with pytest.raises(UserError) as err:
        check_picture(f)
    assert str(f) in str(err.value) and words in str(err.value) and "\n" not in str(err.value)
