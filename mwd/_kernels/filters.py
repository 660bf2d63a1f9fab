"""Kernels of :mod:`mwd.filters`: the [+] and [-] of the navigation state and batched helpers.

:func:`tool_angles` is :func:`mwd.attitude.inc_azi_tf_from_C_bn` of one
attitude in scalar form (the zero-inclination rule as a branch); the test
compares the two.
"""

import math

import numpy as np
from numba import njit

try:  # numba's own LAPACK binding, as its np.linalg.solve calls it
    from numba.core import types as _nb_types
    from numba.np import linalg as _nb_linalg

    _nb_linalg.ensure_lapack()
    _xgesv = _nb_linalg._LAPACK().numba_xgesv(_nb_types.float64)
    _F_INT = _nb_linalg.F_INT_nptype
    _KIND_D = ord(_nb_linalg.get_blas_kind(_nb_types.float64, "solve"))
except (ImportError, AttributeError, TypeError):  # another numba's internals: its np.linalg.solve below
    _xgesv = None

from .attitude import dcm, q_rotvec, qmul
from .earth import gravity, local_nev, nav_rates, radii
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


@njit(cache=True)
def tool_angles(q, C):
    """Inclination, azimuth and gravity toolface of one attitude ``q`` (``C`` is scratch), rules of
    :mod:`mwd.attitude`.

    Not inlined: the update models call it in several places, and numba compiles it once instead of typing
    and lowering a copy at each."""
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


@njit(cache=True)
def slow_couplings(lat, h, ve, vn, F):
    """The EKF's error dynamics without the attitude-dependent blocks, into ``F`` (15, 15):
    position from velocity, Coriolis, the vertical gravity gradient, Earth and transport rate
    acting on the attitude error and the transport rate's dependence on velocity."""
    RM, RN = radii(lat)
    wie = np.empty(3)
    wen = np.empty(3)
    nav_rates(lat, h, ve, vn, wie, wen)
    g = gravity(lat, h)
    for a in range(F.shape[0]):
        for b in range(F.shape[1]):
            F[a, b] = 0.0
    for a in range(3):
        F[a, 3 + a] = 1.0
    w20, w21, w22 = 2.0 * wie[0] + wen[0], 2.0 * wie[1] + wen[1], 2.0 * wie[2] + wen[2]
    F[3, 4], F[3, 5], F[4, 3], F[4, 5], F[5, 3], F[5, 4] = w22, -w21, -w22, w20, w21, -w20
    F[5, 2] = 2.0 * g / math.sqrt(RM * RN)
    w10, w11, w12 = wie[0] + wen[0], wie[1] + wen[1], wie[2] + wen[2]
    F[6, 7], F[6, 8], F[7, 6], F[7, 8], F[8, 6], F[8, 7] = w12, -w11, -w12, w10, w11, -w10
    F[6, 4] = 1.0 / (RM + h)
    F[7, 3] = -1.0 / (RN + h)
    F[8, 3] = -math.tan(lat) / (RN + h)


@njit(cache=True)
def error_transition(q_start, q_end, mid, pos, v, ba, dv, k_prev, k, T, F, C):
    """The EKF's one-cycle error-state transition ``Phi = I + F T + (F T)^2 / 2`` (15, 15).

    ``F`` (15, 15) and ``C`` (3, 3) are filled: ``C`` the body-to-nav DCM of the cycle's attitude (``mid``:
    half-way between the unit quaternions ``q_start`` and ``q_end``, else ``q_start``), ``F`` the error
    dynamics (:func:`slow_couplings` at ``pos`` (lat, lon, h) and ``v`` (ENU), the biases through ``C``, and the
    specific-force coupling from the mean of the increments ``dv[k_prev:k]`` over ``T`` s less the
    accelerometer bias ``ba``).
    """
    qm = np.empty(4)
    if mid:
        sgn = 1.0 if (q_start[0] * q_end[0] + q_start[1] * q_end[1] + q_start[2] * q_end[2]
                      + q_start[3] * q_end[3]) >= 0.0 else -1.0
        for a in range(4):
            qm[a] = q_start[a] + sgn * q_end[a]
        nq = math.sqrt(qm[0] ** 2 + qm[1] ** 2 + qm[2] ** 2 + qm[3] ** 2)
        for a in range(4):
            qm[a] /= nq
    else:
        for a in range(4):
            qm[a] = q_start[a]
    dcm(qm, C)
    slow_couplings(pos[0], pos[2], v[0], v[1], F)
    for a in range(3):
        for b in range(3):
            F[6 + a, 9 + b] = -C[a, b]
            F[3 + a, 12 + b] = -C[a, b]
    fb = np.zeros(3)
    for kk in range(k_prev, k):
        for a in range(3):
            fb[a] += dv[kk, a]
    for a in range(3):
        fb[a] = fb[a] / T - ba[a]
    fn = C @ fb
    F[3, 7], F[3, 8], F[4, 6], F[4, 8], F[5, 6], F[5, 7] = fn[2], -fn[1], -fn[2], fn[0], fn[1], -fn[0]
    # np.eye(15) + F * T + 0.5 * (F @ F) * T * T, element by element in that order (loops compile faster
    # than the array expression; the product stays one BLAS call)
    FF = F @ F
    Phi = np.empty((15, 15))
    for a in range(15):
        for b in range(15):
            Phi[a, b] = ((1.0 if a == b else 0.0) + F[a, b] * T) + 0.5 * FF[a, b] * T * T
    return Phi


