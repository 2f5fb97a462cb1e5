"""Every test runs without a display or a sound card: SDL gets its dummy drivers
before anything can import pygame. The kid and a headless screen are fixtures here, one of
each a test module.

Mutation runs (tools/mutation.py) pass --hypothesis-profile=mutation: each property test
then tries at most MUTATION_EXAMPLES examples, the same ones every run and without a
deadline, and does not shrink a failing example (a failure is all a mutation run needs), so a
mutant's verdict depends on the mutant alone and hundreds of mutants fit in an afternoon. The normal suite keeps every test's own settings."""
import os
import signal
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, settings

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ["SDL_AUDIODRIVER"] = "dummy"
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")


def _die_as_by_default(signum, frame):
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)


# SDL, once a test opens a screen in this process, turns SIGTERM into a quit event that no
# one here reads, so `kill` or a CI's time limit would leave the run going. SDL takes only a
# signal whose handler is the default: with one of Python's own in place it leaves SIGTERM
# alone, and this one ends the run just as the default would. (Children get the default
# back at exec, so `puppet live` under test still quits cleanly on SIGTERM.)
signal.signal(signal.SIGTERM, _die_as_by_default)


@pytest.hookimpl(tryfirst=True)
def pytest_cmdline_main(config):
    """A worker a core (pytest-xdist, as `-n auto`) unless the command line says how many
    (`-n 0`: this process alone, as --pdb needs) or xdist is missing or turned off
    (`-p no:xdist`). A test file's tests stay in one worker (loadscope), so a module fixture
    — the fit set's fits, a character's sweep — is made once. Here rather than in addopts so
    that an environment without xdist still runs the suite, in one process."""
    if (config.pluginmanager.hasplugin("xdist") and config.option.numprocesses is None
            and not hasattr(config, "workerinput")):        # a worker starts no workers
        config.option.numprocesses = "auto"
        if config.option.dist == "no":
            config.option.dist = "loadscope"


# Speed is measured in benchmarks, not in pass/fail tests: hypothesis's own clocks (a 200 ms
# deadline an example, the too-slow check on drawing the examples) are timing asserts that a
# loaded machine fails at random, so the suite's profile turns them off for every property
# test. (Loaded here, before any test module makes its settings, which take it as their
# parent; --hypothesis-profile still chooses another.)
settings.register_profile("suite", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("suite")

MUTATION_EXAMPLES = 20
MUTATION = dict(deadline=None, derandomize=True, database=None, phases=(Phase.explicit, Phase.generate))
settings.register_profile("mutation", max_examples=MUTATION_EXAMPLES, **MUTATION)


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(items):
    """Under the mutation profile, cap the examples of tests whose own @settings ask for
    more (a decorator's settings win over a profile, so the profile alone would not)."""
    if settings.get_current_profile_name() != "mutation":
        return
    for item in items:
        test = getattr(item, "obj", None)
        own = getattr(test, "_hypothesis_internal_use_settings", None)
        if own is not None:
            test._hypothesis_internal_use_settings = settings(
                own, max_examples=min(own.max_examples, MUTATION_EXAMPLES), **MUTATION)


def pytest_addoption(parser):
    parser.addoption("--fresh-fixtures", action="store_true",
                     help="every test makes its own module and session fixtures of these tests "
                          "(tools/mutation.py's test-coverage run: mutmut credits the code a test "
                          "runs, set-up included, to that test alone)")


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    """With --fresh-fixtures: a fixture of the tests' own (not pytest's or a plugin's) kept
    from an earlier test is torn down, so that this test makes it again. Without it, a
    mutant in the kid's set-up would be tried only against the first test that loaded the
    kid, and the rest of its module's tests would not count against it."""
    if not item.config.getoption("--fresh-fixtures"):
        return
    ours = Path(__file__).resolve().parent
    for defs in item._fixtureinfo.name2fixturedefs.values():
        for d in defs:
            if (d.scope != "function" and d.cached_result is not None
                    and Path(d.func.__code__.co_filename).resolve().is_relative_to(ours)):
                d.finish(item._request)


@pytest.fixture(scope="module")
def kid():
    """The kid, loaded once a test module."""
    from rig.character import Character
    from shared import KID

    return Character.load(KID)


@pytest.fixture(scope="module")
def screen(request):
    """A headless screen (SDL's software renderer), once a test module: of the module's
    SCREEN_SIZE, by default (640, 720), the kid's picture's size."""
    from puppet.draw.window import open_screen

    s = open_screen(getattr(request.module, "SCREEN_SIZE", (640, 720)), headless=True)
    yield s
    s.close()
