"""A take's sound: the voice that drove the mouth, a WAV file beside the take.

The take's header names it, `"audio": "take-0003.wav"` — a file name in the take's own
folder, never a path elsewhere — and the WAV's first sample is heard at the take's t = 0
(its first sample). `puppet render --out x.mp4` muxes it; readers that do not know the key
ignore it.

TakeAudio records it in `puppet live --voice … --record`: the voice's thread hands it each
block as it is heard; it keeps them until the take's first sample fixes t = 0, drops the
sound before that (or leads with silence when the voice started after it), and from then
on writes 16-bit PCM as it comes. The file is made exclusively: it never replaces one."""
from __future__ import annotations

import os
import threading
import wave
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from takes.errors import TakeError

if TYPE_CHECKING:
    from takes.format import Take
    from takes.reader import TakeFile

AUDIO_KEY = "audio"
SUFFIX = ".take.jsonl"
MAX_HELD = 30.0               # s of sound kept while the take has no first sample yet


def audio_path_for(take_path: str | os.PathLike[str]) -> Path:
    """takes/show.take.jsonl -> takes/show.wav"""
    p = Path(take_path)
    stem = p.name[:-len(SUFFIX)] if p.name.endswith(SUFFIX) else p.stem
    return p.with_name(stem + ".wav")


def take_audio(take: Take | TakeFile) -> Path | None:
    """The take's WAV when its header names one and it is a file beside the take."""
    name = take.header.get(AUDIO_KEY)
    if not isinstance(name, str) or not name or take.path is None:
        return None
    if Path(name).name != name or name in (".", ".."):
        return None                  # only a file of the take's own folder
    path = take.path.parent / name
    return path if path.is_file() else None


class TakeAudio:
    """TakeAudio(path, rate): add(block, t_heard) from the voice's thread (float samples in
    [-1, 1]; t_heard the monotonic time its last sample was heard); start_at(t0) once the
    take's first sample is known; close()."""

    def __init__(self, path: str | os.PathLike[str], rate: int) -> None:
        self.path, self.rate = Path(path), int(rate)
        try:
            self._file = open(self.path, "xb")
        except FileExistsError:
            raise TakeError(f"{self.path}: already exists; a take's sound is never overwritten") from None
        except OSError as exc:
            raise TakeError(f"{self.path}: cannot create it: {exc.strerror or exc}") from None
        self._wav: wave.Wave_write | None = wave.open(self._file, "wb")
        self._wav.setnchannels(1)
        self._wav.setsampwidth(2)
        self._wav.setframerate(self.rate)
        self._lock = threading.Lock()
        self._held: list[tuple[np.ndarray, float]] = []
        self._t0: float | None = None
        self.frames = 0
        self.error: str | None = None

    def start_at(self, t0: float) -> None:
        with self._lock:
            if self._t0 is not None or self._wav is None:
                return
            self._t0 = t0
            held, self._held = self._held, []
            if held:
                first = held[0][1] - len(held[0][0]) / self.rate     # when the first block began
                if first > t0:
                    self._write(np.zeros(int(round((first - t0) * self.rate)), np.float32))
                else:
                    skip = int(round((t0 - first) * self.rate))
                    joined = np.concatenate([b for b, _ in held])
                    held = [(joined[skip:], held[-1][1])]
            for block, _ in held:
                self._write(block)

    def add(self, block: np.ndarray, t_heard: float) -> None:
        block = np.asarray(block, np.float32)
        with self._lock:
            if self._wav is None:
                return
            if self._t0 is None:
                self._held.append((block, t_heard))
                if sum(len(b) for b, _ in self._held) > MAX_HELD * self.rate:
                    self._held.pop(0)
                return
            self._write(block)

    def _write(self, block: np.ndarray) -> None:
        if self._wav is None:
            return
        try:
            self._wav.writeframes((np.clip(block, -1, 1) * 32767).astype("<i2").tobytes())
            self.frames += len(block)
        except OSError as exc:            # a full disk: the take goes on without its sound
            self.error = f"{self.path}: cannot write: {exc.strerror or exc}"
            self._close()

    def close(self) -> Path:
        with self._lock:
            self._close()
        return self.path

    def _close(self) -> None:
        wav, self._wav = self._wav, None
        if wav is not None:
            try:
                wav.close()
            except OSError:
                pass
            self._file.close()
