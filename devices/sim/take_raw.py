"""A take as the raw values a device would send: its own when it recorded them, else its
angles through a calibration's inverse (for the simulated armatures and replays to a port)."""
from __future__ import annotations

import os

import numpy as np

from devices.calibration import Calibration
from takes.errors import TakeError
from takes.format import Take
from takes.reader import read_take


def load_take(take: Take | str | os.PathLike[str]) -> Take:
    """The take (a Take, or read from a path), refused when it has no samples."""
    take = take if isinstance(take, Take) else read_take(take)
    if take.frames == 0:
        raise TakeError(f"{take.path or 'take'}: has no samples")
    return take


def raw_stream(take: Take, calibration: Calibration | None = None
               ) -> tuple[np.ndarray, Calibration, list[str]]:
    """(raw values (N, channels) int, the calibration whose channels they are, the
    calibration's joints the take lacks (sent at rest)).

    The take's own raw values when it has them and no other calibration is asked for;
    else computed from its angles through the calibration's inverse (`calibration`, or
    the take's). Gaps in the raw values are filled from the angles."""
    cal = calibration or take.calibration
    if cal is None:
        raise TakeError(f"{take.path or 'take'}: has no raw values and no calibration to make "
                        f"them from; give the armature file")
    q, missing = take.columns(cal.joints)
    raw = cal.to_raw(np.radians(q))
    if take.raw is not None and cal.joints == take.joints:
        raw = np.where(np.isnan(take.raw), raw, take.raw).astype(np.int64)
    return raw, cal, missing
