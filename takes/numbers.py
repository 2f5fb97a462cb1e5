"""Many JSON numbers at once: numbers(text) -> float64 array, for the block reader
(takes.lines), or None when the text is anything but JSON numbers (and null) apart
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
    `given` with NULL for each null). A few passes over the bytes, the rest a number at a
    time."""
    c = np.frombuffer(b" " + text + b" ", np.uint8)
    token = c != 32
    edges = np.flatnonzero(token[1:] != token[:-1]) + 1
    starts, ends = edges[0::2], edges[1::2]           # [start, end) of each number in c
    if not len(starts):
        return np.zeros(0)
    negative = c[starts] == 45
    if np.count_nonzero(c == 45) != np.count_nonzero(negative):
        return None                                    # a minus inside a number
    lead = starts + negative                           # the first digit
    if (lead >= ends).any() or not _digit(c[lead]).all():
        return None                                    # "-", "-.5", ".5"
    if ((c[lead] == 48) & (lead + 1 < ends) & _digit(c[lead + 1])).any():
        return None                                    # a leading zero: 01
    dots = np.flatnonzero(c == 46)
    pointed = np.zeros(len(starts), bool)
    decimals = np.zeros(len(starts), np.int64)
    if len(dots):
        owner = np.searchsorted(starts, dots, side="right") - 1
        if ((np.diff(owner) == 0).any() or (dots + 1 >= ends[owner]).any()
                or not _digit(c[dots + 1]).all()):
            return None                                # 1.2.3, 5.
        pointed[owner] = True
        decimals[owner] = ends[owner] - dots - 1
    big = ends - lead - pointed > _DIGITS_OK
    if big.any() and (ends - lead)[big].min() != len(NULL):
        return _floats(given)                          # too many digits to be exact this way
    with _pywarnings.catch_warnings():
        _pywarnings.simplefilter("ignore")
        ints = np.fromstring(text.translate(None, b"."), dtype=np.int64, sep=" ")
    if ints.size != len(starts):
        return None
    nulls = ints == _NULL_VALUE
    if (big != nulls).any() or (nulls & (negative | pointed)).any():
        return _floats(given)                          # a long number that is not a null
    values = ints / _TENS[np.where(big, 0, decimals)]
    values[nulls] = np.nan
    values[(ints == 0) & negative & pointed] = -0.0      # "-0.0000" is -0.0 to json too
    return values


def _digit(b: np.ndarray) -> np.ndarray:
    return (b >= 48) & (b <= 57)


_TENS = 10.0 ** np.arange(_DIGITS_OK + 1)       # each exact (up to 10^22 they are)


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