@njit(cache=True)
def sigma_points(q0, v0, pos0, bg0, ba0, L):
    """Merwe's sigma points about the state ``x0`` from ``L`` (n, n), the lower Cholesky factor of
    ``(n + lambda) P``: :func:`mwd.filters.sigma_deviations` and :func:`mwd.filters.boxplus` in one pass.

    Returns ``ok`` (False if ``L`` holds a value that is not finite), the deviations ``d`` (2n+1, n)
    (rows ``0``, ``+U_k``, ``-U_k`` with ``U = L^T``) and the states ``x0 [+] d_i``: ``q`` (2n+1, 4),
    ``v``, ``pos``, ``bg``, ``ba`` (2n+1, 3).
    """
    n = L.shape[0]
    ok = True
    d = np.empty((2 * n + 1, n))
    for j in range(n):
        d[0, j] = 0.0
    for k in range(n):
        for j in range(n):
            u = L[j, k]
            if not np.isfinite(u):
                ok = False
            d[1 + k, j] = u
            d[1 + n + k, j] = -u
    q, v, pos, bg, ba = boxplus_kernel(q0, v0, pos0, bg0, ba0, d)
    return ok, d, q, v, pos, bg, ba


@njit(cache=True)
def sigma_mean(q, v, pos, bg, ba, mean_d, Wc):
    """The mean of propagated sigma points and their deviations from it, as :meth:`mwd.filters.UKF` takes them.

    ``xbar = X_0 [+] mean_d`` (``mean_d`` (1, 15): the weighted mean of ``X_i [-] X_0``), the deviations
    ``r = X_i [-] xbar`` (m, 15) and ``r`` times each point's covariance weight ``Wc`` (m,).
    Returns ``xq`` (1, 4), ``xv``, ``xpos``, ``xbg``, ``xba`` (1, 3), ``r`` and ``r Wc``.
    """
    xq, xv, xpos, xbg, xba = boxplus_kernel(q[0], v[0], pos[0], bg[0], ba[0], mean_d)
    r = boxminus_kernel(q, v, pos, bg, ba, xq[0], xv[0], xpos[0], xbg[0], xba[0])
    rw = np.empty_like(r)
    for i in range(r.shape[0]):
        for j in range(r.shape[1]):
            rw[i, j] = r[i, j] * Wc[i]
    return xq, xv, xpos, xbg, xba, r, rw


# Element-wise helpers of the compiled filter loops: plain loops instead of slice assignments and array
# expressions, which numba types and lowers far more slowly (and with a shape-error message per assignment);
# the same values, bit for bit.

@njit(cache=True)
def set_vec(dst, src):
    """``dst[:] = src`` for 1-D arrays of one length."""
    for a in range(dst.shape[0]):
        dst[a] = src[a]


@njit(cache=True)
def set_mat(dst, src):
    """``dst[:, :] = src`` for 2-D arrays of one shape."""
    for a in range(dst.shape[0]):
        for b in range(dst.shape[1]):
            dst[a, b] = src[a, b]


@njit(cache=True)
def correct_state(q, v, pos, bg, ba, dx):
    """The one state ``q`` (1, 4), ``v``, ``pos``, ``bg``, ``ba`` (1, 3) moved by the error-state correction
    ``dx`` (1, >= 15) in place: :func:`boxplus_kernel` of the state."""
    qn, vn, pn, bgn, ban = boxplus_kernel(q[0], v[0], pos[0], bg[0], ba[0], dx)
    set_mat(q, qn)
    set_mat(v, vn)
    set_mat(pos, pn)
    set_mat(bg, bgn)
    set_mat(ba, ban)


