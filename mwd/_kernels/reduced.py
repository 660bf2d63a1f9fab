"""The reduced-cost UKFs of :mod:`mwd.reduced` as one compiled loop over the filter epochs.

Both variants propagate the mean alone through the 100 Hz mechanization
and apply the epoch's stacked measurements with the full UKF's unscented
update (31 sigma points drawn from the predicted covariance, the compiled
measurement models of :mod:`mwd.updates`). They differ in how the
covariance crosses the epoch:

* ``PREINTEGRATED``: 31 sigma points drawn at the start of the epoch cross it
  in one step, through the epoch's pre-integrated rotation, velocity and
  position increments (and their bias Jacobians) computed once along the
  mean; the attitude of each sigma point enters exactly (rotation matrices),
  the slow couplings (Earth and transport rate, the vertical gravity
  gradient) linearly.
* ``LINEAR``: the transition matrix of the EKF (:mod:`mwd._ekf`, mid-cycle
  attitude), ``P = Phi P Phi^T + Q``.

The equations are written out in :mod:`mwd.reduced`. Nothing here is public API.
"""

import math

import numpy as np
from numba import njit

from ..updates import compiled_model, stack_epoch
from .attitude import dcm, q_rotvec, qmul
from .earth import gravity
from .filters import boxminus_kernel, boxplus_kernel, cholesky, error_transition, set_mat, slow_couplings
from .filters import correct_state, previous_increments, record_state, solve, stack_scratch, symmetrize
from .strapdown import propagate_batch_serial
from .units import wrap_pi as _wrap

PREINTEGRATED = 0
LINEAR = 1
N = 15


@njit(cache=True)
def sigma_deviations(P, scale, L, D):
    """Merwe's sigma-point deviations into ``D`` (2n+1, n): rows 0, +L[:, k], -L[:, k] with ``L L^T = scale P``.

    :func:`mwd.filters.sigma_deviations` with ``scale = n + lambda``. False if ``scale P`` is not
    positive definite.
    """
    n = P.shape[0]
    sP = np.empty((n, n))
    for a in range(n):
        for b in range(n):
            sP[a, b] = scale * P[a, b]
    if not cholesky(sP, L[:n, :n]):  # the layout of the other calls: one compiled cholesky
        return False
    for a in range(n):
        D[0, a] = 0.0
    for k in range(n):
        for a in range(n):
            D[1 + k, a] = L[a, k]
            D[1 + n + k, a] = -L[a, k]
    return True


@njit(cache=True)
def unscented_update(P, D, Z, Wm, Wc, z, Rd, ang, m, L):
    """The UKF update of :func:`mwd.filters.unscented_update` on the first ``m`` measurement rows.

    ``D`` (2n+1, n) sigma-point deviations, ``Z`` (2n+1, >= m) the models at the sigma points,
    ``z`` the measurements, ``Rd`` their variances, ``ang`` the angle rows; ``L`` (>= m, >= m)
    scratch. Returns ``(ok, dx, P_new, nu, Pzz)``; ``ok`` False when ``Pzz`` is not positive definite.
    """
    ns = D.shape[0]
    zbar = np.zeros(m)
    for a in range(m):
        if ang[a]:
            s = 0.0
            for i in range(ns):
                s += Wm[i] * _wrap(Z[i, a] - Z[0, a])
            zbar[a] = Z[0, a] + s
        else:
            s = 0.0
            for i in range(ns):
                s += Wm[i] * Z[i, a]
            zbar[a] = s
    dz = np.empty((ns, m))
    for i in range(ns):
        for a in range(m):
            e = Z[i, a] - zbar[a]
            dz[i, a] = _wrap(e) if ang[a] else e
    wdz = np.empty((ns, m))
    for i in range(ns):
        for a in range(m):
            wdz[i, a] = dz[i, a] * Wc[i]
    Pzz = wdz.T @ dz
    for a in range(m):
        Pzz[a, a] += Rd[a]
    Pxz = D.T @ wdz
    nu = np.empty(m)
    for a in range(m):
        e = z[a] - zbar[a]
        nu[a] = _wrap(e) if ang[a] else e
    Lm = L[:m, :m]
    if not cholesky(Pzz, Lm):
        return False, np.zeros(P.shape[0]), P, nu, Pzz
    Kt = solve(Lm, Pxz.T)
    Kt = solve(Lm.T, Kt)
    K = Kt.T.copy()
    KPK = K @ Pzz @ K.T
    n = P.shape[0]
    Pn = np.empty((n, n))
    for a in range(n):
        for b in range(n):
            Pn[a, b] = P[a, b] - KPK[a, b]
    symmetrize(Pn)
    return True, K @ nu, Pn, nu, Pzz


