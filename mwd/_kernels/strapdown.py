"""The strapdown mechanization kernels of :mod:`mwd.strapdown` (module docstring there for the equations).

:func:`step_values` is one step on scalars, :func:`mech_step` the same in
place on arrays; :func:`mechanize` runs one trajectory and keeps its history;
:func:`propagate_batch_serial` runs a batch of states (e.g. the sigma points
of the UKF) over a block of samples and keeps only the final states, one
state after the other; :func:`propagate_sigma` does the same with the
states side by side in the CPU's vector registers (the same operations on
each state, so the same bits, in a third of the time or less). The
Earth model is that of :mod:`mwd.earth`, compiled from its source
(:mod:`mwd._kernels.earth`).
"""

import math

import numpy as np
from numba import njit

from ..earth import sqrt
from .attitude import _dcm_entries, _quat_product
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
def _rotvec_quat(x, y, z):
    """:func:`mwd._kernels.attitude.q_rotvec` of one rotation vector as a tuple ``(w, x, y, z)``, without
    its branch: the series and the sine and cosine are both computed and one is chosen by ``a < 1e-4``
    (the values of q_rotvec's branch), so that a loop over states vectorises. Where the series is chosen
    the sine and cosine are taken of 0 and divided by 1 (their result is not used)."""
    a = sqrt(x * x + y * y + z * z)
    small = a < 1e-4
    k = 0.5 - a * a / 48.0
    c = 1.0 - a * a / 8.0 + a ** 4 / 384.0
    half = 0.0 if small else 0.5 * a
    kt = math.sin(half) / (1.0 if small else a)
    ct = math.cos(half)
    k = k if small else kt
    c = c if small else ct
    return c, k * x, k * y, k * z


@njit(cache=True, inline="always")
def step_values(qw, qx, qy, qz, ve0, vn0, vu0, lat, lon, h, t0, t1, t2, u0, u1, u2, pt0, pt1, pt2, pv0, pv1,
                pv2, dt):
    """One step of the local-level (ENU) mechanization on scalars: the module's equations, written once.

    ``(qw, qx, qy, qz)`` the body-to-ENU quaternion, ``(ve0, vn0, vu0)`` the ENU velocity (m/s), ``lat``,
    ``lon`` (rad), ``h`` (m) at the start of the step; ``t``, ``u`` this step's body increments (rad, m/s),
    ``pt``, ``pv`` the previous step's (for the coning and sculling terms). Returns the 10 new values
    ``(qw, qx, qy, qz, ve, vn, vu, lat, lon, h)``. Earth model: :func:`mwd.earth.radii_of_curvature`,
    :func:`mwd.earth.earth_rate_components`, :func:`mwd.earth.transport_rate_components` and
    :func:`mwd.earth.normal_gravity`, compiled.
    """
    sl, cl = math.sin(lat), math.cos(lat)
    R = radii(lat)
    RM, RN = R[0], R[1]
    # Earth rate and transport rate at the start of the step (eqs. 3.18-3.19)
    wr = earth_rate(lat)
    tr = transport_rate(lat, h, ve0, vn0)
    wie0, wie1, wie2 = 0.0, wr[0], wr[1]
    wen0, wen1, wen2 = tr[0], tr[1], tr[2]
    z0 = (wie0 + wen0) * dt
    z1 = (wie1 + wen1) * dt
    z2 = (wie2 + wen2) * dt
    C = _dcm_entries(qw, qx, qy, qz)
    # velocity: sculling (Savage 1998 two-sample form) and rotation compensation
    s0 = u0 + 0.5 * (t1 * u2 - t2 * u1) + (pt1 * u2 - pt2 * u1 + pv1 * t2 - pv2 * t1) / 12.0
    s1 = u1 + 0.5 * (t2 * u0 - t0 * u2) + (pt2 * u0 - pt0 * u2 + pv2 * t0 - pv0 * t2) / 12.0
    s2 = u2 + 0.5 * (t0 * u1 - t1 * u0) + (pt0 * u1 - pt1 * u0 + pv0 * t1 - pv1 * t0) / 12.0
    cn0 = C[0] * u0 + C[1] * u1 + C[2] * u2
    cn1 = C[3] * u0 + C[4] * u1 + C[5] * u2
    cn2 = C[6] * u0 + C[7] * u1 + C[8] * u2
    f0 = C[0] * s0 + C[1] * s1 + C[2] * s2 - 0.5 * (z1 * cn2 - z2 * cn1)
    f1 = C[3] * s0 + C[4] * s1 + C[5] * s2 - 0.5 * (z2 * cn0 - z0 * cn2)
    f2 = C[6] * s0 + C[7] * s1 + C[8] * s2 - 0.5 * (z0 * cn1 - z1 * cn0)
    # Coriolis and WGS-84 normal gravity at the start of the step
    w0, w1, w2 = 2 * wie0 + wen0, 2 * wie1 + wen1, 2 * wie2 + wen2
    g = gravity(lat, h)
    v0 = ve0 + f0 - (w1 * vu0 - w2 * vn0) * dt
    v1 = vn0 + f1 - (w2 * ve0 - w0 * vu0) * dt
    v2 = vu0 + f2 - (w0 * vn0 - w1 * ve0) * dt - g * dt
    # attitude: q_k = q(-zeta) * q_{k-1} * q(phi), phi with the coning correction
    p0 = t0 + (pt1 * t2 - pt2 * t1) / 12.0
    p1 = t1 + (pt2 * t0 - pt0 * t2) / 12.0
    p2 = t2 + (pt0 * t1 - pt1 * t0) / 12.0
    qa = _rotvec_quat(p0, p1, p2)
    qb = _quat_product(qw, qx, qy, qz, qa[0], qa[1], qa[2], qa[3])
    qc = _rotvec_quat(-z0, -z1, -z2)
    qn = _quat_product(qc[0], qc[1], qc[2], qc[3], qb[0], qb[1], qb[2], qb[3])
    n = sqrt(qn[0] * qn[0] + qn[1] * qn[1] + qn[2] * qn[2] + qn[3] * qn[3])
    # position: trapezoidal velocity; radii at the start (they change by ~1e-16
    # per step), cos(lat) and height at the mid-point
    me, mn, mu = 0.5 * (ve0 + v0), 0.5 * (vn0 + v1), 0.5 * (vu0 + v2)
    h_mid = h + 0.5 * mu * dt
    dlat = mn * dt / (RM + h_mid)
    cl_mid = cl - 0.5 * sl * dlat
    return (qn[0] / n, qn[1] / n, qn[2] / n, qn[3] / n, v0, v1, v2, lat + dlat,
            lon + me * dt / ((RN + h_mid) * cl_mid), h + mu * dt)


