"""Kernels of :mod:`mwd.filters`: the [+] and [-] of the navigation state and batched helpers.

:func:`tool_angles` is :func:`mwd.attitude.inc_azi_tf_from_C_bn` of one
attitude in scalar form (the zero-inclination rule as a branch); the test
compares the two.
"""

import math

import numpy as np
from numba import njit

from .attitude import dcm, q_rotvec, qmul
from .earth import local_nev, radii
from .units import wrap_2pi


@njit(cache=True)
def boxplus_kernel(q0, v0, pos0, bg0, ba0, d):
    """``x0 [+] d_i`` for error vectors ``d`` (m, 15); see :mod:`mwd.filters`."""
    m = d.shape[0]
    q = np.empty((m, 4))
    v = np.empty((m, 3))
    pos = np.empty((m, 3))
    bg = np.empty((m, 3))
    ba = np.empty((m, 3))
    lat, lon, h = pos0[0], pos0[1], pos0[2]
    RM, RN = radii(lat)
    cl = math.cos(lat)
    qa = np.empty(4)
    for i in range(m):
        pos[i, 0] = lat + d[i, 1] / (RM + h)
        pos[i, 1] = lon + d[i, 0] / ((RN + h) * cl)
        pos[i, 2] = h + d[i, 2]
        for a in range(3):
            v[i, a] = v0[a] + d[i, 3 + a]
            bg[i, a] = bg0[a] + d[i, 9 + a]
            ba[i, a] = ba0[a] + d[i, 12 + a]
        q_rotvec(d[i, 6], d[i, 7], d[i, 8], qa)
        qmul(qa, q0, q[i])
    return q, v, pos, bg, ba


@njit(cache=True)
def boxminus_kernel(q, v, pos, bg, ba, q0, v0, pos0, bg0, ba0):
    """``X_i [-] x0`` (m, 15)."""
    m = q.shape[0]
    d = np.empty((m, 15))
    lat, lon, h = pos0[0], pos0[1], pos0[2]
    RM, RN = radii(lat)
    cl = math.cos(lat)
    qc = np.empty(4)
    qc[0], qc[1], qc[2], qc[3] = q0[0], -q0[1], -q0[2], -q0[3]
    dq = np.empty(4)
    for i in range(m):
        d[i, 0] = (pos[i, 1] - lon) * (RN + h) * cl
        d[i, 1] = (pos[i, 0] - lat) * (RM + h)
        d[i, 2] = pos[i, 2] - h
        for a in range(3):
            d[i, 3 + a] = v[i, a] - v0[a]
            d[i, 9 + a] = bg[i, a] - bg0[a]
            d[i, 12 + a] = ba[i, a] - ba0[a]
        qmul(q[i], qc, dq)
        if dq[0] < 0.0:
            for a in range(4):
                dq[a] = -dq[a]
        s = math.sqrt(dq[1] * dq[1] + dq[2] * dq[2] + dq[3] * dq[3])
        k = 2.0 / dq[0] if s < 1e-12 else 2.0 * math.atan2(s, dq[0]) / s
        d[i, 6], d[i, 7], d[i, 8] = k * dq[1], k * dq[2], k * dq[3]
    return d


@njit(cache=True)
def dcm_batch(q):
    """DCMs (m, 3, 3) of quaternions ``q`` (m, 4): :func:`mwd.attitude.C_from_quat`."""
    m = q.shape[0]
    C = np.empty((m, 3, 3))
    for i in range(m):
        dcm(q[i], C[i])
    return C


@njit(cache=True)
def local_nev_batch(pos, r0, Cen):
    """:func:`local_nev` of positions ``pos`` (m, 3) (latitude, longitude, height)."""
    m = pos.shape[0]
    out = np.empty((m, 3))
    for i in range(m):
        local_nev(pos[i, 0], pos[i, 1], pos[i, 2], r0, Cen, out[i])
    return out


@njit(cache=True, inline="always")
def tool_angles(q, C):
    """Inclination, azimuth and gravity toolface of one attitude ``q`` (``C`` is scratch), rules of
    :mod:`mwd.attitude`."""
    dcm(q, C)
    # NEV components of the body axes: N = row 1 (ENU), E = row 0, V = -row 2
    tN, tE, tV = C[1, 1], C[0, 1], -C[2, 1]
    zN, zE, zV = C[1, 2], C[0, 2], -C[2, 2]
    xN, xE, xV = C[1, 0], C[0, 0], -C[2, 0]
    horiz = math.hypot(tN, tE)
    inc = math.atan2(horiz, tV)
    a = 0.0 if horiz < 1e-12 else math.atan2(tE, tN)
    ci, si, ca, sa = math.cos(inc), math.sin(inc), math.cos(a), math.sin(a)
    hN, hE, hV = ci * ca, ci * sa, -si
    rN, rE = -sa, ca
    num = (zN * rN + zE * rE) - (xN * hN + xE * hE + xV * hV)
    den = (zN * hN + zE * hE + zV * hV) + (xN * rN + xE * rE)
    return inc, wrap_2pi(a), wrap_2pi(math.atan2(num, den))


@njit(cache=True)
def tool_angles_batch(q):
    """Inclination, azimuth and gravity toolface of states ``q`` (m, 4), rules of :mod:`mwd.attitude`."""
    m = q.shape[0]
    inc = np.empty(m)
    azi = np.empty(m)
    tf = np.empty(m)
    C = np.empty((3, 3))
    for i in range(m):
        inc[i], azi[i], tf[i] = tool_angles(q[i], C)
    return inc, azi, tf


@njit(cache=True)
def cholesky(A, L):
    """Lower Cholesky factor of ``A`` into ``L``; False if ``A`` is not positive definite (or holds NaN)."""
    n = A.shape[0]
    for i in range(n):
        for j in range(i + 1):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if not (s > 0.0):
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
        for j in range(i + 1, n):
            L[i, j] = 0.0
    return True
