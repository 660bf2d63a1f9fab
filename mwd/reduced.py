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
from .files import comment_lines
from .filters import N_STATES, Estimates, compiled_outputs, merwe_weights, run_in_chunks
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
    x0 : mwd.filters.NavStates
        The initial state (a batch of 1).
    fcfg : mwd.filters.FilterConfig
        Noise, initial uncertainty and sigma-point parameters (as :class:`mwd.filters.UKF`).
    prediction : {"preintegrated", "linear"}
        How the covariance crosses a cycle (module docstring).
    """

    name = "ukf-reduced"

    def __init__(self, x0, fcfg, prediction="preintegrated"):
        if prediction not in PREDICTIONS:
            raise ValueError(f"prediction: {prediction!r} must be one of {', '.join(map(repr, PREDICTIONS))}")
        self.prediction = prediction
        self.x = x0.copy()
        self.P = np.diag(np.asarray(fcfg.p0, float) ** 2)
        self.cfg = fcfg
        self.Wm, self.Wc = merwe_weights(N_STATES, fcfg.alpha, fcfg.beta, fcfg.kappa)
        self.scale = fcfg.alpha ** 2 * (N_STATES + fcfg.kappa)
        self.t = 0.0

    def run_compiled(self, imu, meas, origin, k_start, progress=None, full_cov=False):
        """Run from IMU sample ``k_start`` through every epoch of ``meas`` (what :func:`mwd.filters.run_filter`
        calls); returns the :class:`mwd.filters.Estimates`. :class:`mwd.filters.FilterDivergence` names the
        time, the updates and the step."""
        fc = self.cfg
        epochs = np.nonzero(meas.k > k_start)[0]
        n = epochs.size
        tab = tabulate(meas, epochs, meas.config)
        qdiag = np.repeat([fc.q_pos, fc.q_vel, fc.q_att, fc.q_bg, fc.q_ba], 3) ** 2
        r0, Cen = origin_frame(origin)
        out, counts, out_nis, out_cov = compiled_outputs(n, N_STATES, full_cov)
        x = self.x
        ep_k = meas.k[epochs].astype(np.int64)
        mode = PREDICTIONS[self.prediction]

        def chunk(sl, k_prev):
            return _kr.reduced_run(
                mode, x.q, x.v, x.pos, x.bg, x.ba, self.P, imu.dtheta, imu.dv, float(imu.dt), k_prev, ep_k[sl],
                tab.avail[sl], tab.z[sl], tab.r[sl], tab.aux[sl], tab.rows, tab.angles, qdiag, self.Wm, self.Wc,
                float(self.scale), r0, Cen, *(o[sl] for o in out), counts, out_nis[sl],
                out_cov[sl] if full_cov else out_cov)

        run_in_chunks(self, meas, epochs, tab, k_start, CHUNK, chunk, progress,
                      lambda stage, i: f"({_STAGES[stage]}; updates {tab.names(i) or 'none'})")
        names = {k: int(c) for k, c in zip(KIND_NAMES, counts) if c}
        return Estimates(meas.t[epochs], *out, [names], out_nis, out_cov if full_cov else None)


# --------------------------------------------------------------------------
# the comparison with the full UKF: Monte Carlo draws, side-by-side filter times, the cached table
# --------------------------------------------------------------------------

#: the NEES groups the comparison reports (:data:`mwd.consistency.GROUPS`)
NEES_GROUPS = ("position", "velocity", "attitude", "heading")


def job_folder(work, case, filter_name):
    """The Monte Carlo output folder of one case and filter under ``work``: ``<work>/<case>_<filter>``."""
    from pathlib import Path

    return Path(work) / f"{case}_{filter_name}"


def comparison_draws(cases, filter_names, seeds, work, workers=1):
    """Run (or resume) :func:`mwd.montecarlo.run_job` for every case and filter; the per-draw rows.

    Parameters
    ----------
    cases : list of str
        Scenario names (``"case1"`` ...) or YAML paths (:func:`mwd.scenarios.load_scenario`).
    filter_names : list of str
        Filters of :data:`mwd.scenarios.FILTERS`.
    seeds : list of int, or dict
        Consecutive seeds of the draws, or ``case -> list of int`` (each case its own).
    work : path
        Folder holding one job folder per case and filter (:func:`job_folder`); draws already there are kept.
    workers : int
        Dask worker processes of each job.

    Returns
    -------
    draws : pandas.DataFrame
        One row per case, filter and seed: ``case``, ``filter`` and :data:`mwd.montecarlo.DRAW_COLUMNS`.
    epochs : dict
        ``(case, filter) ->`` the job's kept epochs (:func:`mwd.montecarlo.read_results`).
    """
    import pandas as pd

    from . import montecarlo, scenarios

    per_case = seeds if isinstance(seeds, dict) else {case: seeds for case in cases}
    rows, epochs = [], {}
    for case in cases:
        seeds = [int(s) for s in per_case[case]]
        if not seeds or seeds != list(range(seeds[0], seeds[0] + len(seeds))):
            raise ValueError(f"seeds: {seeds!r} must be consecutive whole numbers")
        scn = scenarios.load_scenario(case)
        for f in filter_names:
            scenarios.check_filter(f)
            out = job_folder(work, case, f)
            d, e = montecarlo.run_job(scn, f, len(seeds), out, first_seed=seeds[0], workers=workers,
                                      resume=out.exists())
            d = d.sort_values("seed").reset_index(drop=True)
            d.insert(0, "filter", f)
            d.insert(0, "case", case)
            rows.append(d)
            epochs[(case, f)] = e
    return pd.concat(rows, ignore_index=True), epochs


_WARM = set()


def filter_times(case, filter_names, seed=1, repeats=1):
    """``Result.timings["filter"]`` (s) of each filter on one draw, run side by side in this process.

    The filters take turns (``repeats`` rounds); the best of the rounds is kept for each. A filter
    this process has not timed yet first runs once untimed (numba loads or compiles its kernels on
    first use). Returns a dict ``filter -> seconds``.
    """
    from . import scenarios

    scn = scenarios.load_scenario(case)
    shared = scenarios.error_free(scn)
    best = {}
    for f in filter_names:
        if f not in _WARM:
            scenarios.run(scn, f, seed=seed, shared=shared)
            _WARM.add(f)
    for _ in range(int(repeats)):
        for f in filter_names:
            t = scenarios.run(scn, f, seed=seed, shared=shared).timings["filter"]
            best[f] = min(best.get(f, float("inf")), t)
    return best


def comparison_table(draws, epochs, times=None):
    """The table of the comparison: per case and filter, the mean RMS columns, NEES shares and filter time.

    Parameters
    ----------
    draws, epochs : the output of :func:`comparison_draws`.
    times : dict, optional
        ``(case, filter) -> seconds`` from :func:`filter_times` (NaN where missing).

    Returns
    -------
    pandas.DataFrame
        One row per case and filter: ``case``, ``filter``, ``draws`` (int, those whose covariance
        stayed positive definite), ``seed_first``, ``seed_last``, the mean of each
        :data:`mwd.metrics.RMS_COLUMNS`, ``nees_inside_<group>`` (the fraction of kept epochs whose
        average NEES over the draws is inside the 95 % bounds, :func:`mwd.montecarlo.nees_summary`)
        for :data:`NEES_GROUPS`, and ``filter_s``.
    """
    import pandas as pd

    from . import metrics, montecarlo

    out = []
    for (case, f), d in draws.groupby(["case", "filter"], sort=False):
        ok = d[d.positive_definite.astype(bool)]
        row = {"case": case, "filter": f, "draws": int(len(ok)), "seed_first": int(d.seed.min()),
               "seed_last": int(d.seed.max())}
        row.update({c: float(ok[c].mean()) for c in metrics.RMS_COLUMNS})
        v = montecarlo.nees_summary(epochs[(case, f)])
        for g in NEES_GROUPS:
            row[f"nees_inside_{g}"] = float(v.loc[g, "inside"]) if g in v.index else float("nan")
        row["filter_s"] = float((times or {}).get((case, f), float("nan")))
        out.append(row)
    return pd.DataFrame(out)


#: where the cached comparison lives (under :data:`mwd.paths.DATA_DIR`)
TABLE_FILE = "results/reduced_ukf.csv"
DRAWS_FILE = "results/reduced_ukf_draws.csv"


def write_csv(frame, path, provenance):
    """Write ``frame`` to ``path`` as CSV under ``#`` comment lines (``provenance``, a dict), floats as
    pandas writes them by default (the shortest repr: they read back bit for bit)."""
    from pathlib import Path

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    head = "".join(f"# {k}: {v}\n" for k, v in provenance.items())
    path.write_text(head + frame.to_csv(index=False))


def read_csv(path=None, which="table"):
    """Read the cached comparison (``which="table"``) or its per-draw rows (``"draws"``) and its provenance.

    Returns ``(frame, provenance)``; ValueError naming the file when it is missing.
    """
    from pathlib import Path

    import pandas as pd

    from .paths import DATA_DIR

    if path is None:
        path = DATA_DIR / (TABLE_FILE if which == "table" else DRAWS_FILE)
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no cached comparison (run tools/results_reduced.py)")
    prov = dict(line.strip().partition(": ")[::2] for line in comment_lines(path))
    # pandas 3 parses floats exactly by default; before it, only the "round_trip" parser does
    exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
    return pd.read_csv(path, comment="#", **exact), prov


FILTER_LABELS = {"ukf": "full UKF", "ukf-reduced": "reduced UKF", "ekf": "EKF"}


def reader_table(table, group, filter_names=("ukf", "ukf-reduced")):
    """One group of the cached comparison for readers: per case a row per filter and the ratio to the first.

    ``table``: :func:`comparison_table` (or :func:`read_csv`); ``group``: a key of
    :data:`mwd.metrics.RMS_GROUPS`. Columns ``case``, ``filter`` and the group's headers of
    :data:`mwd.metrics.RMS_HEADERS`; RMS to three significant digits, ratios to three decimals.
    """
    import pandas as pd

    from .metrics import RMS_GROUPS, RMS_HEADERS

    if group not in RMS_GROUPS:
        raise ValueError(f"group: {group!r} is not one of {', '.join(RMS_GROUPS)}")
    cols = list(RMS_GROUPS[group])
    rows = []
    for case, t in table.groupby("case", sort=False):
        t = t.set_index("filter")
        base = t.loc[filter_names[0], cols]
        for f in filter_names:
            rows.append([case.replace("case", "Case "), FILTER_LABELS.get(f, f),
                         *(f"{v:.3g}" for v in t.loc[f, cols])])
        for f in filter_names[1:]:
            rows.append(["", f"ratio {FILTER_LABELS.get(f, f)} / {FILTER_LABELS.get(filter_names[0])}",
                         *(f"{v:.3f}" for v in t.loc[f, cols] / base)])
    return pd.DataFrame(rows, columns=["case", "filter", *(RMS_HEADERS[c] for c in cols)])
