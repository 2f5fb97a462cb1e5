"""The fitting editor, driven headless with posted pygame events as a user would drive it:
drag a joint centre, scroll, toggle a joint's kind, change the draw order, pose, undo,
press S, and reopen what was saved."""
import math
import tomllib

import numpy as np
import pygame
import pytest

from puppet.fit.editor import Editor, part_at
from puppet.fit.session import open_session
from rig.character import Character
from shared import KID_DIR

SCREEN_SIZE = (1000, 700)           # the screen fixture's (conftest.py)

WHEEL = 1.06


@pytest.fixture
def editor(screen, tmp_path):
    session = open_session(KID_DIR / "kid.png", tmp_path / "kidfit")
    ed = Editor(screen, session)
    pygame.event.clear()
    yield ed
    ed.close()
    session.close()


def post(kind, **kw):
    pygame.event.post(pygame.event.Event(kind, **kw))


def key(k, mod=0):
    post(pygame.KEYDOWN, key=k, mod=mod, unicode="", scancode=0)
    post(pygame.KEYUP, key=k, mod=mod, unicode="", scancode=0)


def at(ed, handle):
    return tuple(float(v) for v in ed.view.to_screen(ed.fig.point(handle)))


def drag(a, b, button=1, steps=4):
    post(pygame.MOUSEMOTION, pos=a, rel=(0, 0), buttons=(0, 0, 0))
    post(pygame.MOUSEBUTTONDOWN, pos=a, button=button)
    for t in np.linspace(0, 1, steps + 1)[1:]:
        p = tuple(float(v) for v in np.asarray(a) + t * (np.asarray(b) - a))
        post(pygame.MOUSEMOTION, pos=p, rel=(0, 0), buttons=(1, 0, 0))
    post(pygame.MOUSEBUTTONUP, pos=b, button=button)


def wheel(pos, notches, shift=False):
    post(pygame.MOUSEMOTION, pos=pos, rel=(0, 0), buttons=(0, 0, 0))
    if shift:
        post(pygame.KEYDOWN, key=pygame.K_LSHIFT, mod=pygame.KMOD_LSHIFT, unicode="", scancode=0)
    for _ in range(abs(notches)):
        post(pygame.MOUSEWHEEL, x=0, y=1 if notches > 0 else -1, flipped=False)
    if shift:
        post(pygame.KEYUP, key=pygame.K_LSHIFT, mod=0, unicode="", scancode=0)


def handle_of(ed, joint):
    for k in ed.fig.handles():
        if ed.fig.label(k) == joint:
            return k
    raise KeyError(joint)


def save_and_read(ed):
    key(pygame.K_s)
    ed.step()
    path = ed.session.out / "character.toml"
    assert ed.message == f"saved {path}"
    data = tomllib.loads(path.read_text())
    return {j["name"]: j for limb in data["limb"] for j in limb["joints"]}, data


def test_dragging_a_joint_centre_moves_it_in_the_saved_file(editor):
    h = handle_of(editor, "elbow_l")
    before = np.array(editor.fig.point(h))
    a = at(editor, h)
    drag(a, (a[0] + 30, a[1] + 20))
    editor.step()
    joints, _ = save_and_read(editor)
    moved = np.array(joints["elbow_l"]["at"])
    assert np.allclose(moved, before + np.array([30, 20]) / editor.view.scale, atol=0.06)
    assert "elbow_l" in Character.load(editor.session.out / "character.toml").joint_names


def test_the_wheel_widens_the_joint_under_the_mouse(editor):
    h = handle_of(editor, "wrist_r")
    w0 = list(editor.fig.joint(h).width)
    wheel(at(editor, h), 3)
    editor.step()
    joints, _ = save_and_read(editor)
    assert np.allclose(joints["wrist_r"]["width"], np.array(w0) * WHEEL ** 3, atol=0.06)


def test_the_wheel_narrows_a_tip_and_shift_wheel_shortens_a_joint(editor):
    tip = handle_of(editor, "head tip")
    knee = handle_of(editor, "knee_r")
    tip_w, knee_len = editor.fig.limbs[tip[0]].tip_width, editor.fig.joint(knee).length
    wheel(at(editor, tip), -2)
    wheel(at(editor, knee), -2, shift=True)
    editor.step()
    joints, data = save_and_read(editor)
    head = next(lb for lb in data["limb"] if lb["name"] == "head")
    assert head["tip"]["width"] == pytest.approx(tip_w / WHEEL ** 2, abs=0.06)
    assert joints["knee_r"]["length"] == pytest.approx(knee_len / WHEEL ** 2, abs=0.06)


def test_k_toggles_the_selected_joint_between_radial_and_pin(editor):
    h = handle_of(editor, "elbow_r")
    assert editor.fig.joint(h).kind == "radial"
    drag(at(editor, h), at(editor, h), steps=1)        # a click selects it
    key(pygame.K_k)
    editor.step()
    joints, _ = save_and_read(editor)
    assert joints["elbow_r"]["kind"] == "pin"
    key(pygame.K_k)
    editor.step()
    joints, _ = save_and_read(editor)
    assert joints["elbow_r"]["kind"] == "radial"


def test_brackets_change_the_draw_order_of_the_selected_limb(editor):
    h = handle_of(editor, "knee_l")
    drag(at(editor, h), at(editor, h), steps=1)
    for _ in range(5):
        key(pygame.K_RIGHTBRACKET)
    key(pygame.K_LEFTBRACKET)
    editor.step()
    _, data = save_and_read(editor)
    draws = {lb["name"]: lb["draw"] for lb in data["limb"]}
    assert draws["leg_l"] == 1 + 4 and draws["leg_r"] == 1
    ch = Character.load(editor.session.out / "character.toml")
    order = [ch.parts[p].name for p in ch.layout.quad_part]
    assert order.index("thigh_l") > order.index("chest")          # now drawn over the body


