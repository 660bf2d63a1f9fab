"""Angle wrapping for the compiled kernels: :func:`mwd.units.wrap_pi` and :func:`mwd.units.wrap_2pi` compiled."""

from numba import njit

from .. import units

#: :func:`mwd.units.wrap_pi` compiled: angle (rad) to (-pi, pi]
wrap_pi = njit(cache=True, inline="always")(units.wrap_pi)
#: :func:`mwd.units.wrap_2pi` compiled: angle (rad) to [0, 2 pi)
wrap_2pi = njit(cache=True, inline="always")(units.wrap_2pi)
