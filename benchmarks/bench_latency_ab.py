"""Where a sample's latency goes, arrival → presented, for two checkouts of puppet taking turns.

    python benchmarks/bench_latency_ab.py OLD_TREE [ROUNDS] [SECONDS] [--busy N] [--only VARIANT]

OLD_TREE is a checkout made with `git archive main | tar -x -C OLD_TREE`. Each round runs, for
the old code and this one in turn, the live loop with the simulated armature in a real window
with vsync (on a private Xvfb, or $DISPLAY) and headless at 120 frames/s (as `puppet bench`
does), a child process each. The child times every frame that shows a new sample:

    age       the pose taken (PoseBus.latest() in the frame) − the sample's arrival
    to_call   present() called − the pose taken: posing, drawing, the HUD
    present   present() returned − called: with vsync mostly the wait for the refresh
    latency   the sum: present() returned − arrival (what the HUD shows)
    late      frames presented more than half a period after the refresh they aimed at

and prints the medians over the rounds of each one's p50 and p95, with the pacer's render
time p95 (the target is latency p95 ≤ render p95 + 3 ms). `--busy N` starts N busy loops
beside it for the length of the run. Run it at real-time priority (`chrt -f 5`) to measure
as if the machine were quiet; the frames mostly sleep."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent.parent
SIZE = (1280, 720)
WARM_FRAMES = 30


def child(variant: str, seconds: float) -> dict:
    """In this process: the live loop on the sim armature, each frame's times recorded."""
    from puppet.bench import retried
    from puppet.draw.window import open_screen
    from puppet.paths import DEFAULT_CHARACTER
    from puppet.show.inputs import open_sim
    from puppet.show.live import LiveOptions, LiveShow
    from rig.character import Character

    headless = variant == "headless"
    character = Character.load(DEFAULT_CHARACTER)
    screen = open_screen(SIZE, headless=headless, vsync=True)
    fps = 120.0 if headless else (None if screen.vsync else screen.refresh_rate())
    drive = retried(lambda: open_sim(DEFAULT_CHARACTER), 5)   # a servo late to answer, loaded
    show = LiveShow(screen, character, drive, LiveOptions(fps=fps, frames=WARM_FRAMES))
    frame: dict = {}
    rows: list[tuple] = []
    latest, present = drive.bus.latest, screen.present

    def timed_latest():
        pose = latest()
        frame["pose"], frame["arrival"], frame["seq"] = time.monotonic(), pose[1], pose[2]
        return pose

    def timed_present():
        frame["call"] = time.monotonic()
        present()
        frame["presented"] = time.monotonic()

    sleep = show.pacer.sleep

    def timed_sleep(d):
        frame["planned"] = time.monotonic() + d
        sleep(d)

    drive.bus.latest, screen.present, show.pacer.sleep = timed_latest, timed_present, timed_sleep
    last_seq = None
    try:
        show.run()
        show.options.frames = WARM_FRAMES + max(1, round(seconds * (1.0 / show.pacer.period)))
        n0, t0 = drive.stats().samples, time.monotonic()
        while show.frames < show.options.frames:
            frame.clear()
            t_step = time.monotonic()
            show.step(paced=True)
            target = getattr(show.pacer, "_target", None)
            if "pose" in frame and frame["seq"] != last_seq and frame["arrival"] > 0:
                rows.append((frame["arrival"], frame["pose"], frame["call"], frame["presented"],
                             target if target is not None else float("nan"),
                             frame.get("planned", t_step)))
            last_seq = frame.get("seq", last_seq)
        elapsed = time.monotonic() - t0
        samples = drive.stats().samples - n0
    finally:
        show.close()
        drive.close()
        screen.close()
    a = np.array(rows)
    arrival, pose, call, presented, target, planned = a.T
    if os.environ.get("LATENCY_DUMP"):
        np.save(f"{os.environ['LATENCY_DUMP']}-{variant}-{time.time_ns()}.npy", a)
    period = show.pacer.period
    late = presented > target + period / 2 if screen.vsync or headless else np.zeros(len(a), bool)
    render = show.pacer.render.get(95)[0]
    import puppet

    return {"variant": variant, "tree": str(Path(puppet.__file__).parent.parent),
            "frames": len(a), "samples_per_s": samples / elapsed,
            "frames_per_s": (show.frames - WARM_FRAMES) / elapsed,
            "age": pcts(pose - arrival), "to_call": pcts(call - pose),
            "present": pcts(presented - call), "latency": pcts(presented - arrival),
            "pose_after_start": pcts(pose - planned),
            "presented_after_refresh": pcts(presented - target) if screen.vsync else (0.0, 0.0),
            "render_p95": render, "late": float(np.mean(late)), "lead": show.pacer.lead,
            "margin": show.pacer.margin, "vsync": screen.vsync, "period": show.pacer.period}


