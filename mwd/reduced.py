r"""Reduced-cost UKFs: the full UKF's update, the mean alone through the 100 Hz mechanization.

The full UKF (:class:`mwd.filters.UKF`) pushes each of its 31 sigma points
through the mechanization at every IMU sample: 3,100 mechanization steps
a one-second filter cycle, almost all of its cost. Both filters here step
the mean alone at 100 Hz (100 steps a cycle) and keep the UKF's
measurement update as it is: 31 sigma points drawn from the predicted
covariance, the nonlinear measurement models of :mod:`mwd.updates`, the
unscented mean, innovation covariance and gain. They differ in how the
covariance crosses the cycle of length :math:`T`.

``prediction="preintegrated"`` (:class:`ReducedUKF`'s default). Sigma
points :math:`\delta x_i = (\delta p, \delta v, \phi, \delta b_g, \delta b_a)_i`
drawn about the mean at the start of the cycle cross it in one step
(Forster et al. 2017's pre-integration). Along the mean, with the
bias-corrected increments :math:`\omega_k = \Delta\theta_k - b_g\,\delta t`,
:math:`u_k = \Delta v_k - b_a\,\delta t` and :math:`R_k` the rotation from
the body at sample :math:`k` to the body at the start of the cycle
(:math:`R_0 = I`, :math:`R_{k+1} = R_k \operatorname{Exp}(\omega_k)`):

.. math::

    \Delta V = \sum_k R_k u_k, \quad
    \Delta P = \sum_k \left(\Delta V_k + \tfrac12 R_k u_k\right)\delta t, \quad
    J_R = -\delta t \sum_k R_k, \quad
    J_{Vg} = -\sum_k [R_k u_k \times]\, J_{R,k}

(:math:`\Delta V_k`, :math:`J_{R,k}` the sums before sample :math:`k`;
:math:`J_{Pg}`, :math:`J_{Pa}` the sums of :math:`J_{Vg}`, :math:`J_R` over
:math:`\delta t`). A sigma point whose attitude is
:math:`\operatorname{Exp}(\phi) C_0` (:math:`C_0` the mean's) leaves the
cycle with the deviations

.. math::

    \begin{aligned}
    \delta v^+ &= \delta v + \operatorname{Exp}(\phi) C_0 (\Delta V + J_{Vg}\,\delta b_g + J_R\,\delta b_a)
                 - C_0 \Delta V + T F_v\,\delta x \\
    \delta p^+ &= \delta p + T\,\delta v + \operatorname{Exp}(\phi) C_0 (\Delta P + J_{Pg}\,\delta b_g
                 + J_{Pa}\,\delta b_a) - C_0 \Delta P \\
    \phi^+ &= \operatorname{Log}\!\left(\operatorname{Exp}(\phi)\operatorname{Exp}(C_0 J_R\,\delta b_g)\right)
              + T F_\phi\,\delta x
    \end{aligned}

(the biases unchanged), where :math:`F_v`, :math:`F_\phi` are the slow
couplings of the EKF's error dynamics - Coriolis, the vertical gravity
gradient, Earth and transport rate. The attitude enters exactly, as in the
full UKF; what is linearised is the effect of a bias *difference* between
sigma points on the increments, and the slow couplings. The predicted
sigma points are the propagated mean :math:`\oplus\ \delta x_i^+`; their
mean and covariance are taken as in :class:`mwd.filters.UKF`, then
:math:`Q T` is added. Cost: 100 mechanization steps, 100 pre-integration
steps and 31 one-step propagations a cycle.

``prediction="linear"``. The covariance by the EKF's transition matrix
(:class:`mwd.filters.EKF`, mid-cycle attitude):
:math:`P^- = \Phi P \Phi^T + Q T`, :math:`\Phi = I + F T + \tfrac12 F^2 T^2`; the
sigma points of the update are rebuilt from :math:`P^-` about the
propagated mean (the "mean-only propagation" of Biswas, Qiao and Dempster).

Both run as one compiled loop (:mod:`mwd._kernels.reduced`) through
:func:`mwd.filters.run_filter`, with the same :class:`mwd.filters.Estimates`
(NIS per update kind, the full covariance on request).
"""

