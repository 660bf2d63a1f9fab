"""Compile the package's main numba kernels into its cache before the test workers start.

``python tests/warm_kernels.py FILTER ...`` runs a 250 m well (the
``short_scenario`` of conftest) with each filter named, which compiles the
kernels that run uses (numba writes them to its cache beside the sources).
conftest starts two of these at once on a cold cache, one per core, so that
the test workers load the kernels instead of each compiling them again:
the EKF loop alone takes most of a minute to compile.
"""

import sys
import tempfile
from pathlib import Path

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


def main(filters):
    from mwd import scenarios

    with tempfile.TemporaryDirectory() as d:
        scn = scenario(d)
        for name in filters:
            scenarios.run(scn, name, smooth=name == "ekf")


if __name__ == "__main__":
    main(sys.argv[1:])
