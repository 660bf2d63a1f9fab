"""The industry's survey error model (ISCWSA) and a station-only MWD survey simulated against it.

A conventional MWD survey is a list of stations: at each one the tool stops,
its accelerometers and magnetometers are read (thesis eqs. 1.1-1.3), the
inclination and magnetic azimuth are computed, the declination of the
geomagnetic reference is added and the measured depth of the drill pipe is
written beside them; minimum curvature then chains the stations into
North, East and TVD. Nothing of the true path reaches the result.

The ISCWSA error model (Williamson 2000, SPE 67616; the Rev 5 terms of the
ISCWSA/OWSG tool codes) describes the errors of such a survey as a list of
independent *terms*, each a 1-sigma magnitude, a propagation mode and a
weighting function (how one unit of the term changes depth, inclination and
azimuth at a station). This module holds the term tables as data
(``data/reference/iscwsa_*.csv``) and draws the terms in a Monte Carlo
simulation of the physical survey, not of the linearized model:

============================  ====================================================
weighting (term names)        what is drawn and where it acts
============================  ====================================================
``ABXY_TI1``/``ABXY_TI2``     a transverse accelerometer bias on body x and z
                              (one pair per run; the two TI terms of the model
                              are its two toolface-independent parts)
``ABZ``                       the axial accelerometer bias (body y)
``ASXY_TI1..3``, ``ASZ``      accelerometer scale factors, transverse and axial
``MBXY_TI1/2``, ``MBZ``       magnetometer biases, transverse and axial
``MSXY_TI1..3``, ``MSZ``      magnetometer scale factors
``AMIL``                      axial drill-string interference: a field along
                              the tool axis added to the magnetometer reading
``AZ`` (DEC-...)              a declination error: the reference declination
                              used to turn magnetic into true azimuth is off
``DBH`` (DBH-...)             a declination error that scales as ``1/B_h``
                              (crustal and time-varying field, in rad nT)
``SAGE``                      sag: the sensor axis droops below the hole axis
                              by ``eps sin(I)^(1/4)`` (the model's enhanced sag)
``XYM1``..``XYM4``            the sensor axis misaligned with the hole: high
                              side ``eps |sin I|`` (XYM1), right side
                              ``-eps sin I`` (XYM2, an azimuth error ``-eps``),
                              and a body-fixed pair turning with the toolface
                              T: high side ``eps |cos I| cos T`` / right side
                              ``-eps |cos I| sin T`` (XYM3) and high side
                              ``eps |cos I| sin T`` / right ``eps |cos I| cos T``
                              (XYM4)
``DREF``, ``DSF``, ``DST``    the measured depth: ``+eps`` (reference),
                              ``+eps MD`` (scale), ``+eps MD TVD`` (stretch)
``XCLH``, ``XCLA``            the course error of the minimum-curvature
                              assumption on a tortuous hole (the model's Rev 5
                              XCL terms): a position step at the lower station
                              of each course, ``eps dMD max(|dI|, tau dMD)`` to
                              the high side and
                              ``eps dMD max(|sin I sin dA|, tau dMD)`` to the
                              right, ``tau`` the model's tortuosity
============================  ====================================================

The sensor and misalignment terms change the tool's attitude or its
readings, and eqs. 1.1-1.3 turn them into inclination and azimuth, so the
simulation keeps the nonlinearity the model's weighting functions drop.
Only the XCL terms have no physics here (the simulated true path *is* a
minimum-curvature path), so they are added as the model defines them.

Propagation: a ``random`` term is drawn at every station, every other mode
(``systematic``, ``global``, ``within_pad``, ``well``) once per run (one
well, one survey leg). The tool's toolface at the stations is a draw of its
own, one per run, uniform on the circle, unless it is given: the model's
toolface-independent (TI) terms are exact for a toolface that is the same
at every station. Body axes are those of :mod:`mwd.attitude` (y along the
tool, z to the high side at toolface 0), the model's x-y plane is the
body's x-z plane and its z axis the body's y axis.

Units: SI and radians; depth in metres.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from . import paths
from .attitude import borehole_frame_nev
from .magnetics import MagneticField, sensor_readings, survey_from_readings
from .survey import direction_nev, dogleg, inc_azi_from_direction, ratio_factor
from .units import DEG, G0, wrap_2pi, wrap_pi

#: the reference files of the two models, under data/reference
MODEL_FILES = {"ISCWSA MWD Rev5.11": "iscwsa_mwd_rev5_11.csv", "MWD+IFR1+SAG+MS": "iscwsa_mwd_ifr1_sag_ms.csv"}
#: the models' tortuosity for the XCL terms, 1 deg/100 ft (rad/m)
TORTUOSITY = 1.0 * DEG / 30.48
#: gravity the model's weighting functions use (m/s^2)
G_MODEL = 9.80665
#: propagation modes of the term tables; all but ``random`` are one draw per run for one well
PROPAGATIONS = ("random", "systematic", "global", "within_pad", "well")
#: weighting families this module simulates (column ``weighting`` of a term table)
WEIGHTINGS = ("ABXY_TI1", "ABXY_TI2", "ABZ", "ASXY_TI1", "ASXY_TI2", "ASXY_TI3", "ASZ", "MBXY_TI1", "MBXY_TI2",
              "MBZ", "MSXY_TI1", "MSXY_TI2", "MSXY_TI3", "MSZ", "AMIL", "AZ", "DBH", "SAGE", "XYM1", "XYM2",
              "XYM3", "XYM4", "DREF", "DSF", "DST", "XCLH", "XCLA", "ANXY", "ANZ", "MNXY", "MNZ")
#: the physical source of each weighting: TI parts of one sensor pair share one draw
SOURCE_OF = {"ABXY_TI1": "ABXY", "ABXY_TI2": "ABXY", "ASXY_TI1": "ASXY", "ASXY_TI2": "ASXY", "ASXY_TI3": "ASXY",
             "MBXY_TI1": "MBXY", "MBXY_TI2": "MBXY", "MSXY_TI1": "MSXY", "MSXY_TI2": "MSXY", "MSXY_TI3": "MSXY",
             "ANXY": "ANXY", "MNXY": "MNXY", "ANZ": "ANZ", "MNZ": "MNZ"}
#: group of each weighting for a budget by error source
GROUP_OF = {"AB": "accelerometers", "AS": "accelerometers", "AN": "accelerometers", "MB": "magnetometers",
            "MS": "magnetometers", "MN": "magnetometers", "AM": "axial interference", "AZ": "declination",
            "DB": "declination", "SA": "sag", "XY": "misalignment", "DR": "depth", "DS": "depth",
            "XC": "tortuosity (XCL)"}
#: 1-sigma to 95 % scale of a two-dimensional normal ellipse, sqrt(chi2_2(0.95)) = sqrt(-2 ln 0.05)
K95_2D = math.sqrt(-2.0 * math.log(0.05))
#: columns of a stations solution (the survey.csv columns of one solution)
STATION_COLUMNS = ("solution", "MD", "Inc", "Azi", "TVD", "North", "East", "sigma_north_m", "sigma_east_m",
                   "sigma_tvd_m", "ellipse_major_m", "ellipse_minor_m", "ellipse_major_azi_deg", "sigma_highside_m",
                   "sigma_lateral_m", "sigma_along_m")


@dataclass(frozen=True)
class ErrorTerm:
    """One term of an error model.

    Attributes
    ----------
    name : str
        The model's code, e.g. ``"DEC-OS"``.
    weighting : str
        Weighting family, one of :data:`WEIGHTINGS`.
    magnitude : float
        1-sigma magnitude in ``unit`` (SI and radians: m/s2, nT, rad, rad.nT, m, 1/m, or ``-``).
    unit : str
        Unit as the table writes it.
    propagation : str
        One of :data:`PROPAGATIONS`.
    """

    name: str
    weighting: str
    magnitude: float
    unit: str
    propagation: str

    def magnitude_text(self) -> str:
        """The 1-sigma magnitude in the units a reader knows (degrees, mg, ppm, nT, m)."""
        u, v = self.unit, self.magnitude
        if u == "rad":
            return f"{v / DEG:.3g}°"
        if u == "rad.nT":
            return f"{v / DEG:.4g}° nT"
        if u == "m/s2":
            return f"{v / G0 * 1e3:.3g} mg"
        if u == "-":
            return f"{v * 1e6:.4g} ppm" if v < 0.01 else f"{v:g}"
        if u == "1/m":
            return f"{v:.2g} /m"
        return f"{v:g} {u}"

    @property
    def source(self) -> str:
        """The physical source the term is one part of (a TI pair's terms share it)."""
        return SOURCE_OF.get(self.weighting, self.name)

    @property
    def group(self) -> str:
        """The error source the term belongs to in a budget (accelerometers, declination, depth, ...)."""
        return GROUP_OF.get(self.weighting[:2], GROUP_OF.get(self.name[:2], "other"))

    @property
    def per_station(self) -> bool:
        """True for a term drawn anew at every station."""
        return self.propagation == "random"


@dataclass(frozen=True)
class ErrorModel:
    """A named list of :class:`ErrorTerm`; ``tortuosity`` (rad/m) is that of the XCL terms."""

    name: str
    terms: tuple
    tortuosity: float = TORTUOSITY
    source: str = ""

    def names(self):
        return [t.name for t in self.terms]

    def table(self) -> pd.DataFrame:
        """The terms as a table: name, weighting, magnitude, unit, propagation, source and group."""
        return pd.DataFrame([{"term": t.name, "weighting": t.weighting, "magnitude": t.magnitude, "unit": t.unit,
                              "propagation": t.propagation, "source": t.source, "group": t.group}
                             for t in self.terms])

    def select(self, terms=None, exclude=()):
        """A model with only the terms named in ``terms`` (all by default) and none of ``exclude``.

        Names are term names (``"DEC-OS"``), physical sources (``"ABXY"`` for both
        TI parts) or groups (``"declination"``). Raises ValueError for a name
        that matches nothing.
        """
        def match(t, names):
            return t.name in names or t.source in names or t.group in names

        for names in (terms or (), exclude):
            known = {t.name for t in self.terms} | {t.source for t in self.terms} | {t.group for t in self.terms}
            for n in names:
                if n not in known:
                    raise ValueError(f"terms: {n!r} is not a term, source or group of model {self.name!r}")
        keep = tuple(t for t in self.terms if (terms is None or match(t, terms)) and not match(t, exclude))
        return ErrorModel(self.name, keep, self.tortuosity, self.source)

    def replace(self, new_terms, name=None):
        """A model whose terms of the weighting families of ``new_terms`` are replaced by them (others added)."""
        families = {t.weighting for t in new_terms}
        kept = tuple(t for t in self.terms if t.weighting not in families)
        return ErrorModel(name or self.name, kept + tuple(new_terms), self.tortuosity, self.source)


def read_error_model(path, name=None) -> ErrorModel:
    """Read a term table (CSV with ``#`` comments; columns term, weighting, magnitude, unit, propagation).

    Raises ValueError naming the file, row and field of the first bad value.
    """
    path = Path(path)
    try:
        df = pd.read_csv(path, comment="#", dtype={"term": str, "weighting": str, "unit": str, "propagation": str})
    except (OSError, pd.errors.ParserError) as exc:
        raise ValueError(f"{path}: cannot read the term table ({exc})") from None
    need = ("term", "weighting", "magnitude", "unit", "propagation")
    for c in need:
        if c not in df.columns:
            raise ValueError(f"{path}: column {c!r} is missing")
    terms = []
    for i, row in enumerate(df.itertuples(index=False), start=1):
        if row.weighting not in WEIGHTINGS:
            raise ValueError(f"{path}, row {i}, field weighting: {row.weighting!r} is not one of "
                             f"{', '.join(WEIGHTINGS)}")
        if row.propagation not in PROPAGATIONS:
            raise ValueError(f"{path}, row {i}, field propagation: {row.propagation!r} is not one of "
                             f"{', '.join(PROPAGATIONS)}")
        mag = float(row.magnitude)
        if not (np.isfinite(mag) and mag >= 0):
            raise ValueError(f"{path}, row {i}, field magnitude: {row.magnitude!r} is not a non-negative number")
        terms.append(ErrorTerm(str(row.term), row.weighting, mag, str(row.unit), row.propagation))
    _check_pairs(terms, str(path))
    return ErrorModel(name or path.stem, tuple(terms), TORTUOSITY, str(path))


def _check_pairs(terms, where):
    """The TI parts of one sensor pair must carry one magnitude and one propagation (they are one draw)."""
    by_source = {}
    for t in terms:
        if t.source != t.name:
            first = by_source.setdefault(t.source, t)
            if (first.magnitude, first.propagation) != (t.magnitude, t.propagation):
                raise ValueError(f"{where}: term {t.name}: magnitude/propagation {t.magnitude:g}/{t.propagation} "
                                 f"differ from {first.name}'s {first.magnitude:g}/{first.propagation}; the TI parts "
                                 f"of {t.source} are one physical draw")


@functools.lru_cache(maxsize=None)
def _packaged_model(name) -> ErrorModel:
    """A model of :data:`MODEL_FILES`, read once per process (the models are immutable)."""
    return read_error_model(paths.data_path("reference/" + MODEL_FILES[name]), name)


def load_error_model(name="ISCWSA MWD Rev5.11") -> ErrorModel:
    """One of the models of :data:`MODEL_FILES` by name, or a term table by path."""
    if name in MODEL_FILES:
        return _packaged_model(name)
    if Path(name).suffix == ".csv":
        return read_error_model(name)
    raise ValueError(f"model: {name!r} is neither one of {', '.join(MODEL_FILES)} nor a .csv term table")


def table_5_1_sensor_terms(model, averaging_s=10.0, rate_hz=100.0, g=G_MODEL):
    """The sensor terms of a :class:`mwd.sensors.SensorModel` (thesis Table 5-1 by default) for a station survey.

    Accelerometer and magnetometer bias and scale factor on every axis (one
    draw per run, the turn-on values of :func:`mwd.sensors.corrupt`), and
    their white noise averaged over a station's ``averaging_s`` seconds of
    readings at ``rate_hz`` (one draw per station). Gyro terms play no part
    in a station survey.

    Returns
    -------
    tuple of ErrorTerm
        Named ``T51-...``; with :meth:`ErrorModel.replace` they take the place
        of a model's AB/AS/MB/MS terms and keep its shared terms.
    """
    if not (averaging_s > 0 and rate_hz > 0):
        raise ValueError(f"averaging_s, rate_hz: {averaging_s!r}, {rate_hz!r} must be positive")
    a, m = model.accel, model.mag
    acc_noise = a.white_noise / math.sqrt(averaging_s)  # (m/s^2)/sqrt(Hz) over T seconds
    mag_noise = m.noise / math.sqrt(averaging_s * rate_hz)
    rows = [("ABXY_TI1", a.bias, "m/s2", "systematic"), ("ABXY_TI2", a.bias, "m/s2", "systematic"),
            ("ABZ", a.bias, "m/s2", "systematic"),
            ("ASXY_TI1", a.scale_factor, "-", "systematic"), ("ASXY_TI2", a.scale_factor, "-", "systematic"),
            ("ASXY_TI3", a.scale_factor, "-", "systematic"), ("ASZ", a.scale_factor, "-", "systematic"),
            ("MBXY_TI1", m.bias, "nT", "systematic"), ("MBXY_TI2", m.bias, "nT", "systematic"),
            ("MBZ", m.bias, "nT", "systematic"),
            ("MSXY_TI1", m.scale_factor, "-", "systematic"), ("MSXY_TI2", m.scale_factor, "-", "systematic"),
            ("MSXY_TI3", m.scale_factor, "-", "systematic"), ("MSZ", m.scale_factor, "-", "systematic"),
            ("ANXY", acc_noise, "m/s2", "random"), ("ANZ", acc_noise, "m/s2", "random"),
            ("MNXY", mag_noise, "nT", "random"), ("MNZ", mag_noise, "nT", "random")]
    return tuple(ErrorTerm("T51-" + w.replace("_", "-"), w, float(v), u, p) for w, v, u, p in rows)


# --------------------------------------------------------------------------------------------------------------
# the simulation


@dataclass
class StationDraws:
    """The Monte Carlo of a station-only survey.

    Attributes
    ----------
    md, inc, azi : arrays (n,)
        The true stations: MD (m), inclination and azimuth (rad).
    pos_true : array (d, n, 3)
        True North, East, TVD of the stations (m, from the wellhead) in each
        draw: the minimum-curvature path of the true stations, moved by the
        tortuosity of the XCL terms when the model has them.
    md_meas, inc_meas, azi_meas : arrays (d, n)
        The surveyed listing of each draw (m, rad).
    pos : array (d, n, 3)
        North, East, TVD of each draw's stations by minimum curvature (m).
    toolface : array (d, n)
        Gravity toolface of the tool at the stations (rad).
    model : ErrorModel
        The terms drawn.
    extra : dict
        ``"draws"``: each physical source's draw in its unit, (d, 1, k) per
        run or (d, n, k) per station (k = 2 for a transverse pair).
    """

    md: np.ndarray
    inc: np.ndarray
    azi: np.ndarray
    pos_true: np.ndarray
    md_meas: np.ndarray
    inc_meas: np.ndarray
    azi_meas: np.ndarray
    pos: np.ndarray
    toolface: np.ndarray
    model: ErrorModel
    extra: dict = field(default_factory=dict)

    @property
    def errors_nev(self):
        """Position errors, surveyed minus true, North, East, TVD (m), shape (d, n, 3)."""
        return self.pos - self.pos_true

    @property
    def planned(self):
        """The minimum-curvature path of the true stations (m), shape (n, 3)."""
        return mcm_positions(self.md, self.inc, self.azi, self.pos_true[0, 0])

    @property
    def errors_hla(self):
        """Position errors in the hole's high side, lateral (right) and along-hole axes (m), shape (d, n, 3)."""
        t, h, r = borehole_frame_nev(self.inc, self.azi)
        e = self.errors_nev
        return np.stack([np.sum(e * h, -1), np.sum(e * r, -1), np.sum(e * t, -1)], axis=-1)

    def cov_nev(self):
        """Sample covariance of the NEV errors over the draws (about their mean), shape (n, 3, 3)."""
        return _sample_cov(self.errors_nev)

    def sigma_nev(self):
        """1-sigma North, East, TVD at each station (m), shape (n, 3)."""
        return np.sqrt(np.einsum("nii->ni", self.cov_nev()))

    def sigma_hla(self):
        """1-sigma high side, lateral, along hole at each station (m), shape (n, 3)."""
        return np.sqrt(np.einsum("nii->ni", _sample_cov(self.errors_hla)))


def _sample_cov(e):
    """Covariance over axis 0 of ``e`` (d, n, k), shape (n, k, k)."""
    d = e - e.mean(axis=0)
    return np.einsum("dni,dnj->nij", d, d) / max(e.shape[0] - 1, 1)


def _rng(rng):
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


def mcm_positions(md, inc, azi, start):
    """Minimum-curvature positions of many listings at once (thesis eqs. 3.1, 3.3-3.5).

    Parameters
    ----------
    md, inc, azi : arrays (..., n)
        Listings along the last axis (m, rad).
    start : array (..., 3)
        North, East, TVD of the first station (m).

    Returns
    -------
    array (..., n, 3)
    """
    beta = dogleg(inc[..., :-1], azi[..., :-1], inc[..., 1:], azi[..., 1:])
    t = direction_nev(inc, azi)
    step = 0.5 * (np.diff(md, axis=-1) * ratio_factor(beta))[..., None] * (t[..., :-1, :] + t[..., 1:, :])
    out = np.empty(np.broadcast_shapes(md.shape, inc.shape) + (3,))
    out[..., 0, :] = start
    out[..., 1:, :] = np.asarray(start)[..., None, :] + np.cumsum(step, axis=-2)
    return out


def _draw(model, n_draws, n, rng):
    """Unit normal draws per physical source: (d, 1, k) per run or (d, n, k) per station, and the magnitudes."""
    draws = {}
    for t in model.terms:
        if t.source in draws:
            continue
        width = 2 if t.source in ("ABXY", "ASXY", "MBXY", "MSXY", "ANXY", "MNXY") else 1
        shape = (n_draws, n if t.per_station else 1, width)
        draws[t.source] = (t, t.magnitude * rng.standard_normal(shape))
    return draws


def axis_offsets(inc, tf, total):
    """High-side and right-side angles (rad) by which sag and misalignment turn the sensor axis off the hole's.

    ``inc`` (..., n) the hole's inclination and ``tf`` the gravity toolface (rad); ``total(weighting)``
    the sum of the drawn terms of one weighting family (rad; zero for a family the model lacks):
    ``SAGE sin(I)^(1/4) + XYM1 |sin I| + |cos I| (XYM3 cos T + XYM4 sin T)`` to the high side and
    ``-XYM2 sin I + |cos I| (-XYM3 sin T + XYM4 cos T)`` to the right. Returns ``(d_high, d_right)``.
    """
    si, ci = np.sin(inc), np.cos(inc)
    ct, st = np.cos(tf), np.sin(tf)
    d_high = (total("SAGE") * np.abs(si) ** 0.25 + total("XYM1") * np.abs(si)
              + np.abs(ci) * (total("XYM3") * ct + total("XYM4") * st))
    d_right = -total("XYM2") * si + np.abs(ci) * (-total("XYM3") * st + total("XYM4") * ct)
    return d_high, d_right


def tilted_axis(inc, azi, d_high, d_right):
    """Inclination and azimuth (rad) of the axis turned by ``d_high`` to the high side and ``d_right`` to the
    right of the direction ``inc``, ``azi`` (rad, broadcasting): the sensor axis of :func:`axis_offsets`."""
    t, h, r = borehole_frame_nev(inc, azi)
    t_s = t + d_high[..., None] * h + d_right[..., None] * r
    t_s /= np.linalg.norm(t_s, axis=-1, keepdims=True)
    return inc_azi_from_direction(t_s, azi)


def measured_depth(md, tvd, total):
    """The measured depth with the depth terms (m): ``MD + DREF + DSF MD + DST MD TVD``; ``md``, ``tvd`` (m)
    true, ``total(weighting)`` as in :func:`axis_offsets` (m, 1, 1/m)."""
    return md + total("DREF") + total("DSF") * md + total("DST") * md * tvd


def simulate_stations(md, inc, azi, field: MagneticField, model: ErrorModel, n_draws=500, rng=None,
                      toolface=None, tie_on=(0.0, 0.0, 0.0), tvd=None, g=G_MODEL) -> StationDraws:
    """Monte Carlo of a station-only MWD survey of a well with the terms of ``model``.

    Parameters
    ----------
    md, inc, azi : arrays (n,)
        The true stations: MD (m), inclination and true azimuth (rad).
    field : MagneticField
        The true geomagnetic field at the site (:func:`mwd.magnetics.field_at`).
    model : ErrorModel
        The terms to draw (:func:`load_error_model`, :meth:`ErrorModel.select`).
    n_draws : int
        Number of draws.
    rng : numpy.random.Generator or int or None
        Source of every draw.
    toolface : array (n,) or (n_draws, n), optional
        Gravity toolface of the tool at each station (rad); by default one
        uniform draw per run, the same at every station.
    tie_on : (North, East, TVD)
        True position of the first station (m); the first station's depth
        error moves its surveyed position along the true hole.
    tvd : array (n,), optional
        True TVD of the stations for the stretch term; by default from the
        true listing by minimum curvature.
    g : float
        Gravity (m/s^2).

    Returns
    -------
    StationDraws
    """
    md, inc, azi = (np.asarray(v, dtype=float) for v in (md, inc, azi))
    n = md.size
    if not (inc.shape == azi.shape == (n,)) or n < 2:
        raise ValueError(f"md, inc, azi: need at least two stations of equal length (got {md.shape}, {inc.shape}, "
                         f"{azi.shape})")
    n_draws = int(n_draws)
    if n_draws < 2:
        raise ValueError(f"n_draws: {n_draws} must be at least 2")
    rng = _rng(rng)
    pos_true = mcm_positions(md, inc, azi, np.asarray(tie_on, float))
    tvd = pos_true[:, 2] if tvd is None else np.asarray(tvd, float)
    if toolface is None:
        tf = np.broadcast_to(rng.uniform(0.0, 2 * np.pi, (n_draws, 1)), (n_draws, n))
    else:
        tf = np.broadcast_to(np.asarray(toolface, float), (n_draws, n))
    draws = _draw(model, n_draws, n, rng)

    def eps(source, k=0):
        """The draw of a source, (d, n) broadcast; zero when the model has no such term."""
        if source not in draws:
            return np.zeros((1, 1))
        return draws[source][1][..., k]

    def total(weighting):
        """Sum of the draws of every term of one weighting family (d, n)."""
        out = np.zeros((1, 1))
        for t, x in draws.values():
            if t.weighting == weighting:
                out = out + x[..., 0]
        return out

    # 1. the sensor axis: sag and misalignment turn it away from the hole's axis
    si = np.sin(inc)
    d_high, d_right = axis_offsets(inc, tf, total)
    t, h, r = borehole_frame_nev(inc, azi)
    inc_s, azi_s = tilted_axis(inc, azi, d_high, d_right)

    # 2. the readings of a tool at that attitude in the true field, corrupted by the sensor terms
    f_b, B_b = sensor_readings(inc_s, azi_s, tf, field, g)
    f_b = f_b.copy()
    B_b = B_b.copy()
    for k, ax in ((0, 0), (1, 2)):  # the transverse pair: body x and z
        f_b[..., ax] = f_b[..., ax] * (1 + eps("ASXY", k)) + eps("ABXY", k) + eps("ANXY", k)
        B_b[..., ax] = B_b[..., ax] * (1 + eps("MSXY", k)) + eps("MBXY", k) + eps("MNXY", k)
    f_b[..., 1] = f_b[..., 1] * (1 + total("ASZ")) + total("ABZ") + total("ANZ")
    B_b[..., 1] = B_b[..., 1] * (1 + total("MSZ")) + total("MBZ") + total("MNZ") + total("AMIL")

    # 3. eqs. 1.1-1.3 and the reference declination with its errors
    inc_m, azi_mag, _ = survey_from_readings(f_b, B_b)
    dec_used = field.declination + total("AZ") + total("DBH") / field.horizontal
    azi_m = wrap_2pi(azi_mag + dec_used)

    # 4. the measured depth
    md_m = measured_depth(md, tvd, total)
    md_m = np.broadcast_to(md_m, (n_draws, n))

    # 5. minimum curvature from the tie-on, moved along the hole by the first station's depth error (at a
    # vertical wellhead station this is the tie-on of :class:`mwd.survey.Survey`: TVD = MD, North = East = 0)
    start = np.asarray(tie_on, float) + (md_m[:, :1] - md[0]) * t[0]
    pos = mcm_positions(md_m, inc_m, azi_m, start)

    # 6. the course error of the minimum-curvature assumption: the true hole is tortuous, so its stations lie
    # off the minimum-curvature path of the true stations by a step per course (position-direct)
    dmd = np.diff(md)
    dI = np.abs(np.diff(inc))
    dA = np.abs(wrap_pi(np.diff(azi)))
    tau = model.tortuosity
    steps = np.zeros((n_draws, n, 3))
    weightings = {tt.weighting for tt in model.terms}
    if "XCLH" in weightings:
        w = dmd * np.maximum(dI, tau * dmd)
        steps[:, 1:] += (total("XCLH")[:, 1:] * w)[..., None] * h[1:]
    if "XCLA" in weightings:
        w = dmd * np.maximum(np.abs(si[1:] * np.sin(dA)), tau * dmd)
        steps[:, 1:] += (total("XCLA")[:, 1:] * w)[..., None] * r[1:]
    truth = pos_true + np.cumsum(steps, axis=1)
    return StationDraws(md, inc, azi, truth, md_m.copy(), np.broadcast_to(inc_m, (n_draws, n)).copy(),
                        np.broadcast_to(azi_m, (n_draws, n)).copy(), pos, np.asarray(tf).copy(), model,
                        {"draws": {k: x for k, (_, x) in draws.items()}})


def term_budget(md, inc, azi, field, model, n_draws=500, rng=None, by="group", **kw):
    """1-sigma at the last station, one error source at a time (each run with the same seed).

    Parameters
    ----------
    by : {"group", "source"}
        One run per budget group (:attr:`ErrorTerm.group`) or per physical source.
    Other parameters as :func:`simulate_stations`; ``rng`` must be a seed
    (an int) so that each run draws the same numbers.

    Returns
    -------
    DataFrame
        Index the group or source; columns ``highside``, ``lateral``, ``along``,
        ``north``, ``east``, ``tvd`` (m, 1 sigma at the last station).
    """
    if by not in ("group", "source"):
        raise ValueError(f"by: {by!r} must be 'group' or 'source'")
    keys = []
    for t in model.terms:
        k = getattr(t, by)
        if k not in keys:
            keys.append(k)
    rows = {}
    for k in keys:
        sd = simulate_stations(md, inc, azi, field, model.select([k]), n_draws, rng, **kw)
        hla, nev = sd.sigma_hla()[-1], sd.sigma_nev()[-1]
        rows[k] = dict(zip(("highside", "lateral", "along", "north", "east", "tvd"), np.r_[hla, nev]))
    return pd.DataFrame.from_dict(rows, orient="index")


# --------------------------------------------------------------------------------------------------------------
# ellipses and the stations solution


def horizontal_ellipse(cov_nev):
    """1-sigma semi-axes (m) and major-axis azimuth (rad, [0, pi)) of the horizontal error ellipse.

    ``cov_nev`` (..., 3, 3) or (..., 2, 2); returns ``major, minor, azimuth``, each (...).
    """
    c = np.asarray(cov_nev, float)[..., :2, :2]
    a, b, d = c[..., 0, 0], c[..., 0, 1], c[..., 1, 1]
    mean, diff = 0.5 * (a + d), np.hypot(0.5 * (a - d), b)
    major = np.sqrt(np.maximum(mean + diff, 0.0))
    minor = np.sqrt(np.maximum(mean - diff, 0.0))
    azi = np.mod(0.5 * np.arctan2(2 * b, a - d), np.pi)
    return major, minor, azi


def share_inside_ellipse(errors_ne, cov_ne, k=K95_2D):
    """Share of horizontal errors (d, 2) inside the ellipse ``e^T C^-1 e <= k^2`` of covariance ``cov_ne`` (2, 2)."""
    e = np.asarray(errors_ne, float)
    q = np.einsum("di,ij,dj->d", e, np.linalg.inv(np.asarray(cov_ne, float)[:2, :2]), e)
    return float(np.mean(q <= k * k))


def stations_solution(sd: StationDraws, draw=0, solution="stations") -> pd.DataFrame:
    """The survey of one draw as a listing with the Monte Carlo's spread as its sigmas.

    Columns :data:`STATION_COLUMNS`: MD, Inc, Azi as the tool reported them
    (m, degrees), TVD, North, East by minimum curvature from the wellhead
    (m, as ``python -m mwd survey`` gives them), and the 1-sigma North,
    East, TVD, the horizontal ellipse (semi-axes in m, major-axis azimuth in
    degrees) and the high side, lateral and along-hole sigmas of all draws.
    """
    cov = sd.cov_nev()
    sn = np.sqrt(np.einsum("nii->ni", cov))
    hla = sd.sigma_hla()
    major, minor, az = horizontal_ellipse(cov)
    p = sd.pos[draw]
    return pd.DataFrame({"solution": solution, "MD": sd.md_meas[draw], "Inc": sd.inc_meas[draw] / DEG,
                         "Azi": sd.azi_meas[draw] / DEG, "TVD": p[:, 2], "North": p[:, 0], "East": p[:, 1],
                         "sigma_north_m": sn[:, 0], "sigma_east_m": sn[:, 1], "sigma_tvd_m": sn[:, 2],
                         "ellipse_major_m": major, "ellipse_minor_m": minor, "ellipse_major_azi_deg": az / DEG,
                         "sigma_highside_m": hla[:, 0], "sigma_lateral_m": hla[:, 1], "sigma_along_m": hla[:, 2]},
                        columns=list(STATION_COLUMNS))


# --------------------------------------------------------------------------------------------------------------
# a well's stations and the reference solution


def welleng_covariances(md, inc, azi, field: MagneticField, location, model, date) -> dict:
    """welleng's linearized ISCWSA covariances of the stations ``md`` (m), ``inc``, ``azi`` (rad), the outside
    reference the chapters set the simulation beside.

    ``field`` is the reference field (:class:`mwd.magnetics.MagneticField`), ``location`` the surface
    (:class:`mwd.earth.SurfaceLocation`), ``model`` the name of one of welleng's error models (e.g.
    ``"ISCWSA MWD Rev5.11"``) and ``date`` its survey date. welleng's header takes degrees. Returns
    ``{"cov_nev": (n, 3, 3), "cov_hla": (n, 3, 3), "terms": {term: (3, 3) NEV covariance at TD}}`` in m^2,
    North-East-Vertical down and high side-lateral-along hole. Needs welleng (the test and book extras).
    """
    import warnings

    import welleng

    header = welleng.survey.SurveyHeader(
        latitude=location.lat / DEG, longitude=location.lon / DEG, altitude=location.h, survey_date=date,
        azi_reference="true", b_total=field.total, dip=field.dip / DEG, declination=field.declination / DEG,
        deg=True, depth_unit="meters")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # it warns that it works offline
        s = welleng.survey.Survey(md=md, inc=np.asarray(inc) / DEG, azi=np.asarray(azi) / DEG, header=header,
                                  error_model=model)
    terms = {k: np.asarray(e.cov_NEV)[-1] for k, e in s.err.errors.errors.items()}
    return {"cov_nev": np.asarray(s.cov_nev), "cov_hla": np.asarray(s.cov_hla), "terms": terms}


def plan_stations(plan, step=30.0, md=None):
    """True stations of a planned well: MD every ``step`` metres from the wellhead plus TD, or at ``md``.

    Returns ``md, inc, azi`` (m, rad, rad), each (n,).
    """
    well = plan.survey_m()
    if md is None:
        md = np.unique(np.append(np.arange(well.md[0], well.md[-1], float(step)), well.md[-1]))
    md = np.asarray(md, float)
    inc, azi, _, _ = well.at(md)
    return md, inc, azi


def mwd_stations(plan, sensor_model=None, error_model="ISCWSA MWD Rev5.11", date="2018-01-01", n_draws=500,
                 rng=None, step=30.0, md=None, toolface=None, averaging_s=10.0, rate_hz=100.0, exclude=(),
                 draw=0):
    """The conventional MWD survey of a planned well with a scenario's sensors and the model's shared terms.

    The sensor terms (accelerometer and magnetometer bias, scale factor,
    noise) are those of ``sensor_model`` (a :class:`mwd.sensors.SensorModel`,
    e.g. the thesis' Table 5-1 preset: :func:`table_5_1_sensor_terms`); the
    terms every magnetic survey shares (declination, axial interference,
    sag, misalignment, depth, XCL) are those of ``error_model``. With no
    ``sensor_model`` the model's own sensor terms are used.

    Returns
    -------
    frame : DataFrame
        :func:`stations_solution` of draw ``draw``.
    draws : StationDraws
        All draws (the same ``rng`` gives the same draws).
    """
    from .magnetics import field_at

    model = load_error_model(error_model) if isinstance(error_model, str) else error_model
    if sensor_model is not None:
        model = model.replace(table_5_1_sensor_terms(sensor_model, averaging_s, rate_hz),
                              name=f"{model.name} with {sensor_model.name} sensors")
    if exclude:
        model = model.select(exclude=exclude)
    if plan.surface is None:
        raise ValueError("plan: the well has no surface location (surface_lat, surface_lon, surface_elevation), "
                         "which the geomagnetic reference needs")
    md, inc, azi = plan_stations(plan, step, md)
    sd = simulate_stations(md, inc, azi, field_at(plan.surface, date), model, n_draws, rng, toolface=toolface)
    return stations_solution(sd, draw), sd


# --------------------------------------------------------------------------------------------------------------
# comparisons with the linearized model

#: columns of a sigma table (1 sigma, m)
SIGMA_COLUMNS = ("highside", "lateral", "along", "tvd")


def _hla_of(cov_nev, inc, azi):
    """High side, lateral, along-hole 1-sigma (m) of NEV covariances (..., 3, 3) at directions inc, azi (...)."""
    t, h, r = borehole_frame_nev(inc, azi)
    return np.stack([np.sqrt(np.maximum(np.einsum("...i,...ij,...j->...", v, cov_nev, v), 0.0)) for v in (h, r, t)],
                    axis=-1)


def sigma_table(md, inc, azi, cov_nev) -> pd.DataFrame:
    """1-sigma high side, lateral, along hole and TVD (m) of NEV covariances ``(n, 3, 3)`` at the stations.

    Index MD (m); columns :data:`SIGMA_COLUMNS`.
    """
    cov_nev = np.asarray(cov_nev, float)
    hla = _hla_of(cov_nev, np.asarray(inc), np.asarray(azi))
    return pd.DataFrame(np.c_[hla, np.sqrt(cov_nev[:, 2, 2])], index=pd.Index(np.asarray(md), name="MD"),
                        columns=list(SIGMA_COLUMNS))


def draws_sigma_table(sd: StationDraws) -> pd.DataFrame:
    """:func:`sigma_table` of a Monte Carlo's sample covariance."""
    return sigma_table(sd.md, sd.inc, sd.azi, sd.cov_nev())


def covariance_budget(term_cov, model: ErrorModel, inc_td, azi_td, by="group") -> pd.DataFrame:
    """A linearized model's 1-sigma at TD summed by budget group (or source), the columns of :func:`term_budget`.

    ``term_cov`` maps each term name of ``model`` to its NEV covariance at TD (3, 3), m^2 (e.g.
    welleng's ``ErrorModel.errors.errors[name].cov_NEV`` at the last station); ``inc_td``, ``azi_td``
    (rad) the direction at TD.
    """
    sums = {}
    for t in model.terms:
        k = getattr(t, by)
        sums[k] = sums.get(k, 0.0) + np.asarray(term_cov[t.name])
    rows = {}
    for k, c in sums.items():
        hla = _hla_of(c, inc_td, azi_td)
        rows[k] = dict(zip(("highside", "lateral", "along", "north", "east", "tvd"),
                           np.r_[hla, np.sqrt(np.abs(np.diag(c)))]))
    return pd.DataFrame.from_dict(rows, orient="index")


def scenario_stations(scn, seed=None, n_draws=500, error_model="ISCWSA MWD Rev5.11", averaging_s=10.0):
    """The station-only MWD survey of a scenario: its well, stations, sensors, date and seed.

    The stations are those of the scenario's drilling schedule (one per
    stand, :func:`mwd.kinematics.motion_profile`); the sensor terms are the
    scenario's sensor model (:func:`table_5_1_sensor_terms`, averaged over
    ``averaging_s`` seconds at the schedule's rate), the shared terms those
    of ``error_model``. ``seed`` (default the scenario's) sets every draw.

    Returns
    -------
    frame, draws
        As :func:`mwd_stations`: the listing of the first draw with the
        spread of ``n_draws`` draws as its sigmas, and the draws.
    """
    from .kinematics import motion_profile

    well = scn.plan.survey_m()
    md = motion_profile(float(well.md[0]), float(well.md[-1]), scn.schedule).stations["md_m"].to_numpy()
    seed = scn.seed if seed is None else int(seed)
    return mwd_stations(scn.plan, scn.model, error_model, scn.date, n_draws, np.random.default_rng(seed), md=md,
                        averaging_s=averaging_s, rate_hz=scn.schedule.rate_hz)
