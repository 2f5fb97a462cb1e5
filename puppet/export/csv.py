"""A take as CSV for spreadsheets and plotting: a header row "t,<joint>,…", then a row per
sample (or per frame at --fps): the time in seconds and each joint's angle in degrees.
Written as the take is read, a block at a time (takes.chunks): an hour's take does
not have to fit in memory."""
from __future__ import annotations

import csv
import os

import numpy as np

from puppet.outputs import writing
from takes.chunks import chunks


def write_csv(take, out: str | os.PathLike, fps: float | None = None, force: bool = False) -> int:
    """Write the CSV (a Take, or a takes.reader.TakeFile read as it goes); returns
    the number of data rows. TakeError for a line of the take that is not a take's: then
    nothing is written."""
    # a fixed number of decimals: µs for the time, 1e-4 degrees for the angles
    fmt = ",".join(["%.6f"] + ["%.4f"] * len(take.joints)) + "\n"
    rows = 0
    with writing(out, force) as f:
        csv.writer(f).writerow(["t", *take.joints])
        for times, q in chunks(take, fps):
            table = np.column_stack([times, q]).tolist()
            f.write("".join([fmt % tuple(row) for row in table]))
            rows += len(table)
    return rows
