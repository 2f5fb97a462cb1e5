"""`puppet fit --auto` on the evaluation set (tests/data/fit/, where each picture came from
is in its SOURCES): outside pictures in many styles, poses and backgrounds, and the kid.
The design's targets are the behaviour asserted here (benchmarks/bench_fit.py prints the
same figures with the times, which are not tested):
- at least 90 % of the pictures give a character that `puppet check` accepts and whose rest
  mesh covers at least 97 % of the figure;
- the joints marked by hand (joints.toml) are found within 4 % of the figure's height at the
  median, and none farther than WORST, the design's 12 % (the worst today, about 11 %: the
  nurse's wrists, her hands on her hips placed at the standard proportions, and the teddy's
  shoulders);
- drawn at rest, the characters look like their pictures: the median share of the figure
  that differs visibly at most 1 %, layers and all;
- a limb moved away leaves little of itself on the body (each limb on a layer of its own, the
  body painted in behind it): at the median at most GHOSTS of its pixels, a third or less of
  what the same skeleton over one flat picture leaves, and no picture worse than flat."""
import numpy as np
import pytest

from puppet.fit import evaluate

WORST = 0.12
GHOSTS = 0.05


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    from puppet.draw.window import open_screen

    base = tmp_path_factory.mktemp("fit-set")
    screen = open_screen((1024, 1024), headless=True)
    try:
        return [evaluate.evaluate(p, base / p.stem, screen) for p in evaluate.pictures()]
    finally:
        screen.close()


def test_the_set_holds_twenty_pictures_and_eight_marked_ones():
    pictures = evaluate.pictures()
    assert len(pictures) >= 20
    marked = evaluate.marks()
    assert len(marked) >= 8 and {p.name for p in pictures} >= set(marked)
    for name, joints in marked.items():
        assert set(joints) == set(evaluate.MARKED), name


def test_nine_pictures_in_ten_give_a_character_that_covers_its_figure(results):
    failed = {r.picture.name: r.error or f"covers {r.coverage:.1%}" for r in results if not r.success}
    assert len(failed) <= 0.1 * len(results), failed


def test_only_a_picture_without_a_figure_is_refused(results):
    assert all(r.ok for r in results), {r.picture.name: r.error for r in results if not r.ok}


def test_the_joints_are_found_where_they_were_marked(results):
    errors = {f"{r.picture.name} {j}": e for r in results for j, e in r.joint_errors.items()}
    assert len(errors) >= 8 * len(evaluate.MARKED)
    assert np.median(list(errors.values())) <= 0.04
    worst = max(errors, key=errors.get)
    assert errors[worst] <= WORST, f"{worst} is {errors[worst]:.1%} of the figure's height away"


def test_at_rest_the_characters_look_like_their_pictures(results):
    assert np.median([r.difference for r in results]) <= 0.01


def test_a_moved_limb_leaves_little_of_itself_behind(results):
    made = [r for r in results if r.ok]
    layered, flat = [r.ghosts for r in made], [r.ghosts_flat for r in made]
    assert np.median(layered) <= GHOSTS and np.median(layered) <= np.median(flat) / 3, (
        f"median {np.median(layered):.1%} with layers, {np.median(flat):.1%} flat")
    worse = {r.picture.name: (r.ghosts, r.ghosts_flat) for r in made if r.ghosts > r.ghosts_flat}
    assert not worse, worse


def test_a_characters_swap_drawings_kept_aside_are_not_its_figure(results):
    """The kid's other mouths and eyes wait in a corner of its picture: no mesh covers them,
    and they are not the figure the coverage is measured on."""
    aside = evaluate.drawings_aside(evaluate.KID)
    assert len(aside) == 4
    figure = evaluate.truth(evaluate.KID)
    assert not any(figure[y:y + h, x:x + w].any() for x, y, w, h in aside)
    kid, = [r for r in results if r.picture == evaluate.KID]
    assert kid.success, f"the kid covers {kid.coverage:.1%}"
