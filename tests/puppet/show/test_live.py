"""The live loop headless: the mouse as a virtual armature, the keys, the overlays, a device
pose under the mouse's, and the replay of a take."""
import math
import time
from pathlib import Path

import numpy as np
import pygame
import pytest

from devices.reader import PoseBus
from puppet.show.inputs import Input, MouseInput, open_replay
from puppet.show.live import BACKGROUND, LiveOptions, LiveShow
from shared import KID
from takes.reader import read_take

DEMO = KID.parent / "demo.take.jsonl"
SCREEN_SIZE = (1280, 720)             # the screen fixture's (conftest.py)


@pytest.fixture
def show(screen, kid):
    shows = []

    def make(drive=None, **options):
        s = LiveShow(screen, kid, drive or MouseInput(), LiveOptions(**options))
        shows.append(s)
        return s

    yield make
    for s in shows:
        s.close()
    pygame.event.clear()


class FixedDevice(Input):
    """A device that always reports the same pose (published once, as a reader would)."""
    name = "fixed"

    def __init__(self, pose):
        super().__init__()
        self.bus = PoseBus(tuple(pose))
        self.bus.publish(np.array(list(pose.values()), dtype=float), time.monotonic())


def post(kind, **fields):
    pygame.event.post(pygame.event.Event(kind, **fields))


def on_screen(show, point):
    return tuple(int(round(v)) for v in show.view.to_screen(np.asarray(point, float)))


def rotated(point, pivot, degrees):
    """`point` turned about `pivot` counter-clockwise on screen (image y points down)."""
    a = math.radians(degrees)
    dx, dy = np.subtract(point, pivot)
    return pivot + np.array([dx * math.cos(a) + dy * math.sin(a), -dx * math.sin(a) + dy * math.cos(a)])


def drag(show, part, degrees, release=True):
    """Drag `part` by its middle `degrees` about the joint that moves it; returns that joint."""
    i = [p.name for p in show.character.parts].index(part)
    j = show.character.parts[i].joint
    grab = show.character.layout.bones(show.mesh)[i].mean(axis=0)
    pivot = show.character.layout.joint_pivots(show.mesh)[j]
    post(pygame.MOUSEBUTTONDOWN, pos=on_screen(show, grab), button=1)
    show.step()
    for k in range(1, 5):                       # in steps, as a hand moves
        post(pygame.MOUSEMOTION, pos=on_screen(show, rotated(grab, pivot, degrees * k / 4)),
             rel=(0, 0), buttons=(1, 0, 0))
        show.step()
    if release:
        post(pygame.MOUSEBUTTONUP, pos=(0, 0), button=1)
        show.step()
    return j


def test_dragging_the_forearm_turns_the_elbow_and_it_stays(show):
    s = show()
    s.step()
    j = drag(s, "forearm_l", 40)
    assert s.character.joint_names[j] == "elbow_l"
    assert math.degrees(s.mesh.joint_angles[j]) == pytest.approx(40, abs=2)
    s.step()                                    # a virtual armature: the joint stays put
    assert math.degrees(s.mesh.joint_angles[j]) == pytest.approx(40, abs=2)


def test_dragging_stops_at_the_joint_limit(show, kid):
    s = show()
    s.step()
    j = drag(s, "head", 120)                    # the neck turns at most 40 degrees
    assert s.character.joint_names[j] == "neck"
    assert s.mesh.joint_angles[j] == pytest.approx(kid.limits["neck"][1])


def test_a_drag_overrides_the_device_only_while_held(show):
    s = show(FixedDevice({"elbow_r": math.radians(-30)}))
    s.step()
    j = drag(s, "forearm_r", 50, release=False)
    assert math.degrees(s.mesh.joint_angles[j]) == pytest.approx(-30 + 50, abs=2)
    post(pygame.MOUSEBUTTONUP, pos=(0, 0), button=1)
    s.step()
    assert math.degrees(s.mesh.joint_angles[j]) == pytest.approx(-30, abs=1e-6)


