"""`puppet live --voice`: the voice drives the character's `mouth` swap set (a show hook,
like the OSC links: before_frame, shown, hud_line)."""
from __future__ import annotations

import time

MOUTH = "mouth"


class VoiceLink:
    def __init__(self, voice) -> None:
        self.voice = voice
        self.shown_shape, self.t_sound = "closed", 0.0

    def before_frame(self, show) -> None:
        """The voice writes its shape on the show's swap board itself, as the sound comes
        (a lost voice closes the mouth there); a device that drives the mouth wins."""
        v = self.voice
        v.watch(time.monotonic())                        # a microphone that went quiet: gone
        board = show.drive.swaps if MOUTH in show.swaps.sets else None
        if v.board is not board:
            v.board = board
            v._publish()
        self.shown_shape, self.t_sound = v.shape, v.t_sound

    def shown(self, angles) -> None:
        pass

    def hud_line(self) -> str:
        v = self.voice
        if v.fault:
            return f"{v.fault}: mouth closed"
        return f"{v.name}: {v.level_db:5.0f} dB, mouth {v.shape}"

    def close(self) -> None:
        self.voice.close()
