"""A real window under Xvfb (CI installs it; skipped only when Xvfb cannot start): a present()
that waits must let the device's reader thread run meanwhile; Xvfb has no vsync of its own,
and SDL's stand-in for it (a sleep) is dropped."""
import json
import os
import subprocess
import sys
import textwrap

import pytest

from puppet.bench.xvfb import private_xvfb, window_env


@pytest.fixture(scope="module")
def display():
    with private_xvfb() as d:
        if d is None:
            if os.environ.get("CI"):
                pytest.fail("Xvfb is missing or does not start in CI (.ci/run installs it)")
            pytest.skip("Xvfb is not installed or does not start (apt-get install xvfb)")
        yield d


def _child(code: str, display: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=window_env(display),
                          capture_output=True, text=True, timeout=timeout)


# The other thread stamps the clock at each of its turns; the main thread notes when each
# present() began and ended. Had present() kept the interpreter lock, no turn could fall
# inside one but the single forced switch as present() returns; with it released the
# other thread takes many turns while SDL waits for the display's refresh (here SDL's
# stand-in for one, put back for the probe: Xvfb has none).
PRESENT_PROBE = """
    import ctypes, json, threading, time
    import numpy as np
    from puppet.draw.sdl_geometry import sdl_renderer_of
    from puppet.draw.window import open_screen

    screen = open_screen((320, 240), vsync=True)
    lib, ren = sdl_renderer_of(screen.window)
    lib.SDL_RenderSetVSync.argtypes = [ctypes.c_void_p, ctypes.c_int]
    lib.SDL_RenderSetVSync(ren, 1)
    stamps, stop, spans = [], [False], []

    def other():
        while not stop[0]:
            stamps.append(time.perf_counter())
            time.sleep(0.0005)
    threading.Thread(target=other, daemon=True).start()
    for frame in range(60):
        screen.renderer.clear()
        t0 = time.perf_counter()
        screen.present()
        spans.append((t0, time.perf_counter()))
    stop[0] = True
    t = np.array(stamps)
    turns = [int(np.count_nonzero((t > a) & (t < b))) for a, b in spans]
    print(json.dumps({"unlocked": screen.presents_unlocked,
                      "frames_with_turns": sum(n >= 3 for n in turns), "turns": turns}))
"""


def test_another_thread_runs_while_a_vsynced_present_waits(display):
    done = _child(PRESENT_PROBE, display)
    assert done.returncode == 0, done.stderr
    probe = json.loads(done.stdout.strip().splitlines()[-1])
    assert probe["unlocked"], probe
    assert probe["frames_with_turns"] >= 30, probe          # of 60 frames


# Mesa's software OpenGL (a window under Xvfb) rasterises a frame inside SDL_RenderPresent
# unless asked first: Screen.finish has the drawing done (glFinish) so that the live loop's
# render time counts it and present() is left only the wait for the display.
FINISH_PROBE = """
    import json
    import pygame
    from puppet.draw.window import open_screen

    screen = open_screen((320, 240), vsync=True)
    ren = screen.renderer
    ren.draw_color = (10, 20, 200, 255)
    ren.clear()
    ren.draw_color = (230, 120, 0, 255)
    ren.fill_rect(pygame.Rect(100, 80, 60, 40))
    screen.finish()
    picture = ren.to_surface()
    screen.present()
    print(json.dumps({"finisher": bool(screen._finish_fn),
                      "inside": list(picture.get_at((130, 100)))[:3],
                      "outside": list(picture.get_at((10, 10)))[:3]}))
"""


def test_a_windows_drawing_is_done_before_present_and_is_the_frame_drawn(display):
    done = _child(FINISH_PROBE, display)
    assert done.returncode == 0, done.stderr
    probe = json.loads(done.stdout.strip().splitlines()[-1])
    assert probe["finisher"], probe
    assert probe["inside"] == [230, 120, 0] and probe["outside"] == [10, 20, 200], probe


