"""The error-state EKF of :mod:`mwd.filters` as one compiled loop over the filter epochs.

The same filter, step for step, as :class:`mwd.filters.EKF` driven by
:func:`mwd.filters.run_filter` - prediction by the mechanization, the
transition matrix with the mid-cycle (or start-of-cycle) attitude, the
stacked measurements of the epoch in the order of :data:`mwd.updates.KINDS`,
their Jacobians by the same central differences, the Joseph update - without
the Python interpreter between epochs. The measurements come as the tables
of :func:`mwd.updates.tabulate`, their models and noise through the compiled
dispatch of :mod:`mwd.updates`; nothing here knows a kind by name. The tests
run both on the same data and compare. Nothing here is public API.

numba caches a compiled function by its own source file only, while the
loop inlines the kernels of :mod:`mwd.updates` and :mod:`mwd._kernels`;
:mod:`mwd._kernels` drops the package's numba caches when any of those
sources changed (see ``_kernels._SOURCES``).
"""

import math

import numpy as np
from numba import njit

from ._kernels.filters import boxplus_kernel
from ._kernels.filters import cholesky as _cholesky
from ._kernels.filters import add_into, error_transition, previous_increments, set_mat, set_vec, solve
from ._kernels.filters import correct_state, record_state, stack_scratch, symmetrize
from ._kernels.strapdown import propagate_batch_serial
from ._kernels.units import wrap_pi as _wrap
from .updates import compiled_model, stack_epoch


