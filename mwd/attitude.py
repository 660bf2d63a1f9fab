"""Attitude of the tool: quaternions, DCMs, and inclination / azimuth / toolface.

Body frame ``b`` (thesis Fig. 2-4): ``y`` along the tool axis toward the bit;
at gravity toolface zero ``z`` points to the high side of the hole and ``x``
to its right side. Navigation frame ``n`` is ENU. The DCM ``C_bn`` projects
body vectors onto ENU (``v_n = C_bn @ v_b``); its columns are the body axes
expressed in ENU. Quaternions are Hamilton, scalar first, and ``q_bn``
rotates body into navigation: ``v_n = q_bn * v_b * conj(q_bn)``.

The borehole directions follow Sawaryn and Thorogood (2005) and thesis
eq. 3.9, in North-East-Vertical (NEV) well axes:

* tangent  ``t = (sin I cos A, sin I sin A, cos I)``
* high side ``h = (cos I cos A, cos I sin A, -sin I)``
* right side ``r = (-sin A, cos A, 0)``

with ``h x r = t``. For gravity toolface ``T`` (clockwise from the high side,
looking down hole) the body axes are

* ``y = t``
* ``z = cos T h + sin T r``
* ``x = cos T r - sin T h``

Zero inclination rule
---------------------
At ``I = 0`` the high side is undefined: ``h`` degenerates to the horizontal
direction of bearing ``A`` and only ``A + T`` is observable (the bearing of
body ``z``). :func:`inc_azi_tf_from_C_bn` then returns azimuth 0 and toolface
equal to the bearing of ``z`` from north, which is the north-referenced
("magnetic") toolface used near vertical. The rebuilt attitude is the same.
The switch happens when the horizontal part of the tool axis is below
:data:`VERTICAL_EPS` (a sine of inclination of 1e-12, i.e. 2e-7 arcsec).
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from .earth import T_NEV_ENU
from .units import wrap_2pi

#: horizontal part of the unit tool axis below which the hole is treated as vertical
VERTICAL_EPS = 1e-12


@register_jitable
def borehole_axes(inc, azi):
    """Tangent, high-side and right-side unit vectors in NEV, each a triple ``(N, E, V)``.

    Thesis eqs. 3.7 and 3.9 (Liu et al. 2001). Plain arithmetic on scalars or
    arrays (the right side's vertical component is the scalar 0); the
    compiled kernels compile this same function.
    """
    si, ci, sa, ca = np.sin(inc), np.cos(inc), np.sin(azi), np.cos(azi)
    return (si * ca, si * sa, ci), (ci * ca, ci * sa, -si), (-sa, ca, 0.0)


@register_jitable
def body_axes_nev(inc, azi, tf):
    """Body ``x``, ``y`` (the tool axis ``t``) and ``z`` axes in NEV, each a triple ``(N, E, V)``.

    ``z = cos T h + sin T r`` and ``x = cos T r - sin T h`` for gravity
    toolface ``T`` (module docstring). Plain arithmetic on scalars or arrays
    (broadcast alike); the compiled kernels compile this same function.
    """
    t, h, r = borehole_axes(inc, azi)
    st, ct = np.sin(tf), np.cos(tf)
    x = (ct * r[0] - st * h[0], ct * r[1] - st * h[1], ct * r[2] - st * h[2])
    z = (ct * h[0] + st * r[0], ct * h[1] + st * r[1], ct * h[2] + st * r[2])
    return x, t, z


def borehole_frame_nev(inc, azi):
    """Tangent, high-side and right-side unit vectors in NEV, each shape ``(..., 3)``.

    Thesis eqs. 3.7 and 3.9 (Liu et al. 2001); :func:`borehole_axes` stacked.
    """
    inc = np.asarray(inc, dtype=float)
    azi = np.asarray(azi, dtype=float)
    return tuple(np.stack(np.broadcast_arrays(*v), axis=-1) for v in borehole_axes(inc, azi))


def C_bn_from_inc_azi_tf(inc, azi, tf):
    """Body-to-ENU DCM from inclination, azimuth and gravity toolface (rad).

    Returns an array of shape ``(..., 3, 3)`` whose columns are the body
    ``x``, ``y``, ``z`` axes in ENU (:func:`body_axes_nev` re-ordered).
    """
    inc, azi, tf = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (inc, azi, tf)))
    x, t, z = body_axes_nev(inc, azi, tf)
    C_bw = np.stack([np.stack(np.broadcast_arrays(*v), -1) for v in (x, t, z)], -1)  # columns in NEV
    # the one NEV -> ENU conversion; its product also keeps zero entries +0.0 (a -0.0 would turn the
    # atan2 of Euler angles at the vertical by pi)
    return T_NEV_ENU @ C_bw


def inc_azi_tf_from_C_bn(C_bn):
    """Inclination, azimuth and gravity toolface (rad) from the body-to-ENU DCM.

    Inclination is in ``[0, pi]``, azimuth and toolface in ``[0, 2 pi)``.
    At zero inclination the rule of the module docstring applies (azimuth 0,
    toolface = bearing of body ``z`` from north).

    Parameters
    ----------
    C_bn : array, shape (..., 3, 3)

    Returns
    -------
    inc, azi, tf : arrays of shape (...)
    """
    C_bn = np.asarray(C_bn, dtype=float)
    C_bw = T_NEV_ENU @ C_bn
    t = C_bw[..., :, 1]
    z = C_bw[..., :, 2]
    x = C_bw[..., :, 0]
    horiz = np.hypot(t[..., 0], t[..., 1])
    inc = np.arctan2(horiz, t[..., 2])
    vertical = horiz < VERTICAL_EPS
    azi = np.where(vertical, 0.0, np.arctan2(t[..., 1], t[..., 0]))
    _, h, r = borehole_frame_nev(inc, azi)
    # toolface from whichever transverse axis is better conditioned: both give
    # the same angle, z = cos T h + sin T r and x = cos T r - sin T h
    tf = np.arctan2(np.sum(z * r, -1) - np.sum(x * h, -1), np.sum(z * h, -1) + np.sum(x * r, -1))
    return inc, wrap_2pi(azi), wrap_2pi(tf)


def euler_from_C_bn(C_bn):
    """Pitch, roll and heading (rad) of the Euler sequence of thesis eq. 2.3, read from the body-to-ENU DCM.

    The plain atan2 extraction: ``pitch = atan2(C[2, 1], hypot(C[2, 0], C[2, 2]))``,
    ``roll = atan2(-C[2, 0], C[2, 2])``, ``heading = atan2(-C[0, 1], C[1, 1])``. Away from the
    vertical they are ``pitch = inc - pi/2``, ``heading = -azi`` and ``roll = tf`` (modulo
    ``2 pi``); at a vertical tool (pitch ``-pi/2``) heading and roll are ``0/0`` and only
    ``heading - roll`` is defined, which is why the package carries attitude as a quaternion
    and reads angles with :func:`inc_azi_tf_from_C_bn`. For teaching the singularity only.

    Parameters
    ----------
    C_bn : array, shape (..., 3, 3)

    Returns
    -------
    pitch, roll, heading : arrays of shape (...)
        Pitch in ``[-pi/2, pi/2]``, roll and heading in ``(-pi, pi]`` (rad).
    """
    C = np.asarray(C_bn, dtype=float)
    pitch = np.arctan2(C[..., 2, 1], np.hypot(C[..., 2, 0], C[..., 2, 2]))
    roll = np.arctan2(-C[..., 2, 0], C[..., 2, 2])
    heading = np.arctan2(-C[..., 0, 1], C[..., 1, 1])
    return pitch, roll, heading

# --------------------------------------------------------------------------
# quaternions (Hamilton, scalar first)
# --------------------------------------------------------------------------

@register_jitable(inline="always")
def quat_product(pw, px, py, pz, qw, qx, qy, qz):
    """Components ``(w, x, y, z)`` of the Hamilton product ``p * q`` from the components of ``p`` and ``q``.

    Plain arithmetic on scalars or arrays: :func:`quat_multiply` applies it
    to stacked quaternions and the compiled kernels compile this same function
    (:func:`mwd._kernels.attitude.qmul`).
    """
    return (pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw)


def quat_multiply(p, q):
    """Hamilton product ``p * q`` of quaternions shaped ``(..., 4)``, scalar first."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    return np.stack(quat_product(*np.moveaxis(p, -1, 0), *np.moveaxis(q, -1, 0)), axis=-1)


def quat_conjugate(q):
    """Conjugate (inverse, for a unit quaternion) of ``q`` shaped ``(..., 4)``."""
    q = np.array(q, dtype=float)
    q[..., 1:] *= -1.0
    return q


def quat_normalize(q):
    """Unit quaternion with non-negative scalar part (a canonical sign)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0.0, -q, q)


@register_jitable(inline="always")
def dcm_entries(w, x, y, z):
    """The nine entries, row by row, of the DCM of the unit quaternion ``(w, x, y, z)``.

    Groves (2013) eq. 2.34. Plain arithmetic on scalars or arrays:
    :func:`C_from_quat` stacks it and the compiled kernels compile this same
    function (:func:`mwd._kernels.attitude.dcm`).
    """
    return (w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z)


def C_from_quat(q):
    """DCM from a unit quaternion: ``C(q) v = q * v * conj(q)``. Shape ``(..., 3, 3)``.

    Groves (2013) eq. 2.34 (:func:`dcm_entries` stacked).
    """
    q = np.asarray(q, dtype=float)
    return np.stack(dcm_entries(*np.moveaxis(q, -1, 0)), axis=-1).reshape(q.shape[:-1] + (3, 3))


def quat_from_C(C):
    """Unit quaternion (scalar first, non-negative scalar) from a DCM ``(..., 3, 3)``.

    Shepperd's method: the largest of the four squared components is taken
    from the diagonal, the others from the off-diagonal sums, so the result
    is accurate for every rotation (Groves 2013 eq. 2.35 and its variants).
    """
    C = np.asarray(C, dtype=float)
    tr = np.trace(C, axis1=-2, axis2=-1)
    d = np.stack([tr, C[..., 0, 0], C[..., 1, 1], C[..., 2, 2]], axis=-1)
    k = np.argmax(d, axis=-1)
    q = np.empty(C.shape[:-2] + (4,))
    c = C
    # candidate 0: w largest
    s0 = np.sqrt(np.maximum(1.0 + tr, 0.0)) * 2.0
    s1 = np.sqrt(np.maximum(1.0 + 2 * c[..., 0, 0] - tr, 0.0)) * 2.0
    s2 = np.sqrt(np.maximum(1.0 + 2 * c[..., 1, 1] - tr, 0.0)) * 2.0
    s3 = np.sqrt(np.maximum(1.0 + 2 * c[..., 2, 2] - tr, 0.0)) * 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        cand = np.stack(
            [
                np.stack([s0 / 4, (c[..., 2, 1] - c[..., 1, 2]) / s0, (c[..., 0, 2] - c[..., 2, 0]) / s0,
                          (c[..., 1, 0] - c[..., 0, 1]) / s0], -1),
                np.stack([(c[..., 2, 1] - c[..., 1, 2]) / s1, s1 / 4, (c[..., 0, 1] + c[..., 1, 0]) / s1,
                          (c[..., 0, 2] + c[..., 2, 0]) / s1], -1),
                np.stack([(c[..., 0, 2] - c[..., 2, 0]) / s2, (c[..., 0, 1] + c[..., 1, 0]) / s2, s2 / 4,
                          (c[..., 1, 2] + c[..., 2, 1]) / s2], -1),
                np.stack([(c[..., 1, 0] - c[..., 0, 1]) / s3, (c[..., 0, 2] + c[..., 2, 0]) / s3,
                          (c[..., 1, 2] + c[..., 2, 1]) / s3, s3 / 4], -1),
            ],
            axis=-2,
        )
    q = np.take_along_axis(cand, k[..., None, None], axis=-2)[..., 0, :]
    return quat_normalize(q)


def quat_from_rotvec(phi):
    """Quaternion of the rotation vector ``phi`` (rad), shape ``(..., 3)`` -> ``(..., 4)``.

    Groves (2013) eq. 2.40, with the small-angle series below 1e-4 rad.
    """
    phi = np.asarray(phi, dtype=float)
    a = np.linalg.norm(phi, axis=-1, keepdims=True)
    small = a < 1e-4
    half = 0.5 * a
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(small, 0.5 - a**2 / 48.0, np.sin(half) / np.where(small, 1.0, a))
    return np.concatenate([np.cos(half), k * phi], axis=-1)


def quat_from_inc_azi_tf(inc, azi, tf):
    """``q_bn`` from inclination, azimuth and gravity toolface (rad)."""
    return quat_from_C(C_bn_from_inc_azi_tf(inc, azi, tf))


def inc_azi_tf_from_quat(q_bn):
    """Inclination, azimuth and gravity toolface (rad) from ``q_bn``."""
    return inc_azi_tf_from_C_bn(C_from_quat(q_bn))


def attitude_angle_between(C1, C2):
    """Angle (rad) of the rotation that takes attitude ``C1`` to ``C2`` (both ``(..., 3, 3)``)."""
    R = np.swapaxes(C1, -1, -2) @ C2
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    # use the skew part for accuracy at small angles
    s = 0.5 * np.linalg.norm(
        np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1), axis=-1
    )
    return np.arctan2(s, c)
