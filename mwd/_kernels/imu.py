"""Kernels of :mod:`mwd.imu`: the exact inverse of the mechanization step and the nav-to-body rotation."""

import math

import numpy as np
from numba import njit

from .attitude import dcm, q_rotvec, qmul
from .earth import gravity, nav_rates
from .strapdown import solve_I_plus_skew


@njit(cache=True)
def inverse_mechanization(lat, lon, h, v_n, q_bn, dt):
    """Body increments ``dtheta``, ``dv`` (n-1, 3) (rad, m/s) that make
    :func:`mwd._kernels.strapdown.mech_step` reproduce the reference.

    ``lat, lon, h`` (n,) (rad, rad, m), ``v_n`` (n, 3) ENU velocity (m/s),
    ``q_bn`` (n, 4) attitude, ``dt`` sample interval (s).

    Step k (from sample k-1 to k) inverts the forward step exactly: the
    rotation vector from ``q_{k-1}^* q(zeta) q_k``, the coning term solved as
    a linear equation in ``dtheta_k``; the specific-force increment from the
    velocity change less Coriolis and gravity, the rotation and sculling
    terms solved as a linear equation in ``dv_k``.
    """
    n = lat.size
    dth = np.zeros((n - 1, 3))
    dvb = np.zeros((n - 1, 3))
    wie = np.empty(3)
    wen = np.empty(3)
    qa = np.empty(4)
    qb = np.empty(4)
    qc = np.empty(4)
    C = np.empty((3, 3))
    sol = np.empty(3)
    pth0, pth1, pth2 = 0.0, 0.0, 0.0
    pv0, pv1, pv2 = 0.0, 0.0, 0.0
    for k in range(1, n):
        la, hh = lat[k - 1], h[k - 1]
        ve, vn, vu = v_n[k - 1, 0], v_n[k - 1, 1], v_n[k - 1, 2]
        nav_rates(la, hh, ve, vn, wie, wen)
        z0 = (wie[0] + wen[0]) * dt
        z1 = (wie[1] + wen[1]) * dt
        z2 = (wie[2] + wen[2]) * dt
        # q(phi) = conj(q_{k-1}) * q(zeta) * q_k
        q_rotvec(z0, z1, z2, qa)
        qmul(qa, q_bn[k], qb)
        qc[0], qc[1], qc[2], qc[3] = q_bn[k - 1, 0], -q_bn[k - 1, 1], -q_bn[k - 1, 2], -q_bn[k - 1, 3]
        qmul(qc, qb, qa)
        if qa[0] < 0.0:
            for a in range(4):
                qa[a] = -qa[a]
        sv = math.sqrt(qa[1] * qa[1] + qa[2] * qa[2] + qa[3] * qa[3])
        ang = 2.0 * math.atan2(sv, qa[0])
        kk = 2.0 / qa[0] * (1.0 + sv * sv / (3.0 * qa[0] * qa[0])) if sv < 1e-6 else ang / sv
        ph0, ph1, ph2 = kk * qa[1], kk * qa[2], kk * qa[3]
        # (I + [pdth/12 x]) dtheta = phi
        solve_I_plus_skew(pth0 / 12.0, pth1 / 12.0, pth2 / 12.0, ph0, ph1, ph2, sol)
        t0, t1, t2 = sol[0], sol[1], sol[2]
        # specific-force increment in the navigation frame
        w0, w1, w2 = 2 * wie[0] + wen[0], 2 * wie[1] + wen[1], 2 * wie[2] + wen[2]
        g = gravity(la, hh)
        f0 = v_n[k, 0] - ve + (w1 * vu - w2 * vn) * dt
        f1 = v_n[k, 1] - vn + (w2 * ve - w0 * vu) * dt
        f2 = v_n[k, 2] - vu + (w0 * vn - w1 * ve) * dt + g * dt
        dcm(q_bn[k - 1], C)
        cz0 = C[0, 0] * z0 + C[1, 0] * z1 + C[2, 0] * z2
        cz1 = C[0, 1] * z0 + C[1, 1] * z1 + C[2, 1] * z2
        cz2 = C[0, 2] * z0 + C[1, 2] * z1 + C[2, 2] * z2
        b0 = C[0, 0] * f0 + C[1, 0] * f1 + C[2, 0] * f2
        b1 = C[0, 1] * f0 + C[1, 1] * f1 + C[2, 1] * f2
        b2 = C[0, 2] * f0 + C[1, 2] * f1 + C[2, 2] * f2
        # minus (1/12) dv_{k-1} x dtheta_k
        b0 -= (pv1 * t2 - pv2 * t1) / 12.0
        b1 -= (pv2 * t0 - pv0 * t2) / 12.0
        b2 -= (pv0 * t1 - pv1 * t0) / 12.0
        solve_I_plus_skew(0.5 * t0 + pth0 / 12.0 - 0.5 * cz0, 0.5 * t1 + pth1 / 12.0 - 0.5 * cz1,
                          0.5 * t2 + pth2 / 12.0 - 0.5 * cz2, b0, b1, b2, sol)
        dth[k - 1, 0], dth[k - 1, 1], dth[k - 1, 2] = t0, t1, t2
        dvb[k - 1, 0], dvb[k - 1, 1], dvb[k - 1, 2] = sol[0], sol[1], sol[2]
        pth0, pth1, pth2 = t0, t1, t2
        pv0, pv1, pv2 = sol[0], sol[1], sol[2]
    return dth, dvb


@njit(cache=True)
def nav_to_body(q, x):
    """``C_nb x_i`` for attitudes ``q`` (n, 4) and navigation-frame vectors ``x`` (n, 3)."""
    n = q.shape[0]
    out = np.empty((n, 3))
    C = np.empty((3, 3))
    for i in range(n):
        dcm(q[i], C)
        for a in range(3):
            out[i, a] = C[0, a] * x[i, 0] + C[1, a] * x[i, 1] + C[2, a] * x[i, 2]
    return out
