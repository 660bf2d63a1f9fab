"""The strapdown mechanization kernels of :mod:`mwd.strapdown` (module docstring there for the equations).

:func:`mech_step` is one step in place; :func:`mechanize` runs one
trajectory and keeps its history; :func:`propagate_batch` and
:func:`propagate_batch_serial` run a batch of states (e.g. the sigma points
of the UKF) over a block of samples and keep only the final states. The
Earth model is that of :mod:`mwd.earth`, compiled from its source
(:mod:`mwd._kernels.earth`).
"""

import math

import numpy as np
from numba import njit, prange

from .attitude import dcm, q_rotvec, qmul
from .earth import earth_rate, gravity, radii, transport_rate


@njit(cache=True, inline="always")
def solve_I_plus_skew(w0, w1, w2, b0, b1, b2, out):
    """Solve ``(I + [w x]) x = b`` exactly: ``x = (b - w x b + (w.b) w) / (1 + |w|^2)``."""
    c0 = w1 * b2 - w2 * b1
    c1 = w2 * b0 - w0 * b2
    c2 = w0 * b1 - w1 * b0
    d = w0 * b0 + w1 * b1 + w2 * b2
    n = 1.0 + w0 * w0 + w1 * w1 + w2 * w2
    out[0] = (b0 - c0 + d * w0) / n
    out[1] = (b1 - c1 + d * w1) / n
    out[2] = (b2 - c2 + d * w2) / n


@njit(cache=True, inline="always")
def mech_step(q, v, pos, dth, dv, pdth, pdv, dt, wie, wen, qa, qb, C):
    """One step of the local-level (ENU) mechanization, in place on ``q`` (4,), ``v`` (3,), ``pos`` (lat, lon, h).

    ``dth``, ``dv``: this step's body increments (rad, m/s); ``pdth``,
    ``pdv``: the previous step's (for the coning and sculling terms).
    ``wie``, ``wen`` (3,), ``qa``, ``qb`` (4,), ``C`` (3, 3): scratch arrays. Earth model:
    :func:`mwd.earth.radii_of_curvature`, :func:`mwd.earth.earth_rate_components`,
    :func:`mwd.earth.transport_rate_components` and :func:`mwd.earth.normal_gravity`, compiled.
    """
    lat, h = pos[0], pos[2]
    sl, cl = math.sin(lat), math.cos(lat)
    R = radii(lat)
    RM, RN = R[0], R[1]
    # Earth rate and transport rate at the start of the step (eqs. 3.18-3.19)
    wr = earth_rate(lat)
    tr = transport_rate(lat, h, v[0], v[1])
    wie0, wie1, wie2 = 0.0, wr[0], wr[1]
    wen0, wen1, wen2 = tr[0], tr[1], tr[2]
    z0 = (wie0 + wen0) * dt
    z1 = (wie1 + wen1) * dt
    z2 = (wie2 + wen2) * dt
    dcm(q, C)
    # velocity: sculling (Savage 1998 two-sample form) and rotation compensation
    s0 = dv[0] + 0.5 * (dth[1] * dv[2] - dth[2] * dv[1]) + (pdth[1] * dv[2] - pdth[2] * dv[1]
                                                          + pdv[1] * dth[2] - pdv[2] * dth[1]) / 12.0
    s1 = dv[1] + 0.5 * (dth[2] * dv[0] - dth[0] * dv[2]) + (pdth[2] * dv[0] - pdth[0] * dv[2]
                                                          + pdv[2] * dth[0] - pdv[0] * dth[2]) / 12.0
    s2 = dv[2] + 0.5 * (dth[0] * dv[1] - dth[1] * dv[0]) + (pdth[0] * dv[1] - pdth[1] * dv[0]
                                                          + pdv[0] * dth[1] - pdv[1] * dth[0]) / 12.0
    cn0 = C[0, 0] * dv[0] + C[0, 1] * dv[1] + C[0, 2] * dv[2]
    cn1 = C[1, 0] * dv[0] + C[1, 1] * dv[1] + C[1, 2] * dv[2]
    cn2 = C[2, 0] * dv[0] + C[2, 1] * dv[1] + C[2, 2] * dv[2]
    f0 = C[0, 0] * s0 + C[0, 1] * s1 + C[0, 2] * s2 - 0.5 * (z1 * cn2 - z2 * cn1)
    f1 = C[1, 0] * s0 + C[1, 1] * s1 + C[1, 2] * s2 - 0.5 * (z2 * cn0 - z0 * cn2)
    f2 = C[2, 0] * s0 + C[2, 1] * s1 + C[2, 2] * s2 - 0.5 * (z0 * cn1 - z1 * cn0)
    # Coriolis and WGS-84 normal gravity at the start of the step
    w0, w1, w2 = 2 * wie0 + wen0, 2 * wie1 + wen1, 2 * wie2 + wen2
    g = gravity(lat, h)
    ve0, vn0, vu0 = v[0], v[1], v[2]
    v[0] = ve0 + f0 - (w1 * vu0 - w2 * vn0) * dt
    v[1] = vn0 + f1 - (w2 * ve0 - w0 * vu0) * dt
    v[2] = vu0 + f2 - (w0 * vn0 - w1 * ve0) * dt - g * dt
    # attitude: q_k = q(-zeta) * q_{k-1} * q(phi), phi with the coning correction
    p0 = dth[0] + (pdth[1] * dth[2] - pdth[2] * dth[1]) / 12.0
    p1 = dth[1] + (pdth[2] * dth[0] - pdth[0] * dth[2]) / 12.0
    p2 = dth[2] + (pdth[0] * dth[1] - pdth[1] * dth[0]) / 12.0
    q_rotvec(p0, p1, p2, qa)
    qmul(q, qa, qb)
    q_rotvec(-z0, -z1, -z2, qa)
    qmul(qa, qb, q)
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for a in range(4):
        q[a] /= n
    # position: trapezoidal velocity; radii at the start (they change by ~1e-16
    # per step), cos(lat) and height at the mid-point
    me, mn, mu = 0.5 * (ve0 + v[0]), 0.5 * (vn0 + v[1]), 0.5 * (vu0 + v[2])
    h_mid = h + 0.5 * mu * dt
    dlat = mn * dt / (RM + h_mid)
    cl_mid = cl - 0.5 * sl * dlat
    pos[0] = lat + dlat
    pos[1] = pos[1] + me * dt / ((RN + h_mid) * cl_mid)
    pos[2] = h + mu * dt


