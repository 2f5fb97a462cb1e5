"""A voice for the mouth: a WAV file played in at its own pace, or the default input device
(sounddevice, which needs PortAudio). Either runs beside the show and keeps the newest mouth
shape; the show reads it each frame and never waits for sound."""
from __future__ import annotations

import os
import threading
import time

import numpy as np

from devices.errors import DeviceError
from devices.voice import MouthShapes, read_wav

BLOCK_S = 0.0025          # sound is fed in blocks this long (a hop), each when its sound is due


class VoiceInput:
    """The shared state: `shape`, `level_db`, `t_sound` (time.monotonic() at which the sound
    that set the shape was played), `fault` (a line when the voice is gone: mouth closed).

    `board`: a SwapBoard (devices.swap_channels) the shape is written on as soon as it
    changes, from the thread the sound arrives in, so the next frame drawn, the recorder and
    OSC out all have it without waiting for a frame. `set_name` is the swap set it drives."""

    name = "voice"
    set_name = "mouth"
    stall_s: float | None = None      # a live input silent this long has gone away (None: never)

    def __init__(self, rate: int) -> None:
        self.shapes = MouthShapes(rate)
        self.shape, self.level_db, self.t_sound = "closed", -120.0, 0.0
        self.fault: str | None = None
        self.changes = 0
        self.board = None
        self.tape = None             # a takes.audio.TakeAudio while a take records
        self.rate = rate
        self.t_heard = 0.0           # time.monotonic() of the last block
        self._stalled = False
        self._lock = threading.Lock()

    _gone = False                # the stream ended: whatever comes after is not heard

    def feed(self, block: np.ndarray, t_played: float) -> None:
        if self._gone:
            return
        self.t_heard = time.monotonic()
        if self._stalled:            # the input is back after a stall
            self._stalled, self.fault = False, None
        tape = self.tape
        if tape is not None:
            tape.add(block, t_played)
        shape = self.shapes.feed(block)
        with self._lock:
            if shape != self.shape:
                self.changes += 1
                self.t_sound = t_played
            self.shape, self.level_db = shape, self.shapes.level_db
        self._publish()

    def lost(self, why: str) -> None:
        with self._lock:
            self.shape, self.fault = "closed", why
        self._publish()

    def watch(self, now: float) -> None:
        """Called every frame: a live input that has sent nothing for stall_s is taken for
        gone (an unplugged USB microphone often just stops): the mouth closes, `fault` says so."""
        if self.stall_s is None or self.fault is not None or not self.t_heard:
            return
        if now - self.t_heard > self.stall_s:
            self.lost(f"{self.name}: nothing heard for {self.stall_s:g} s (unplugged?)")
            self._stalled = True

    _closing = False

    def ended(self) -> None:
        """A live input's stream stopped (PortAudio's finished callback): unless puppet
        closed it, the device went away, for good."""
        if not self._closing:
            self._gone, self._stalled = True, False
            self.lost(f"{self.name}: the input device went away")

    def _publish(self) -> None:
        board = self.board
        if board is not None and self.set_name not in board.device_sets:
            board.set(self.set_name, self.shape)

    def close(self) -> None:
        pass


class WavVoice(VoiceInput):
    """WavVoice(path, loop=True): the file played in real time from start()."""

    def __init__(self, path: str | os.PathLike[str], loop: bool = True) -> None:
        self.samples, rate = read_wav(path)
        super().__init__(rate)
        self.path, self.loop = str(path), loop
        self.name = f"voice {path}"
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._play, name="voice", daemon=True)
        self.t0 = 0.0

    def start(self) -> "WavVoice":
        self.t0 = time.monotonic()
        self._thread.start()
        return self

    def _play(self) -> None:
        block = max(1, int(self.rate * BLOCK_S))
        n, at = len(self.samples), 0
        while not self._stop.is_set():
            if at >= n:
                if not self.loop:
                    self.lost("voice: the file has ended")
                    return
                at, self.t0 = 0, self.t0 + n / self.rate
            due = self.t0 + (at + block) / self.rate          # the block's last sample is heard
            wait = due - time.monotonic()
            if wait > 0:
                self._stop.wait(wait)
            self.feed(self.samples[at:at + block], due)
            at += block

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(1.0)


class MicrophoneVoice(VoiceInput):
    """The default input device; DeviceError (one line) where there is none. A device that
    goes away mid-show ends its stream (PortAudio calls `ended`) or stops calling back
    (VoiceInput.watch): either way the mouth closes and the show goes on."""

    RATE = 16000
    stall_s = 0.5

    def __init__(self) -> None:
        super().__init__(self.RATE)
        try:
            import sounddevice as sd
        except (ImportError, OSError) as exc:
            raise DeviceError("--voice: no audio input: sounddevice and PortAudio are needed "
                              f"({exc}); give a WAV file instead: --voice FILE.wav") from None
        try:
            sd.check_input_settings(samplerate=self.RATE, channels=1)
            self._stream = sd.InputStream(samplerate=self.RATE, channels=1, blocksize=int(self.RATE * BLOCK_S),
                                          dtype="float32", callback=self._callback,
                                          finished_callback=self.ended)
        except Exception as exc:          # PortAudioError and ValueError: no usable device
            raise DeviceError(f"--voice: no audio input device: {exc}") from None
        self.name = "voice: microphone"

    def _callback(self, indata: np.ndarray, frames: int, time_info: object, status: object) -> None:
        self.feed(np.asarray(indata[:, 0]), time.monotonic())

    def start(self) -> "MicrophoneVoice":
        self._stream.start()
        self.t_heard = time.monotonic()
        return self

    def close(self) -> None:
        self._closing = True
        try:
            self._stream.stop()
            self._stream.close()
        except Exception:                 # a device that went away: nothing left to stop
            pass


def open_voice(target: str) -> VoiceInput:
    """`--voice FILE.wav`, or `--voice` alone (""): the default input device."""
    return (WavVoice(target) if target else MicrophoneVoice()).start()
