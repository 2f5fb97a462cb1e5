"""Vowels made from nothing: a glottal pulse train through two formant resonators, so that
the demo, the tests and the latency benchmark need no outside recording."""
from __future__ import annotations

import os
import wave
from pathlib import Path
from typing import Iterable

import numpy as np

FORMANTS = {"open": (800.0, 1200.0), "wide": (450.0, 2200.0), "round": (350.0, 800.0)}   # A, E, O/U


def _resonate(x: np.ndarray, f: float, rate: int, bandwidth: float = 90.0) -> np.ndarray:
    """A two-pole resonator at f Hz (a formant), unit gain at its peak, as a direct loop:
    this makes a file once, it is not on any per-frame path."""
    r = np.exp(-np.pi * bandwidth / rate)
    a1, a2 = 2 * r * np.cos(2 * np.pi * f / rate), -r * r
    y = np.zeros_like(x)
    y1 = y2 = 0.0
    g = 1 - r
    for i, v in enumerate(x.tolist()):
        y0 = g * v + a1 * y1 + a2 * y2
        y[i] = y0
        y2, y1 = y1, y0
    return y


def vowel(shape: str, seconds: float, rate: int = 16000, pitch: float = 130.0) -> np.ndarray:
    n = int(seconds * rate)
    t = np.arange(n) / rate
    pulses = ((t * pitch) % 1.0 < pitch / rate).astype(float)     # one sample a period
    f1, f2 = FORMANTS[shape]
    y = _resonate(pulses, f1, rate) + 0.7 * _resonate(pulses, f2, rate)
    ramp = np.minimum(1.0, np.minimum(t, t[::-1]) / 0.01)         # no clicks
    out: np.ndarray = (y / max(np.abs(y).max(), 1e-9) * 0.5 * ramp).astype(np.float32)
    return out


def sequence(parts: Iterable[tuple[str, float]], rate: int = 16000) -> tuple[np.ndarray, list[tuple[float, str]]]:
    """parts: [(shape or "closed" for silence, seconds)] -> (samples, [(onset s, shape)])."""
    out, onsets, at = [], [], 0.0
    for shape, seconds in parts:
        out.append(np.zeros(int(seconds * rate), np.float32) if shape == "closed"
                   else vowel(shape, seconds, rate))
        onsets.append((at, shape))
        at += len(out[-1]) / rate
    return np.concatenate(out), onsets


def write_wav(path: str | os.PathLike[str], samples: np.ndarray, rate: int = 16000) -> None:
    pcm = (np.clip(samples, -1, 1) * 32767).astype("<i2")
    with wave.open(str(Path(path)), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(pcm.tobytes())
