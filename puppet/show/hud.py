"""The HUD's text and the key help."""
from __future__ import annotations

from puppet.show.tweaks import TWEAKS

HELP_LINES = (
    "puppet live: keys",
    "",
    "drag a limb    turn the joint that moves it",
    "H              HUD on/off",
    "K              skeleton: bones, pivots, circles, degenerate segments",
    "Space          pause (the puppet holds its pose)",
    "M              texture mapping: affine / bilinear / perspective",
    "R              record on/off",
    "N              drop a marker into the take being recorded",
    "F              fullscreen",
    "B              automatic blinks on/off",
    *(f"{t.key.upper():<15}{t.what}" for t in TWEAKS),
    "0              reset rods and dragged joints",
    "? or F1        this help",
    "Esc or Q       quit",
)


def _ms(pair) -> str:
    return "-" if pair is None else f"p50 {pair[0] * 1e3:.1f} ms  p95 {pair[1] * 1e3:.1f} ms"


def _swaps_line(show) -> str:
    """The drawing each swap set shows, and which the device drives (an armature's channel,
    a take, OSC: marked *)."""
    board = getattr(show.drive, "swaps", None)
    sets = getattr(show.swaps, "sets", {})
    if board is None or not sets:
        return ""
    state, device = board.state, board.device_sets
    return "swaps: " + ", ".join(f"{name} {state.get(name, spec.default)}" + ("*" if name in device else "")
                                 for name, spec in sets.items())


def hud_lines(show) -> list[str]:
    """The HUD for a LiveShow: rate, device, latency, errors, recording, mode."""
    frame = show.frame_ms.get(50)
    lines = [f"{show.character.name}   {show.fps.value:5.1f} fps"
             + (f"   frame {frame[0]:.1f} ms" if frame else "")]
    pacer = getattr(show, "pacer", None)
    if pacer is not None:
        lines.append(pacer.budget_line())
    stats = show.drive.stats()
    if stats is None:
        lines.append(f"device: {show.drive.name} (drag the limbs)")
    else:
        lines.append(f"device: {show.drive.name}   {stats.status.value}")
        lines.append(f"samples: {stats.samples_per_s:.0f}/s   ({stats.samples} in all)")
        lines.append(f"latency (arrival -> presented): {_ms(show.latency.get(50, 95))}")
        detail = ", ".join(f"{k} {v}" for k, v in sorted(stats.detail.items()))
        lines.append(f"errors: {stats.errors}" + (f" ({detail})" if detail else "")
                     + f"   reconnects: {stats.reconnects}")
        if stats.last_error:
            lines.append(f"last: {stats.last_error[:80]}")
        lines += [f"> {line[:80]}" for line in show.news if line != stats.last_error]
    lines += [hook.hud_line() for hook in getattr(show, "hooks", ())]
    swaps = _swaps_line(show)
    if swaps:
        lines.append(swaps)
    mode = [f"mapping {show.drawer.mapping}"]
    if show.paused:
        mode.append("PAUSED")
    mode.append(show.recorder.status())
    lines.append("   ".join(mode) + "   (? keys)")
    return lines