@njit(cache=True)
def record_state(j, q, v, pos, bg, ba, P, out_q, out_v, out_pos, out_bg, out_ba, out_sigma):
    """Row ``j`` of the outputs: the one state's ``q``, ``v``, ``pos``, ``bg``, ``ba`` and the standard
    deviations of the first ``out_sigma.shape[1]`` states from the diagonal of ``P``."""
    set_vec(out_q[j], q[0])
    set_vec(out_v[j], v[0])
    set_vec(out_pos[j], pos[0])
    set_vec(out_bg[j], bg[0])
    set_vec(out_ba[j], ba[0])
    for a in range(out_sigma.shape[1]):
        out_sigma[j, a] = math.sqrt(P[a, a])


@njit(cache=True)
def stack_scratch(rows):
    """The work arrays of one epoch's stacked update, for update kinds of ``rows`` (K,) rows each.

    Returns the most rows an epoch can stack ``n_z`` (the sum of ``rows``), the present kinds and their row
    counts (K,) int64, the measurement vector and the diagonal of its noise (n_z,) and its angle flags
    (n_z,) bool (all False)."""
    n_z = 0
    for u in range(rows.shape[0]):
        n_z += rows[u]
    return (n_z, np.empty(rows.shape[0], np.int64), np.empty(rows.shape[0], np.int64), np.empty(n_z),
            np.empty(n_z), np.zeros(n_z, np.bool_))


@njit(cache=True)
def previous_increments(dtheta, dv, k, pdth, pdv):
    """The increments of sample ``k - 1`` into ``pdth[0]``, ``pdv[0]`` (zeros at ``k = 0``): the previous
    sample of the coning and sculling terms when one state is propagated from sample ``k``."""
    if k > 0:
        for a in range(3):
            pdth[0, a] = dtheta[k - 1, a]
            pdv[0, a] = dv[k - 1, a]
    else:
        for a in range(3):
            pdth[0, a] = 0.0
            pdv[0, a] = 0.0


@njit(cache=True)
def symmetrize(P):
    """``P[:, :] = 0.5 * (P + P.T)`` in place (the sum is the same in either order)."""
    n = P.shape[0]
    for a in range(n):
        for b in range(a, n):
            s = 0.5 * (P[a, b] + P[b, a])
            P[a, b] = s
            P[b, a] = s


@njit(cache=True)
def add_into(dst, A, B):
    """``dst[:, :] = A + B`` for 2-D arrays of one shape."""
    for a in range(dst.shape[0]):
        for b in range(dst.shape[1]):
            dst[a, b] = A[a, b] + B[a, b]


@njit(cache=True)
def _copy_finite(src, dst):
    """``dst[:, :] = src`` column by column, refusing a NaN or an infinity as numba's ``np.linalg.solve`` does."""
    for j in range(src.shape[1]):
        for i in range(src.shape[0]):
            x = src[i, j]
            if not np.isfinite(x):
                raise np.linalg.LinAlgError("Array must not contain infs or NaNs.")
            dst[i, j] = x


if _xgesv is not None:
    @njit(cache=True)
    def solve(a, b):
        """``np.linalg.solve(a, b)`` for ``a`` (n, n) and ``b`` (n, k) float64: LAPACK's ``dgesv`` on
        Fortran-ordered copies, the call numba's ``np.linalg.solve`` makes (so the same bits), without the
        shape-error and layout code that makes numba's version slow to compile. Returns (n, k), Fortran order.
        """
        n = a.shape[0]
        nrhs = b.shape[1]
        if a.shape[1] != n or b.shape[0] != n:
            raise ValueError("solve: a must be (n, n) and b (n, k)")
        acpy = np.empty((n, n)).T
        bcpy = np.empty((nrhs, n)).T
        _copy_finite(a, acpy)
        _copy_finite(b, bcpy)
        if n == 0:
            return bcpy
        ipiv = np.empty(n, dtype=_F_INT)
        r = _xgesv(_KIND_D, n, nrhs, acpy.ctypes, n, ipiv.ctypes, bcpy.ctypes, n)
        if r != 0:
            raise np.linalg.LinAlgError("Matrix is singular to machine precision.")
        _keep_alive(acpy, ipiv)
        return bcpy
else:
    @njit(cache=True)
    def solve(a, b):
        """``np.linalg.solve(a, b)`` (numba's)."""
        return np.linalg.solve(a, b)


@njit(cache=True)
def _keep_alive(a, b):
    """Uses the arrays after the LAPACK call (so that they are alive during it)."""
    return a.shape[0] + b.shape[0]
