"""The error-state EKF of :mod:`mwd.filters` as one compiled loop over the filter epochs.

The same filter, step for step, as :class:`mwd.filters.EKF` driven by
:func:`mwd.filters.run_filter` - prediction by the mechanization, the
transition matrix with the mid-cycle (or start-of-cycle) attitude, the
stacked measurements of :func:`mwd.filters.epoch_updates` in the same order,
their Jacobians by the same central differences, the Joseph update - without
the Python interpreter between epochs. The tests run both on the same data
and compare. Nothing here is public API.
"""

import math

import numpy as np
from numba import njit

from ._fast import _propagate_state, _ratio_factor, boxplus_kernel, dcm, gravity, local_nev, nav_rates, radii
from ._fast import tool_angles as _inc_azi_tf

#: update kinds, in the order :func:`mwd.filters.epoch_updates` stacks them
KINDS = ("velocity", "cupt", "zupt", "station", "heading")
_VEL, _CUPT, _ZUPT, _STATION, _HEADING = 0, 1, 2, 3, 4
_TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def _wrap(a):
    return math.pi - ((math.pi - a) % _TWO_PI)


@njit(cache=True, inline="always")
def _dogleg(i1, a1, i2, a2):
    s = math.sin(0.5 * (i2 - i1)) ** 2 + math.sin(i1) * math.sin(i2) * math.sin(0.5 * (a2 - a1)) ** 2
    s = min(max(s, 0.0), 1.0)
    return 2.0 * math.asin(math.sqrt(s))


@njit(cache=True)
def _cholesky(A, L):
    """Lower Cholesky factor of ``A`` into ``L``; False if ``A`` is not positive definite."""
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
def _eval(kinds, nrow, bearing, qX, vX, pX, i, r0, Cen, aux, Zi, C, tmp):
    """The stacked measurement model at state ``i`` of a batch, into ``Zi``."""
    r = 0
    for u in range(nrow.shape[0]):
        kind = kinds[u]
        if kind == _VEL:
            dcm(qX[i], C)
            if nrow[u] == 3:  # body-frame velocity C_nb v_n
                for a in range(3):
                    Zi[r + a] = C[0, a] * vX[i, 0] + C[1, a] * vX[i, 1] + C[2, a] * vX[i, 2]
            else:
                Zi[r] = math.sqrt(vX[i, 0] ** 2 + vX[i, 1] ** 2 + vX[i, 2] ** 2)
        elif kind == _ZUPT:
            for a in range(3):
                Zi[r + a] = vX[i, a]
        elif kind == _STATION:
            local_nev(pX[i, 0], pX[i, 1], pX[i, 2], r0, Cen, tmp)
            for a in range(3):
                Zi[r + a] = tmp[a]
        elif kind == _HEADING:
            inc, azi, tf = _inc_azi_tf(qX[i], C)
            Zi[r] = (azi + tf) % _TWO_PI if bearing else azi
        else:  # CUPT: position minus MCM from the last station with the state's own inclination/azimuth
            inc1, azi1, d_md = aux[0], aux[1], aux[2]
            inc, azi, tf = _inc_azi_tf(qX[i], C)
            b = _dogleg(inc1, azi1, inc, azi)
            f = 0.5 * d_md * _ratio_factor(b)
            local_nev(pX[i, 0], pX[i, 1], pX[i, 2], r0, Cen, tmp)
            t2 = (math.sin(inc) * math.cos(azi), math.sin(inc) * math.sin(azi), math.cos(inc))
            for a in range(3):
                Zi[r + a] = tmp[a] - (aux[3 + a] + f * (aux[6 + a] + t2[a]))
        r += nrow[u]


