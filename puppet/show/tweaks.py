"""Rod parameters changed live, the patent's examples: elongate the arms, cinch the waist,
enlarge the feet, detach the head. Each key steps through a few settings and back; they
apply on top of the character file's own [tweak.*] tables. Parts are found by name (a
character without feet simply has nothing to enlarge)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class LiveTweak:
    key: str                       # the key that steps it
    what: str                      # for the help and the status line
    names: tuple[str, ...]         # parts whose name contains one of these
    field: str                     # "length", "width", "size" (both) or "offset"
    steps: tuple                   # settings in turn; the first is the file's own


TWEAKS = (
    LiveTweak("e", "elongate arms", ("upper_arm", "forearm"), "length", (1.0, 1.3, 1.6)),
    LiveTweak("w", "cinch waist", ("waist",), "width", (1.0, 0.8, 0.65)),
    LiveTweak("g", "enlarge feet", ("foot",), "size", (1.0, 1.35, 1.7)),
    LiveTweak("d", "detach head", ("head",), "offset", ((0.0, 0.0), (0.0, -40.0), (0.0, -90.0))),
)


class RodTweaks:
    def __init__(self, character) -> None:
        self.base = character            # with the file's tweaks
        self.character = character
        self.step = {t.key: 0 for t in TWEAKS}

    def parts(self, tweak: LiveTweak) -> list[str]:
        return [p.name for p in self.base.parts
                if p.kind == "rod" or tweak.field == "width"
                if any(n in p.name for n in tweak.names)]

    def press(self, key: str) -> str | None:
        """Step the tweak on `key`; returns a line for the status display, None if not a tweak key."""
        tweak = next((t for t in TWEAKS if t.key == key), None)
        if tweak is None:
            return None
        if not self.parts(tweak):
            return f"{tweak.what}: this character has no such part"
        self.step[key] = (self.step[key] + 1) % len(tweak.steps)
        self.character = self._build()
        value = tweak.steps[self.step[key]]
        shown = f"offset {value[0]:g}, {value[1]:g} px" if tweak.field == "offset" else f"x{value:g}"
        return f"{tweak.what}: {shown}"

    def reset(self) -> str:
        self.step = {t.key: 0 for t in TWEAKS}
        self.character = self.base
        return "rods as the character file has them"

    def _build(self):
        ch = self.base
        for tweak in TWEAKS:
            value = tweak.steps[self.step[tweak.key]]
            if self.step[tweak.key] == 0:
                continue
            for name in self.parts(tweak):
                own = self.base.tweaks.get(name)
                length = own.length if own else 1.0
                width = own.width if own else 1.0
                if tweak.field == "length":
                    ch = ch.with_tweak(name, length=length * value)
                elif tweak.field == "width":
                    ch = ch.with_tweak(name, width=width * value)
                elif tweak.field == "size":
                    ch = ch.with_tweak(name, length=length * value, width=width * value)
                else:
                    ox, oy = own.offset if own else (0.0, 0.0)
                    ch = ch.with_tweak(name, offset=(ox + value[0], oy + value[1]))
        return ch