@njit(cache=True)
def preintegrate(bg, ba, dtheta, dv, dt, pdth):
    """The epoch's increments in the body frame at its start, along the mean, and their bias Jacobians.

    With the bias-corrected increments ``w_k = dtheta_k - b_g dt``, ``u_k = dv_k - b_a dt``, the
    rotation ``R_k`` from the body at sample ``k`` to the body at the start (``R_0 = I``,
    ``R_{k+1} = R_k Exp(w_k)`` with the mechanization's coning term; ``pdth`` the increment before
    the epoch) and ``f_k = R_k (u_k + w_k x u_k / 2)``: ``dV = sum f_k``, ``dP = sum (dV_k + f_k / 2) dt`` (``dV_k``
    the sum before ``k``), and for a gyro-bias change ``db_g`` and accelerometer-bias change ``db_a``
    (first order, Forster et al. 2017, in the start frame): attitude ``J_R db_g`` with
    ``J_R = -dt sum R_k``, velocity ``J_Vg db_g + J_R db_a`` with ``J_Vg = -sum [f_k x] J_R,k``,
    position the sums of those over dt (``J_Pg``, ``J_Pa``).

    Returns ``dV``, ``dP`` (3,), ``J_R``, ``J_Vg``, ``J_Pg``, ``J_Pa`` (3, 3).
    """
    r = np.array([1.0, 0.0, 0.0, 0.0])
    qa = np.empty(4)
    qb = np.empty(4)
    R = np.empty((3, 3))
    dV = np.zeros(3)
    dP = np.zeros(3)
    JR = np.zeros((3, 3))
    JVg = np.zeros((3, 3))
    JPg = np.zeros((3, 3))
    JPa = np.zeros((3, 3))
    f = np.empty(3)
    w = np.empty(3)
    u = np.empty(3)
    p0, p1, p2 = pdth[0], pdth[1], pdth[2]
    for k in range(dtheta.shape[0]):
        for a in range(3):
            w[a] = dtheta[k, a] - bg[a] * dt
            u[a] = dv[k, a] - ba[a] * dt
        dcm(r, R)
        # the sample's velocity increment with the rotation during the sample (the mechanization's
        # 0.5 dtheta x dv), resolved at the start of the sample
        s0 = u[0] + 0.5 * (w[1] * u[2] - w[2] * u[1])
        s1 = u[1] + 0.5 * (w[2] * u[0] - w[0] * u[2])
        s2 = u[2] + 0.5 * (w[0] * u[1] - w[1] * u[0])
        for a in range(3):
            f[a] = R[a, 0] * s0 + R[a, 1] * s1 + R[a, 2] * s2
        for a in range(3):
            # position first (velocity before this sample plus half of its increment)
            dP[a] += (dV[a] + 0.5 * f[a]) * dt
            for b in range(3):
                JPg[a, b] += JVg[a, b] * dt
                JPa[a, b] += JR[a, b] * dt
        for b in range(3):
            # J_Vg -= [f x] J_R
            JVg[0, b] -= -f[2] * JR[1, b] + f[1] * JR[2, b]
            JVg[1, b] -= f[2] * JR[0, b] - f[0] * JR[2, b]
            JVg[2, b] -= -f[1] * JR[0, b] + f[0] * JR[1, b]
        for a in range(3):
            dV[a] += f[a]
            for b in range(3):
                JR[a, b] -= R[a, b] * dt
        c0 = w[0] + (p1 * w[2] - p2 * w[1]) / 12.0
        c1 = w[1] + (p2 * w[0] - p0 * w[2]) / 12.0
        c2 = w[2] + (p0 * w[1] - p1 * w[0]) / 12.0
        q_rotvec(c0, c1, c2, qa)
        qmul(r, qa, qb)
        n = math.sqrt(qb[0] ** 2 + qb[1] ** 2 + qb[2] ** 2 + qb[3] ** 2)
        for a in range(4):
            r[a] = qb[a] / n
        p0, p1, p2 = w[0], w[1], w[2]
    return dV, dP, JR, JVg, JPg, JPa


