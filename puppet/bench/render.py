"""Rendering and the live loop: one frame of the default character at 1280×720 headless,
the live loop's whole frame (events, pose, render, HUD, present), and the latency from a
sample's arrival to the frame that shows it being presented, through the real live loop
with the simulated Dynamixel armature at 120 Hz."""
from __future__ import annotations

import time

import numpy as np

from puppet.bench import Row, retried
from puppet.bench.stats import times_ms

SIZE = (1280, 720)
RENDER_TARGET_MS, FRAME_TARGET_MS = 6.0, 8.3
LATENCY_OVER_RENDER_MS = 3.0   # arrival -> presented p95 above the frame's render time


def motion(character, character_path):
    """The character's demo take; for a character without one (every one `puppet fit`
    writes), 10 s of every joint swinging ±30° at its own pace, 100 samples a second."""
    from puppet.paths import demo_take_of
    from takes.format import Take
    from takes.reader import read_take

    demo = demo_take_of(character_path)
    if demo is not None:
        return read_take(demo)
    t = np.arange(1000) / 100.0
    periods = 1.5 + 0.37 * np.arange(len(character.joint_names))
    q = 30.0 * np.sin(2 * np.pi * t[:, None] / periods)
    return Take.from_arrays(character.joint_names, t, q, rate_hz=100, loop=True)


def demo_poses(character, character_path, every: int = 4) -> list[dict]:
    take = motion(character, character_path)
    return [dict(zip(take.joints, np.radians(q).tolist())) for q in take.q[::every]]


def render_times(screen, character, poses, mapping="bilinear", grid=None, frames=300, batched=None):
    """Clear, draw the posed character, present: seconds per frame, and the triangle count."""
    from puppet.draw.renderer import CharacterRenderer
    from puppet.draw.view import View

    drawer = CharacterRenderer(screen.renderer, screen.window, character, mapping, grid=grid, batched=batched)
    view = View.fit(character.picture_size, SIZE)
    meshes = [character.pose(p) for p in poses]
    ren, times = screen.renderer, []
    try:
        for i in range(frames + 10):
            t0 = time.perf_counter()
            ren.clear()
            drawer.draw(meshes[i % len(meshes)], view)
            ren.present()
            times.append(time.perf_counter() - t0)
        return times[10:], drawer.layout.n_triangles
    finally:
        drawer.close()


def frame_times(screen, character, character_path, mapping="bilinear", frames=300):
    """LiveShow.step driven by the character's demo take: the live loop's whole frame."""
    from devices.reader import Reader
    from devices.replay_source import ReplaySource
    from puppet.show.inputs import ReaderInput
    from puppet.show.live import LiveOptions, LiveShow

    replay = ReplaySource(motion(character, character_path), loop=True)
    drive = ReaderInput(f"replay {replay.take.name()}", Reader(replay, replay.calibration).start())
    show = LiveShow(screen, character, drive, LiveOptions(mapping=mapping))
    times = []
    try:
        for _ in range(frames + 10):
            t0 = time.perf_counter()
            show.step()
            times.append(time.perf_counter() - t0)
    finally:
        show.close()
        drive.close()
    return times[10:]


def latency(screen, character, character_path, mapping="bilinear", frames=300):
    """The whole path at a 120 Hz loop: ((p50, p95) seconds, frames per second, the frame's
    render time p95 in seconds)."""
    from puppet.show.live import LiveOptions, LiveShow

    drive = _open_sim(character_path)
    show = LiveShow(screen, character, drive, LiveOptions(mapping=mapping, fps=120.0, frames=frames))
    try:
        show.run()
        while show.latency.get(50, 95) is None and show.frames < 20 * frames:
            show.run()                # no sample shown yet (a machine too busy): go on
        return show.latency.get(50, 95), show.fps.value, show.pacer.render.get(95)[0]
    finally:
        show.close()
        drive.close()


def _open_sim(character_path, attempts: int = 5):
    """open_sim, tried again when a simulated servo, descheduled on a busy machine, missed
    its reply deadline while the armature was being opened."""
    from puppet.show.inputs import open_sim

    return retried(lambda: open_sim(character_path), attempts)


def measure(character, character_path, frames: int = 300) -> list[Row]:
    from puppet.draw.window import open_screen

    screen = open_screen(SIZE, headless=True)
    try:
        poses = demo_poses(character, character_path)
        times, n_tri = render_times(screen, character, poses, frames=frames)
        r_med, r_p95 = times_ms(times)
        f_med, f_p95 = times_ms(frame_times(screen, character, character_path, frames=frames))
        (l50, l95), fps, render = latency(screen, character, character_path, frames=max(frames, 120))
    finally:
        screen.close()
    size = f"{SIZE[0]}×{SIZE[1]}"
    return [
        Row("render one frame", r_med, r_p95, "ms", RENDER_TARGET_MS,
            note=f"{character.name} at {size}, headless software renderer, bilinear, {n_tri} triangles"),
        Row("whole frame (pose + render + HUD)", f_med, f_p95, "ms", FRAME_TARGET_MS,
            note="LiveShow.step driven by the demo take; 8.3 ms is 120 frames/s"),
        Row("sample arrival → frame presented", l50 * 1e3, l95 * 1e3, "ms",
            render * 1e3 + LATENCY_OVER_RENDER_MS, on_p95=True,
            note=f"the live loop at 120 Hz ({fps:.0f} frames/s), simulated Dynamixel armature read "
                 f"through dynamixel-sdk; the target is on p95: the frame's render time (p95 "
                 f"{render * 1e3:.1f} ms) plus {LATENCY_OVER_RENDER_MS:g} ms"),
    ]


BIG_RATIO_TARGET = 2.0


def measure_big(character, character_path, big, frames: int = 300) -> list[Row]:
    """A big character's render against the default character's, the two interleaved batch
    by batch: the ratio of their medians, and of their slow ends."""
    from puppet.bench.pose import random_poses
    from puppet.draw.window import open_screen

    screen = open_screen(SIZE, headless=True)
    try:
        kid_poses, big_poses = demo_poses(character, character_path), random_poses(big, 16)
        kid_t, big_t = [], []
        rounds = 5 if frames >= 100 else 2
        for _ in range(rounds):
            kid_t += render_times(screen, character, kid_poses, frames=max(frames // rounds, 10))[0]
            t, n_big = render_times(screen, big, big_poses, frames=max(frames // rounds, 10))
            big_t += t
    finally:
        screen.close()
    (k_med, k_p95), (b_med, b_p95) = times_ms(kid_t), times_ms(big_t)
    return [Row(f"render, {big.name} ÷ {character.name}", b_med / k_med, b_p95 / k_p95, "×", BIG_RATIO_TARGET,
                note=f"{b_med:.2f} ms against {k_med:.2f} ms, {n_big} triangles, bilinear, same screen")]
