"""Filter consistency over Monte Carlo draws: NEES, NIS and their chi-square bounds.

A filter is consistent when its errors are as large as its covariance says
(Bar-Shalom, Li and Kirubarajan 2001, §5.4). For an error ``e`` (n,) of a
group of states with covariance ``P`` (n, n) the normalized estimation
error squared is ``NEES = e^T P^-1 e``; for an innovation ``nu`` with
covariance ``S`` the normalized innovation squared is ``NIS = nu^T S^-1
nu``. With a consistent filter each is chi-square distributed with ``n``
degrees of freedom, so the average over ``N`` independent draws at one
epoch, times ``N``, is chi-square with ``N n`` degrees of freedom. The
average is inside the two-sided 95 % interval

    [chi2_{Nn}(0.025) / N, chi2_{Nn}(0.975) / N]

(:func:`chi2_bounds`) at 95 % of the epochs of a consistent filter; far
more epochs above the interval mean an overconfident filter (its sigma too
small), below it an overcautious one.

The groups of states (:data:`GROUPS`): position (3, m), velocity (3, m/s),
attitude (3, rad), heading (1) and the whole 15-state error. The heading
group is the azimuth error against the sigma of the vertical attitude error
``phi_U``: the azimuth of the tool axis turns by ``-phi_U`` when the
attitude turns by ``phi_U`` about the vertical, so its variance is
``P[att_u, att_u]`` (the ``sigma_att_u`` column of ``estimates.csv``).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from .filters import ATT, N_STATES, POS, VEL

#: the NEES groups: name -> indices into the 15-element error state (:data:`mwd.filters.STATE_NAMES`)
GROUPS = {
    "position": tuple(range(POS.start, POS.stop)),
    "velocity": tuple(range(VEL.start, VEL.stop)),
    "attitude": tuple(range(ATT.start, ATT.stop)),
    "heading": (ATT.stop - 1,),
    "state": tuple(range(N_STATES)),
}


def chi2_bounds(runs: int, dof: int, level: float = 0.95):
    """Two-sided ``level`` interval of the average of ``runs`` chi-square(``dof``) variables.

    Parameters
    ----------
    runs : int
        Number of independent draws ``N`` averaged (at least 1).
    dof : int
        Degrees of freedom ``n`` of each (the dimension of the error or innovation, at least 1).
    level : float
        Probability inside the interval (0 < level < 1), 0.95 by default.

    Returns
    -------
    (float, float)
        ``chi2_{Nn}((1 - level) / 2) / N`` and ``chi2_{Nn}((1 + level) / 2) / N``
        (Bar-Shalom, Li and Kirubarajan 2001, eq. 5.4.2-7). For ``N = 20``:
        ``n = 3`` gives 2.02-4.16, ``n = 1`` gives 0.48-1.71.
    """
    for name, v in (("runs", runs), ("dof", dof)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{name}: {v!r} must be a whole number, at least 1")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level: {level!r} must lie between 0 and 1")
    nd = int(runs) * int(dof)
    lo, hi = stats.chi2.ppf([(1.0 - level) / 2.0, (1.0 + level) / 2.0], nd)
    return float(lo) / runs, float(hi) / runs


def nees(errors, cov, indices=None):
    """Normalized estimation error squared ``e^T P^-1 e`` of one group of states at each epoch.

    Parameters
    ----------
    errors : array (..., 15)
        Estimation errors (estimate minus truth) in the order of :data:`mwd.filters.STATE_NAMES`.
    cov : array (..., 15, 15)
        The filter's covariance at the same epochs.
    indices : sequence of int, optional
        The group's states (:data:`GROUPS`); all 15 by default.

    Returns
    -------
    array (...)
        The NEES; NaN where an error of the group is NaN.
    """
    e = np.asarray(errors, float)
    P = np.asarray(cov, float)
    idx = list(range(e.shape[-1])) if indices is None else list(indices)
    e = e[..., idx]
    P = P[..., idx, :][..., :, idx]
    ok = np.all(np.isfinite(e), axis=-1)
    out = np.full(e.shape[:-1], np.nan)
    if ok.any():
        x = np.linalg.solve(P[ok], e[ok][..., None])[..., 0]
        out[ok] = np.einsum("...i,...i->...", e[ok], x)
    return out


def average_nees(values: pd.DataFrame, runs: int, dof: dict, level: float = 0.95) -> pd.DataFrame:
    """Per-epoch average over the draws of per-draw NEES columns, with the bounds and a verdict.

    Parameters
    ----------
    values : pandas.DataFrame
        One row per draw and epoch: columns ``seed``, ``t_s`` and one NEES
        column per group named in ``dof``.
    runs : int
        The number of draws ``N`` (an epoch missing in some draw is averaged over those that have it,
        with its own bounds).
    dof : dict
        Group name -> degrees of freedom.

    Returns
    -------
    pandas.DataFrame
        Index ``t_s``; for each group ``g`` the columns ``g`` (the average),
        ``g_lo``, ``g_hi`` (the bounds of :func:`chi2_bounds` for the draws
        averaged) and ``g_inside`` (bool).
    """
    out = {}
    grouped = values.groupby("t_s")
    for g, n in dof.items():
        mean = grouped[g].mean()
        count = grouped[g].count()
        lo = pd.Series(np.nan, index=mean.index)
        hi = pd.Series(np.nan, index=mean.index)
        for c in np.unique(count.to_numpy()):
            if c >= 1:
                b = chi2_bounds(int(c), int(n), level)
                lo[count == c], hi[count == c] = b
        out[g], out[f"{g}_lo"], out[f"{g}_hi"] = mean, lo, hi
        out[f"{g}_inside"] = (mean >= lo) & (mean <= hi)
    frame = pd.DataFrame(out)
    frame.index.name = "t_s"
    return frame


def verdict(average: pd.DataFrame, groups) -> pd.DataFrame:
    """Median of the average NEES (or NIS) and the fractions of epochs inside, above and below the bounds.

    ``average``: :func:`average_nees`; ``groups``: the group names. Returns one
    row per group: ``median``, ``inside``, ``above`` (overconfident),
    ``below`` (overcautious) as fractions of the epochs with a value, and
    ``epochs``.
    """
    rows = {}
    for g in groups:
        v = average[g]
        ok = v.notna()
        m = v[ok]
        lo, hi = average[f"{g}_lo"][ok], average[f"{g}_hi"][ok]
        n = int(ok.sum())
        rows[g] = {"median": float(m.median()) if n else np.nan,
                   "inside": float(((m >= lo) & (m <= hi)).mean()) if n else np.nan,
                   "above": float((m > hi).mean()) if n else np.nan,
                   "below": float((m < lo).mean()) if n else np.nan, "epochs": n}
    return pd.DataFrame(rows).T.astype({"epochs": int})


def nis_verdict(sums, counts, dof, level: float = 0.95) -> pd.DataFrame:
    """NIS of each update kind pooled over all its updates of all draws, against its own bounds.

    Parameters
    ----------
    sums, counts : dict
        Update kind -> sum of the NIS of its updates, and their number (over all draws).
    dof : dict
        Update kind -> rows of its measurement.

    Returns
    -------
    pandas.DataFrame
        One row per kind with updates: ``mean`` (the average NIS), ``lo``, ``hi`` (:func:`chi2_bounds`
        with ``runs`` the number of updates) and ``inside`` (bool), ``updates``.
    """
    rows = {}
    for k, c in counts.items():
        if c < 1:
            continue
        lo, hi = chi2_bounds(int(c), int(dof[k]), level)
        m = sums[k] / c
        rows[k] = {"mean": m, "lo": lo, "hi": hi, "inside": bool(lo <= m <= hi), "updates": int(c)}
    return pd.DataFrame(rows).T
