r"""The definitive survey: a Rauch-Tung-Striebel smoother on the filter epochs (Rauch et al. 1965; Särkkä 2008).

The forward filters of :mod:`mwd.filters` give at each 1 Hz epoch ``k`` the
estimate from the data up to ``k``. The smoother gives the estimate from all
the data of the run, past and future, by one backward sweep over what the
forward pass kept (:func:`mwd.filters.run_filter` with ``smooth=True``):

* the predicted state :math:`\hat x_{k+1|k}` and covariance :math:`P_{k+1|k}`,
* the filtered state :math:`\hat x_{k|k}` and covariance :math:`P_{k|k}`,
* the link between the two epochs: for the EKF the one-epoch error-state
  transition :math:`\Phi_{k+1}` (the matrix its covariance prediction used);
  for the UKF the cross-covariance of the sigma points of the prediction,

  .. math::

     C_{k+1} = \sum_i W^c_i \, \delta_i \, (\mathcal X_i^{k+1} \boxminus \hat x_{k+1|k})^T,

  with :math:`\delta_i` the sigma-point deviations about :math:`\hat x_{k|k}`
  and :math:`\mathcal X_i^{k+1}` those points propagated through the
  mechanization (the unscented RTS smoother, Särkkä 2008).

With :math:`C_{k+1} = P_{k|k}\Phi_{k+1}^T` for the EKF, both smoothers are the
same recursion, from :math:`\hat x^s_{n-1} = \hat x_{n-1|n-1}`,
:math:`P^s_{n-1} = P_{n-1|n-1}` backwards:

.. math::

   G_k &= C_{k+1} P_{k+1|k}^{-1}, \\
   \hat x^s_k &= \hat x_{k|k} \boxplus
       G_k \left(\hat x^s_{k+1} \boxminus \hat x_{k+1|k}\right), \\
   P^s_k &= P_{k|k} + G_k \left(P^s_{k+1} - P_{k+1|k}\right) G_k^T .

The states are the full navigation states; :math:`\boxplus` and
:math:`\boxminus` are the filters' own (:func:`mwd.filters.boxplus`,
:func:`mwd.filters.boxminus`): the attitude is corrected multiplicatively, by
the rotation vector of the smoothed error about the filtered attitude, as the
forward filters correct it after an update. The smoothed covariance is that of
the error about the smoothed state, first order in the correction (the change
of the attitude error's frame by the correction itself is left out).

Why the epochs and not the IMU samples: between two epochs the forward
filter has no measurement, so its estimate in between is the prediction
from the last epoch; the smoother needs only what the forward pass computed
at the epochs, and the backward sweep never runs the mechanization again.
Its cost is one 15 x 15 solve per epoch; its memory three 15 x 15 matrices and
a predicted state per epoch (5.5 kB: 20 MB for an hour of 1 Hz epochs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: the two links between epochs: the EKF's transition matrix, the UKF's cross-covariance
LINKS = ("transition", "cross")


@dataclass
class ForwardMoments:
    """What the forward pass keeps for the smoother, at each of its ``n`` epochs (SI units).

    Attributes
    ----------
    link_kind : {"transition", "cross"}
        What ``link`` holds.
    q_pred, v_pred, pos_pred, bg_pred, ba_pred : arrays (n, 4), (n, 3) x 4
        The predicted state of each epoch, before its update (quaternion,
        ENU velocity, latitude/longitude (rad) and height (m), biases).
    P_pred : array (n, 15, 15)
        Its covariance.
    P_filt : array (n, 15, 15)
        The covariance after the epoch's update.
    link : array (n, 15, 15)
        ``transition``: the error-state transition from the epoch before to
        this one; ``cross``: the cross-covariance of the error at the epoch
        before with the predicted error at this one (row: the epoch before).
        Row 0 links the initial state and is not used.
    aug_pred : array (n, A) or None
        With ``A`` augmented states (:class:`mwd.filters.Augmentation`: the MD error,
        the interference): their predicted values at each epoch; the covariances are
        then (15 + A) square.
    """

    link_kind: str
    q_pred: np.ndarray
    v_pred: np.ndarray
    pos_pred: np.ndarray
    bg_pred: np.ndarray
    ba_pred: np.ndarray
    P_pred: np.ndarray
    P_filt: np.ndarray
    link: np.ndarray
    aug_pred: np.ndarray | None = None

    @classmethod
    def empty(cls, n, link_kind, P_filt, n_states=15):
        """Room for ``n`` epochs, the filtered covariances in ``P_filt`` (n, n_states, n_states);
        ``n_states`` 15 plus the augmented states."""
        if link_kind not in LINKS:
            raise ValueError(f"link_kind: {link_kind!r} must be one of {LINKS}")
        if isinstance(n_states, bool) or not isinstance(n_states, (int, np.integer)) or n_states < 15:
            raise ValueError(f"n_states: {n_states!r} must be 15, or more with augmented states")
        m = np.empty
        return cls(link_kind, m((n, 4)), m((n, 3)), m((n, 3)), m((n, 3)), m((n, 3)), m((n, n_states, n_states)),
                   P_filt, m((n, n_states, n_states)), m((n, n_states - 15)) if n_states > 15 else None)

    @property
    def nbytes(self):
        """Bytes held."""
        return sum(getattr(self, k).nbytes for k in ("q_pred", "v_pred", "pos_pred", "bg_pred", "ba_pred",
                                                      "P_pred", "P_filt", "link"))


def cross_covariance(d, r, Wc):
    """The unscented cross-covariance ``sum_i Wc_i d_i r_i^T`` (m, m) of two sets of sigma-point deviations.

    ``d`` (2m+1, m): the sigma points' deviations from the mean they were drawn about;
    ``r`` (2m+1, m): their images' deviations from the images' mean; ``Wc`` (2m+1,) the
    covariance weights (:func:`mwd.filters.merwe_weights`).
    """
    return (np.asarray(d, float) * np.asarray(Wc, float)[:, None]).T @ np.asarray(r, float)


#: epochs whose smoother gains are computed in one call (memory: 3.6 kB an epoch while they are used)
_GAIN_BLOCK = 1024


def rts(x_filt, P_filt, x_pred, P_pred, link, link_kind="transition", plus=None, minus=None):
    """The Rauch-Tung-Striebel recursion of the module docstring, on any state with ``plus`` and ``minus``.

    Parameters
    ----------
    x_filt, x_pred : sequences of ``n`` states
        Filtered and predicted states of each epoch (vectors, or whatever
        ``plus`` and ``minus`` take).
    P_filt, P_pred, link : arrays (n, m, m)
        Filtered and predicted covariances and the link of each epoch to the
        one before (``link[0]`` is not used).
    link_kind : {"transition", "cross"}
        ``link`` is the transition ``Phi_k`` (then ``C_k = P_{k-1|k-1} Phi_k^T``)
        or the cross-covariance ``C_k`` itself.
    plus, minus : callables, optional
        ``plus(x, d)`` and ``minus(x1, x0)``; default vector addition and
        subtraction.

    Returns
    -------
    xs : list of ``n`` states
        The smoothed states.
    Ps : array (n, m, m)
        Their covariances.
    G : array (n, m, m)
        The smoother gains (``G[n-1]`` is zero).
    """
    if link_kind not in LINKS:
        raise ValueError(f"link_kind: {link_kind!r} must be one of {LINKS}")
    plus = plus or (lambda x, d: x + d)
    minus = minus or (lambda x1, x0: x1 - x0)
    P_filt = np.asarray(P_filt, float)
    P_pred = np.asarray(P_pred, float)
    link = np.asarray(link, float)
    n = P_filt.shape[0]
    xs = [None] * n
    Ps = np.empty_like(P_filt)
    G = np.zeros_like(P_filt)
    xs[n - 1] = x_filt[n - 1]
    Ps[n - 1] = P_filt[n - 1]
    a = n - 1
    for k in range(n - 2, -1, -1):
        if k < a:
            # the gains depend on the forward run only: a block of them in one stacked call (each matrix
            # takes the same BLAS and LAPACK calls as one at a time, so the bits are those of one at a time)
            a = max(0, k + 1 - _GAIN_BLOCK)
            C = P_filt[a:k + 1] @ np.swapaxes(link[a + 1:k + 2], 1, 2) if link_kind == "transition" \
                else link[a + 1:k + 2]
            GT = np.linalg.solve(P_pred[a + 1:k + 2], np.swapaxes(C, 1, 2))  # P_pred symmetric: G^T
        Gk = GT[k - a].T
        xs[k] = plus(x_filt[k], Gk @ minus(xs[k + 1], x_pred[k + 1]))
        P = P_filt[k] + Gk @ (Ps[k + 1] - P_pred[k + 1]) @ Gk.T
        Ps[k] = 0.5 * (P + P.T)
        G[k] = Gk
    return xs, Ps, G


def smooth(est):
    """The smoothed estimates of a forward run kept with ``smooth=True``.

    Parameters
    ----------
    est : mwd.filters.Estimates
        Output of :func:`mwd.filters.run_filter` with ``smooth=True`` (its
        :attr:`~mwd.filters.Estimates.moments`).

    Returns
    -------
    mwd.filters.Estimates
        The same epochs with the smoothed states, standard deviations and
        covariances (``cov``); no NIS and no moments.
    """
    from .filters import Estimates, NavStates, boxminus, boxplus

    m = est.moments
    if m is None:
        raise ValueError("estimates: no forward moments kept; run the filter with smooth=True")
    n = est.t.size
    if m.aug_pred is None:
        # the states are epoch numbers and [+], [-] the filters' kernels on rows of the arrays (the same calls as
        # filters.boxplus and filters.boxminus, without a NavStates per epoch: 0.9 -> 0.6 s for 17,000 epochs)
        from ._kernels.filters import boxminus_kernel, boxplus_kernel

        qf, vf, pf, gf, af = est.q, est.v, est.pos, est.bg, est.ba
        qp, vp, pp, gp, ap = m.q_pred, m.v_pred, m.pos_pred, m.bg_pred, m.ba_pred
        # the smoothed states; row n - 1 stays the filtered state
        qs, vs, ps, gs, as_ = (np.array(a, dtype=float, order="C") for a in (qf, vf, pf, gf, af))

        def plus(k, d):
            q, v, pos, bg, ba = boxplus_kernel(qf[k], vf[k], pf[k], gf[k], af[k], d[None, :])
            qs[k], vs[k], ps[k], gs[k], as_[k] = q[0], v[0], pos[0], bg[0], ba[0]
            return k

        def minus(j, i):
            s = slice(j, j + 1)
            return boxminus_kernel(qs[s], vs[s], ps[s], gs[s], as_[s], qp[i], vp[i], pp[i], gp[i], ap[i])[0]

        epochs = range(n)
        _, Ps, _ = rts(epochs, m.P_filt, epochs, m.P_pred, m.link, m.link_kind, plus, minus)
        sigma = np.sqrt(np.diagonal(Ps, axis1=1, axis2=2))[:, :15]
        return Estimates(est.t.copy(), qs, vs, ps, gs, as_, sigma, list(est.updates), None, Ps)
    xf = [NavStates(est.q[k:k + 1], est.v[k:k + 1], est.pos[k:k + 1], est.bg[k:k + 1], est.ba[k:k + 1])
          for k in range(n)]
    xp = [NavStates(m.q_pred[k:k + 1], m.v_pred[k:k + 1], m.pos_pred[k:k + 1], m.bg_pred[k:k + 1],
                    m.ba_pred[k:k + 1]) for k in range(n)]
    # the augmented states (the MD error, the interference) ride along as additive components
    from .filters import _aug_out

    xs, Ps, _ = rts(list(zip(xf, est.aug)), m.P_filt, list(zip(xp, m.aug_pred)), m.P_pred, m.link, m.link_kind,
                    lambda x, d: (boxplus(x[0], d[None, :]), x[1] + d[15:]),
                    lambda x1, x0: np.r_[boxminus(x1[0], x0[0])[0], x1[1] - x0[1]])
    aug = np.array([x[1] for x in xs])
    md = _aug_out(est.aug_names, np.hstack([aug, np.sqrt(np.diagonal(Ps, axis1=1, axis2=2))[:, 15:]]))
    xs = [x[0] for x in xs]
    cat = lambda name: np.concatenate([getattr(x, name) for x in xs])  # noqa: E731
    sigma = np.sqrt(np.diagonal(Ps, axis1=1, axis2=2))[:, :15]
    return Estimates(est.t.copy(), cat("q"), cat("v"), cat("pos"), cat("bg"), cat("ba"), sigma, list(est.updates),
                     None, Ps, **md)


#: the position columns of the error tables (:data:`mwd.metrics.RMS_COLUMNS`): North, East, height (m)
POSITION_COLUMNS = ("lat_m", "lon_m", "height_m")


def rms_ratios(results):
    """Forward and smoothed position RMS over the run, and their ratio, of runs made with ``smooth=True``.

    ``results``: :class:`mwd.scenarios.Result` objects. Returns a DataFrame, one
    row per run (``case``, ``filter``, ``seed``), columns ``forward_<c>``,
    ``smoothed_<c>`` (m) and ``ratio_<c>`` for ``c`` in :data:`POSITION_COLUMNS`.
    """
    import pandas as pd

    rows = []
    for r in results:
        if r.smoothed_rms is None:
            raise ValueError(f"results: the run of {r.scenario.name} seed {r.seed} was made without smooth=True")
        row = {"case": r.scenario.name, "filter": r.filter_name.upper(), "seed": int(r.seed)}
        for c in POSITION_COLUMNS:
            f, s = float(r.rms[c]), float(r.smoothed_rms[c])
            row.update({f"forward_{c}": f, f"smoothed_{c}": s, f"ratio_{c}": s / f})
        rows.append(row)
    return pd.DataFrame(rows)


def depth_error_floor(res):
    """RMS over the run (m) of the position error that the depth error alone makes, North, East, height.

    The aiding's station coordinates and CUPTs put the tool at the measured
    depth, ``MD + dMD``: along the path's tangent (Inc, Azi) at the epoch that
    is ``dMD (sin I cos A, sin I sin A, cos I)`` in North, East, TVD. No state
    of the filters holds ``dMD``, so neither the forward filter nor the smoother
    removes it. Returns a Series indexed by :data:`POSITION_COLUMNS`.
    """
    import pandas as pd

    from .survey import direction_nev

    t = res.estimates.t
    meas = res.measurements
    j = np.searchsorted(meas.t, t - 1e-9)
    k = meas.k[j]
    d_md = meas.md[j] - res.ref.md[k]
    nev = d_md[:, None] * direction_nev(res.ref.inc[k], res.ref.azi[k])
    e = np.column_stack([nev[:, 0], nev[:, 1], -nev[:, 2]])
    return pd.Series(np.sqrt(np.mean(e**2, axis=0)), index=list(POSITION_COLUMNS))