from __future__ import annotations

import numpy as np

from ._kernels import reduced as _kr
from .filters import N_STATES, Estimates, FilterConfig, FilterDivergence, NavStates, merwe_weights
from .updates import KIND_NAMES, origin_frame, tabulate

#: the ways the covariance crosses a filter cycle
PREDICTIONS = {"preintegrated": _kr.PREINTEGRATED, "linear": _kr.LINEAR}

#: epochs per call of the compiled loop (the progress callback runs between calls)
CHUNK = 2000

_STAGES = ("the sigma points of the prediction", "the sigma points of the update", "the innovation covariance",
           "the covariance after the update")


class ReducedUKF:
    """A reduced-cost UKF: the mean alone through the mechanization, the UKF's unscented update.

    Parameters
    ----------
    x0 : NavStates
        The initial state (a batch of 1).
    fcfg : FilterConfig
        Noise, initial uncertainty and sigma-point parameters (as :class:`mwd.filters.UKF`).
    prediction : {"preintegrated", "linear"}
        How the covariance crosses a cycle (module docstring).
    """

    name = "ukf-reduced"

    def __init__(self, x0: NavStates, fcfg: FilterConfig, prediction: str = "preintegrated"):
        if prediction not in PREDICTIONS:
            raise ValueError(f"prediction: {prediction!r} must be one of {', '.join(map(repr, PREDICTIONS))}")
        self.prediction = prediction
        self.x = x0.copy()
        self.P = np.diag(np.asarray(fcfg.p0, float) ** 2)
        self.cfg = fcfg
        self.Wm, self.Wc = merwe_weights(N_STATES, fcfg.alpha, fcfg.beta, fcfg.kappa)
        self.scale = fcfg.alpha ** 2 * (N_STATES + fcfg.kappa)
        self.t = 0.0

    def run_compiled(self, imu, meas, origin, k_start, progress=None, full_cov=False) -> Estimates:
        """Run from IMU sample ``k_start`` through every epoch of ``meas`` (what :func:`mwd.filters.run_filter`
        calls); :class:`mwd.filters.FilterDivergence` names the time, the updates and the step."""
        fc = self.cfg
        epochs = np.nonzero(meas.k > k_start)[0]
        n = epochs.size
        tab = tabulate(meas, epochs, meas.config)
        qdiag = np.repeat([fc.q_pos, fc.q_vel, fc.q_att, fc.q_bg, fc.q_ba], 3) ** 2
        r0, Cen = origin_frame(origin)
        out = [np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)),
               np.empty((n, N_STATES))]
        counts = np.zeros(len(KIND_NAMES), np.int64)
        out_nis = np.full((n, len(KIND_NAMES)), np.nan)
        out_cov = np.empty((n if full_cov else 0, N_STATES, N_STATES))
        x = self.x
        ep_k = meas.k[epochs].astype(np.int64)
        k_prev = k_start
        mode = PREDICTIONS[self.prediction]
        for a in range(0, n, CHUNK):
            b = min(a + CHUNK, n)
            sl = slice(a, b)
            j_bad, stage = _kr.reduced_run(
                mode, x.q, x.v, x.pos, x.bg, x.ba, self.P, imu.dtheta, imu.dv, float(imu.dt), int(k_prev), ep_k[sl],
                tab.avail[sl], tab.z[sl], tab.r[sl], tab.aux[sl], tab.rows, tab.angles, qdiag, self.Wm, self.Wc,
                float(self.scale), r0, Cen, *(o[sl] for o in out), counts, out_nis[sl],
                out_cov[sl] if full_cov else out_cov)
            if j_bad >= 0:
                j = epochs[a + j_bad]
                raise FilterDivergence(f"covariance not positive definite at t = {meas.t[j]:.2f} s "
                                       f"({_STAGES[stage]}; updates {tab.names(a + j_bad) or 'none'})")
            k_prev = meas.k[epochs[b - 1]]
            self.t = meas.t[epochs[b - 1]]
            if progress is not None:
                progress(b, n)
        names = {k: int(c) for k, c in zip(KIND_NAMES, counts) if c}
        return Estimates(meas.t[epochs], *out, [names], out_nis, out_cov if full_cov else None)