@njit(cache=True, inline="always")
def mech_step(q, v, pos, dth, dv, pdth, pdv, dt, wie, wen, qa, qb, C):
    """One step of the local-level (ENU) mechanization (:func:`step_values`), in place on ``q`` (4,), ``v``
    (3,), ``pos`` (lat, lon, h).

    ``dth``, ``dv``: this step's body increments (rad, m/s); ``pdth``,
    ``pdv``: the previous step's (for the coning and sculling terms).
    ``wie``, ``wen`` (3,), ``qa``, ``qb`` (4,), ``C`` (3, 3): scratch arrays the callers keep (unused).
    """
    r = step_values(q[0], q[1], q[2], q[3], v[0], v[1], v[2], pos[0], pos[1], pos[2], dth[0], dth[1], dth[2],
                    dv[0], dv[1], dv[2], pdth[0], pdth[1], pdth[2], pdv[0], pdv[1], pdv[2], dt)
    q[0], q[1], q[2], q[3] = r[0], r[1], r[2], r[3]
    v[0], v[1], v[2] = r[4], r[5], r[6]
    pos[0], pos[1], pos[2] = r[7], r[8], r[9]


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

    Compiled once and called, not inlined into the batch kernel: numba would type and lower the
    mechanization once more."""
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


@njit(cache=True)
def propagate_batch_serial(q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba):
    """Propagate m states over a block of increments, in place, one state after the other.

    ``q`` (m, 4), ``v`` (m, 3), ``pos`` (m, 3), ``pdth``/``pdv`` (m, 3) the
    previous corrected increments of each state; ``dtheta``/``dv`` (K, 3)
    the measured increments; ``bg``/``ba`` (m, 3) each state's gyro and
    accelerometer bias (rad/s, m/s^2), removed before the step. Memory use is
    independent of K: only the final states are kept.
    """
    for i in range(q.shape[0]):
        _propagate_state(i, q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba)


# ---------------------------------------------------------------------------------------------------------
# Sigma points, several states at once: the states of a chunk of LANES lie side by side in memory (structure
# of arrays) and the innermost loop runs over them, one sample at a time, so that LLVM's loop vectorizer
# carries out each state's arithmetic in AVX2 vector registers (4 doubles). Each state gets the IEEE
# operations of mech_step, in mech_step's order: the bits are those of propagate_batch_serial
# (tests/test_kernels.py checks it bit for bit). No fast-math, no FMA contraction (numba asks for neither).

#: states per chunk: the trip count of the vector loop over states (two AVX2 vectors)
LANES = 8
#: rows of a chunk (one row of LANES doubles each): q (4), v (3), lat/lon/h (3), the previous corrected
#: increments (3 + 3) and the biases (3 + 3)
_ROWS = 22


# error_model="numpy" drops numba's division-by-zero checks (a branch at each division), which would keep the
# loop from vectorising
@njit(cache=True, error_model="numpy")
def _lane_steps(S, dtheta, dv, dt):
    """:func:`mech_step` over the samples of ``dtheta``/``dv`` (K, 3) for the LANES states of chunk ``S``.

    ``S`` (_ROWS * LANES,) in place; the biases removed as in :func:`_propagate_state`.
    """
    L = LANES
    for kk in range(dtheta.shape[0]):
        d0, d1, d2 = dtheta[kk, 0], dtheta[kk, 1], dtheta[kk, 2]
        e0, e1, e2 = dv[kk, 0], dv[kk, 1], dv[kk, 2]
        for i in range(L):
            qw, qx, qy, qz = S[i], S[L + i], S[2 * L + i], S[3 * L + i]
            ve0, vn0, vu0 = S[4 * L + i], S[5 * L + i], S[6 * L + i]
            lat, lon, h = S[7 * L + i], S[8 * L + i], S[9 * L + i]
            pt0, pt1, pt2 = S[10 * L + i], S[11 * L + i], S[12 * L + i]
            pv0, pv1, pv2 = S[13 * L + i], S[14 * L + i], S[15 * L + i]
            t0 = d0 - S[16 * L + i] * dt
            t1 = d1 - S[17 * L + i] * dt
            t2 = d2 - S[18 * L + i] * dt
            u0 = e0 - S[19 * L + i] * dt
            u1 = e1 - S[20 * L + i] * dt
            u2 = e2 - S[21 * L + i] * dt
            r = step_values(qw, qx, qy, qz, ve0, vn0, vu0, lat, lon, h, t0, t1, t2, u0, u1, u2, pt0, pt1, pt2,
                            pv0, pv1, pv2, dt)
            S[i] = r[0]
            S[1 * L + i] = r[1]
            S[2 * L + i] = r[2]
            S[3 * L + i] = r[3]
            S[4 * L + i] = r[4]
            S[5 * L + i] = r[5]
            S[6 * L + i] = r[6]
            S[7 * L + i] = r[7]
            S[8 * L + i] = r[8]
            S[9 * L + i] = r[9]
            S[10 * L + i] = t0
            S[11 * L + i] = t1
            S[12 * L + i] = t2
            S[13 * L + i] = u0
            S[14 * L + i] = u1
            S[15 * L + i] = u2


@njit(cache=True)
def _sigma_chunk(c, q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba):
    """Propagate chunk ``c`` (states ``c * LANES`` on) of a batch in place: copied into the rows of ``S``,
    propagated by :func:`_lane_steps` and copied back."""
    m = q.shape[0]
    lo = c * LANES
    S = np.empty(_ROWS * LANES)
    for j in range(LANES):
        i = min(lo + j, m - 1)  # lanes past the last state repeat it
        for a in range(4):
            S[a * LANES + j] = q[i, a]
        for a in range(3):
            S[(4 + a) * LANES + j] = v[i, a]
            S[(7 + a) * LANES + j] = pos[i, a]
            S[(10 + a) * LANES + j] = pdth[i, a]
            S[(13 + a) * LANES + j] = pdv[i, a]
            S[(16 + a) * LANES + j] = bg[i, a]
            S[(19 + a) * LANES + j] = ba[i, a]
    _lane_steps(S, dtheta, dv, dt)
    for j in range(min(LANES, m - lo)):
        i = lo + j
        for a in range(4):
            q[i, a] = S[a * LANES + j]
        for a in range(3):
            v[i, a] = S[(4 + a) * LANES + j]
            pos[i, a] = S[(7 + a) * LANES + j]
            pdth[i, a] = S[(10 + a) * LANES + j]
            pdv[i, a] = S[(13 + a) * LANES + j]


@njit(cache=True, nogil=True)
def propagate_sigma(q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba, first, stop):
    """:func:`propagate_batch_serial` for the chunks ``first..stop-1`` of LANES states with the states in
    vector lanes: the same bits, about a third of the time for batches of several states (the UKF's sigma
    points). Chunks ``0..ceil(m / LANES)-1`` cover the batch; ``nogil``: disjoint chunks may run on two
    threads at once."""
    for c in range(first, stop):
        _sigma_chunk(c, q, v, pos, pdth, pdv, dtheta, dv, dt, bg, ba)