def test_a_click_beside_the_character_grabs_nothing(show):
    s = show()
    s.step()
    post(pygame.MOUSEBUTTONDOWN, pos=(5, 700), button=1)
    s.step()
    assert s.mouse.dragging is None
    # inside the head's mesh but on a transparent corner of the picture: nothing either
    assert s.mouse.joint_at((230, 30), s.mesh) is None


def test_keys_toggle_the_overlays_pause_and_quit(show):
    s = show()
    s.step()
    assert s.show_hud and not s.show_skeleton and not s.paused and not s.show_help
    for key, text in ((pygame.K_h, "h"), (pygame.K_k, "k"), (pygame.K_SPACE, " "), (pygame.K_SLASH, "?")):
        post(pygame.KEYDOWN, key=key, unicode=text, mod=0)
    s.step()
    assert not s.show_hud and s.show_skeleton and s.paused and s.show_help
    post(pygame.KEYDOWN, key=pygame.K_q, unicode="q", mod=0)
    s.step()
    assert not s.running


def frame(show):
    show.step()
    return pygame.surfarray.array3d(show.screen.renderer.to_surface()).swapaxes(0, 1).astype(int)


def test_the_skeleton_overlay_marks_segments_past_their_critical_angle(show, kid):
    s = show(FixedDevice({"elbow_l": math.radians(140)}))
    s.show_hud = False
    plain = frame(s)
    s.show_skeleton = True
    marked = frame(s)
    assert s.mesh.degenerate.any()
    j = kid.joint_names.index("elbow_l")
    x, y = on_screen(s, kid.layout.joint_pivots(s.mesh)[j])
    r = int(kid.layout.joint_radius[j] * s.view.scale)
    near = (slice(y - r, y + r), slice(x - r, x + r))
    redder = (marked[near][..., 0] - marked[near][..., 1]) - (plain[near][..., 0] - plain[near][..., 1])
    assert (redder > 30).sum() > 20


def test_the_hud_shows_and_hides(show):
    s = show()
    with_hud = frame(s)
    s.key(pygame.K_h, "h")
    without = frame(s)
    corner = (slice(8, 40), slice(8, 200))
    assert np.any(with_hud[corner] != without[corner])
    assert np.all(without[corner] == BACKGROUND[:3])


def test_tweak_keys_lengthen_the_arms_and_reset(show):
    s = show()
    s.step()
    hand = [p.name for p in s.character.parts].index("hand_l")
    before = s.character.layout.bones(s.mesh)[hand, 1].copy()
    s.key(pygame.K_e, "e")
    s.step()
    assert s.character.layout.bones(s.mesh)[hand, 1, 0] > before[0] + 20    # the hand reaches further out
    s.key(pygame.K_0, "0")
    s.step()
    assert np.allclose(s.character.layout.bones(s.mesh)[hand, 1], before)


def test_the_mapping_key_cycles_affine_bilinear_perspective(show):
    s = show(mapping="affine")
    n = s.drawer.layout.n_triangles
    s.key(pygame.K_m, "m")
    assert s.drawer.mapping == "bilinear" and s.drawer.layout.n_triangles > n
    s.key(pygame.K_m, "m")
    s.step()
    assert s.drawer.mapping == "perspective" and not s.drawer.layout.fixed_uv
    s.key(pygame.K_m, "m")
    assert s.drawer.mapping == "affine" and s.drawer.layout.n_triangles == n


def test_the_replay_of_the_demo_take_moves_the_puppet(show):
    demo = read_take(DEMO)
    source = open_replay(str(DEMO))
    try:
        deadline = time.monotonic() + 10
        while source.bus.latest()[2] < 3 and time.monotonic() < deadline:
            time.sleep(0.01)
        s = show(source)
        order = [demo.joints.index(j) for j in s.character.joint_names]
        elbow = s.character.joint_names.index("elbow_l")
        drawn = []
        while time.monotonic() < deadline:
            s.step()
            drawn.append(np.degrees(s.mesh.joint_angles))
            seen = np.array(drawn)[:, elbow]
            if seen.max() - seen.min() > 30:
                break
    finally:
        source.close()
    assert s.latency.get(50) is not None                # fresh samples reached the frames
    assert seen.max() - seen.min() > 30                 # the elbow swings (5..65 degrees in the take)
    # and every pose drawn is one of the take's, joint for joint
    gap = np.abs(np.array(drawn)[:, None, :] - demo.q[None, :, order]).max(axis=2).min(axis=1)
    assert np.all(gap < 1e-3)