@njit(cache=True)
def mechanize(q0, v0, pos0, dtheta, dv, dt, pdth0, pdv0, h_ref, hold_height, out_every):
    """Run :func:`mech_step` over all increments from one initial state.

    Returns the history every ``out_every`` steps (including the initial
    state): ``q`` (m, 4), ``v`` (m, 3), ``pos`` (m, 3) as lat, lon, h. With
    ``hold_height`` the height is reset to ``h_ref[k]`` after each step.
    """
    n = dtheta.shape[0]
    m = n // out_every + 1
    Q = np.empty((m, 4))
    V = np.empty((m, 3))
    P = np.empty((m, 3))
    q = q0.copy()
    v = v0.copy()
    pos = pos0.copy()
    pdth = pdth0.copy()
    pdv = pdv0.copy()
    wie = np.empty(3)
    wen = np.empty(3)
    qa = np.empty(4)
    qb = np.empty(4)
    C = np.empty((3, 3))
    Q[0], V[0], P[0] = q, v, pos
    j = 1
    for k in range(n):
        mech_step(q, v, pos, dtheta[k], dv[k], pdth, pdv, dt, wie, wen, qa, qb, C)
        if hold_height:
            pos[2] = h_ref[k + 1]
        pdth[:] = dtheta[k]
        pdv[:] = dv[k]
        if (k + 1) % out_every == 0:
            Q[j], V[j], P[j] = q, v, pos
            j += 1
    return Q[:j], V[:j], P[:j]


@njit(cache=True)
def _propagate_state(i, q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba):
    """Propagate state ``i`` of a batch over all increments, in place (biases removed first).

    Compiled once and called by both batch kernels, not inlined into each: numba would type and lower the
    mechanization once per kernel (in the parallel one, inside its parallel loop, at a higher cost still)."""
    wie = np.empty(3)
    wen = np.empty(3)
    qa = np.empty(4)
    qb = np.empty(4)
    C = np.empty((3, 3))
    cth = np.empty(3)
    cdv = np.empty(3)
    qi, vi, pi, pth, pv = q[i], v[i], pos[i], pdth[i], pdv[i]
    for k in range(dtheta.shape[0]):
        for a in range(3):
            cth[a] = dtheta[k, a] - bg[i, a] * dt
            cdv[a] = dv[k, a] - ba[i, a] * dt
        mech_step(qi, vi, pi, cth, cdv, pth, pv, dt, wie, wen, qa, qb, C)
        for a in range(3):
            pth[a] = cth[a]
            pv[a] = cdv[a]


@njit(cache=True, parallel=True)
def propagate_batch(q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba):
    """Propagate m states together over a block of increments, in place, one thread per share of states.

    ``q`` (m, 4), ``v`` (m, 3), ``pos`` (m, 3), ``pdth``/``pdv`` (m, 3) the
    previous corrected increments of each state; ``dtheta``/``dv`` (K, 3)
    the measured increments; ``bg``/``ba`` (m, 3) each state's gyro and
    accelerometer bias (rad/s, m/s^2), removed before the step. Memory use is
    independent of K: only the final states are kept.
    """
    for i in prange(q.shape[0]):
        _propagate_state(i, q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba)


@njit(cache=True)
def propagate_batch_serial(q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba):
    """:func:`propagate_batch` on one thread: for the short blocks of a filter cycle, where starting
    threads costs more than the work."""
    for i in range(q.shape[0]):
        _propagate_state(i, q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba)
