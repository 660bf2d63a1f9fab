"""Compile the package's main numba kernels into its cache before the test workers and notebooks start.

``python tests/warm_kernels.py FILTER ...`` runs a 250 m well (the
``short_scenario`` of conftest) with each filter named, which compiles the
kernels that run uses (numba writes them to its cache beside the sources).
``python tests/warm_kernels.py --if-cold`` (:func:`warm_if_cold`; the
Makefile's ``warm``, and conftest before the test workers start) does nothing
on a warm cache and on a cold one starts two of these at once, one per core,
so that the test workers and the book's kernels load the kernels instead of
each compiling them again. The first process compiles the kernels every run
shares (the reference trajectory, the inverse mechanization, the sensor
errors) and then says so through a marker file; the second waits for it
before it starts its filters, so that it loads those kernels instead of
compiling them a second time at the same moment.
"""

import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: the filters each warm-up process runs: two processes, one per core
GROUPS = (("ekf",), ("ukf", "ukf-reduced"))

# the short well of conftest.short_scenario (a 250 m build-and-hold well at 0.2 m/s, the Table 5-1 unit)
PLAN = ("name: short\ntype: build-hold\nunits: m\nsurface_lat: 51.2123\nsurface_lon: -114.0248\n"
        "surface_elevation: 1119\nkop_tvd: 20\nbuild_rate: 8.4\ntarget_tvd: 220\ntarget_north: -80\n"
        "target_east: -60\n")


def scenario(folder):
    """The short scenario, its plan written into ``folder``."""
    from mwd import scenarios

    plan = Path(folder) / "plan.yaml"
    plan.write_text(PLAN)
    return scenarios.scenario_from_dict({
        "name": "short", "plan": str(plan), "seed": 1,
        "schedule": {"speed_mps": 0.2, "stop_s": 120, "initial_s": 300},
        "sensors": {"preset": "thesis_table_5_1"},
    }, source="short")


def main(filters, ready=None, wait_for=None, timeout=600.0):
    """Run the short scenario with each filter of ``filters``.

    ``ready``: a path written once the kernels every run shares are compiled (a run without a filter, the
    station-only survey, goes first). ``wait_for``: a path to wait for (at most ``timeout`` s) before the
    filters run.
    """
    from mwd import scenarios

    with tempfile.TemporaryDirectory() as d:
        scn = scenario(d)
        if ready is not None:
            scenarios.run(scn, scenarios.STATIONS_ONLY)
            Path(ready).write_text("ready\n")
        if wait_for is not None:
            t_end = time.monotonic() + timeout
            while not Path(wait_for).exists() and time.monotonic() < t_end:
                time.sleep(0.2)
        for name in filters:
            scenarios.run(scn, name, smooth=name == "ekf")


def warm_if_cold() -> bool:
    """On a cold numba cache, compile the main kernels in two processes at once; True if they ran.

    Does nothing on a warm cache. A failed warm-up is reported on stderr and
    not raised: whatever runs next compiles what it needs itself (and reports
    its own failure).
    """
    here = Path(__file__).resolve().parent
    sys.path.insert(0, str(here.parent))
    from mwd._kernels import cache_is_cold

    if not cache_is_cold():
        return False
    with tempfile.TemporaryDirectory() as d:
        marker = str(Path(d) / "shared-kernels-compiled")
        code = (f"import sys; sys.path[:0] = [{str(here.parent)!r}, {str(here)!r}]; import warm_kernels; "
                "warm_kernels.main(sys.argv[3:], **{sys.argv[1]: sys.argv[2]})")
        procs = [subprocess.Popen([sys.executable, "-c", code, role, marker, *names])
                 for role, names in zip(("ready", "wait_for"), GROUPS)]
        codes = [procs[0].wait()]
        if codes[0] and not Path(marker).exists():  # the first failed before the marker: do not wait for it
            Path(marker).write_text("failed\n")
        codes.append(procs[1].wait())
    if any(codes):
        sys.stderr.write(f"tests/warm_kernels.py: status {codes}; the kernels compile where they are first used\n")
    return True


if __name__ == "__main__":
    if sys.argv[1:] == ["--if-cold"]:
        warm_if_cold()
    else:
        main(sys.argv[1:])