def test_dragging_a_limb_in_pose_mode_turns_its_joint(editor):
    rest = pygame.surfarray.array3d(editor.screenshot()).copy()
    key(pygame.K_TAB)
    editor.step()
    assert editor.mode == "pose"
    ch = editor.character
    mesh = ch.pose()
    forearm = [p.name for p in ch.parts].index("forearm_l")
    grab = tuple(editor.view.to_screen(ch.layout.bones(mesh)[forearm].mean(axis=0)))
    pivot = editor.view.to_screen(ch.layout.joint_pivots(mesh)[ch.joint_names.index("elbow_l")])
    up = (grab[0], grab[1] - 60)                      # counter-clockwise about the elbow
    drag(grab, up)
    editor.step()
    def ccw(p):                                       # on screen, y down
        return math.atan2(-(p[1] - pivot[1]), p[0] - pivot[0])
    expected = ccw(up) - ccw(grab)
    assert editor.angles["elbow_l"] == pytest.approx(expected, abs=1e-6)
    assert set(editor.angles) == {"elbow_l"}
    posed = pygame.surfarray.array3d(editor.screenshot())
    assert (posed != rest).any(axis=-1).sum() > 1000
    key(pygame.K_r)
    editor.step()
    assert editor.angles == {}


def test_a_pose_is_tried_not_saved(editor):
    joints0, _ = save_and_read(editor)
    ch = editor.character
    mesh = ch.pose()
    shin = [p.name for p in ch.parts].index("shin_r")
    grab = tuple(editor.view.to_screen(ch.layout.bones(mesh)[shin].mean(axis=0)))
    drag(grab, (grab[0] + 60, grab[1]), button=3)       # right-drag poses from edit mode too
    editor.step()
    assert editor.angles.get("knee_r", 0) != 0
    joints1, _ = save_and_read(editor)
    assert joints1 == joints0


def test_part_at_finds_the_topmost_part():
    ch = Character.load(KID_DIR / "character.toml")
    mesh = ch.pose()
    names = [p.name for p in ch.parts]
    for part in ("forearm_l", "head", "shin_r", "chest"):
        mid = ch.layout.bones(mesh)[names.index(part)].mean(axis=0)
        assert names[part_at(ch.layout, mesh, mid)] == part
    assert part_at(ch.layout, mesh, (2, 2)) == -1


def test_undo_puts_a_dragged_joint_back(editor):
    h = handle_of(editor, "knee_r")
    before = list(editor.fig.point(h))
    a = at(editor, h)
    drag(a, (a[0] - 40, a[1]))
    editor.step()
    assert editor.fig.point(h) != before
    key(pygame.K_z, mod=pygame.KMOD_LCTRL)
    editor.step()
    assert editor.fig.point(h) == before


def test_a_skeleton_that_cannot_be_built_is_shown_and_not_saved(editor):
    elbow, wrist = handle_of(editor, "elbow_r"), handle_of(editor, "wrist_r")
    drag(at(editor, elbow), at(editor, wrist))
    editor.step()
    assert "forearm_r" in editor.error or "same point" in editor.error
    assert editor.character is not None                  # the last good one still draws
    key(pygame.K_s)
    editor.step()
    assert editor.message.startswith("not saved:")
    assert not (editor.session.out / "character.toml").exists()


def test_escape_asks_twice_when_unsaved_once_when_saved(editor):
    h = handle_of(editor, "hip_l")
    a = at(editor, h)
    drag(a, (a[0] + 5, a[1]))
    key(pygame.K_ESCAPE)
    assert editor.step() is True
    assert "Esc again" in editor.message
    key(pygame.K_ESCAPE)
    assert editor.step() is False


def test_reopening_the_saved_folder_goes_on_with_the_edit(screen, editor):
    h = handle_of(editor, "shoulder_r")
    a = at(editor, h)
    drag(a, (a[0] - 12, a[1] + 6))
    editor.step()
    joints, _ = save_and_read(editor)
    out = editor.session.out
    session = open_session(out)
    try:
        again = Editor(screen, session)
        assert again.fig.to_data() == editor.fig.to_data()
        h2 = handle_of(again, "shoulder_r")
        wheel(at(again, h2), 1)
        again.step()
        joints2, _ = save_and_read(again)
        assert joints2["shoulder_r"]["at"] == joints["shoulder_r"]["at"]
        assert joints2["shoulder_r"]["width"] != joints["shoulder_r"]["width"]
        assert sorted(p.name for p in out.iterdir()) == ["character.toml", "kid.png", "kid_layers.png"]
        again.close()
    finally:
        session.close()


def test_m_measures_widths_again_after_a_joint_has_moved(editor):
    h = handle_of(editor, "elbow_l")
    wheel(at(editor, h), 6)                      # far too wide
    editor.step()
    wide = list(editor.fig.joint(h).width)
    key(pygame.K_m)
    editor.step()
    assert max(editor.fig.joint(h).width) < max(wide) / 1.2
    assert editor.message == "widths measured from the picture"


def test_closing_the_window_ends_the_loop(editor, capsys):
    a = at(editor, handle_of(editor, "neck"))
    drag(a, (a[0], a[1] - 4))
    post(pygame.QUIT)
    editor.run()                                  # returns: the window was closed
    assert capsys.readouterr().out == "left without saving\n"