# SDL stands in for a vsync the display lacks by sleeping in present() until a period after
# the last one, the frame already sent: the pose it shows only grows older. Under Xvfb the
# screen says it has no vsync, and the live loop paces itself.
VSYNC_PROBE = """
    import json
    from puppet.draw.window import open_screen
    from puppet.paths import DEFAULT_CHARACTER
    from puppet.show.inputs import MouseInput
    from puppet.show.live import LiveOptions, LiveShow
    from rig.character import Character

    screen = open_screen((320, 240), vsync=True)
    show = LiveShow(screen, Character.load(DEFAULT_CHARACTER), MouseInput(), LiveOptions(frames=5))
    show.run()
    print(json.dumps({"vsync": screen.vsync, "paced_by_vsync": show.pacer.vsync,
                      "period": show.pacer.period, "frames": show.frames}))
    show.close(); screen.close()
"""


def test_sdls_stand_in_for_a_vsync_xvfb_lacks_is_dropped_and_the_loop_paces_itself(display):
    done = _child(VSYNC_PROBE, display)
    assert done.returncode == 0, done.stderr
    probe = json.loads(done.stdout.strip().splitlines()[-1])
    assert probe["vsync"] is False and probe["paced_by_vsync"] is False, probe
    assert abs(probe["period"] - 1 / 60) < 1e-3 and probe["frames"] == 5, probe


def test_live_in_a_window_reads_the_sim_armature_and_names_it(display, tmp_path):
    done = subprocess.run([sys.executable, "-m", "puppet", "live", "--frames", "90"],
                          env=window_env(display), capture_output=True, text=True, timeout=120,
                          cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    last = done.stdout.strip().splitlines()[-1]
    assert "in a window" in last and "sim: 14 simulated Dynamixel servos" in last, last
    assert " 0 samples/s" not in last and "samples/s" in last, last


# What the window's drawing and the display server cost the device is CPU time: on a busy
# machine they keep the reader (and the simulated servos) off a core after a reply came in.
# puppet live reads its device on SCHED_FIFO where the system allows it, the simulated
# servos above it, as a real wire would not wait for a CPU either.
PRIORITY_PROBE = """
    import json, os, threading
    from puppet.show.inputs import open_sim
    from puppet.show.live import LiveOptions, LiveShow
    from puppet.paths import DEFAULT_CHARACTER
    from puppet.draw.window import open_screen
    from rig.character import Character

    def may():                   # may a thread go on SCHED_FIFO here? (asked from a throwaway one)
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            got.append(True)
        except OSError:
            got.append(False)
    got = []
    probe = threading.Thread(target=may)
    probe.start(); probe.join()
    screen = open_screen((640, 360), vsync=True)
    source = open_sim(DEFAULT_CHARACTER)
    show = LiveShow(screen, Character.load(DEFAULT_CHARACTER), source, LiveOptions(frames=30))
    show.run()
    mask = ~getattr(os, "SCHED_RESET_ON_FORK", 0)
    reader = os.sched_getscheduler(source.reader._thread.native_id) & mask
    sims = []
    for pid in os.listdir("/proc"):
        try:
            with open(f"/proc/{pid}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read()
        except (OSError, ValueError):
            continue
        if ppid == os.getpid() and b"puppet.show.sim_armature" in cmd:
            sims += [(t == pid, os.sched_getscheduler(int(t)) & mask,
                      os.sched_getparam(int(t)).sched_priority) for t in os.listdir(f"/proc/{pid}/task")]
    print(json.dumps({"allowed": got[0], "reader": reader, "fifo": os.SCHED_FIFO,
                      "reader_priority": os.sched_getparam(source.reader._thread.native_id).sched_priority,
                      "sim_threads": sims, "samples": source.stats().samples, "vsync": screen.vsync}))
    show.close(); source.close(); screen.close()
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_live_in_a_window_reads_the_device_at_realtime_priority_where_allowed(display):
    done = _child(PRIORITY_PROBE, display)
    assert done.returncode == 0, done.stderr
    probe = json.loads(done.stdout.strip().splitlines()[-1])
    if not probe["allowed"]:
        pytest.skip("this system does not allow SCHED_FIFO (not root, no rtprio limit)")
    assert probe["samples"] > 0, probe
    assert probe["reader"] == probe["fifo"], probe
    # the simulator's main thread and the one it serves the port from (threads numpy's BLAS
    # starts as it is imported stay as they were): on FIFO, above the reader
    above = [main for main, policy, prio in probe["sim_threads"]
             if policy == probe["fifo"] and prio > probe["reader_priority"]]
    assert True in above and len(above) >= 2, probe
