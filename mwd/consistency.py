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
    from scipy import stats  # noqa: PLC0415 - scipy.stats costs 0.6 s of CPU to import; a run needs none of it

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


# --------------------------------------------------------------------------
# what the filters' consistency remedies take from the sensor model
# --------------------------------------------------------------------------

def stop_heading_variances(p0, sigma2, n, m):
    """The filter's and the true heading variance after ``m`` of a stop's ``n`` headings that share one error.

    The ``n`` headings of a stop carry one common error of variance ``sigma2``
    (rad^2 or deg^2, as ``p0``); the filter gives each the variance
    ``n sigma2``, as if they were independent. From a prior variance ``p0``,
    after ``m`` of them the filter's information is ``a + b`` with
    ``a = 1 / p0`` and ``b = m / (n sigma2)``; its estimate is the weighted
    mean of the prior and of headings whose common error does not average
    down, so the true variance is ``(a + b^2 sigma2) / (a + b)^2``. The two
    agree at ``m = 0`` and ``m = n`` only (between them the filter is
    overcautious).

    Returns
    -------
    (float, float)
        The filter's variance and the true variance of its error.
    """
    a, b = 1.0 / p0, m / (n * sigma2)
    return 1.0 / (a + b), (a + b ** 2 * sigma2) / (a + b) ** 2


def heading_white_noise(model, environment, terms, rate_hz, update_rate):
    """The white noise of one filter epoch's averaged readings: what the heading-bias state leaves the headings.

    A stop's magnetometer heading of one epoch is computed from the readings
    averaged over the epoch's ``rate_hz / update_rate`` samples
    (:func:`mwd.aiding.make_measurements`). Their errors that change from one
    epoch to the next: the magnetometers' white noise (``model.mag.noise``
    per sample, averaged: ``noise / sqrt(samples)``), the accelerometers'
    velocity random walk averaged over the epoch of ``T = 1 / update_rate``
    s (``white_noise / sqrt(T)``) and the stationary vibration, whose mean
    over an epoch is its velocity's change over the epoch divided by ``T``
    (``sqrt(2) v_rms / T``, ``v_rms`` of :func:`mwd.aiding.vibration_velocity_rms`:
    at a 1 s epoch the velocities at its ends are nearly independent).
    The error the headings of a stop share is the heading-bias state's.

    Parameters
    ----------
    model : mwd.sensors.SensorModel
    environment : mwd.sensors.Environment
    terms : sequence of str
        The sensor error terms simulated (:data:`mwd.sensors.TERMS`): ``mag``,
        ``noise`` and ``vibration`` enter.
    rate_hz, update_rate : float
        The IMU rate and the filter's epoch rate (Hz).

    Returns
    -------
    (float, float)
        Standard deviations per axis of an epoch's averaged magnetometer (nT)
        and accelerometer (m/s^2) readings (``FilterConfig.heading_white``).
    """
    from .aiding import vibration_velocity_rms  # noqa: PLC0415

    samples = rate_hz / update_rate
    T = 1.0 / update_rate
    w_B = model.mag.noise / np.sqrt(samples) if "mag" in terms else 0.0
    w_f2 = model.accel.white_noise ** 2 / T if "noise" in terms else 0.0
    if "vibration" in terms and environment.vibration_stationary > 0:
        w_f2 += (np.sqrt(2.0) * vibration_velocity_rms(environment.vibration_stationary,
                                                        environment.vibration_band) / T) ** 2
    return float(w_B), float(np.sqrt(w_f2))


def vibration_displacement_rms(band, rate_hz):
    """RMS displacement (m) of the simulated drilling vibration per 1 m/s^2 RMS of its force.

    The vibration force of :func:`mwd.sensors.corrupt` is white noise through the band's fourth-order
    Butterworth band-pass filter (``band`` (low, high) Hz, at the IMU rate ``rate_hz``), scaled to unit RMS;
    its displacement is its double integral, of variance ``int S(f) / (2 pi f)^4 df`` over the one-sided
    spectrum ``S`` (the filter's power response, computed with ``scipy.signal.sosfreqz``).
    """
    from scipy import signal  # noqa: PLC0415

    nyq = 0.5 * rate_hz
    sos = signal.butter(4, [band[0] / nyq, band[1] / nyq], btype="bandpass", output="sos")
    energy = float(np.sum(signal.sosfilt(sos, np.r_[1.0, np.zeros(4095)]) ** 2))
    f, h = signal.sosfreqz(sos, worN=1 << 16, fs=rate_hz)
    s = np.abs(h[1:]) ** 2 / energy * 2.0 / rate_hz  # one-sided spectrum of the unit-RMS force, (m/s^2)^2/Hz
    return float(np.sqrt(np.sum(s / (2 * np.pi * f[1:]) ** 4) * (f[1] - f[0])))


