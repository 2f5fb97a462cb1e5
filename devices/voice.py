"""The mouth from the voice: a sound's level and a simple spectral classification choose a
mouth shape every hop (2.5 ms), smoothed so that the mouth neither chatters nor lags.

Shapes are the kid's `mouth` swap set: "closed" (M/B/P, and silence), "open" (A), "wide"
(E), "round" (O/U). The classification looks at where a frame's energy lies: a vowel's
first two formants put A's energy in the middle band (F1 near 700-800 Hz), E's partly high
(F2 near 2 kHz), O/U's low (F1 and F2 below 900 Hz). numpy only: no device here."""
from __future__ import annotations

import os
import wave
from pathlib import Path

import numpy as np

from devices.errors import DeviceConfigError

SHAPES = ("closed", "open", "wide", "round")
RATES = (8000, 11025, 16000, 22050, 24000, 32000, 44100, 48000)
# A decision every 2.5 ms over the last 16 ms of sound: a new vowel fills most of the window
# 8 ms after its onset (with 24 ms it took 12), and a decision waits for at most 2.5 ms of sound
HOP_S, WINDOW_S = 0.0025, 0.016
OPEN_DB, CLOSE_DB = -38.0, -44.0      # level gate with hysteresis (dBFS of the frame's RMS)
HOLD = 4                              # hops (10 ms) a new vowel must win before the mouth changes
LEVEL_HOPS = 4                        # the level is the RMS of the last 10 ms
BANDS = (200.0, 600.0, 1400.0, 3200.0)   # low | mid | high
E_HIGH = 0.02                         # high band over low band above which a closed-jaw vowel is E


class VoiceError(DeviceConfigError):
    """A sound file puppet cannot use: one line naming it and why."""


def read_wav(path: str | os.PathLike[str]) -> tuple[np.ndarray, int]:
    """(mono float32 samples in [-1, 1], rate) of a PCM WAV file."""
    path = Path(path)
    try:
        with wave.open(str(path), "rb") as w:
            channels, width, rate, n = w.getnchannels(), w.getsampwidth(), w.getframerate(), w.getnframes()
            data = w.readframes(n)
    except FileNotFoundError:
        raise VoiceError(f"{path}: no such file") from None
    except (wave.Error, EOFError) as exc:
        raise VoiceError(f"{path}: not a PCM WAV file ({exc or 'it ends too soon'})") from None
    except OSError as exc:
        raise VoiceError(f"{path}: cannot read it: {exc}") from None
    if rate not in RATES:
        raise VoiceError(f"{path}: sample rate {rate} Hz cannot be used "
                         f"(one of {', '.join(map(str, RATES))})")
    if width not in (1, 2, 4) or channels < 1:
        raise VoiceError(f"{path}: {8 * width}-bit samples cannot be used (8, 16 or 32-bit PCM)")
    if n == 0:
        raise VoiceError(f"{path}: holds no sound")
    kind = {1: np.uint8, 2: np.int16, 4: np.int32}[width]
    x = np.frombuffer(data, kind).astype(np.float32)
    if width == 1:
        x = x - 128.0
    x /= float(2 ** (8 * width - 1))
    return x.reshape(-1, channels).mean(axis=1), rate


class MouthShapes:
    """MouthShapes(rate) — feed(samples) -> the mouth shape after them (a str of SHAPES).

    Samples arrive in blocks of any size; each whole hop is one decision over the last
    window. Per hop: one FFT of WINDOW_S of samples."""

    def __init__(self, rate: int) -> None:
        self.rate = rate
        self.hop = max(1, int(round(rate * HOP_S)))
        self.win = max(self.hop, int(round(rate * WINDOW_S)))
        self._buf = np.zeros(self.win, np.float32)
        self._pending = np.zeros(0, np.float32)
        self._taper = np.hanning(self.win).astype(np.float32)
        f = np.fft.rfftfreq(self.win, 1.0 / rate)
        self._band = np.digitize(f, BANDS) - 1               # -1 below, 3 above: ignored
        self.shape, self.level_db = "closed", -120.0
        self._voiced, self._candidate, self._count = False, "closed", 0

    def feed(self, samples: np.ndarray) -> str:
        x = np.concatenate((self._pending, np.asarray(samples, np.float32)))
        n = len(x) // self.hop
        for k in range(n):                                   # a hop is 2.5 ms of sound
            self._hop(x[k * self.hop:(k + 1) * self.hop])
        self._pending = x[n * self.hop:]
        return self.shape

    def _hop(self, hop: np.ndarray) -> None:
        self._buf = np.concatenate((self._buf[len(hop):], hop))
        rms = float(np.sqrt(np.mean(np.square(self._buf[-LEVEL_HOPS * self.hop:]))))
        self.level_db = 20 * np.log10(max(rms, 1e-6))
        self._voiced = self.level_db > (CLOSE_DB if self._voiced else OPEN_DB)
        vowel = self.vowel(self._buf) if self._voiced else "closed"
        if vowel == self.shape:
            self._count = 0
            return
        if vowel != self._candidate:
            self._candidate, self._count = vowel, 0
        self._count += 1
        # Opening and closing follow the level at once (the mouth must not lag the
        # sound); a change of vowel waits HOLD hops (it must not chatter).
        if self._count >= HOLD or "closed" in (vowel, self.shape):
            self.shape, self._count = vowel, 0

    def vowel(self, frame: np.ndarray) -> str:
        power = np.abs(np.fft.rfft(frame * self._taper)) ** 2
        e = np.bincount(self._band[self._band >= 0], power[self._band >= 0], minlength=4)[:3]
        low, mid, high = e / max(e.sum(), 1e-12)
        if mid > low:                  # F1 high: an open jaw
            return "open"
        # F1 low: E keeps some energy up at F2 (~2 kHz), O/U next to none (F2 below 900 Hz)
        return "wide" if high > E_HIGH * low else "round"


def shapes_of(samples: np.ndarray, rate: int) -> list[str]:
    """The shape after every hop of a whole sound (for takes and tests)."""
    m = MouthShapes(rate)
    return [m.feed(samples[i:i + m.hop]) for i in range(0, len(samples) - m.hop + 1, m.hop)]