def shot_of(show, tmp_path, name, **pose):
    shot = tmp_path / f"{name}.png"
    s = show(FixedDevice({j: math.radians(d) for j, d in pose.items()}), frames=5, screenshot=shot,
             fps=1000.0)
    s.show_hud = False
    s.run()
    assert s.frames == 5
    image = pygame.image.load(str(shot))
    assert image.get_size() == (1280, 720)
    return pygame.surfarray.array3d(image).swapaxes(0, 1).astype(int)


def test_a_headless_run_stops_after_its_frames_and_writes_the_last_one(show, tmp_path):
    rest = shot_of(show, tmp_path, "rest")
    bent = shot_of(show, tmp_path, "bent", elbow_l=90.0)
    assert (np.abs(rest - BACKGROUND[:3]).max(axis=-1) > 40).mean() > 0.05    # the kid is drawn
    changed = np.any(rest != bent, axis=-1)
    _, xs = np.nonzero(changed)
    assert changed.sum() > 500 and xs.min() > 640      # only the kid's left forearm and hand moved


def test_the_demo_take_covers_the_kid_and_loops_cleanly(kid):
    take = read_take(DEMO)
    assert set(take.joints) == set(kid.joint_names) and take.complete and not take.warnings
    step = np.abs(np.diff(take.q, axis=0)).max()
    wrap = np.abs(take.q[0] - take.q[-1]).max()             # last sample -> first, as it loops
    assert wrap <= 1.5 * step
    assert take.loop_period == pytest.approx(4.0)


def test_r_records_what_the_mouse_does(show, tmp_path):
    s = show(record=str(tmp_path / "mouse.take.jsonl"))
    s.step()
    drag(s, "forearm_l", 40)
    for _ in range(3):
        s.step()
    assert s.recorder.recording
    s.key(pygame.K_r, "r")                               # stop
    take = read_take(tmp_path / "mouse.take.jsonl")
    assert take.complete and take.frames >= 8 and take.character == "kid"
    elbow = take.q[:, take.joints.index("elbow_l")]
    assert elbow[0] == pytest.approx(0) and elbow[-1] == pytest.approx(40, abs=2)
    s.key(pygame.K_r, "r")                               # again: a new, numbered take beside it
    s.step()
    s.key(pygame.K_r, "r")
    assert s.recorder.last_path == tmp_path / "take-0001.take.jsonl"
    assert read_take(s.recorder.last_path).frames >= 1


def test_r_with_no_take_named_records_into_recordings_not_the_takes_package(show, tmp_path, monkeypatch):
    package = tmp_path / "takes"                         # puppet's own folder has the takes package
    package.mkdir()
    (package / "__init__.py").write_text("")
    monkeypatch.chdir(tmp_path)
    s = show()
    s.step()
    s.key(pygame.K_r, "r")
    s.step()
    s.key(pygame.K_r, "r")
    assert s.recorder.last_path == Path("recordings", "take-0001.take.jsonl")
    assert read_take(tmp_path / "recordings" / "take-0001.take.jsonl").frames >= 1
    assert [p.name for p in package.iterdir()] == ["__init__.py"]


def test_n_drops_markers_into_the_take(show, tmp_path):
    s = show(record=str(tmp_path / "marked.take.jsonl"))
    s.step()
    s.key(pygame.K_n, "n")
    s.step()
    s.key(pygame.K_n, "n")
    s.step()
    s.key(pygame.K_r, "r")
    take = read_take(tmp_path / "marked.take.jsonl")
    assert [m.label for m in take.markers] == ["marker 1", "marker 2"]
    assert take.markers[0].t <= take.markers[1].t
    s.key(pygame.K_n, "n")                               # not recording: nothing to mark, no error


