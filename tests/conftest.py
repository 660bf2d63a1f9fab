"""Shared fixtures: the reconstructed Table 5-4 S-well and its Case 1 reference (0.1 m/s)."""

import json
from pathlib import Path

import mwd

import numpy as np
import pytest

from mwd import earth, imu, kinematics
from mwd.survey import Survey
from mwd.units import DEG


def s_well_survey():
    """Stations of the thesis' Table 5-4 well read as 2.8 deg/10 m (R = 10 m / 2.8 deg).

    Built here from the geometry alone (R = 10 m / 2.8 deg), independently of
    mwd.planning, so the kinematics tests do not depend on the planner.
    """
    R = 10.0 / (2.8 * DEG)
    kop = 29.54
    eob = kop + R * 50 * DEG
    tvd_eob = kop + R * np.sin(50 * DEG)
    dop = eob + (357.74 - tvd_eob) / np.cos(50 * DEG)
    eod = dop + R * 10 * DEG
    tvd_eod = 357.74 + R * (np.sin(50 * DEG) - np.sin(40 * DEG))
    td = eod + (607.06 - tvd_eod) / np.cos(40 * DEG)
    return Survey.from_degrees([0, kop, eob, dop, eod, td], [0, 0, 50, 50, 40, 40], [208.201] * 6, tie_on=(0, 0, 0))


@pytest.hookimpl(tryfirst=True)
def pytest_sessionstart(session):
    """On a cold numba cache, compile the main kernels once, two processes at once, before the tests start.

    Without this every test worker compiles the EKF loop and the UKF's
    kernels for itself (about a minute of one core each). Runs in the main
    process only (not in pytest-xdist's workers) and does nothing on a warm
    cache (``make test`` warms it before the tests and the book start,
    :func:`warm_kernels.warm_if_cold`).
    """
    if hasattr(session.config, "workerinput"):
        return
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    import warm_kernels

    warm_kernels.warm_if_cold()


#: the seconds each test file took in a recorded run (setup, call and teardown of its tests), rewritten by
#: ``pytest --record-seconds``: the files run longest first (:func:`pytest_collection_modifyitems`)
SECONDS = Path(__file__).with_name("file_seconds.json")


def pytest_addoption(parser):
    parser.addoption("--record-seconds", action="store_true",
                     help=f"write each test file's seconds to {SECONDS.name} (the order of later runs)")


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(session, config, items):
    """The test files longest first, each file's tests together and in their own order.

    With ``--dist loadfile`` (``make test``) pytest-xdist hands each worker a
    whole file at a time in this order, so the long files start first and the
    short ones fill in at the end, and a file's module fixtures are made
    once, by one worker. A file not in :data:`SECONDS` starts first.
    """
    try:
        seconds = json.loads(SECONDS.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        seconds = {}
    first = {}
    for i, item in enumerate(items):
        first.setdefault(item.path, i)
    root = Path(__file__).parent

    def key(item):
        rel = item.path.relative_to(root).as_posix() if item.path.is_relative_to(root) else str(item.path)
        return -seconds.get(rel, float("inf")), first[item.path]

    items.sort(key=key)  # stable: a file's tests keep their order


#: with ``--record-seconds``, in the main process: each test file's seconds so far
_SPENT = {}


def pytest_configure(config):
    if config.getoption("record_seconds") and not hasattr(config, "workerinput"):
        _SPENT["on"] = True


def pytest_runtest_logreport(report):
    """With ``--record-seconds``, add each phase's duration to its file's (the reports of xdist's workers too)."""
    if _SPENT:
        rel = report.nodeid.split("::", 1)[0].removeprefix("tests/")
        _SPENT[rel] = _SPENT.get(rel, 0.0) + report.duration


def pytest_sessionfinish(session):
    if _SPENT and not hasattr(session.config, "workerinput"):
        rounded = {k: round(v, 1) for k, v in sorted(_SPENT.items()) if k != "on"}
        SECONDS.write_text(json.dumps(rounded, indent=1) + "\n", encoding="utf-8")


@pytest.fixture(scope="session")
def site():
    return earth.SurfaceLocation.from_degrees(51.2123, -114.0248, 1119.0)


@pytest.fixture(scope="session")
def s_well():
    """The planner's reconstruction, data/thesis_table_5_4.yaml, in metres."""
    from mwd import plan_file

    return plan_file.load_plan(mwd.data_path("thesis_table_5_4.yaml")).survey_m()


@pytest.fixture(scope="session")
def case1_reference(s_well, site):
    return kinematics.reference_trajectory(s_well, kinematics.DrillingSchedule(speed=0.1), site)


@pytest.fixture(scope="session")
def case1_imu(case1_reference):
    return imu.ideal_imu(case1_reference)


def stationary_reference(site, duration_s, rate=100.0):
    """The tool at rest in a vertical hole at the surface for ``duration_s`` seconds."""
    return kinematics.stationary_reference(site, duration_s, rate)


@pytest.fixture(scope="session")
def static_hour(site):
    ref = stationary_reference(site, 3600.0)
    return ref, imu.ideal_imu(ref)


@pytest.fixture(scope="session")
def short_scenario(tmp_path_factory):
    """A 250 m build-and-hold well drilled at 0.2 m/s with the Table 5-1 unit: a fast end-to-end case."""
    from mwd import scenarios

    import warm_kernels

    return warm_kernels.scenario(tmp_path_factory.mktemp("short"))


@pytest.fixture(scope="session")
def short_run(short_scenario):
    """``short_run(filter_name)``: :func:`mwd.scenarios.run` of :func:`short_scenario` with its own seed.

    Made once per test process for each filter and shared by the tests that
    only read it (many take the plain EKF run as their baseline); a test
    that checks a run against a second one of the same inputs makes that
    second one itself. The result must not be changed.
    """
    from mwd import scenarios

    made = {}

    def run(filter_name):
        if filter_name not in made:
            made[filter_name] = scenarios.run(short_scenario, filter_name)
        return made[filter_name]

    return run


# the compile note a cold numba cache prints once; it is not an error
COMPILE_NOTE = "compiling the numerical kernels once"


def run_cli(*args):
    """``python -m mwd ARGS`` run in this process (:func:`mwd.cli.main`): ``(status, stdout, stderr)``.

    A fresh interpreter costs seconds per call (the imports), so the command
    tests call the entry point that ``python -m mwd`` calls (``mwd/__main__.py``,
    run for real by :func:`run_python_m`). Warnings are written to the
    captured stderr as the interpreter would print them, so a test that wants
    an empty stderr still sees a ``RuntimeWarning``; argparse's exit is its status.
    """
    import contextlib
    import io
    import warnings

    from mwd import cli

    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stdout(out), \
            contextlib.redirect_stderr(err):
        warnings.simplefilter("always")  # then the interpreter's default ignores
        for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
            warnings.simplefilter("ignore", category)
        try:
            code = cli.main([str(a) for a in args])
        except SystemExit as exc:  # argparse: usage errors (2) and --help (0)
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    shown = "".join(warnings.formatwarning(w.message, w.category, w.filename, w.lineno) for w in caught)
    text = err.getvalue() + shown
    text = "".join(line for line in text.splitlines(True) if COMPILE_NOTE not in line)
    return code, out.getvalue(), text


def run_python_m(*args, **kwargs):
    """``python -m mwd ARGS`` in a fresh interpreter: ``(status, stdout, stderr)``."""
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "mwd", *map(str, args)], capture_output=True, text=True, **kwargs)
    return p.returncode, p.stdout, p.stderr
