"""Kernels of :mod:`mwd.survey`: the ratio factor and the minimum-curvature arcs (thesis eqs. 3.4-3.5, 3.12-3.13).

The ratio factor and the dogleg are written once, here, as scalar
functions: the filter kernels call them compiled and
:func:`mwd.survey.ratio_factor` and :func:`mwd.survey.dogleg` are their NumPy
ufuncs. This module imports nothing from :mod:`mwd.survey`, which imports it.
"""

import math

import numpy as np
from numba import njit, prange, vectorize

from .units import wrap_2pi

#: dogleg (rad) below which the ratio factor uses its series, thesis eq. 3.5
RF_SERIES_LIMIT = 0.02


def _ratio_factor(b):
    b2 = b * b
    if b < RF_SERIES_LIMIT:
        return 1.0 + b2 / 12.0 * (1.0 + b2 / 10.0 * (1.0 + 17.0 * b2 / 168.0 * (1.0 + 31.0 * b2 / 306.0)))
    return 2.0 / b * math.tan(0.5 * b)


_RF_DOC = """Minimum-curvature ratio factor ``(2 / b) tan(b / 2)`` of a dogleg ``b`` (rad), thesis eq. 3.4.

Below :data:`RF_SERIES_LIMIT` the Taylor series of eq. 3.5 (exact to
rounding there, no 0/0 at a straight course).
"""
_ratio_factor.__doc__ = _RF_DOC
#: the ratio factor of one dogleg, compiled (see :func:`mwd.survey.ratio_factor`)
ratio_factor = njit(cache=True, inline="always")(_ratio_factor)
#: the same scalar function as a NumPy ufunc (float64 to float64), behind :func:`mwd.survey.ratio_factor`
ratio_factor_ufunc = vectorize(["float64(float64)"], cache=True)(_ratio_factor)


def _dogleg(i1, a1, i2, a2):
    s = math.sin(0.5 * (i2 - i1)) ** 2 + math.sin(i1) * math.sin(i2) * math.sin(0.5 * (a2 - a1)) ** 2
    return 2.0 * math.asin(math.sqrt(min(max(s, 0.0), 1.0)))


_dogleg.__doc__ = """Dogleg angle (rad) between two survey directions (inc, azi in rad), thesis eq. 3.1.

``2 asin(sqrt(sin^2((I2-I1)/2) + sin I1 sin I2 sin^2((A2-A1)/2)))``, the
well-conditioned form of Sawaryn and Thorogood (2005).
"""
#: the dogleg of one course, compiled (see :func:`mwd.survey.dogleg`)
dogleg = njit(cache=True, inline="always")(_dogleg)
#: the same scalar function as a NumPy ufunc, behind :func:`mwd.survey.dogleg`
dogleg_ufunc = vectorize(["float64(float64, float64, float64, float64)"], cache=True)(_dogleg)


@njit(cache=True, inline="always")
def sin_ratio(lam, beta):
    """``sin(lam beta) / sin(beta)``, with its series ``lam (1 + (1 - lam^2) beta^2 / 6)`` below 1e-4 rad."""
    if beta < 1e-4:
        return lam * (1.0 + (1.0 - lam * lam) * beta * beta / 6.0)
    return math.sin(lam * beta) / math.sin(beta)


@njit(cache=True, parallel=True)
def arc_eval(s, k, md, t_st, beta, pos_st, azi_st):
    """Minimum-curvature arc state at depths ``s`` on courses ``k`` (thesis eqs. 3.12-3.13).

    Parameters: ``s`` (n,) depths; ``k`` (n,) course index (station above);
    ``md`` (m,) station depths; ``t_st`` (m, 3) station tangents (NEV);
    ``beta`` (m-1,) course doglegs; ``pos_st`` (m, 3) station positions;
    ``azi_st`` (m,) station azimuths (used where the tangent is vertical).

    Returns ``t`` (n, 3), ``dt/ds`` (n, 3), ``pos`` (n, 3), ``inc`` (n,), ``azi`` (n,).
    """
    n = s.size
    t = np.empty((n, 3))
    dt = np.empty((n, 3))
    pos = np.empty((n, 3))
    inc = np.empty(n)
    azi = np.empty(n)
    for i in prange(n):  # samples are independent
        j = k[i]
        d = md[j + 1] - md[j]
        lam = (s[i] - md[j]) / d
        b = beta[j]
        c1 = sin_ratio(1.0 - lam, b)
        c2 = sin_ratio(lam, b)
        kb = 1.0 if b < 1e-8 else b / math.sin(b)
        e1 = math.cos((1.0 - lam) * b)
        e2 = math.cos(lam * b)
        nrm = 0.0
        for a in range(3):
            t[i, a] = c1 * t_st[j, a] + c2 * t_st[j + 1, a]
            nrm += t[i, a] * t[i, a]
        nrm = math.sqrt(nrm)
        step = 0.5 * lam * d * ratio_factor(lam * b)
        for a in range(3):
            t[i, a] /= nrm
            dt[i, a] = kb / d * (e2 * t_st[j + 1, a] - e1 * t_st[j, a])
            pos[i, a] = pos_st[j, a] + step * (t_st[j, a] + t[i, a])
        horiz = math.hypot(t[i, 0], t[i, 1])
        inc[i] = math.atan2(horiz, t[i, 2])
        if horiz < 1e-12:
            azi[i] = azi_st[j]
        else:
            azi[i] = wrap_2pi(math.atan2(t[i, 1], t[i, 0]))
        if s[i] == md[j]:  # exactly on a station: the station itself
            for a in range(3):
                pos[i, a] = pos_st[j, a]
        elif s[i] == md[j + 1]:
            for a in range(3):
                pos[i, a] = pos_st[j + 1, a]
    return t, dt, pos, inc, azi