def vibration_remainder_variance(ref, environment, terms):
    r"""Per-axis variance (m^2/s^2) of the vibration velocity's slow remainder at every reference sample.

    The vibration force is ``V(t) x(t)``: band-limited unit noise ``x`` times the level ``V``
    (:func:`mwd.sensors.vibration_level`), which ramps at every start and stop of drilling. Its integral,
    the vibration velocity the strapdown solution follows (:func:`mwd.sensors.vibration_velocity`), is by
    parts

    .. math:: \int V x \, dt = V X - \int \dot V X \, dt = V X - \dot V D + \sum_{t_j < t} \Delta\dot V_j D(t_j)

    with ``X``, ``D`` the unit noise's velocity and displacement (both bounded: the band has no DC) and
    ``Delta dV_j`` the jumps of the level's slope (the kinks of a piecewise linear ``V``: the ends of each
    ramp). ``V X`` is the vibration in the band; the sum is the remainder: a random walk with one step per
    kink, constant between them, independent from kink to kink (``D`` forgets itself in a fraction of a
    second, the kinks are seconds apart), of per-axis variance ``sigma_D^2 sum_j Delta dV_j^2``
    (``sigma_D`` :func:`vibration_displacement_rms`; the body axes' equal variances make the ENU ones
    equal). No aiding sees it and the reference position does not carry it.

    Parameters
    ----------
    ref : mwd.kinematics.Reference
        The run's reference (``n + 1`` samples).
    environment : mwd.sensors.Environment
    terms : sequence of str
        The sensor error terms; without ``vibration`` the remainder is zero.

    Returns
    -------
    (n + 1,) array
        The variance per ENU axis at each reference sample (m^2/s^2).
    """
    from .sensors import vibration_level  # noqa: PLC0415

    n1 = len(ref.t)
    if "vibration" not in terms or not (environment.vibration_drilling or environment.vibration_stationary):
        return np.zeros(n1)
    dt = float(ref.t[1] - ref.t[0])
    V = vibration_level(ref, environment)
    slope = np.diff(V) / dt
    kink = np.diff(slope, prepend=0.0)  # at sample k + 1 the slope of (k, k + 1) less that of (k - 1, k)
    s_D = vibration_displacement_rms(environment.vibration_band, 1.0 / dt)
    return np.r_[0.0, s_D ** 2 * np.cumsum(kink ** 2)]


def consider_vibration_remainder(est, variance):
    """The estimates with the vibration velocity's slow remainder "considered" in the velocity covariance.

    The velocity truth of a vibrating tool (``velocity_truth: vibrating``) carries the remainder of
    :func:`vibration_remainder_variance`. At rest the filter's velocity does not: the ZUPTs (a few mm/s)
    hold it to the mean path within a few epochs (and must: the reference position does not move with the
    remainder). While drilling it does: the MD-rate velocities, as noisy as the vibration (some 5 cm/s),
    hardly pull the estimate off the strapdown solution, which integrates the remainder as the truth does.
    As with the MD error (:func:`mwd.filters.consider_md_error`; Schmidt 1966, Brown and Hwang 2012, §7.6)
    its variance where the filter does not follow it is added to the velocity covariance the filter
    reports, ``P_vel + sigma_r^2 I`` (:func:`mwd.scenarios.run` gives the variance at the rest epochs and
    zero while drilling); the estimates, and so every error and RMS, are unchanged.

    Parameters
    ----------
    est : mwd.filters.Estimates
    variance : (n,) array
        The remainder's per-axis variance at the estimates' epochs (m^2/s^2).

    Returns
    -------
    mwd.filters.Estimates
        A copy with ``sigma`` (and ``cov``, when kept) of the velocity states changed.
    """
    from dataclasses import replace  # noqa: PLC0415

    var = np.asarray(variance, float)
    if var.shape != (len(est.t),) or not np.all(np.isfinite(var) & (var >= 0)):
        raise ValueError(f"consider_vibration_remainder: variance of shape {var.shape} must be ({len(est.t)},), "
                         "finite and not negative")
    sigma = est.sigma.copy()
    sigma[:, VEL] = np.sqrt(sigma[:, VEL] ** 2 + var[:, None])
    cov = None
    if est.cov is not None:
        cov = est.cov.copy()
        i = np.arange(VEL.start, VEL.stop)
        cov[:, i, i] += var[:, None]
    return replace(est, sigma=sigma, cov=cov)
