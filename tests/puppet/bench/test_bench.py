"""`puppet bench --json` runs every row end to end (the figures themselves belong in the
benchmark, not in pass/fail tests)."""
import json
import os
import shutil
import subprocess
import sys

EXPECTED = {
    "Character.pose", "Character.pose, 200 joints", "pose cost a joint", "pose fixed cost",
    "render, 200 joints ÷ kid", "render one frame", "whole frame (pose + render + HUD)",
    "sample arrival → frame presented", "Dynamixel read rate (Fast Sync Read)", "Dynamixel reader CPU",
    "Dynamixel rate, 1% bad replies", "Dynamixel rate, 5% bad replies", "Dynamixel rate, two busy processes",
    "serial parser", "serial over socket://: pty ÷ socket throughput",
    "serial over socket://: CPU ÷ a pty's (500 Hz)", "socket://: frames behind an over-long line",
    "long take: its name to its first sample", "long take: its markers, an hour's",
    "long take: memory to open it",
    "OSC out: sample arrival → bundle sent (500/s)", "OSC out: CPU added (500/s)",
}
# the rows in a real window, where there is a display or an Xvfb to open it on
IN_A_WINDOW = {"device samples/s in a window", "sample arrival → presented, in a window"}


def test_bench_writes_every_row(tmp_path):
    out = tmp_path / "bench.json"
    done = subprocess.run([sys.executable, "-m", "puppet", "bench", "--quick", "--json", str(out)],
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    doc = json.loads(out.read_text(encoding="utf-8"))
    rows = {r["what"]: r for r in doc["rows"]}
    windowed = bool(os.environ.get("DISPLAY") or shutil.which("Xvfb"))
    assert set(rows) == EXPECTED | (IN_A_WINDOW if windowed else set())
    for r in rows.values():
        assert r["median"] > 0 and r["p95"] > 0 and r["target"] > 0, r
        assert isinstance(r["passed"], bool) and r["unit"] and r["target_text"]
        assert r["what"] in done.stdout                       # the table shows the same rows
    assert "wire limit = " in rows["Dynamixel read rate (Fast Sync Read)"]["note"]
    assert "a bare write/select/read loop" in rows["Dynamixel read rate (Fast Sync Read)"]["note"]
    memory = rows["long take: memory to open it"]
    assert memory["unit"] == "% of the file" and memory["target"] == 100.0


def test_bench_refuses_an_unwritable_json_path(tmp_path):
    done = subprocess.run([sys.executable, "-m", "puppet", "bench", "--quick", "--json",
                           str(tmp_path / "no" / "such" / "b.json")], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "no such folder" in done.stderr
