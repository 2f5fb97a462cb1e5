"""What many tests share: the repository's paths and a wait for something another thread or
process does in its own time. (Set-up that needs pytest — fixtures, profiles — is in
conftest.py.)"""
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data"
KID_DIR = ROOT / "config" / "characters" / "kid"
KID = KID_DIR / "character.toml"
STICK_DIR = DATA / "stick"
STICK = STICK_DIR / "character.toml"
SIM = ROOT / "config" / "armatures" / "sim.toml"


def wait_until(predicate, limit=30.0):
    """Poll until predicate() holds. A reader thread or a child process runs on its own time,
    so this fails only if it never happens; the limit is generous because a loaded machine
    is slow, and a passing test never waits it out."""
    end = time.monotonic() + limit
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError(f"gave up waiting after {limit:g} s")
        time.sleep(0.005)