def test_r_records_the_device_samples_from_the_reader_thread(show, tmp_path):
    source = open_replay(str(DEMO))
    try:
        s = show(source, record=str(tmp_path / "replayed.take.jsonl"))
        deadline = time.monotonic() + 10
        while s.recorder.recorder.frames < 20 and time.monotonic() < deadline:
            s.step()
        assert "REC replayed" in s.recorder.status()
        s.key(pygame.K_r, "r")
    finally:
        source.close()
    take = read_take(tmp_path / "replayed.take.jsonl")
    demo = read_take(DEMO)
    assert take.frames >= 20 and take.header["device"]["kind"] == "replay"
    recorded, _ = take.columns(demo.joints)
    nearest = np.abs(recorded[:, None, :] - demo.q[None, :, :]).max(axis=2).min(axis=1)
    assert np.all(nearest < 1e-3)                  # every sample recorded is one of the take's


def test_the_rod_tweaks_detach_the_head_enlarge_the_feet_and_cinch_the_waist(kid):
    from puppet.show.tweaks import RodTweaks

    names = [p.name for p in kid.parts]
    t = RodTweaks(kid)
    rest = kid.pose()

    def width(mesh, part):
        """Mean width of the part's far edges (l1 r1 of its quads)."""
        q = kid.layout.quads[kid.layout.quad_part == names.index(part)]
        v = mesh.vertices
        return np.hypot(*(v[q[:, 3]] - v[q[:, 2]]).T).mean()

    assert t.press("d") == "detach head: offset 0, -40 px"
    head = names.index("head")
    assert np.allclose(t.character.layout.bones(t.character.pose())[head] - kid.layout.bones(rest)[head], [0, -40])
    assert t.press("g").startswith("enlarge feet")
    assert width(t.character.pose(), "foot_l") > 1.2 * width(rest, "foot_l")
    assert t.press("w").startswith("cinch waist")
    assert width(t.character.pose(), "waist") == pytest.approx(0.8 * width(rest, "waist"), rel=0.02)
    t.reset()
    assert np.allclose(t.character.pose().vertices, rest.vertices)


class ArrivingDevice(Input):
    """A device whose next sample arrives while the frame waits to start (as the pacer's
    wait for one lets it): each wait_newer() sees one more sample published."""
    name = "arriving"

    def __init__(self, joints):
        super().__init__()
        device = self
        self.published = 0

        class Bus(PoseBus):
            def wait_newer(self, seq, timeout):
                device.publish()
                return super().wait_newer(seq, timeout)

        self.bus = Bus(tuple(joints))
        self.publish()

    def publish(self):
        self.published += 1
        self.bus.publish(np.full(len(self.bus.joints), 0.01 * self.published), time.monotonic())


def test_without_vsync_the_frame_shows_the_sample_that_arrived_as_it_started(show, kid):
    device = ArrivingDevice(kid.joint_names)
    s = show(device, fps=10.0)                  # headless: the loop's own deadlines
    s.step(paced=True)                          # the first sets them
    early = 0
    for _ in range(5):
        before = device.published
        s.step(paced=True)
        angles, _, seq = s._held
        early += device.published - before      # the frame started on a sample's arrival
        assert seq == device.published          # and shows it, not the one before it
        assert angles[0] == pytest.approx(0.01 * device.published)
    # a frame with time to spare before its deadline waits for a sample; on a loaded
    # machine one whose measured render time outgrew the 100 ms period has none to spare
    assert early >= 3


def test_the_meters_give_percentiles_and_rates():
    from puppet.show.meters import Percentiles, Rate

    p = Percentiles(100)
    assert p.get(50) is None
    for v in range(1000):                        # only the last 100 count
        p.add(v)
    assert p.get(50, 95) == pytest.approx((949.5, 994.05))
    r = Rate(window=1.0)
    for k in range(31):
        r.tick(now=100.0 + k / 60)               # half a second at 60 a second
    assert r.value == pytest.approx(60)
    for k in range(31, 121):
        r.tick(now=100.0 + k / 60)
    assert r.value == pytest.approx(60, rel=0.02)
