"""Recording in `puppet live` (R on/off, or --record TAKE from the start).

With a device (or a replay) the reader thread writes every sample, at device rate, as the
device sent it (takes.recorder.Recorder taps the reader). With the mouse alone there is no
device thread: the render loop writes the pose it shows, once a frame. A take never
overwrites a file; takes started with R are numbered (recordings/take-0001.take.jsonl, ...)."""
from __future__ import annotations

import itertools
import time
from pathlib import Path

import numpy as np

from puppet.paths import RECORDINGS
from rig.joint_map import JointMap
from takes.errors import TakeError


class LiveRecorder:
    """`voice`: a devices.voice_input voice whose sound each take keeps beside it (a WAV
    named in its header; takes.audio)."""

    def __init__(self, drive, character, first_path: str | None = None, voice=None) -> None:
        self.drive, self.character, self.voice = drive, character, voice
        self._next = Path(first_path) if first_path else None
        self.folder = self._next.parent if self._next else RECORDINGS
        self.recorder = None
        self.last_path: Path | None = None
        self._seq = itertools.count()
        self._markers = 0
        self._to_take: JointMap | None = None     # the character's joints to the take's

    @property
    def recording(self) -> bool:
        return self.recorder is not None and self.recorder.recording

    def start(self) -> str:
        """Start a take; TakeError when the file cannot be made (it exists, no permission)."""
        from takes.recorder import Recorder, next_take_path

        path = self._next or next_take_path(self.folder)
        self._next = None
        header = {"character": self.character.name}
        audio = self._audio_for(path, header)
        reader = self.drive.reader
        try:
            if reader is not None:
                self.recorder = Recorder.for_reader(path, reader, header)
            else:
                header["device"] = {"kind": self.drive.name}
                self.recorder = Recorder(path, self.character.joint_names, header, swaps=self.drive.swaps)
        except BaseException:
            if audio is not None:
                audio.close()
                audio.path.unlink(missing_ok=True)
            raise
        if audio is not None:
            self.recorder.audio = audio
            self.voice.tape = audio                              # the voice's blocks from now on
        if reader is not None:
            reader.on_sample = self.recorder.on_sample          # from the next sample on
        self.last_path = path
        return f"recording {path}" + (f" and its sound {audio.path.name}" if audio else "")

    def _audio_for(self, path, header):
        """The voice's WAV beside the take (named in its header), or None without a voice."""
        if self.voice is None or not getattr(self.voice, "rate", None):
            return None
        from takes.audio import AUDIO_KEY, TakeAudio, audio_path_for

        audio = TakeAudio(audio_path_for(path), self.voice.rate)     # TakeError: it exists
        header[AUDIO_KEY] = audio.path.name
        return audio

    def stop(self) -> str:
        rec, self.recorder = self.recorder, None
        if rec is None:
            return "not recording"
        if self.drive.reader is not None:
            self.drive.reader.on_sample = None
        if self.voice is not None:
            self.voice.tape = None
        path = rec.close()
        if rec.error:
            return f"recording stopped: {rec.error}"
        return f"wrote {path} ({rec.frames} samples, {rec.duration:.1f} s)"

    def toggle(self) -> str:
        if self.recording:
            return self.stop()
        try:
            return self.start()
        except TakeError as exc:
            return f"cannot record: {exc}"

    def frame(self, angles: np.ndarray) -> None:
        """The render loop's pose (the character's joint order), for a recording without a
        device thread: in the take's joints, also after a switch of character."""
        if self.recorder is None or self.drive.reader is not None:
            return
        from devices.source import Sample

        names = self.character.joint_names
        if self._to_take is None or self._to_take.channels != names or \
                self._to_take.joints != self.recorder.joints:
            self._to_take = JointMap(names, self.recorder.joints)
        q = self._to_take.map(angles)
        self.recorder.on_sample(Sample(time.monotonic(), next(self._seq), ()), q)

    def marker(self, text: str | None = None) -> str:
        """Drop a numbered marker into the take being recorded (a cue to find in the take
        later), labelled `text` when one is given (show control sends its cue's name)."""
        if not self.recording:
            return "not recording: no take to mark"
        self._markers += 1
        label = text or f"marker {self._markers}"
        self.recorder.marker(label)
        return f"{label} at {self.recorder.duration:.1f} s"

    def status(self) -> str:
        rec = self.recorder
        if rec is None:
            return "not recording"
        if rec.error:
            return f"recording stopped: {rec.error}"
        return f"REC {rec.path.name} {rec.duration:.1f} s"

    def close(self) -> str | None:
        return self.stop() if self.recorder is not None else None
