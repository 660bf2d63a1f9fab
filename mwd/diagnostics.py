"""Diagnostics of a run that explain its errors: where the book's chapter 5 numbers come from.

- :func:`tilt_floor` and :func:`fine_alignment_summary`: what a fine
  alignment at rest can reach (the tilt settles at the accelerometer error
  over g) and what it reached;
- :func:`magnetometer_heading_errors` and :func:`heading_error_per_stop`:
  how wrong the magnetometer headings used at the stops are, and how much of
  that is a bias that stays for the whole stop;
- :func:`spurious_specific_force`: the horizontal specific force an EKF
  transition matrix invents when it resolves a cycle's body-axis specific
  force with the attitude at the start (or middle) of the cycle;
- :func:`summarize`: what a run's tables and figures need, without its
  100 Hz reference and sensor data (a run of a thesis case holds about 1 GB
  of them; a chapter that keeps ten runs keeps their summaries).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import alignment, attitude, earth
from .kinematics import DRILLING
from .units import DEG, wrap_pi


def tilt_floor(ideal, measured, ref, k=0) -> float:
    """The horizontal accelerometer error at rest over g: the tilt a ZUPT alignment settles at (deg).

    At rest no filter can tell a tilt from an accelerometer bias, so the
    levelled tilt error tends to the horizontal part of the mean error of the
    measured specific force, divided by gravity.

    Parameters
    ----------
    ideal, measured : mwd.imu.IMUData
        Error-free and corrupted increments of the same stationary run
        (``dv`` (n, 3) in m/s, ``dt`` in s).
    ref : mwd.kinematics.Reference
        The stationary reference (its attitude at sample ``k`` and its site).
    k : int
        Sample whose attitude levels the error.

    Returns
    -------
    float
        ``hypot(dF_N, dF_E) / g`` in degrees.
    """
    f_err_n = ref.C_bn(k) @ (measured.dv - ideal.dv).mean(axis=0) / measured.dt
    g = earth.normal_gravity(ref.origin.lat, ref.origin.h)
    return float(np.hypot(f_err_n[0], f_err_n[1]) / g / DEG)


def fine_alignment_summary(result, C_bn_true, tilt_floor_deg=np.nan, settle_s=300.0) -> dict:
    """One row of the fine-alignment table: tilt and heading errors and the filter's sigmas.

    Parameters
    ----------
    result : mwd.alignment.FineAlignmentResult
        The alignment's epochs.
    C_bn_true : array (3, 3)
        The true attitude (the tool is at rest).
    tilt_floor_deg : float
        The accelerometer error over g (deg, :func:`tilt_floor`), carried into the row.
    settle_s : float
        Time (s) after which the tilt is taken as settled.

    Returns
    -------
    dict
        ``"tilt error, mean of the last 5 min (deg)"`` and its std over
        ``t > settle_s``, the tilt floor, the final tilt sigma, and the heading
        error and its sigma at the last epoch (all deg; the heading error is
        the azimuth error of a horizontal body axis, ``-dpsi_U``).
    """
    err = alignment.attitude_error(result.C_bn, C_bn_true) / DEG
    tilt = np.hypot(err[:, 0], err[:, 1])
    settled = result.t > settle_s
    return {"tilt error, mean of the last 5 min (deg)": float(tilt[settled].mean()),
            "tilt error, its std (deg)": float(tilt[settled].std()),
            "horizontal accelerometer error over g (deg)": float(tilt_floor_deg),
            "tilt sigma (deg)": float(np.hypot(*result.sigma_att[-1, :2]) / DEG),
            "heading error after 10 min (deg)": float(-err[-1, 2]),
            "heading sigma (deg)": float(result.sigma_att[-1, 2] / DEG)}


def magnetometer_heading_errors(ref, measurements) -> pd.DataFrame:
    """Error of every magnetometer heading the filter is given, against the reference.

    Parameters
    ----------
    ref : mwd.kinematics.Reference
        The run's reference.
    measurements : mwd.aiding.Measurements
        The run's measurements (``epoch_heading`` in rad, NaN where none is used).

    Returns
    -------
    pandas.DataFrame
        One row per heading: ``t_s``, ``station_id``, ``error_deg`` (wrapped
        to (-180, 180]); the heading is the azimuth, or the bearing of body z
        (azimuth plus toolface) where ``epoch_heading_is_bearing``.
    """
    m = measurements
    ok = np.isfinite(m.epoch_heading)
    _, a_t, t_t = attitude.inc_azi_tf_from_C_bn(ref.C_bn(m.k[ok]))
    truth = np.where(m.epoch_heading_is_bearing[ok], a_t + t_t, a_t)
    return pd.DataFrame({"t_s": m.t[ok], "station_id": m.station_id[ok],
                         "error_deg": wrap_pi(m.epoch_heading[ok] - truth) / DEG})


def heading_error_per_stop(errors: pd.DataFrame) -> pd.DataFrame:
    """Mean, spread and count of the heading errors of each stop.

    Parameters
    ----------
    errors : pandas.DataFrame
        :func:`magnetometer_heading_errors`.

    Returns
    -------
    pandas.DataFrame
        Index ``station_id``; columns ``mean`` and ``std`` (deg, ``std`` with
        one degree of freedom removed) and ``count``.
    """
    return errors.groupby("station_id").error_deg.agg(["mean", "std", "count"])


def spurious_specific_force(ref, imu, measurements, update_rate, every=10) -> pd.DataFrame:
    """Horizontal specific force (m/s^2) left by resolving a cycle's mean with one attitude.

    The exact mean specific force of a filter cycle in the navigation frame
    resolves each sample's increment with its own (true) attitude. A
    transition matrix built once per cycle resolves the cycle's summed
    body-axis increment with one attitude; the horizontal difference is a
    specific force that is not there.

    Parameters
    ----------
    ref : mwd.kinematics.Reference
        The run's reference (true attitude, ``rate_hz``, ``dt``).
    imu : mwd.imu.IMUData
        The measured increments (``dv`` (n, 3), m/s).
    measurements : mwd.aiding.Measurements
        The run's epochs (``k`` the last sample of each cycle, ``mode``).
    update_rate : float
        Filter cycles per second (Hz).
    every : int
        Use one cycle in ``every``.

    Returns
    -------
    pandas.DataFrame
        Rows ``drilling`` and ``stationary``; columns ``"start of cycle, median
        (m/s^2)"`` and ``"mid of cycle, median (m/s^2)"``: the median over the
        cycles of the horizontal norm of the difference.
    """
    step = int(round(ref.rate_hz / update_rate))
    rows = {}
    for name, drilling in (("drilling", True), ("stationary", False)):
        k_end = measurements.k[(measurements.mode == DRILLING) == drilling][::every]
        k_end = k_end[k_end >= step]
        idx = k_end[:, None] - step + np.arange(step)  # the samples of each cycle
        dv = imu.dv[idx]  # (cycles, samples, 3)
        C = ref.C_bn(idx.ravel()).reshape(*idx.shape, 3, 3)
        f_exact = np.einsum("nmij,nmj->ni", C, dv) / (step * ref.dt)
        row = {}
        for where, k_att in (("start", idx[:, 0]), ("mid", idx[:, step // 2])):
            f_k = np.einsum("nij,nj->ni", ref.C_bn(k_att), dv.sum(axis=1)) / (step * ref.dt)
            row[f"{where} of cycle, median (m/s^2)"] = float(np.median(np.linalg.norm((f_k - f_exact)[:, :2], axis=1)))
        rows[name] = row
    return pd.DataFrame(rows).T


@dataclass
class RunSummary:
    """A run without its 100 Hz data: the per-epoch results and what the figures draw.

    Attributes
    ----------
    scenario : mwd.scenarios.Scenario
        The scenario run.
    filter_name : str
        ``"ukf"`` or ``"ekf"``.
    seed : int
        The seed of the run.
    measurements : mwd.aiding.Measurements
        The external measurements at the filter epochs.
    estimates : mwd.filters.Estimates
        The filter's states and standard deviations at its epochs.
    errors : pandas.DataFrame
        :func:`mwd.metrics.navigation_errors` of the run.
    rms : pandas.Series
        Their RMS (:data:`mwd.metrics.RMS_COLUMNS`).
    stations : pandas.DataFrame
        The reference's survey stations (``md_m``, ``t_start_s``, ``t_end_s``).
    origin : mwd.earth.SurfaceLocation
        The surface location.
    timings : dict
        Seconds per stage of the run.
    """

    scenario: object
    filter_name: str
    seed: int
    measurements: object
    estimates: object
    errors: pd.DataFrame
    rms: pd.Series
    stations: pd.DataFrame
    origin: object
    timings: dict = field(default_factory=dict)


def summarize(result) -> RunSummary:
    """The :class:`RunSummary` of a :class:`mwd.scenarios.Result`; drop the Result to free its data."""
    return RunSummary(result.scenario, result.filter_name, result.seed, result.measurements, result.estimates,
                      result.errors, result.rms, result.ref.stations, result.ref.origin, dict(result.timings))