def pcts(x) -> tuple[float, float]:
    return float(np.percentile(x, 50)), float(np.percentile(x, 95))


def run_child(tree: Path, variant: str, seconds: float, display: str | None) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), PYGAME_HIDE_SUPPORT_PROMPT="1")
    if variant == "headless":
        env["SDL_VIDEODRIVER"] = "dummy"
    else:
        env.pop("SDL_VIDEODRIVER", None)
        env["DISPLAY"] = display or ""
    env.setdefault("SDL_AUDIODRIVER", "dummy")
    done = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", variant, str(seconds)],
                          cwd=tree, env=env, capture_output=True, text=True, timeout=120)
    if done.returncode != 0:
        raise RuntimeError(f"{tree} {variant}: {done.stderr.strip()[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def report(results: dict) -> None:
    keys = ("age", "to_call", "present", "latency", "pose_after_start", "presented_after_refresh")
    print(f"{'variant':<9} {'code':<4} " + " ".join(f"{k + ' p50/p95':>15}" for k in keys)
          + f" {'render p95':>10} {'target':>7} {'late':>6} {'lead':>6} {'samples/s':>9} {'fps':>5}")
    for (variant, code), rs in results.items():
        med = lambda f: float(np.median([f(r) for r in rs]))  # noqa: E731
        cells = [f"{med(lambda r: r[k][0]) * 1e3:6.2f}/{med(lambda r: r[k][1]) * 1e3:6.2f}" for k in keys]
        render = med(lambda r: r["render_p95"]) * 1e3
        print(f"{variant:<9} {code:<4} " + " ".join(f"{c:>15}" for c in cells)
              + f" {render:10.2f} {render + 3:7.2f} {med(lambda r: r['late']) * 100:5.1f}%"
              f" {med(lambda r: r['lead']) * 1e3:6.2f} {med(lambda r: r['samples_per_s']):9.0f}"
              f" {med(lambda r: r['frames_per_s']):5.1f}")
        lat95 = [r["latency"][1] * 1e3 for r in rs]
        vsync = "/".join(sorted({str(r["vsync"]) for r in rs}))
        print(f"{'':<14} latency p95 of each round: " + ", ".join(f"{x:.2f}" for x in lat95)
              + f"; paced by vsync: {vsync}; period {med(lambda r: r['period']) * 1e3:.2f} ms")


def main(argv: list[str]) -> int:
    if argv[:1] == ["--child"]:
        print(json.dumps(child(argv[1], float(argv[2]))), flush=True)
        return 0
    busy = 0
    if "--busy" in argv:
        i = argv.index("--busy")
        busy = int(argv[i + 1])
        del argv[i:i + 2]
    variants = ("window", "headless")
    if "--only" in argv:
        i = argv.index("--only")
        variants = (argv[i + 1],)
        del argv[i:i + 2]
    old = Path(argv[0]).resolve()
    rounds = int(argv[1]) if len(argv) > 1 else 5
    seconds = float(argv[2]) if len(argv) > 2 else 3.0
    sys.path.insert(0, str(HERE))
    from puppet.bench.xvfb import a_display

    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))    # the busy loops stopped too

    loops = [subprocess.Popen([sys.executable, "-c", "while True: pass"],
                              preexec_fn=lambda: os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0)))
             for _ in range(busy)]
    results: dict = {}
    try:
        with a_display() as (display, what):
            for r in range(rounds):
                for variant in variants:
                    trees = (("old", old), ("new", HERE)) if r % 2 == 0 else (("new", HERE), ("old", old))
                    for code, tree in trees:
                        if variant == "window" and display is None:
                            continue
                        got = run_child(tree, variant, seconds, display)
                        results.setdefault((variant, code), []).append(got)
    finally:
        for p in loops:
            p.kill()
            p.wait()
    policy = "real-time (SCHED_FIFO)" if os.sched_getscheduler(0) == os.SCHED_FIFO else "normal priority"
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"{rounds} rounds of {seconds:g} s, old and new taking turns, at {policy}, {busy} busy "
          f"loops beside, windows on {what}, load average {load}; medians over the rounds (ms):")
    report(dict(sorted(results.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
