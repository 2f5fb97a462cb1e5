"""A take is on the disk, not only in the kernel's cache: the writer fdatasyncs its file at
least every fsync_interval s while recording, and once more after the end line, before it
closes. Watched from outside with strace(1) attached to the recording process itself (this
one, so that what the writer runs is the code under test, also for mutation testing, which
follows what each test calls in its own process): no root, no mock."""
import os
import re
import shutil
import signal
import subprocess
from contextlib import contextmanager

import pytest

from takes.writer import TakeWriter

SYSCALL = re.compile(r"^(?:\d+\s+)?(write|fdatasync|fsync|close)\((\d+)<([^>]*)>(.*)$")


def record(path) -> None:
    now = [0.0]
    writer = TakeWriter(path, ["elbow_l", "knee_r"], flush_interval=0.0,
                        fsync_interval=0.25, clock=lambda: now[0])
    for k in range(16):                       # 2 s of samples, 8 a second (exact in binary)
        now[0] = k * 0.125
        writer.sample(now[0], [k, -k], [2048 + k, 2048 - k])
    writer.close()


@contextmanager
def traced(log):
    """strace(1) attached to this process, all its threads, for the block."""
    if shutil.which("strace") is None:
        if os.environ.get("CI"):
            pytest.fail("strace is missing: .ci/run installs it")
        pytest.skip("needs strace(1) (apt install strace)")
    proc = subprocess.Popen(["strace", "-f", "-y", "-s", "4096", "-o", str(log),
                             "-e", "trace=write,fdatasync,fsync,close", "-p", str(os.getpid())],
                            stderr=subprocess.PIPE, text=True)
    said = proc.stderr.readline()             # "strace: Process N attached ..." once it is
    if "attached" not in said:
        proc.kill()
        pytest.skip(f"strace cannot attach to this process: {said.strip()}")
    try:
        yield
    finally:
        proc.send_signal(signal.SIGINT)       # detach; the log is complete once it exits
        proc.communicate(timeout=60)


def trace_recording(tmp_path):
    """The write, fdatasync, fsync and close calls the recording made on its take file, in order."""
    take, log = tmp_path / "t.take.jsonl", tmp_path / "strace.txt"
    with traced(log):
        record(take)
    calls = []
    for line in log.read_text().splitlines():
        m = SYSCALL.match(line)
        if m and m.group(3) == str(take):
            name, rest = m.group(1), m.group(4)
            times = [float(t) for t in re.findall(r'\\"t\\": ([0-9.]+)', rest)]
            calls.append((name, times, "end" in rest))
    return take, calls


def test_a_take_is_synced_to_disk_while_recording_and_at_its_end(tmp_path):
    take, calls = trace_recording(tmp_path)
    names = [c[0] for c in calls]
    assert names.count("write") == 18                      # header, 16 samples, end line
    syncs = [i for i, n in enumerate(names) if n in ("fdatasync", "fsync")]
    assert syncs, "the take was never synced to disk"
    # the end: its line written, then synced, then the file closed
    assert names[-3:] == ["write", names[-2], "close"] and names[-2] in ("fdatasync", "fsync")
    assert calls[-3][2]                                    # that last write is the end line
    # while recording: the first write once fsync_interval (0.25 s) has passed since the
    # last sync syncs, and no other (a sync costs the device thread a disk's latency)
    synced_after = [calls[i - 1][1] for i in syncs[:-1]]
    assert synced_after == [[0.25], [0.5], [0.75], [1.0], [1.25], [1.5], [1.75]]
    assert take.read_text().count("\n") == 18
