"""Sound to drawn mouth: a synthesized saying (vowels and silences) played in from a WAV in
real time beside a headless live show of the kid, drawn at 60 fps on SDL's software renderer.

    python benchmarks/bench_voice.py [SECONDS]

For every change of mouth in the saying, the latency is from the moment the sound that
changes it is played (its onset, by the player's clock) to the present() of the first frame
that draws the new mouth. Prints median and p95 over all changes (target: p95 <= 50 ms),
and its two parts: the analysis (onset to the hop that changed the shape, the voice's
t_sound) and the show (that hop to the frame presented: waiting for the next frame, then
drawing it). The run ends after SECONDS, or with a line and status 1 after 3 x SECONDS + 30 s
whatever happens."""
from __future__ import annotations

import os
import sys
import tempfile
import threading
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import numpy as np

from devices.voice_input import WavVoice
from devices.voice_synth import sequence, write_wav

ROOT = Path(__file__).resolve().parent.parent
KID = ROOT / "config/characters/kid/character.toml"
SAYING = [("closed", 0.25), ("open", 0.3), ("closed", 0.15), ("wide", 0.3), ("round", 0.3),
          ("closed", 0.2), ("round", 0.25), ("open", 0.25), ("closed", 0.3)]


def measure(seconds: float = 20.0, fps: float = 60.0, size=(640, 720)) -> np.ndarray:
    """(N, 2) seconds: for each change, onset -> decided and decided -> presented."""
    from puppet.draw.window import open_screen
    from puppet.show.inputs import MouseInput
    from puppet.show.live import LiveOptions, LiveShow
    from puppet.show.voice_link import VoiceLink
    from rig.character import Character

    x, onsets = sequence(SAYING)
    length = len(x) / 16000
    with tempfile.TemporaryDirectory() as d:
        write_wav(Path(d) / "say.wav", x)
        kid = Character.load(KID)
        screen = open_screen(size, headless=True)
        voice = WavVoice(Path(d) / "say.wav")
        link = VoiceLink(voice)
        show = LiveShow(screen, kid, MouseInput(), LiveOptions(mapping="bilinear", fps=fps, hooks=(link,)))
        show.swaps.blinker.on = False
        uv = {s: kid.pose({}, {"mouth": s}).uv for s in ("closed", "open", "wide", "round")}
        shown, latencies = "closed", []
        voice.start()
        # The player moves voice.t0 on by the saying's length each time it loops, so the
        # run's own start is kept here: measured from voice.t0, the run never ended.
        start = voice.t0
        try:
            while time.monotonic() - start < seconds:
                show.step(paced=True)                    # as `puppet live` runs it; present() last
                now = time.monotonic()
                drawn = next((s for s, a in uv.items() if show.mesh.uv is a), None)
                if drawn is not None and drawn != shown:
                    t = (now - start) % length           # where in the saying we are
                    before = [o for o, s in onsets if o <= t and s == drawn]
                    decided = now - voice.t_sound
                    if before and 0 <= decided <= t - max(before):
                        latencies.append((t - max(before) - decided, decided))
                    shown = drawn
        finally:
            link.close()
            show.close()
            screen.close()
    return np.array(latencies).reshape(-1, 2)


def _give_up_after(seconds: float) -> None:
    """A run that cannot finish (a starved machine, a thread that never lets go) ends
    with a line and status 1 rather than hanging whoever started it."""
    def give_up():
        print(f"bench_voice: no result after {seconds:g} s; giving up", file=sys.stderr, flush=True)
        os._exit(1)
    timer = threading.Timer(seconds, give_up)
    timer.daemon = True
    timer.start()


def main() -> int:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
    _give_up_after(3 * seconds + 30)
    parts = measure(seconds) * 1e3
    lat = parts.sum(axis=1)
    print(f"sound -> drawn mouth, {len(lat)} changes over {seconds:g} s: "
          f"median {np.median(lat):.1f} ms, p95 {np.percentile(lat, 95):.1f} ms (target p95 <= 50 ms)")
    for k, what in enumerate(("sound -> mouth decided (the analysis)", "decided -> presented (the show)")):
        print(f"  {what}: median {np.median(parts[:, k]):.1f} ms, p95 {np.percentile(parts[:, k], 95):.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
