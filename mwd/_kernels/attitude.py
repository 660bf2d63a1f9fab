"""Quaternion and DCM helpers of the kernels (conventions of :mod:`mwd.attitude`).

The quaternion product and the DCM are :func:`mwd.attitude.quat_product` and
:func:`mwd.attitude.dcm_entries` compiled. The rotation-vector quaternion and
Shepperd's method write into caller-supplied arrays and keep their own
scalar form (a cosine series below 1e-4 rad, a branch per largest
component); ``tests/test_kernels.py`` checks them against
:func:`mwd.attitude.quat_from_rotvec`, :func:`mwd.attitude.quat_from_C` and
scipy's ``Rotation``.
"""

import math

from numba import njit

from .. import attitude

_quat_product = njit(cache=True, inline="always")(attitude.quat_product)
_dcm_entries = njit(cache=True, inline="always")(attitude.dcm_entries)


@njit(cache=True, inline="always")
def qmul(p, q, out):
    """Hamilton product ``p * q`` of quaternions (4,) into ``out`` (4,): :func:`mwd.attitude.quat_multiply`."""
    r = _quat_product(p[0], p[1], p[2], p[3], q[0], q[1], q[2], q[3])
    out[0], out[1], out[2], out[3] = r[0], r[1], r[2], r[3]


@njit(cache=True, inline="always")
def dcm(q, C):
    """DCM (3, 3) of the unit quaternion ``q`` (4,) into ``C``: :func:`mwd.attitude.C_from_quat`."""
    e = _dcm_entries(q[0], q[1], q[2], q[3])
    C[0, 0], C[0, 1], C[0, 2] = e[0], e[1], e[2]
    C[1, 0], C[1, 1], C[1, 2] = e[3], e[4], e[5]
    C[2, 0], C[2, 1], C[2, 2] = e[6], e[7], e[8]


@njit(cache=True, inline="always")
def q_rotvec(x, y, z, out):
    """Quaternion of the rotation vector ``(x, y, z)`` (rad) into ``out`` (4,): :func:`mwd.attitude.quat_from_rotvec`.

    Below 1e-4 rad both the sine and the cosine of the half angle use their
    series (the NumPy function takes the cosine as it is; they agree to
    rounding).
    """
    a = math.sqrt(x * x + y * y + z * z)
    if a < 1e-4:
        k = 0.5 - a * a / 48.0
        c = 1.0 - a * a / 8.0 + a ** 4 / 384.0
    else:
        k = math.sin(0.5 * a) / a
        c = math.cos(0.5 * a)
    out[0], out[1], out[2], out[3] = c, k * x, k * y, k * z


@njit(cache=True, inline="always")
def quat_from_C3(C, out):
    """Shepperd's method for one DCM ``C`` (3, 3) into ``out`` (4,), scalar part non-negative.

    :func:`mwd.attitude.quat_from_C` of one matrix.
    """
    tr = C[0, 0] + C[1, 1] + C[2, 2]
    if tr >= C[0, 0] and tr >= C[1, 1] and tr >= C[2, 2]:
        s = math.sqrt(max(1.0 + tr, 0.0)) * 2.0
        w, x, y, z = 0.25 * s, (C[2, 1] - C[1, 2]) / s, (C[0, 2] - C[2, 0]) / s, (C[1, 0] - C[0, 1]) / s
    elif C[0, 0] >= C[1, 1] and C[0, 0] >= C[2, 2]:
        s = math.sqrt(max(1.0 + 2.0 * C[0, 0] - tr, 0.0)) * 2.0
        w, x, y, z = (C[2, 1] - C[1, 2]) / s, 0.25 * s, (C[0, 1] + C[1, 0]) / s, (C[0, 2] + C[2, 0]) / s
    elif C[1, 1] >= C[2, 2]:
        s = math.sqrt(max(1.0 + 2.0 * C[1, 1] - tr, 0.0)) * 2.0
        w, x, y, z = (C[0, 2] - C[2, 0]) / s, (C[0, 1] + C[1, 0]) / s, 0.25 * s, (C[1, 2] + C[2, 1]) / s
    else:
        s = math.sqrt(max(1.0 + 2.0 * C[2, 2] - tr, 0.0)) * 2.0
        w, x, y, z = (C[1, 0] - C[0, 1]) / s, (C[0, 2] + C[2, 0]) / s, (C[1, 2] + C[2, 1]) / s, 0.25 * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0.0:
        n = -n
    out[0], out[1], out[2], out[3] = w / n, x / n, y / n, z / n