@njit(cache=True)
def propagate_deviations(D, q0, dV, dP, JR, JVg, JPg, JPa, Fs, T, out):
    """The error-state deviations ``D`` (m, 15) at the start of the epoch carried to its end, into ``out``.

    For a deviation (dp, dv, phi, db_g, db_a) about the mean whose attitude at the start is
    ``C_0`` (body to ENU, from ``q0``): the sigma point's attitude is ``Exp(phi) C_0``, so its
    velocity gains ``Exp(phi) C_0 (dV + J_Vg db_g + J_R db_a)`` where the mean gains ``C_0 dV``
    (likewise the position with ``dP``, ``J_Pg``, ``J_Pa``), and its attitude error at the end is
    ``Log(Exp(phi) Exp(C_0 J_R db_g))``. The slow couplings ``Fs`` (15, 15) act linearly over ``T``.
    """
    C0 = np.empty((3, 3))
    dcm(q0, C0)
    Ci = np.empty((3, 3))
    qp = np.empty(4)
    qg = np.empty(4)
    qe = np.empty(4)
    qi = np.empty(4)
    a3 = np.empty(3)
    b3 = np.empty(3)
    g3 = np.empty(3)
    C0dV = C0 @ dV
    C0dP = C0 @ dP
    C0JR = C0 @ JR
    m = D.shape[0]
    lin = np.empty(15)
    for i in range(m):
        d = D[i]
        for a in range(3, 9):
            s = 0.0
            for b in range(15):
                s += Fs[a, b] * d[b]
            lin[a] = s
        q_rotvec(d[6], d[7], d[8], qp)
        qmul(qp, q0, qi)
        dcm(qi, Ci)
        for a in range(3):
            a3[a] = dV[a]
            b3[a] = dP[a]
            g3[a] = 0.0
            for b in range(3):
                a3[a] += JVg[a, b] * d[9 + b] + JR[a, b] * d[12 + b]
                b3[a] += JPg[a, b] * d[9 + b] + JPa[a, b] * d[12 + b]
                g3[a] += C0JR[a, b] * d[9 + b]
        for a in range(3):
            cv = Ci[a, 0] * a3[0] + Ci[a, 1] * a3[1] + Ci[a, 2] * a3[2]
            cp = Ci[a, 0] * b3[0] + Ci[a, 1] * b3[1] + Ci[a, 2] * b3[2]
            out[i, a] = d[a] + d[3 + a] * T + (cp - C0dP[a])
            out[i, 3 + a] = d[3 + a] + (cv - C0dV[a]) + T * (lin[3 + a])
        for a in range(3):
            out[i, 9 + a] = d[9 + a]
            out[i, 12 + a] = d[12 + a]
        q_rotvec(g3[0], g3[1], g3[2], qg)
        qmul(qp, qg, qe)
        if qe[0] < 0.0:
            for a in range(4):
                qe[a] = -qe[a]
        s = math.sqrt(qe[1] * qe[1] + qe[2] * qe[2] + qe[3] * qe[3])
        k = 2.0 / qe[0] if s < 1e-12 else 2.0 * math.atan2(s, qe[0]) / s
        for a in range(3):
            out[i, 6 + a] = k * qe[1 + a] + T * lin[6 + a]


