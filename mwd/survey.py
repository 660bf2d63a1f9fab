"""Directional survey calculations: six methods, dogleg severity, interpolation.

A survey listing is measured depth (MD), inclination and azimuth at stations.
This module turns it into North, East and TVD by the methods compared in
thesis Table 3-1 (after Bourgoyne et al. 1991, ch. 8):

=======================  ===================================================
``tangential``           the lower station's direction over the whole course
``balanced-tangential``  half the course along each station's direction
``average-angle``        the course along the mean inclination and azimuth
``radius-of-curvature``  constant build and turn rates (a helix-like curve)
``mercury``              balanced tangential over the course less the survey
                         tool's length, tangential over the tool length
``mcm``                  minimum curvature: a circular arc (thesis eqs.
                         3.1, 3.3-3.5; Sawaryn and Thorogood 2005)
=======================  ===================================================

and positions and directions anywhere between stations by following the
minimum-curvature arc (thesis eqs. 3.12-3.13). Angles are radians and
lengths are in the listing's unit (metres or feet) throughout; only
:func:`read_survey_csv`, :func:`write_survey_csv` and :class:`Survey`'s
``*_deg`` accessors speak degrees. Positions are arrays ``(n, 3)`` with
columns North, East, TVD (down).
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ._kernels.survey import RF_SERIES_LIMIT  # noqa: F401 (public: the series limit of ratio_factor)
from ._kernels.survey import arc_eval, dogleg_ufunc, ratio_factor_ufunc
from .choices import SURVEY_METHODS
from .files import read_csv_columns
from .units import DEG, DLS_COURSE_LENGTH, check_length_units, wrap_2pi, wrap_pi

#: names of the survey methods, as the command line spells them
METHODS = SURVEY_METHODS
#: input columns of a survey listing (degrees for the angles)
SURVEY_COLUMNS = ("MD", "Inc", "Azi")
#: columns of a computed listing
LISTING_COLUMNS = ("MD", "Inc", "Azi", "TVD", "North", "East", "DLS")
#: Mercury method's default survey-tool length, in metres and in feet (a
#: 15 ft / 4.57 m instrument section; give the real one when it is known)
MERCURY_TOOL_LENGTH = {"m": 4.572, "ft": 15.0}
#: most rows a resampled listing may have (a 1 cm step over 100 km)
MAX_LISTING_ROWS = 10_000_000


class SurveyError(ValueError):
    """A survey listing that cannot be used; the message names row and column."""


def direction_nev(inc, azi):
    """Unit tangent ``(sin I cos A, sin I sin A, cos I)`` in North, East, TVD (thesis eq. 3.7)."""
    inc = np.asarray(inc, dtype=float)
    azi = np.asarray(azi, dtype=float)
    return np.stack([np.sin(inc) * np.cos(azi), np.sin(inc) * np.sin(azi), np.cos(inc)], axis=-1)


def inc_azi_from_direction(t, azi_if_vertical=0.0):
    """Inclination and azimuth (rad) of direction(s) ``t`` ``(..., 3)`` in NEV.

    Where the direction is vertical the azimuth is undefined; it is then
    ``azi_if_vertical`` (broadcast), usually the azimuth of the station above.
    """
    t = np.asarray(t, dtype=float)
    horiz = np.hypot(t[..., 0], t[..., 1])
    inc = np.arctan2(horiz, t[..., 2])
    azi = np.where(horiz < 1e-12, azi_if_vertical, np.arctan2(t[..., 1], t[..., 0]))
    return inc, wrap_2pi(azi)


def dogleg(inc1, azi1, inc2, azi2):
    """Dogleg angle (rad) between two survey directions, thesis eq. 3.1.

    ``beta = 2 asin( sqrt( sin^2((I2-I1)/2) + sin I1 sin I2 sin^2((A2-A1)/2) ) )``,
    the well-conditioned form recommended by Sawaryn and Thorogood (2005)
    for small angles (the ``acos`` form loses half the digits there).
    """
    return dogleg_ufunc(inc1, azi1, inc2, azi2)


def ratio_factor(beta):
    """Minimum-curvature ratio factor ``RF = (2 / beta) tan(beta / 2)``, thesis eq. 3.4.

    Below :data:`mwd._kernels.survey.RF_SERIES_LIMIT` (0.02 rad) the Taylor series of eq. 3.5 is
    used, ``1 + b^2/12 (1 + b^2/10 (1 + 17 b^2/168 (1 + 31 b^2/306)))``, which
    is exact to rounding there and avoids 0/0 at a straight course.

    Element-wise on a float or an array of doglegs (rad). The formula is
    written once, as the scalar :func:`mwd._kernels.survey.ratio_factor` that
    the compiled filter and survey kernels call; this is its NumPy ufunc (the
    choice between series and closed form is a branch per element, which one
    NumPy expression cannot share with compiled scalar code).
    """
    return ratio_factor_ufunc(np.asarray(beta, dtype=float))


def _sinc(u):
    """``sin(u) / u`` with the limit 1 at 0."""
    return np.sinc(np.asarray(u, dtype=float) / np.pi)


def course_displacements(md, inc, azi, method="mcm", tool_length=None):
    """North, East, TVD increments of every course of a listing.

    Parameters
    ----------
    md, inc, azi : arrays, shape (n,)
        Stations: measured depth (listing units), inclination and azimuth (rad).
    method : str
        One of :data:`METHODS`.
    tool_length : float, optional
        Survey-tool length for ``mercury`` (listing units); must not exceed
        any course length.

    Returns
    -------
    array, shape (n - 1, 3)
        Increments (dNorth, dEast, dTVD) from station ``i`` to ``i + 1``.
    """
    if method not in METHODS:
        raise ValueError(f"method: unknown survey method {method!r} (expected one of {', '.join(METHODS)})")
    md = np.asarray(md, dtype=float)
    inc = np.asarray(inc, dtype=float)
    azi = np.asarray(azi, dtype=float)
    dmd = np.diff(md)[:, None]
    i1, i2, a1, a2 = inc[:-1], inc[1:], azi[:-1], azi[1:]
    t1, t2 = direction_nev(i1, a1), direction_nev(i2, a2)
    if method == "tangential":
        return dmd * t2
    if method == "balanced-tangential":
        return 0.5 * dmd * (t1 + t2)
    if method == "mercury":
        if tool_length is None:
            raise ValueError("tool_length: the Mercury method needs the survey tool's length")
        L = float(tool_length)
        if not np.isfinite(L) or L < 0 or np.any(L > dmd):
            raise ValueError(
                f"tool_length: {tool_length!r} must be non-negative and no longer than the shortest course "
                f"({float(dmd.min()):g})"
            )
        return 0.5 * (dmd - L) * (t1 + t2) + L * t2
    if method == "average-angle":
        return dmd * direction_nev(0.5 * (i1 + i2), a1 + 0.5 * wrap_pi(a2 - a1))
    if method == "radius-of-curvature":
        di, da = i2 - i1, wrap_pi(a2 - a1)
        im, am = 0.5 * (i1 + i2), a1 + 0.5 * da
        k_i = _sinc(0.5 * di)  # (sin I2 - sin I1)/dI = cos Im * k_i ; (cos I1 - cos I2)/dI = sin Im * k_i
        k_a = _sinc(0.5 * da)
        horiz = dmd[:, 0] * np.sin(im) * k_i
        return np.stack(
            [horiz * np.cos(am) * k_a, horiz * np.sin(am) * k_a, dmd[:, 0] * np.cos(im) * k_i], axis=-1
        )
    # minimum curvature, thesis eq. 3.3 / 3.11
    beta = dogleg(i1, a1, i2, a2)
    if np.any(beta > np.pi - 1e-9):
        k = int(np.argmax(beta > np.pi - 1e-9))
        raise ValueError(f"dogleg: stations {k + 1} and {k + 2} point in opposite directions (180 deg dogleg)")
    return 0.5 * dmd * ratio_factor(beta)[:, None] * (t1 + t2)


def positions(md, inc, azi, method="mcm", tie_on=None, tool_length=None):
    """Station positions (North, East, TVD), shape ``(n, 3)``.

    ``tie_on`` is the position of the first station as (TVD, North, East);
    by default its TVD equals its MD (a vertical hole above the tie-on) and
    North = East = 0.
    """
    md = np.asarray(md, dtype=float)
    if tie_on is None:
        tie_on = (md[0], 0.0, 0.0)
    tvd0, n0, e0 = tie_on
    p = np.empty((md.size, 3))
    p[0] = (n0, e0, tvd0)
    if md.size > 1:
        p[1:] = p[0] + np.cumsum(course_displacements(md, inc, azi, method, tool_length), axis=0)
    return p


def dls(md, inc, azi, units="m"):
    """Dogleg severity (deg per 30 m, or per 100 ft) of the course ending at each station.

    The first station gets 0. Shape ``(n,)``.
    """
    check_length_units(units)
    md = np.asarray(md, dtype=float)
    inc = np.asarray(inc, dtype=float)
    azi = np.asarray(azi, dtype=float)
    out = np.zeros(md.size)
    if md.size > 1:
        beta = dogleg(inc[:-1], azi[:-1], inc[1:], azi[1:])
        out[1:] = beta / DEG / np.diff(md) * DLS_COURSE_LENGTH[units]
    return out


def validate_listing(md, inc_deg, azi_deg, source="survey"):
    """Check a listing given in degrees; raise :class:`SurveyError` naming row and column.

    Rows are counted from 1 (the first station). Checks: finite numbers, MD
    strictly increasing with finite course lengths (no overflow), inclination
    within [0, 180] degrees.
    """
    cols = {"MD": np.asarray(md, dtype=float), "Inc": np.asarray(inc_deg, dtype=float),
            "Azi": np.asarray(azi_deg, dtype=float)}
    n = cols["MD"].size
    if n == 0:
        raise SurveyError(f"{source}: no survey stations")
    for name, v in cols.items():
        if v.shape != (n,):
            raise SurveyError(f"{source}: column {name} has {v.size} values, MD has {n}")
        bad = ~np.isfinite(v)
        if bad.any():
            k = int(np.argmax(bad))
            raise SurveyError(f"{source}, row {k + 1}, column {name}: value {v[k]!r} is not a finite number")
    bad = (cols["Inc"] < 0) | (cols["Inc"] > 180)
    if bad.any():
        k = int(np.argmax(bad))
        raise SurveyError(f"{source}, row {k + 1}, column Inc: {cols['Inc'][k]:g} deg is outside [0, 180]")
    with np.errstate(over="ignore", invalid="ignore"):
        d = np.diff(cols["MD"])
    if np.any(d <= 0):
        k = int(np.argmax(d <= 0)) + 1
        raise SurveyError(
            f"{source}, row {k + 1}, column MD: {cols['MD'][k]:g} does not increase from {cols['MD'][k - 1]:g}"
        )
    if not np.all(np.isfinite(d)):
        k = int(np.argmax(~np.isfinite(d))) + 1
        raise SurveyError(f"{source}, row {k + 1}, column MD: the course from {cols['MD'][k - 1]:g} to "
                          f"{cols['MD'][k]:g} is longer than a floating-point number can hold")


def check_listing_step(md_start, md_end, step, name="step"):
    """Check a listing interval; return the number of rows it gives from ``md_start`` to ``md_end``.

    Parameters
    ----------
    md_start, md_end : float
        First and last depth (listing units), ``md_end >= md_start``.
    step : float
        Interval (listing units), positive.
    name : str
        The step's name in messages (an option or key, e.g. ``"--step"``).

    Returns
    -------
    int
        Rows of :func:`listing_grid` at most (the grid plus the last depth).

    Raises
    ------
    ValueError
        For a step that is not a positive number, or one that would give
        more than :data:`MAX_LISTING_ROWS` rows (the message gives the
        count and the limit).
    """
    step = float(step)
    if not np.isfinite(step) or step <= 0:
        raise ValueError(f"{name}: {step!r} must be a positive length")
    with np.errstate(over="ignore"):
        rows = np.floor((float(md_end) - float(md_start)) / step) + 2
    if not rows <= MAX_LISTING_ROWS:
        raise ValueError(f"{name}: {step:g} over MD {md_start:g} to {md_end:g} would list {rows:,.0f} rows, more "
                         f"than the limit of {MAX_LISTING_ROWS:,}; use a longer step")
    return int(rows)


def listing_grid(md_start, md_end, step, name="step"):
    """Depths every ``step`` from ``md_start`` below ``md_end``, plus ``md_end``: a listing's rows.

    Checked first by :func:`check_listing_step` (same parameters).
    """
    check_listing_step(md_start, md_end, step, name)
    return np.unique(np.append(np.arange(md_start, md_end, float(step)), md_end))


@dataclass
class Survey:
    """A survey listing with positions by minimum curvature unless told otherwise.

    Attributes
    ----------
    md : array (n,)
        Measured depth of the stations (listing units, ``units``).
    inc, azi : arrays (n,)
        Inclination and azimuth (rad); azimuth is kept in [0, 2 pi).
    units : {"m", "ft"}
        Length unit of MD and positions; sets the DLS course length.
    tie_on : (TVD, North, East), optional
        Position of the first station; default TVD = MD, North = East = 0.
    """

    md: np.ndarray
    inc: np.ndarray
    azi: np.ndarray
    units: str = "m"
    tie_on: tuple | None = None
    _pos: np.ndarray | None = field(default=None, repr=False, compare=False)
    _arc_data: tuple | None = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        check_length_units(self.units)
        self.md = np.asarray(self.md, dtype=float).copy()
        self.inc = np.asarray(self.inc, dtype=float).copy()
        self.azi = wrap_2pi(np.asarray(self.azi, dtype=float))
        validate_listing(self.md, self.inc / DEG, self.azi / DEG)
        if self.tie_on is None:
            self.tie_on = (float(self.md[0]), 0.0, 0.0)
        else:
            self.tie_on = tuple(float(v) for v in self.tie_on)
            if len(self.tie_on) != 3 or not np.all(np.isfinite(self.tie_on)):
                raise ValueError(f"tie_on: {self.tie_on!r} must be three finite numbers TVD, North, East")

    @classmethod
    def from_degrees(cls, md, inc_deg, azi_deg, units="m", tie_on=None, source="survey"):
        """Build from MD and angles in degrees, validating them first."""
        validate_listing(md, inc_deg, azi_deg, source)
        return cls(np.asarray(md, float), np.asarray(inc_deg, float) * DEG, np.asarray(azi_deg, float) * DEG,
                   units, tie_on)

    @property
    def inc_deg(self):
        return self.inc / DEG

    @property
    def azi_deg(self):
        return self.azi / DEG

    def positions(self, method="mcm", tool_length=None):
        """Station positions (North, East, TVD) by ``method``, shape ``(n, 3)``."""
        if method == "mercury" and tool_length is None:
            tool_length = MERCURY_TOOL_LENGTH[self.units]
        if method == "mcm":
            if self._pos is None:
                self._pos = positions(self.md, self.inc, self.azi, "mcm", self.tie_on)
            return self._pos.copy()
        return positions(self.md, self.inc, self.azi, method, self.tie_on, tool_length)

    def dls(self):
        """DLS (deg/30 m or deg/100 ft) of the course ending at each station."""
        return dls(self.md, self.inc, self.azi, self.units)

    def _check_depths(self, md_query):
        s = np.atleast_1d(np.asarray(md_query, dtype=float))
        if not np.all(np.isfinite(s)):
            raise ValueError("md: interpolation depths must be finite")
        lo, hi = self.md[0], self.md[-1]
        out = (s < lo - 1e-9 * max(1.0, abs(lo))) | (s > hi + 1e-9 * max(1.0, abs(hi)))
        if out.any():
            raise ValueError(f"md: {s[out][0]:g} is outside the survey's range [{lo:g}, {hi:g}]")
        return np.clip(s, lo, hi)

    def _arcs(self, s):
        """Tangent, dt/ds, position, inclination, azimuth at depths ``s`` (compiled kernel)."""
        if self._arc_data is None:
            t_st = direction_nev(self.inc, self.azi)
            beta = dogleg(self.inc[:-1], self.azi[:-1], self.inc[1:], self.azi[1:])
            self._arc_data = (t_st, beta, self.positions("mcm"))
        t_st, beta, pos_st = self._arc_data
        k = np.clip(np.searchsorted(self.md, s, side="right") - 1, 0, self.md.size - 2)
        t, dt, pos, inc, azi = arc_eval(s, k, self.md, t_st, beta, pos_st, self.azi)
        return t, dt, pos, inc, azi, beta[k] / DEG / np.diff(self.md)[k] * DLS_COURSE_LENGTH[self.units]

    def at(self, md_query):
        """Inclination, azimuth (rad), position ``(m, 3)`` and DLS along the minimum-curvature arcs.

        Thesis eqs. 3.12-3.13: on the course from station ``i`` to ``i+1``
        with dogleg ``beta`` the tangent at fraction ``lam`` of the course is
        ``t = [sin((1-lam) beta) t_i + sin(lam beta) t_{i+1}] / sin(beta)``,
        and the position is the minimum-curvature step from station ``i``
        over ``lam`` of the course (the same circle). Where the tangent is
        vertical the azimuth is that of the station above. On a station the
        station itself is returned.

        Raises ValueError for a depth outside ``[md[0], md[-1]]``.
        """
        s = self._check_depths(md_query)
        if self.md.size == 1:
            n = s.size
            return (np.full(n, self.inc[0]), np.full(n, self.azi[0]), np.repeat(self.positions()[:1], n, 0),
                    np.zeros(n))
        _, _, pos, inc, azi, d = self._arcs(s)
        for idx in (np.searchsorted(self.md, s, side="left"),):
            hit = (idx < self.md.size) & (self.md[np.minimum(idx, self.md.size - 1)] == s)
            if hit.any():
                inc[hit], azi[hit] = self.inc[idx[hit]], self.azi[idx[hit]]
        return inc, azi, pos, d

    def tangent_and_curvature(self, md_query):
        """Unit tangent ``t`` and its derivative ``dt/ds`` along the arcs, both ``(m, 3)`` in NEV.

        ``dt/ds`` is the curvature vector (1/length unit): its norm is the
        arc's curvature ``beta / dMD`` and it points to the arc's centre.
        Differentiating eq. 3.13 with ``lam = (s - md_i) / dMD``::

            dt/ds = beta / (dMD sin beta) [cos(lam beta) t2 - cos((1 - lam) beta) t1]

        On a station the course below it is used (the course above, at TD).
        """
        if self.md.size < 2:
            raise ValueError("md: a single-station survey has no arcs")
        t, dt, *_ = self._arcs(self._check_depths(md_query))
        return t, dt

    def _grid(self, step):
        """Depths every ``step`` from the first station, plus the last station."""
        return listing_grid(self.md[0], self.md[-1], step)

    def resample(self, step):
        """Listing every ``step`` along the minimum-curvature arcs from the first station.

        The last station is always included. Returns a new :class:`Survey`.
        """
        grid = self._grid(step)
        inc, azi, pos, _ = self.at(grid)
        return Survey(grid, inc, azi, self.units, (pos[0, 2], pos[0, 0], pos[0, 1]))

    def listing(self, method="mcm", tool_length=None, step=None):
        """A :class:`pandas.DataFrame` with :data:`LISTING_COLUMNS` (degrees, listing units).

        With ``step`` the listing is resampled along the minimum-curvature
        arcs (and DLS is that of the course each point lies on); ``step``
        is only meaningful with ``method="mcm"``.
        """
        if step is not None:
            if method != "mcm":
                raise ValueError(f"step: resampling follows minimum-curvature arcs; it cannot be used with "
                                 f"method {method!r}")
            md = self._grid(step)
            inc, azi, pos, d = self.at(md)
            d[0] = 0.0  # the first station has no course above it
        else:
            md, inc, azi, pos, d = self.md, self.inc, self.azi, self.positions(method, tool_length), self.dls()
        return pd.DataFrame(
            {"MD": md, "Inc": inc / DEG, "Azi": wrap_2pi(azi) / DEG, "TVD": pos[:, 2],
             "North": pos[:, 0], "East": pos[:, 1], "DLS": d},
            columns=list(LISTING_COLUMNS),
        )


def read_survey_csv(path, units="m", tie_on=None, solution=None) -> Survey:
    """Read a CSV listing with columns MD, Inc, Azi (degrees; MD in ``units``).

    Column names are matched ignoring case and surrounding spaces; other
    columns are ignored (see :func:`mwd.files.read_csv_columns`; rows are
    data rows counted from 1). A file with a ``solution`` column (the
    ``survey.csv`` of ``simulate``) holds several surveys: ``solution`` names
    the one to read, and a file of several solutions needs it. Raises
    :class:`SurveyError` naming the file, row and column of the first problem.
    """
    check_length_units(units)
    try:
        values = read_csv_columns(path, SURVEY_COLUMNS)
    except ValueError as exc:
        raise SurveyError(str(exc)) from None
    labels = _solution_labels(path)
    if labels is None and solution is not None:
        raise SurveyError(f"{path}: no solution column, so there is no solution {solution!r} to choose")
    if labels is not None:
        if labels.size != values["MD"].size:
            raise SurveyError(f"{path}: column solution has {labels.size} rows, MD has {values['MD'].size}")
        names = list(dict.fromkeys(labels))
        if solution is None and len(names) > 1:
            raise SurveyError(f"{path}: {len(names)} solutions ({', '.join(names)}); choose one with --solution")
        if solution is not None and solution not in names:
            raise SurveyError(f"{path}: no solution {solution!r} (found: {', '.join(names) or 'none'})")
        keep = labels == (solution if solution is not None else names[0]) if names else np.ones(0, bool)
        values = {k: v[keep] for k, v in values.items()}
    return Survey.from_degrees(values["MD"], values["Inc"], values["Azi"], units, tie_on, source=str(path))


def _solution_labels(path):
    """The ``solution`` column of a CSV file as strings (n,), or None if it has none (names as in
    :func:`mwd.files.read_csv_columns`: case and surrounding spaces ignored)."""
    frame = pd.read_csv(path, usecols=lambda c: str(c).strip().lower() == "solution", dtype=str,
                        keep_default_na=False, skip_blank_lines=True, encoding="utf-8-sig")
    if frame.shape[1] == 0:
        return None
    if frame.shape[1] > 1:
        raise SurveyError(f"{path}: {frame.shape[1]} columns name column solution; keep one")
    return frame.iloc[:, 0].str.strip().to_numpy()


def write_survey_csv(survey_or_frame, path, float_format="%.6f"):
    """Write a listing to CSV atomically (a temporary file renamed into place).

    Accepts a :class:`Survey` (written as MD, Inc, Azi) or a DataFrame.
    """
    if isinstance(survey_or_frame, Survey):
        df = pd.DataFrame({"MD": survey_or_frame.md, "Inc": survey_or_frame.inc_deg, "Azi": survey_or_frame.azi_deg})
    else:
        df = survey_or_frame
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".", prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            df.to_csv(fh, index=False, float_format=float_format)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