@njit(cache=True)
def ekf_run(q, v, pos, bg, ba, P, dtheta, dv, dt, k_start,
            ep_k, ep_drilling, ep_md_ok, ep_speed, ep_md, ep_station, ep_fix, ep_heading, ep_bearing,
            st_md, st_pos, st_sigma, st_inc, st_azi,
            vector_form, cupt, sig_long, sig_lat, zupt_sigma, heading_sigma, md_sigma, pos_floor,
            qdiag, jac_deltas, jac_step, r0, Cen, mid,
            out_q, out_v, out_pos, out_bg, out_ba, out_sigma, counts):
    """Run the EKF over epochs ``ep_*`` from state (q, v, pos, bg, ba) (1, .) and covariance P, in place.

    Returns ``(-1, 0)`` on success, or ``(epoch, stage)`` where the
    covariance stopped being positive definite: stage 0 the innovation
    covariance of the epoch's update, 1 the covariance after it.
    """
    n_ep = ep_k.shape[0]
    N = 15
    I15 = np.eye(N)
    pdth = np.zeros((1, 3))
    pdv = np.zeros((1, 3))
    wie = np.empty(3)
    wen = np.empty(3)
    C = np.empty((3, 3))
    tmp = np.empty(3)
    F = np.zeros((N, N))
    kinds = np.empty(5, np.int64)
    nrow = np.empty(5, np.int64)
    z = np.empty(13)
    Rd = np.empty(13)
    ang = np.zeros(13, np.bool_)
    aux = np.empty(9)
    Z = np.empty((2 * N + 1, 13))
    L = np.empty((13, 13))
    LP = np.empty((N, N))
    k_prev = k_start
    for j in range(n_ep):
        k = ep_k[j]
        # ---- prediction
        if k_prev > 0:
            for a in range(3):
                pdth[0, a] = dtheta[k_prev - 1, a]
                pdv[0, a] = dv[k_prev - 1, a]
        else:
            pdth[:] = 0.0
            pdv[:] = 0.0
        T = dt * (k - k_prev)
        q_start = q[0].copy()
        _propagate_state(0, q, v, pos, pdth, pdv, dtheta[k_prev:k], dv[k_prev:k], dt, bg, ba)
        qm = np.empty(4)
        if mid:
            sgn = 1.0 if (q_start[0] * q[0, 0] + q_start[1] * q[0, 1] + q_start[2] * q[0, 2]
                          + q_start[3] * q[0, 3]) >= 0.0 else -1.0
            for a in range(4):
                qm[a] = q_start[a] + sgn * q[0, a]
            nq = math.sqrt(qm[0] ** 2 + qm[1] ** 2 + qm[2] ** 2 + qm[3] ** 2)
            for a in range(4):
                qm[a] /= nq
        else:
            qm[:] = q_start
        dcm(qm, C)
        lat, h = pos[0, 0], pos[0, 2]
        RM, RN = radii(lat)
        nav_rates(lat, h, v[0, 0], v[0, 1], wie, wen)
        g = gravity(lat, h)
        F[:] = 0.0
        for a in range(3):
            F[a, 3 + a] = 1.0
        w2 = 2.0 * wie + wen
        F[3, 4], F[3, 5], F[4, 3], F[4, 5], F[5, 3], F[5, 4] = w2[2], -w2[1], -w2[2], w2[0], w2[1], -w2[0]
        F[5, 2] = 2.0 * g / math.sqrt(RM * RN)
        w1 = wie + wen
        F[6, 7], F[6, 8], F[7, 6], F[7, 8], F[8, 6], F[8, 7] = w1[2], -w1[1], -w1[2], w1[0], w1[1], -w1[0]
        F[6, 4] = 1.0 / (RM + h)
        F[7, 3] = -1.0 / (RN + h)
        F[8, 3] = -math.tan(lat) / (RN + h)
        for a in range(3):
            for b in range(3):
                F[6 + a, 9 + b] = -C[a, b]
                F[3 + a, 12 + b] = -C[a, b]
        fb = np.zeros(3)
        for kk in range(k_prev, k):
            for a in range(3):
                fb[a] += dv[kk, a]
        for a in range(3):
            fb[a] = fb[a] / T - ba[0, a]
        fn = C @ fb
        F[3, 7], F[3, 8], F[4, 6], F[4, 8], F[5, 6], F[5, 7] = fn[2], -fn[1], -fn[2], fn[0], fn[1], -fn[0]
        Phi = I15 + F * T + 0.5 * (F @ F) * T * T
        P[:, :] = Phi @ P @ Phi.T
        for a in range(N):
            P[a, a] += qdiag[a] * T
        P[:, :] = 0.5 * (P + P.T)
        k_prev = k
        # ---- the epoch's updates, stacked as in filters.epoch_updates
        nu_ = 0
        m = 0
        bearing = False
        if ep_drilling[j]:
            if ep_md_ok[j]:
                if vector_form:
                    kinds[nu_], nrow[nu_] = _VEL, 3
                    z[m], z[m + 1], z[m + 2] = 0.0, ep_speed[j], 0.0
                    Rd[m], Rd[m + 1], Rd[m + 2] = sig_lat ** 2, sig_long ** 2, sig_lat ** 2
                    m += 3
                else:
                    kinds[nu_], nrow[nu_] = _VEL, 1
                    z[m], Rd[m] = ep_speed[j], sig_long ** 2
                    m += 1
                nu_ += 1
                if cupt:
                    s = ep_station[j]
                    inc1, azi1 = st_inc[s], st_azi[s]
                    inc2, azi2, _ = _inc_azi_tf(q[0], C)
                    beta = _dogleg(inc1, azi1, inc2, azi2)
                    rf = 0.5 * _ratio_factor(beta)
                    t1 = (math.sin(inc1) * math.cos(azi1), math.sin(inc1) * math.sin(azi1), math.cos(inc1))
                    t2 = (math.sin(inc2) * math.cos(azi2), math.sin(inc2) * math.sin(azi2), math.cos(inc2))
                    aux[0], aux[1], aux[2] = inc1, azi1, ep_md[j] - st_md[s]
                    for a in range(3):
                        aux[3 + a] = st_pos[s, a]
                        aux[6 + a] = t1[a]
                        sig2 = (rf * (t1[a] + t2[a]) * md_sigma) ** 2 + pos_floor ** 2
                        z[m + a] = 0.0
                        Rd[m + a] = sig2 + st_sigma[s, a] ** 2
                    kinds[nu_], nrow[nu_] = _CUPT, 3
                    nu_ += 1
                    m += 3
        else:
            kinds[nu_], nrow[nu_] = _ZUPT, 3
            for a in range(3):
                z[m + a], Rd[m + a] = 0.0, zupt_sigma ** 2
            nu_ += 1
            m += 3
            s = ep_fix[j]
            if s >= 0:
                kinds[nu_], nrow[nu_] = _STATION, 3
                for a in range(3):
                    z[m + a], Rd[m + a] = st_pos[s, a], st_sigma[s, a] ** 2
                nu_ += 1
                m += 3
            if not math.isnan(ep_heading[j]):
                kinds[nu_], nrow[nu_] = _HEADING, 1
                z[m], Rd[m] = ep_heading[j], heading_sigma ** 2
                bearing = ep_bearing[j]
                nu_ += 1
                m += 1
        if nu_ > 0:
            for u in range(nu_):
                counts[kinds[u]] += 1
            r = 0
            for u in range(nu_):
                for a in range(nrow[u]):
                    ang[r + a] = kinds[u] == _HEADING
                r += nrow[u]
            qX, vX, pX, bgX, baX = boxplus_kernel(q[0], v[0], pos[0], bg[0], ba[0], jac_deltas)
            for i in range(2 * N + 1):
                _eval(kinds[:nu_], nrow[:nu_], bearing, qX, vX, pX, i, r0, Cen, aux, Z[i], C, tmp)
            H = np.empty((m, N))
            for a in range(m):
                for b in range(N):
                    d = Z[1 + b, a] - Z[1 + N + b, a]
                    if ang[a]:
                        d = _wrap(d)
                    H[a, b] = d / (2.0 * jac_step[b])
            nu = np.empty(m)
            for a in range(m):
                nu[a] = z[a] - Z[0, a]
                if ang[a]:
                    nu[a] = _wrap(nu[a])
            PHt = P @ H.T
            S = H @ PHt
            for a in range(m):
                S[a, a] += Rd[a]
            Lm = L[:m, :m]
            if not _cholesky(S, Lm):
                return j, 0
            # K = P H^T S^-1, from S = L L^T
            Kt = np.linalg.solve(Lm, PHt.T)
            Kt = np.linalg.solve(Lm.T, Kt)
            K = Kt.T.copy()
            dx = (K @ nu).reshape(1, N)
            qn, vn, pn, bgn, ban = boxplus_kernel(q[0], v[0], pos[0], bg[0], ba[0], dx)
            q[:], v[:], pos[:], bg[:], ba[:] = qn, vn, pn, bgn, ban
            IKH = I15 - K @ H
            KR = K.copy()
            for b in range(m):
                for a in range(N):
                    KR[a, b] *= Rd[b]
            P[:, :] = IKH @ P @ IKH.T + KR @ K.T
            P[:, :] = 0.5 * (P + P.T)
            if not _cholesky(P, LP):
                return j, 1
        out_q[j] = q[0]
        out_v[j] = v[0]
        out_pos[j] = pos[0]
        out_bg[j] = bg[0]
        out_ba[j] = ba[0]
        for a in range(N):
            out_sigma[j, a] = math.sqrt(P[a, a])
    return -1, 0
