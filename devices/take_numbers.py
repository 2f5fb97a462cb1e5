"""Many JSON numbers at once: numbers(text) -> float64 array, for the block reader
(devices.take_lines), or None when the text is anything but JSON numbers (and null) apart
from spaces — the reader then reads those lines with the json module.

Numbers as puppet writes them (no exponent, at most 15 digits) are read as integers with
their points taken out, then divided by ten to the power of their decimals: an integer
and a power of ten below 2^53 are exact, so the one division rounds correctly and gives
the very float the json module gives, at about five times the speed of numpy's float
parser. More digits go through numpy's float parser, which rounds correctly too, after a
check that they are JSON (numpy's parser also takes +1, .5, 5. and 01). An exponent is
left to the json module."""
from __future__ import annotations

import warnings as _pywarnings

import numpy as np

NULL = b"1152921504606846976"      # 2^60 stands for null: no number of 15 digits reaches it
_NULL_VALUE = 2 ** 60
_DIGITS_OK = 15                    # digits an integer read exactly may have (2^53 > 10^15)
_LEFTOVERS = b"0123456789.- "
# digits 1-9 to '1', 0 and points kept, anything else a space: see json_numbers
_CLASSES = bytes.maketrans(bytes(range(256)), bytes(
    c if c in b"0." else ord("1") if 49 <= c <= 57 else 32 for c in range(256)))


def numbers(text: bytes) -> np.ndarray | None:
    """The numbers in text (spaces between them; null is nan), or None."""
    rest = text.translate(None, _LEFTOVERS)
    if rest and rest.replace(b"null", b""):
        return None                       # an exponent (only a take's first µs have them), or not JSON
    if NULL in text:
        return _floats(text)
    return _decimals(text.replace(b"null", NULL) if rest else text, text)


def _floats(text: bytes) -> np.ndarray | None:
    if not json_numbers(text):
        return None
    with np.errstate(all="ignore"), _pywarnings.catch_warnings():
        _pywarnings.simplefilter("ignore")         # numpy's "could not be read to its end"
        return np.fromstring(text.replace(b"null", b"nan"), dtype=np.float64, sep=" ")


def _decimals(text: bytes, given: bytes) -> np.ndarray | None:
    """Numbers of digits, one point at most and a leading minus, as exact decimals (`text`:
    `given` with NULL for each null)."""
    c = np.frombuffer(text, np.uint8)
    if not len(c):
        return np.zeros(0)
    token = np.concatenate([[False], c != 32, [False]])
    edges = np.flatnonzero(token[1:] != token[:-1])
    starts, ends = edges[0::2], edges[1::2]           # [start, end) of each number
    digit = (c >= 48) & (c <= 57)
    minus = c == 45
    lead = starts + minus[starts]                      # the first digit
    if (np.count_nonzero(minus) != np.count_nonzero(minus[starts])
            or lead.size and (lead >= len(c)).any()):
        return None                                    # a minus inside a number, or alone
    if not digit[lead].all():
        return None                                    # "-", "-.5", ".5"
    after = np.minimum(lead + 1, len(c) - 1)
    if ((c[lead] == 48) & (lead + 1 < ends) & digit[after]).any():
        return None                                    # a leading zero: 01
    dots = np.flatnonzero(c == 46)
    owner = np.searchsorted(starts, dots, side="right") - 1
    if len(dots) and (np.bincount(owner, minlength=len(starts)).max() > 1
                      or not (digit[dots - 1] & digit[np.minimum(dots + 1, len(c) - 1)]).all()
                      or (dots + 1 >= ends[owner]).any()):
        return None                                    # 1.2.3, 5.
    lengths = ends - lead - np.bincount(owner, minlength=len(starts))
    if lengths.max(initial=0) > _DIGITS_OK:
        if not (lengths[lengths > _DIGITS_OK] == len(NULL)).all():
            return _floats(given)                      # too many digits to be exact this way
    with _pywarnings.catch_warnings():
        _pywarnings.simplefilter("ignore")
        ints = np.fromstring(text.translate(None, b"."), dtype=np.int64, sep=" ")
    if ints.size != len(starts):
        return None
    scale = np.ones(len(starts))
    pointed = np.zeros(len(starts), bool)
    if len(dots):
        scale[owner] = 10.0 ** (ends[owner] - dots - 1)
        pointed[owner] = True
    values = ints / scale
    nulls = ints == _NULL_VALUE
    if nulls.any():
        if (lengths[nulls] != len(NULL)).any() or minus[starts][nulls].any():
            return _floats(given)
        values[nulls] = np.nan
    values[(ints == 0) & minus[starts] & pointed] = -0.0     # "-0.0000" is -0.0 to json too
    return values


def json_numbers(text: bytes) -> bool:
    """False where numpy's float parser would take what JSON refuses: +1, .5, 5., 01 (a
    point must have digits both sides, a number may not start with 0 and another digit)."""
    if b"+" in text:
        return False
    c = np.frombuffer(text.translate(_CLASSES), np.uint8)
    digit = c >= 48
    dots = np.flatnonzero(c[1:-1] == 46) + 1
    if len(dots) and not (digit[dots - 1] & digit[dots + 1]).all():
        return False
    if c[-1:] == 46 or c[:1] == 46:
        return False
    # a 0 followed by a digit, with no digit or point before it: a leading zero
    zeros = np.flatnonzero(c[:-1] == 48)
    zeros = zeros[digit[zeros + 1]]
    before = c[np.maximum(zeros - 1, 0)]
    return not ((zeros == 0) | (before == 32)).any()
