"""The survey of a run as a drilling engineer reads it: ``survey.csv``, stations with their uncertainty.

One row per station (and per grid point of ``step`` metres of MD) and per
solution: the station's MD, the solution's inclination and azimuth and its
position from the wellhead (TVD, North, East as ``python -m mwd survey``
lists them), and the 1-sigma uncertainty of that position rotated

* to North, East, Vertical (down): ``sigma_north_m``, ``sigma_east_m``, ``sigma_tvd_m``;
* to the horizontal error ellipse: semi-axes ``ellipse_major_m`` and
  ``ellipse_minor_m`` (the square roots of the eigenvalues of the North-East
  block) and the azimuth of the major axis from North, in [0, 180) degrees;
* to the borehole's highside, lateral and along-hole axes of the station's
  Inc ``I`` and Azi ``A`` (the ISCWSA HLA frame): in North, East, Vertical,
  ``h = (cos I cos A, cos I sin A, -sin I)``, ``l = (-sin A, cos A, 0)``,
  ``a = (sin I cos A, sin I sin A, cos I)``.

A solution is a :class:`SurveySolution`: the forward filter, the smoothed one
(:func:`from_estimates`), or any survey with a position covariance per
station. :func:`survey_frame` is the one place the table is made.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from . import attitude, earth
from .filters import POS
from .units import DEG, wrap_2pi

#: the columns of ``survey.csv``, in order
SURVEY_TABLE_COLUMNS = ("solution", "MD", "Inc", "Azi", "TVD", "North", "East", "sigma_north_m", "sigma_east_m",
                        "sigma_tvd_m", "ellipse_major_m", "ellipse_minor_m", "ellipse_major_azi_deg",
                        "sigma_highside_m", "sigma_lateral_m", "sigma_along_m")

#: ENU (the filters' position error states) to North, East, Vertical down
ENU_TO_NEV = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


@dataclass
class SurveySolution:
    """One solution's survey: ``n`` points in MD order (m, rad) with their position covariance.

    Attributes
    ----------
    name : str
        The ``solution`` column (``forward``, ``smoothed``, ``stations``, ...).
    md, inc, azi : arrays (n,)
        Measured depth (m), inclination and azimuth (rad).
    nev : array (n, 3)
        Position North, East, TVD (m) from the wellhead.
    cov_nev : array (n, 3, 3)
        Covariance of the position error in North, East, Vertical down (m^2).
    """

    name: str
    md: np.ndarray
    inc: np.ndarray
    azi: np.ndarray
    nev: np.ndarray
    cov_nev: np.ndarray


def horizontal_ellipse(cov_ne):
    """Semi-axes (m) and major-axis azimuth (deg, [0, 180)) of the 1-sigma ellipse of (..., 2, 2) N-E covariances.

    ``lambda = (a + c)/2 +- sqrt(((a - c)/2)^2 + b^2)`` for ``[[a, b], [b, c]]``
    and the major axis at ``0.5 atan2(2b, a - c)`` from North towards East.
    Returns ``major``, ``minor``, ``azimuth_deg`` with the leading shape.
    """
    C = np.asarray(cov_ne, float)
    a, b, c = C[..., 0, 0], C[..., 0, 1], C[..., 1, 1]
    mid = 0.5 * (a + c)
    rad = np.hypot(0.5 * (a - c), b)
    major = np.sqrt(mid + rad)
    minor = np.sqrt(np.maximum(mid - rad, 0.0))
    azi = np.mod(0.5 * np.arctan2(2.0 * b, a - c) / DEG, 180.0)
    return major, minor, azi


def hla_axes(inc, azi):
    """The highside, lateral and along-hole unit vectors (n, 3, 3) in North, East, Vertical (rows h, l, a)."""
    inc, azi = np.atleast_1d(np.asarray(inc, float)), np.atleast_1d(np.asarray(azi, float))
    si, ci, sa, ca = np.sin(inc), np.cos(inc), np.sin(azi), np.cos(azi)
    z = np.zeros_like(inc)
    h = np.stack([ci * ca, ci * sa, -si], -1)
    lat = np.stack([-sa, ca, z], -1)
    a = np.stack([si * ca, si * sa, ci], -1)
    return np.stack([h, lat, a], -2)


def survey_frame(solutions) -> pd.DataFrame:
    """The ``survey.csv`` table of a list of :class:`SurveySolution`, rows by solution then MD.

    Angles in degrees (Azi in [0, 360)), lengths in metres; the columns are
    :data:`SURVEY_TABLE_COLUMNS` (the module docstring says what each holds).
    """
    frames = []
    for s in solutions:
        C = np.asarray(s.cov_nev, float)
        if C.shape != (len(s.md), 3, 3):
            raise ValueError(f"solution {s.name}: cov_nev has shape {C.shape}, expected ({len(s.md)}, 3, 3)")
        major, minor, ell_azi = horizontal_ellipse(C[:, :2, :2])
        U = hla_axes(s.inc, s.azi)
        hla = np.einsum("nij,njk,nik->ni", U, C, U)
        frames.append(pd.DataFrame({
            "solution": s.name, "MD": s.md, "Inc": np.asarray(s.inc) / DEG, "Azi": wrap_2pi(np.asarray(s.azi)) / DEG,
            "TVD": s.nev[:, 2], "North": s.nev[:, 0], "East": s.nev[:, 1],
            "sigma_north_m": np.sqrt(C[:, 0, 0]), "sigma_east_m": np.sqrt(C[:, 1, 1]),
            "sigma_tvd_m": np.sqrt(C[:, 2, 2]), "ellipse_major_m": major, "ellipse_minor_m": minor,
            "ellipse_major_azi_deg": ell_azi, "sigma_highside_m": np.sqrt(hla[:, 0]),
            "sigma_lateral_m": np.sqrt(hla[:, 1]), "sigma_along_m": np.sqrt(hla[:, 2])}))
    if not frames:
        return pd.DataFrame(columns=list(SURVEY_TABLE_COLUMNS))
    return pd.concat(frames, ignore_index=True)[list(SURVEY_TABLE_COLUMNS)]


def survey_epochs(est, ref, step=None):
    """The epochs of a run's survey: the last epoch of each station, and the first to reach each ``step`` of MD.

    Parameters
    ----------
    est : mwd.filters.Estimates
        The run's estimates (their epochs ``t``).
    ref : mwd.kinematics.Reference
        The run's reference: its stations (MD, start and end times) and the
        MD at each epoch.
    step : float, optional
        A grid of MD every ``step`` m from the first station (points at a
        station's MD are left to the station).

    Returns
    -------
    idx : int array (n,)
        Epoch indices, in MD order.
    md : array (n,)
        Their MD (m): the station's, or the MD reached at the epoch.
    """
    t = np.asarray(est.t)
    k = np.clip(np.searchsorted(ref.t, t - 1e-9), 0, len(ref.t) - 1)
    md_e = np.maximum.accumulate(ref.md[k])
    idx, md = [], []
    for md_s, t1 in zip(ref.stations.md_m, ref.stations.t_end_s):
        j = int(np.searchsorted(t, t1 + 1e-9)) - 1
        if j >= 0 and abs(md_e[j] - md_s) < 1e-6:
            idx.append(j)
            md.append(float(md_s))
    if step is not None:
        if not step > 0:
            raise ValueError(f"step: {step!r} must be a positive number of metres")
        st = np.array(md)
        for g in np.arange(md_e[0], md_e[-1] + 1e-9, step):
            if st.size and np.min(np.abs(st - g)) < 1e-6:
                continue
            j = int(np.searchsorted(md_e, g - 1e-9))
            if j < len(t):
                idx.append(j)
                md.append(float(md_e[j]))
    order = np.argsort(md, kind="stable")
    idx, md = np.array(idx, int)[order], np.array(md)[order]
    keep = np.r_[True, np.diff(md) > 1e-6] if md.size else np.zeros(0, bool)
    return idx[keep], md[keep]


def from_estimates(name, est, origin, idx, md) -> SurveySolution:
    """A filter's survey at epochs ``idx`` (from :func:`survey_epochs`) of estimates with ``cov``.

    Inclination and azimuth from the estimated attitude, the position from the
    estimated latitude, longitude and height about the wellhead ``origin``
    (:func:`mwd.earth.local_from_geodetic`), its covariance the position block
    of the filter's covariance (East, North, Up) turned to North, East, Vertical.
    """
    if est.cov is None:
        raise ValueError(f"solution {name}: the estimates carry no covariance (run the filter with full_cov=True)")
    idx = np.asarray(idx, int)
    inc, azi, _ = attitude.inc_azi_tf_from_C_bn(attitude.C_from_quat(est.q[idx]))
    nev = earth.local_from_geodetic(est.pos[idx, 0], est.pos[idx, 1], est.pos[idx, 2], origin)
    C = ENU_TO_NEV @ est.cov[idx][:, POS, POS] @ ENU_TO_NEV.T
    return SurveySolution(name, np.asarray(md, float), inc, azi, nev, C)


def run_survey(res, step=None) -> pd.DataFrame:
    """The ``survey.csv`` table of a run of :func:`mwd.scenarios.run`: the ``forward`` solution at its
    stations (and every ``step`` m of MD), and the ``smoothed`` one when the run was made with
    ``smooth=True`` (the reduced-cost UKF has no smoother: forward only)."""
    idx, md = survey_epochs(res.estimates, res.ref, step)
    origin = res.scenario.plan.surface
    solutions = [from_estimates("forward", res.estimates, origin, idx, md)]
    if res.smoothed is not None:
        solutions.append(from_estimates("smoothed", res.smoothed, origin, idx, md))
    return survey_frame(solutions)
