"""mwd: inertial measurement-while-drilling surveying with a MEMS strapdown INS.

This package is the working half of the book *Inertial MWD surveying*; the
notebooks in ``book/`` tell the story and call it. Every module shares the
conventions below, stated here once.

Units
-----
Inside the package everything is SI and radians: metres, seconds, m/s,
m/s^2, rad, rad/s, nanotesla for magnetic flux density. Degrees, feet and
dogleg severities in deg/30 m or deg/100 ft appear only at the edges (CSV
files, command line, tables and plots), and then in names that say so:
``inc_deg``, ``dls_deg_per_30m``. Unit factors are the named constants of
:mod:`mwd.units`.

Frames
------
=====  ====================================================================
``n``  navigation frame: local level East-North-Up (ENU), as in the thesis'
       strapdown chapters (Noureldin et al. 2013).
``w``  well frame: North, East, True Vertical Depth (down), as drillers use
       it (Sawaryn and Thorogood 2005). :func:`mwd.earth.enu_from_nev` and
       :func:`mwd.earth.nev_from_enu` are the only places that swap between
       ``n`` and ``w``.
``b``  body frame of the tool (thesis Fig. 2-4): ``y`` forward along the
       tool axis toward the bit, ``x`` and ``z`` transverse; at gravity
       toolface zero ``z`` points to the high side and ``x`` to the right
       side of the hole.
``e``  Earth-centred Earth-fixed (WGS 84); ``i`` inertial.
=====  ====================================================================

Attitude
--------
Attitude is stored as a unit quaternion ``q_bn`` (Hamilton convention,
scalar first) or as the direction cosine matrix ``C_bn`` that projects body
vectors onto the navigation frame: ``v_n = C_bn @ v_b``. Euler angles are
never a state: with ``y`` along the tool axis a vertical hole is exactly the
pitch = -90 deg singularity. Inclination (angle of the tool axis from
down), azimuth (bearing of its horizontal part from true north, clockwise)
and gravity toolface (angle from the high side to the body ``z`` axis,
clockwise looking down hole) are outputs only, see :mod:`mwd.attitude`.
At zero inclination the high side does not exist; the rule there is that
azimuth is reported as 0 and the toolface becomes the bearing of body ``z``
from north (a north-referenced, i.e. magnetic-style, toolface).

Names and shapes
----------------
Quantities are named ``<quantity>_<frame>`` in the style of Groves (2013):
``f_b`` specific force in body axes, ``omega_ib_b`` body angular rate with
respect to inertial space resolved in body axes, ``v_n`` velocity in ENU.
Time series are arrays shaped ``(n, 3)``; time is seconds from the start of
a run; measured depth (MD) is metres.

Randomness
----------
Every function that draws random numbers takes an ``rng`` argument (a
:class:`numpy.random.Generator` or a seed); nothing seeds globally.

Errors
------
Bad input raises :class:`ValueError` whose message names the field and the
offending value (and, for files, the file, row and column).
"""

__version__ = "0.1.0"

import os as _os

# The compiled kernels' parallel regions run on numba's OpenMP layer. GNU OpenMP's default is to
# spin-wait some 300,000 rounds at each barrier; when another process holds the cores (a book build
# next to a test run) every one of the UKF's 17,000 parallel regions per case then waits for a
# descheduled thread: Case 1's filter took 21 s instead of 6 s with two runs side by side. Measured
# on the 2-core machine (Case 1 filter alone / two runs side by side): spin 300,000 6.1 / 21 s,
# 10,000 6.7 / 12.4 s, 3,000 7.2 / 9.5 s. 10,000 keeps most of the speed of short parallel regions
# (the filterpy comparison of benchmarks/bench_filters.py) and halves the loss on a busy machine.
# It has to be set before OpenMP starts; a value already in the environment wins.
_os.environ.setdefault("GOMP_SPINCOUNT", "10000")

__all__ = ["units", "earth", "attitude", "survey", "magnetics", "paths", "planning", "kinematics", "imu", "strapdown",
           "sensors", "aiding", "updates", "alignment", "filters", "metrics", "scenarios",
           "allan", "config", "plan_file", "quantities", "data_path", "__version__"]


def __getattr__(name):
    """The modules of :data:`__all__` (and ``data_path``), each imported when first used: ``import mwd`` alone
    imports nothing else, so that ``python -m mwd --help`` answers at once."""
    import importlib

    if name == "data_path":
        from .paths import data_path

        return data_path
    if name in __all__:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