@njit(cache=True)
def ekf_run(q, v, pos, bg, ba, P, dtheta, dv, dt, k_start, ep_k, avail, tab_z, tab_r, tab_aux, rows, angles,
            qdiag, jac_deltas, jac_step, r0, Cen, mid, out_q, out_v, out_pos, out_bg, out_ba, out_sigma, counts,
            out_nis, out_cov, pred_q, pred_v, pred_pos, pred_bg, pred_ba, pred_P, pred_phi, infl, gate, gate_infl,
            max_consecutive, in_a_row, out_rej, aug_x, aug_g, aug_tau, aug_sigma, aug_reset, out_aug):
    """Run the EKF over epochs ``ep_k`` from state (q, v, pos, bg, ba) (1, .) and covariance P, in place.

    ``avail``, ``tab_z``, ``tab_r``, ``tab_aux``, ``rows``, ``angles``: the
    :class:`mwd.updates.EpochTable` of the epochs. ``out_nis`` (n, K): the NIS
    of each kind's block of the stacked innovation (left as it is where the
    kind had no update); ``out_cov`` (n, 15, 15) the covariance after each
    epoch, or (0, 15, 15) for none. ``pred_q`` ... ``pred_ba`` (n, .), ``pred_P``
    and ``pred_phi`` (n, 15, 15): the predicted state and covariance of each
    epoch and the transition matrix of its prediction, for the smoother (or
    arrays of 0 rows for none). Shock recovery (:mod:`mwd.shocks`):
    ``infl`` (n, 15) variances added after each epoch's prediction, or
    (0, 15) for none; ``gate`` (K,) NIS thresholds per kind (``inf``: none):
    a kind whose block of the innovation exceeds its threshold is dropped
    from the epoch's update and marked in ``out_rej`` (n, K), and
    ``gate_infl`` (15,) is added after the next epoch's prediction; a kind
    rejected at ``max_consecutive`` epochs in a row passes at the next
    (``in_a_row`` (K,), the running counts, carried between calls). Returns ``(-1, 0)`` on
    success, or ``(epoch, stage)`` where the covariance stopped being
    positive definite: stage 0 the innovation covariance of the epoch's
    update, 1 the covariance after it.

    The ``A`` augmented states (:class:`mwd.filters.Augmentation`; ``A`` = 0: none): ``P`` is
    (15 + A, 15 + A), ``aug_x`` (A,) their estimates (updated in place), ``aug_g`` (n, K, MAX_ROWS, A)
    the sensitivities of :func:`mwd.filters.augmented_table` (or (0, K, MAX_ROWS, 0)), ``aug_tau``
    and ``aug_sigma`` (A,) their correlation times (s, ``inf``: a random constant) and standard
    deviations, ``aug_reset`` (n, A) the epochs at which each starts anew (or (0, 0)), and
    ``out_aug`` (n, 2A) receives their estimates and standard deviations after each epoch;
    ``out_cov`` and ``pred_*`` are then (15 + A) square.
    """
    n_ep = ep_k.shape[0]
    NX = 15
    N = P.shape[0]
    NA = aug_x.shape[0]
    aug = NA > 0
    resets = aug_reset.shape[0] > 0
    I15 = np.eye(N)
    Phi_aug = np.eye(N)
    fac = np.ones(NA)
    pdth = np.zeros((1, 3))
    pdv = np.zeros((1, 3))
    C = np.empty((3, 3))
    tmp = np.empty(3)
    F = np.zeros((NX, NX))
    n_z, kinds, nrow, z, Rd, ang = stack_scratch(rows)
    Z = np.empty((2 * NX + 1, n_z))
    g = np.zeros((n_z, NA))
    L = np.empty((n_z, n_z))
    LP = np.empty((N, N))
    k_prev = k_start
    pending = False
    for j in range(n_ep):
        k = ep_k[j]
        # ---- prediction
        previous_increments(dtheta, dv, k_prev, pdth, pdv)
        T = dt * (k - k_prev)
        q_start = q[0].copy()
        # the one state, by the UKF's own compiled propagation (numba compiles the mechanization once for both)
        propagate_batch_serial(q, v, pos, pdth, pdv, dtheta[k_prev:k], dv[k_prev:k], dt, bg, ba)
        Phi = error_transition(q_start, q[0], mid, pos[0], v[0], ba[0], dv, k_prev, k, T, F, C)
        if aug:
            for a in range(NX):
                for b in range(NX):
                    Phi_aug[a, b] = Phi[a, b]
            for s in range(NA):
                f = 0.0 if (resets and aug_reset[j, s]) else math.exp(-T / aug_tau[s])
                fac[s] = f
                Phi_aug[NX + s, NX + s] = f
                aug_x[s] *= f
            Phi = Phi_aug
            set_mat(P, Phi @ P @ Phi.T)
            for s in range(NA):
                P[NX + s, NX + s] += aug_sigma[s] ** 2 * (1.0 - fac[s] * fac[s])
        else:
            set_mat(P, Phi @ P @ Phi.T)
        for a in range(NX):
            P[a, a] += qdiag[a] * T
        if infl.shape[0] > 0:
            for a in range(NX):
                P[a, a] += infl[j, a]
        if pending:
            for a in range(NX):
                P[a, a] += gate_infl[a]
            pending = False
        symmetrize(P)
        k_prev = k
        if pred_P.shape[0] > 0:
            set_vec(pred_q[j], q[0])
            set_vec(pred_v[j], v[0])
            set_vec(pred_pos[j], pos[0])
            set_vec(pred_bg[j], bg[0])
            set_vec(pred_ba[j], ba[0])
            set_mat(pred_P[j], P)
            set_mat(pred_phi[j], Phi)
        # ---- the epoch's updates, stacked in the order of the kinds
        nu_, m = stack_epoch(j, q[0], avail, rows, tab_z, tab_r, tab_aux, angles, z, Rd, ang, kinds, nrow, counts, C)
        if nu_ > 0:
            qX, vX, pX, bgX, baX = boxplus_kernel(q[0], v[0], pos[0], bg[0], ba[0], jac_deltas)
            for i in range(2 * NX + 1):
                r = np.int64(0)  # not the literal 0, for which numba would compile compiled_model once more
                for u in range(nu_):
                    c = kinds[u]
                    compiled_model(c, qX[i], vX[i], pX[i], tab_aux[j, c], r0, Cen, Z[i], r, nrow[u], C, tmp)
                    r += nrow[u]
            H = np.empty((m, N))
            for a in range(m):
                for b in range(NX):
                    d = Z[1 + b, a] - Z[1 + NX + b, a]
                    if ang[a]:
                        d = _wrap(d)
                    H[a, b] = d / (2.0 * jac_step[b])
            if aug:  # the augmented states' columns: the kinds' sensitivities
                r = 0
                for u in range(nu_):
                    for a in range(nrow[u]):
                        for s in range(NA):
                            g[r + a, s] = aug_g[j, kinds[u], a, s]
                    r += nrow[u]
                for a in range(m):
                    for s in range(NA):
                        H[a, NX + s] = g[a, s]
            nu = np.empty(m)
            for a in range(m):
                nu[a] = z[a] - Z[0, a]
                if aug:
                    for s in range(NA):
                        nu[a] -= g[a, s] * aug_x[s]
                if ang[a]:
                    nu[a] = _wrap(nu[a])
            PHt = P @ H.T
            S = H @ PHt
            for a in range(m):
                S[a, a] += Rd[a]
            Lm = L[:m, :m]
            if not _cholesky(S, Lm):
                return j, 0
            r = 0
            n_rej = 0
            keep = np.empty(m, np.int64)
            mk = 0
            for u in range(nu_):
                nr = nrow[u]
                vk = nu[r:r + nr].copy()
                # as np.linalg.solve(Sk, vk): the same LAPACK call
                nis_u = vk @ solve(S[r:r + nr, r:r + nr], vk.reshape(1, nr).T)[:, 0].copy()
                out_nis[j, kinds[u]] = nis_u
                if nis_u > gate[kinds[u]] and in_a_row[kinds[u]] < max_consecutive:
                    out_rej[j, kinds[u]] = True
                    counts[kinds[u]] -= 1
                    n_rej += 1
                    pending = True
                    in_a_row[kinds[u]] += 1
                else:
                    in_a_row[kinds[u]] = 0
                    for a in range(nr):
                        keep[mk] = r + a
                        mk += 1
                r += nr
            Rk = Rd[:m].copy()
            if n_rej > 0:  # the epoch's update without the rejected kinds (the kept rows, in order)
                Hk = np.empty((mk, N))
                nuk = np.empty(mk)
                Rkk = np.empty(mk)
                for a in range(mk):
                    for b in range(N):
                        Hk[a, b] = H[keep[a], b]
                    nuk[a] = nu[keep[a]]
                    Rkk[a] = Rk[keep[a]]
                H, nu, Rk = Hk, nuk, Rkk
                m = mk
                PHt = P @ H.T
                S = H @ PHt
                for a in range(m):
                    S[a, a] += Rk[a]
                Lm = L[:m, :m]
                if m > 0 and not _cholesky(S, Lm):
                    return j, 0
            if m > 0:
                # K = P H^T S^-1, from S = L L^T
                Kt = solve(Lm, PHt.T)
                Kt = solve(Lm.T, Kt)
                K = Kt.T.copy()
                dx = (K @ nu).reshape(1, N)
                correct_state(q, v, pos, bg, ba, dx)
                if aug:
                    for s in range(NA):
                        aug_x[s] += dx[0, NX + s]
                KH = K @ H
                IKH = np.empty((N, N))
                for a in range(N):
                    for b in range(N):
                        IKH[a, b] = I15[a, b] - KH[a, b]
                KR = K.copy()
                for b in range(m):
                    for a in range(N):
                        KR[a, b] *= Rk[b]
                add_into(P, IKH @ P @ IKH.T, KR @ K.T)
                symmetrize(P)
                if not _cholesky(P, LP[:N, :N]):  # the layout of the other call: one compiled cholesky
                    return j, 1
        record_state(j, q, v, pos, bg, ba, P, out_q, out_v, out_pos, out_bg, out_ba, out_sigma)
        if aug:
            for s in range(NA):
                out_aug[j, s] = aug_x[s]
                out_aug[j, NA + s] = math.sqrt(P[NX + s, NX + s])
        if out_cov.shape[0] > 0:
            set_mat(out_cov[j], P)
    return -1, 0
