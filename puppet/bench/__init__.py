"""`puppet bench`: the figures of docs/architecture.md §6, measured on this machine, one module a row
group. Each module's measure() returns Rows; benchmarks/*.py call the same functions for
their longer comparisons, so the product and the scripts never measure differently."""
from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class Row:
    what: str
    median: float
    p95: float          # the slow end: for times the 95th percentile, for rates the 5th
    unit: str
    target: float
    higher_is_better: bool = False
    note: str = ""      # how the figure is made (a formula, the conditions)
    on_p95: bool = False   # the target is on the slow end, not the median (latency)

    @property
    def passed(self) -> bool:
        value = self.p95 if self.on_p95 else self.median
        return value >= self.target if self.higher_is_better else value <= self.target

    def as_dict(self) -> dict:
        d = asdict(self)
        d["passed"] = self.passed
        d["target_text"] = self.target_text
        return d

    @property
    def target_text(self) -> str:
        return (f"{'p95 ' if self.on_p95 else ''}{'≥' if self.higher_is_better else '≤'} "
                f"{_fmt(self.target)} {self.unit}")


def _fmt(v: float) -> str:
    if v >= 1000:
        return f"{v:,.0f}"
    if v >= 100:
        return f"{v:.0f}"
    if v >= 10:
        return f"{v:.1f}"
    return f"{v:.3g}" if v < 1 else f"{v:.2f}"


def table(rows: list[Row]) -> str:
    head = ("what", "median", "p95", "target", "")
    body = [(r.what, f"{_fmt(r.median)} {r.unit}", f"{_fmt(r.p95)} {r.unit}", r.target_text,
             "pass" if r.passed else "FAIL") for r in rows]
    widths = [max(len(x[i]) for x in [head, *body]) for i in range(5)]
    lines = ["  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(line, widths)))
             for line in [head, *body]]
    notes = [f"  {r.what}: {r.note}" for r in rows if r.note]
    return "\n".join(lines[:1] + ["-" * len(lines[0])] + lines[1:] + ([""] + notes if notes else []))


def retried(opening, attempts: int, pause: float = 0.2):
    """opening()'s result, tried again after a DeviceError up to `attempts` times: a simulated
    servo descheduled on a busy machine misses its reply deadline while the chain is opened."""
    import time

    from devices.errors import DeviceError

    for attempt in range(attempts):
        try:
            return opening()
        except DeviceError:
            if attempt == attempts - 1:
                raise
            time.sleep(pause)
