"""Compiled (numba) kernels behind the vectorised hot paths, one module per module they serve.

* :mod:`.units`: angle wrapping (:func:`mwd.units.wrap_pi`, :func:`mwd.units.wrap_2pi` compiled);
* :mod:`.earth`: normal gravity, radii of curvature, Earth and transport rate, ECEF and geodetic
  coordinates, local North/East/TVD (the functions of :mod:`mwd.earth` compiled);
* :mod:`.attitude`: quaternion product, DCM, rotation-vector quaternion, Shepperd's method;
* :mod:`.survey`: the ratio factor and the minimum-curvature arcs of :class:`mwd.survey.Survey`;
* :mod:`.kinematics`: the reference trajectory of :func:`mwd.kinematics.reference_trajectory`;
* :mod:`.imu`: the inverse mechanization and the nav-to-body rotation of :mod:`mwd.imu`;
* :mod:`.strapdown`: the mechanization step, one trajectory and batches of states;
* :mod:`.filters`: the [+] and [-] of the navigation state and the batched helpers of the filters;
* :mod:`.sensors`: the sensor-error pass of :func:`mwd.sensors.corrupt`.

Where a NumPy function of the package computes the same formula, the formula is written once:
either the NumPy module holds it as a scalar function of plain arithmetic that numba compiles
here (e.g. :func:`mwd.earth.normal_gravity`), or the NumPy function calls the kernel (e.g.
:func:`mwd.survey.ratio_factor`). ``tests/test_kernels.py`` checks every kernel against its
NumPy reference. Nothing here is public API. Conventions as in :mod:`mwd.attitude`: Hamilton
quaternions, scalar first, ``C_bn`` body to ENU. Kernels use ``cache=True``: the compiled code is
kept in ``__pycache__`` next to the source.
"""

import hashlib
from pathlib import Path

_PKG = Path(__file__).resolve().parent.parent
#: the sources the kernels are compiled from (glob patterns in the package folder)
_SOURCES = ("earth.py", "attitude.py", "units.py", "updates.py", "_kernels/*.py")


def _drop_stale_caches():
    """Delete the package's numba cache files when a source of the kernels changed since they were written.

    numba checks a cached kernel against its own file only: a kernel that
    compiles a function of :mod:`mwd.earth`, or inlines a kernel of another
    file (:mod:`mwd._ekf` inlines :mod:`.strapdown` and :mod:`mwd.updates`), would keep running the
    old code after that file changed. A digest of :data:`_SOURCES` kept
    beside the cache tells. Best effort: a read-only installation keeps its
    caches.
    """
    try:
        h = hashlib.sha256()
        for pattern in _SOURCES:
            for p in sorted(_PKG.glob(pattern)):
                h.update(p.name.encode() + b"\0" + p.read_bytes())
        digest = h.hexdigest()
        stamp = _PKG / "_kernels" / "__pycache__" / "sources.sha256"
        if stamp.is_file() and stamp.read_text() == digest:
            return
        for d in (_PKG / "__pycache__", _PKG / "_kernels" / "__pycache__"):
            for f in [*d.glob("*.nbi"), *d.glob("*.nbc")]:
                f.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:
        pass


_drop_stale_caches()


def cache_is_cold(filter_name: str | None = None) -> bool:
    """Whether the kernels a simulation runs have no compiled copy in numba's cache yet.

    True when any of the kernels every run calls (the reference trajectory,
    the sensor errors) or the loop of the filter ``filter_name`` (``"ekf"``:
    the compiled EKF loop and its one-state propagation; ``"ukf"``: its sigma
    points and their propagation; ``"ukf-reduced"``: the reduced UKF's loop and its one-state propagation;
    ``"mwd-stations"``: none; None: all three; ``"trajectory"``: the reference and the inverse
    mechanization alone) has no cache index file where
    numba would look for it (``__pycache__`` beside the source, or
    ``NUMBA_CACHE_DIR``): the first call then compiles them, which takes a
    minute or so instead of a second. False when it cannot tell.
    """
    try:
        from .. import _ekf
        from . import filters, imu, kinematics, reduced, sensors, strapdown

        if filter_name == "trajectory":  # the command that generates the error-free data only
            kernels = (kinematics.reference_kernel, imu.inverse_mechanization)
        else:
            one = strapdown.propagate_batch_serial  # the one-state propagation inside the EKF's and reduced UKF's
            loops = {"ekf": (_ekf.ekf_run, one), "ukf": (filters.sigma_points, strapdown.propagate_sigma),
                     "ukf-reduced": (reduced.reduced_run, one), "mwd-stations": ()}
            kernels = (kinematics.reference_kernel, sensors.triad_compose,
                       *(sum(loops.values(), ()) if filter_name is None else loops.get(filter_name, ())))
        return not all(Path(k._cache._cache_file._index_path).is_file() for k in kernels)
    except (AttributeError, OSError):  # another numba's internals: say nothing rather than something wrong
        return False