@njit(cache=True)
def reduced_run(mode, q, v, pos, bg, ba, P, dtheta, dv, dt, k_start, ep_k, avail, tab_z, tab_r, tab_aux, rows,
                angles, qdiag, Wm, Wc, scale, r0, Cen, out_q, out_v, out_pos, out_bg, out_ba, out_sigma, counts,
                out_nis, out_cov):
    """Run a reduced-cost UKF (``mode``: :data:`PREINTEGRATED` or :data:`LINEAR`) over epochs ``ep_k``, in place.

    Arguments as :func:`mwd._ekf.ekf_run`, with ``Wm``, ``Wc`` (31,) Merwe's weights and ``scale`` =
    n + lambda. Returns ``(-1, 0)`` on success or ``(epoch, stage)`` where the covariance stopped being
    positive definite: stage 0 before the prediction's sigma points, 1 before the update's, 2 the
    innovation covariance, 3 the covariance after the update.
    """
    n_ep = ep_k.shape[0]
    ns = 2 * N + 1
    pdth = np.zeros((1, 3))
    pdv = np.zeros((1, 3))
    C = np.empty((3, 3))
    tmp = np.empty(3)
    Fs = np.zeros((N, N))
    F = np.zeros((N, N))
    n_z, kinds, nrow, z, Rd, ang = stack_scratch(rows)
    Z = np.empty((ns, n_z))
    L = np.empty((N, N))
    Lz = np.empty((n_z, n_z))
    D = np.empty((ns, N))
    Dn = np.empty((ns, N))
    k_prev = k_start
    for j in range(n_ep):
        k = ep_k[j]
        previous_increments(dtheta, dv, k_prev, pdth, pdv)
        T = dt * (k - k_prev)
        q_start = q[0].copy()
        if mode == PREINTEGRATED:
            slow_couplings(pos[0, 0], pos[0, 2], v[0, 0], v[0, 1], Fs)
            if not sigma_deviations(P, scale, L, D):
                return j, 0
            dV, dP, JR, JVg, JPg, JPa = preintegrate(bg[0], ba[0], dtheta[k_prev:k], dv[k_prev:k], dt, pdth[0])
        # ---- the mean through the mechanization
        # the one state, by the UKF's own compiled propagation (numba compiles the mechanization once for both)
        propagate_batch_serial(q, v, pos, pdth, pdv, dtheta[k_prev:k], dv[k_prev:k], dt, bg, ba)
        if mode == PREINTEGRATED:
            propagate_deviations(D, q_start, dV, dP, JR, JVg, JPg, JPa, Fs, T, Dn)
            qX, vX, pX, bgX, baX = boxplus_kernel(q[0], v[0], pos[0], bg[0], ba[0], Dn)
            d0 = boxminus_kernel(qX, vX, pX, bgX, baX, qX[0], vX[0], pX[0], bgX[0], baX[0])
            md = (Wm.reshape(1, ns) @ d0)
            qm, vm, pm, bgm, bam = boxplus_kernel(qX[0], vX[0], pX[0], bgX[0], baX[0], md)
            r = boxminus_kernel(qX, vX, pX, bgX, baX, qm[0], vm[0], pm[0], bgm[0], bam[0])
            rw = np.empty((ns, N))
            for i in range(ns):
                for a in range(N):
                    rw[i, a] = r[i, a] * Wc[i]
            set_mat(P, rw.T @ r)
            set_mat(q, qm)
            set_mat(v, vm)
            set_mat(pos, pm)
            set_mat(bg, bgm)
            set_mat(ba, bam)
        else:
            # the EKF's transition matrix (mwd._ekf.ekf_run), at the propagated position and velocity
            # (np.bool_: the EKF's argument type, not the literal True, so that one compiled copy serves both)
            Phi = error_transition(q_start, q[0], np.bool_(True), pos[0], v[0], ba[0], dv, k_prev, k, T, F, C)
            set_mat(P, Phi @ P @ Phi.T)
        for a in range(N):
            P[a, a] += qdiag[a] * T
        symmetrize(P)
        k_prev = k
        # ---- the epoch's updates, stacked in the order of the kinds
        nu_, m = stack_epoch(j, q[0], avail, rows, tab_z, tab_r, tab_aux, angles, z, Rd, ang, kinds, nrow, counts, C)
        if nu_ > 0:
            if not sigma_deviations(P, scale, L, D):
                return j, 1
            qX, vX, pX, bgX, baX = boxplus_kernel(q[0], v[0], pos[0], bg[0], ba[0], D)
            for i in range(ns):
                rr = np.int64(0)  # not the literal 0, for which numba would compile compiled_model once more
                for u in range(nu_):
                    c = kinds[u]
                    compiled_model(c, qX[i], vX[i], pX[i], tab_aux[j, c], r0, Cen, Z[i], rr, nrow[u], C, tmp)
                    rr += nrow[u]
            ok, dx, Pn, nu, Pzz = unscented_update(P, D, Z, Wm, Wc, z, Rd, ang, m, Lz)
            if not ok:
                return j, 2
            rr = 0
            for u in range(nu_):
                nr = nrow[u]
                vk = nu[rr:rr + nr].copy()
                # as np.linalg.solve(Sk, vk): the same LAPACK call
                x = solve(Pzz[rr:rr + nr, rr:rr + nr], vk.reshape(1, nr).T)[:, 0].copy()
                out_nis[j, kinds[u]] = vk @ x
                rr += nr
            correct_state(q, v, pos, bg, ba, dx.reshape(1, N))
            set_mat(P, Pn)
            if not cholesky(P, L[:N, :N]):  # the layout of the other calls: one compiled cholesky
                return j, 3
        record_state(j, q, v, pos, bg, ba, P, out_q, out_v, out_pos, out_bg, out_ba, out_sigma)
        if out_cov.shape[0] > 0:
            set_mat(out_cov[j], P)
    return -1, 0
