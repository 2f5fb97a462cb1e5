"""Where puppet's own data lives: config/ beside the packages (an editable install, as the
README sets it up); and where a show puts the takes it records unasked."""
from __future__ import annotations

from pathlib import Path

CONFIG = Path(__file__).resolve().parent.parent / "config"
DEFAULT_CHARACTER = CONFIG / "characters" / "kid" / "character.toml"
SIM_ARMATURE = CONFIG / "armatures" / "sim.toml"
DEMO_TAKE = "demo.take.jsonl"        # beside a character file: the motion `--device sim` plays
# Numbered takes started with R or /puppet/record when `--record` named none: recordings/ in
# the folder puppet runs in, where its other unnamed outputs go (puppet-live.png). Not
# takes/, which in puppet's own folder is the takes package.
RECORDINGS = Path("recordings")


def demo_take_of(character_path) -> Path | None:
    take = Path(character_path).parent / DEMO_TAKE
    return take if take.is_file() else None
