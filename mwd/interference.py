"""Drill-string magnetic interference, the tool's reference field, and three corrections.

The magnetized drill string above and below the non-magnetic collars adds a
field to what the magnetometers read. Its part along the tool axis (body
``y``; ISCWSA's axial magnetic interference, AMIL) is the same whatever the
toolface and so never averages out; its cross-axial part (body ``x``, ``z``)
is fixed in the tool, so at a station it acts as a magnetometer bias and
while the string rotates it turns with the tool and averages out of a
reading taken over whole turns. What does not average out with rotation:
the axial part and the axial magnetometer bias, the magnetometers' scale
factors (they scale the Earth's field, which does not rotate with the tool)
and any field induced in the string by the Earth's field (it points along
the Earth's field, not along body axes). :class:`Interference` holds one
axial and one cross-axial value per bottom-hole assembly (BHA), changing at
given times.

The tool's *reference field* (declination, dip, total field from a model
such as IGRF) is wrong by the model's error; :class:`ReferenceErrors` draws
that error once per run. The declination error enters every magnetic
azimuth as it is; the dip and total-field errors enter the corrections
below, which compare the readings with the reference.

Corrections, each one function:

* :func:`short_collar` - replace the axial reading by the one the reference
  field requires (total field or dip), station by station;
* :func:`multi_station` - magnetometer biases and scale factors estimated by
  least squares from many stations against the reference total field and
  dip (multi-station analysis, MSA);
* :func:`ins_estimate` - the biases estimated from the difference between
  the magnetic headings and the INS's gyro-carried headings at the stations
  (an estimator on the INS's station azimuths, outside the navigation
  filter);
* the interference as states of the navigation filter
  (``FilterConfig.interference_state``): :func:`interference_state_table`
  gives the heading updates' sensitivity to it, :func:`filter_interference`
  the filter's estimate per BHA, and :func:`station_errors` the stations
  corrected with it beside the other corrections (:func:`filter_draw` on
  filter runs, cached by :func:`write_filter_results`).

:func:`simulate_stations` draws the readings of a run's stations (a
station-level Monte Carlo: no filter run), :func:`compare` applies the
corrections and returns the azimuth errors.

Units: nT, rad, s; body axes as in :mod:`mwd.magnetics`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .magnetics import MagneticField, sensor_readings, survey_from_readings
from .units import DEG, HOUR, wrap_2pi, wrap_pi

#: names of the corrections, in the order tables list them
CORRECTIONS = ("short_collar", "multi_station", "ins")
#: the columns of :func:`compare` and of the summary tables
METHODS = ("uncorrected",) + CORRECTIONS
#: a further method :func:`compare` knows: the INS estimate from the headings alone (no field residuals)
INS_HEADINGS = "ins_headings"
#: below this inclination (rad) a heading is the bearing of body z (as :class:`mwd.aiding.AidingConfig`)
VERTICAL_INCLINATION = 5.0 * DEG


# --------------------------------------------------------------------------
# the interference and the reference field
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Interference:
    """Drill-string interference in body axes (nT), one value per bottom-hole assembly.

    Attributes
    ----------
    starts : tuple of float
        Time (s from the start of the run) from which each BHA is in the
        hole; the first is 0, the rest increasing.
    axial : tuple of float
        Field along the tool axis (body ``y``) of each BHA (nT).
    cross : tuple of (float, float)
        Cross-axial field (body ``x``, ``z``) of each BHA (nT), fixed in the tool.
    """

    starts: tuple = (0.0,)
    axial: tuple = (0.0,)
    cross: tuple = ((0.0, 0.0),)

    def __post_init__(self):
        n = len(self.starts)
        if not (n >= 1 and len(self.axial) == n and len(self.cross) == n):
            raise ValueError(f"interference: starts, axial and cross need one entry per BHA, got "
                             f"{len(self.starts)}, {len(self.axial)}, {len(self.cross)}")
        if self.starts[0] != 0.0 or any(b <= a for a, b in zip(self.starts, self.starts[1:])):
            raise ValueError(f"interference: starts {self.starts!r} must begin at 0 s and increase")
        vals = list(self.starts) + list(self.axial) + [c for xz in self.cross for c in xz]
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals):
            raise ValueError("interference: every value must be a finite number")

    @classmethod
    def constant(cls, axial, cross=(0.0, 0.0)):
        """One BHA for the whole run."""
        return cls((0.0,), (float(axial),), (tuple(map(float, cross)),))

    @property
    def vectors(self):
        """(n_bha, 3) interference vectors in body axes (nT)."""
        return np.array([[c[0], a, c[1]] for a, c in zip(self.axial, self.cross)], dtype=float)

    @property
    def is_zero(self):
        return not np.any(self.vectors)

    def bha_index(self, t):
        """Index of the BHA in the hole at times ``t`` (s), ``(n,)`` integers."""
        k = np.searchsorted(np.asarray(self.starts), np.asarray(t, dtype=float), side="right") - 1
        return np.clip(k, 0, None)

    def field_b(self, t):
        """Interference at times ``t`` (s), ``(n, 3)`` in body axes (nT)."""
        return self.vectors[self.bha_index(t)]

    def check_against(self, total, where="interference"):
        """ValueError ``"<where>: ..."`` if any BHA's field is not smaller than the total field ``total`` (nT)."""
        for i, v in enumerate(self.vectors):
            m = float(np.linalg.norm(v))
            if m >= total:
                raise ValueError(f"{where}: BHA {i + 1}'s interference of {m:.0f} nT is not smaller than the "
                                 f"Earth's total field here, {total:.0f} nT")


@dataclass(frozen=True)
class ReferenceErrors:
    """Standard deviations of the tool's reference field: declination, dip (rad) and total field (nT)."""

    declination: float = 0.0
    dip: float = 0.0
    total: float = 0.0

    def __post_init__(self):
        for name in ("declination", "dip", "total"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: a standard deviation must be a finite number, not negative, got {v!r}")

    def draw(self, true_field: MagneticField, rng) -> MagneticField:
        """The reference field a run believes in: the true field plus one draw of each error."""
        e = rng.normal(0.0, 1.0, 3) * [self.declination, self.dip, self.total]
        return MagneticField(true_field.declination + e[0], true_field.dip + e[1], true_field.total + e[2])


# --------------------------------------------------------------------------
# headings and their gradients
# --------------------------------------------------------------------------

def heading(f_b, B_b, vertical_inclination=VERTICAL_INCLINATION):
    """Magnetic heading (rad): the azimuth of eq. 1.3, or below ``vertical_inclination`` the bearing of body z.

    Returns ``(heading, inc)``, arrays of the leading shape of ``f_b``.
    """
    inc, azi_m, tf = survey_from_readings(f_b, B_b)
    return wrap_2pi(np.where(inc < vertical_inclination, azi_m + tf, azi_m)), inc


def heading_gradient(f_b, B_b, vertical_inclination=VERTICAL_INCLINATION, step=1.0):
    """Gradient of :func:`heading` with respect to the field readings, ``(n, 3)`` (rad/nT), central differences."""
    f_b = np.atleast_2d(f_b)
    B_b = np.atleast_2d(B_b)
    h0, _ = heading(f_b, B_b, vertical_inclination)
    J = np.empty(B_b.shape)
    for i in range(3):
        d = np.zeros(3)
        d[i] = step
        hp, _ = heading(f_b, B_b + d, vertical_inclination)
        hm, _ = heading(f_b, B_b - d, vertical_inclination)
        J[:, i] = (wrap_pi(hp - h0) - wrap_pi(hm - h0)) / (2 * step)
    return J


def axis_field_cosine(inc, azi_mag, dip):
    """Cosine of the angle between the tool axis and the field: ``cos I sin D + sin I cos D cos A_m``.

    ``D`` the dip, ``A_m`` the magnetic azimuth (rad). The axial reading is
    ``B cos(theta)``; where this cosine is near zero (the axis near
    perpendicular to the field: an east-west hole close to horizontal)
    the short-collar correction is undefined.
    """
    return np.cos(inc) * np.sin(dip) + np.sin(inc) * np.cos(dip) * np.cos(azi_mag)


# --------------------------------------------------------------------------
# the short-collar correction
# --------------------------------------------------------------------------

@dataclass
class ShortCollar:
    """Result of :func:`short_collar`: corrected readings ``B_b`` (n, 3), the magnetic azimuth ``azi_mag`` (n,)
    from them (rad; the uncorrected azimuth where undefined), ``defined`` (n,) and ``sensitivity`` (n,),
    the normalized derivative of the matched quantity with respect to the axial reading."""

    B_b: np.ndarray
    azi_mag: np.ndarray
    defined: np.ndarray
    sensitivity: np.ndarray


def short_collar(f_b, B_b, reference: MagneticField, method="total", min_angle=5.0 * DEG, strict=False):
    r"""Short-collar correction: the axial reading replaced by the one the reference field requires.

    The cross-axial readings ``B_x``, ``B_z`` are kept and the axial one is
    solved for, so that an axial interference or axial bias of any size is
    removed; what remains are the cross-axial errors and the reference
    field's error.

    ``method="total"`` matches the total field ``B`` of the reference:

    .. math:: B_y = \pm\sqrt{B^2 - B_x^2 - B_z^2}

    the sign of the measured ``B_y``. Its sensitivity to the axial reading
    is ``|B_y| / B = |cos(theta)|``, theta the angle between the tool axis
    and the field (:func:`axis_field_cosine`), so an error ``dB`` of the
    reference total field becomes an axial error ``dB / cos(theta)``.

    ``method="dip"`` matches the reference dip ``D``: with ``d`` the unit
    vector down in body axes (``-f / |f|``), ``a = d_x B_x + d_z B_z``,
    ``Q = B_x^2 + B_z^2`` and ``s = sin D``, the axial reading solves
    ``a + d_y B_y = s sqrt(Q + B_y^2)``, i.e.

    .. math:: (d_y^2 - s^2) B_y^2 + 2 a d_y B_y + a^2 - s^2 Q = 0

    the root with ``a + d_y B_y`` of the sign of ``s`` nearest the measured
    ``B_y``. Its sensitivity is the derivative of ``sin D`` with respect to
    ``B_y / |B|``.

    The azimuth then follows from the corrected readings by eq. 1.3
    (:func:`mwd.magnetics.survey_from_readings`).

    Undefined where the tool axis is near perpendicular to the field: where
    the sensitivity is below ``sin(min_angle)`` (for the total-field method
    ``|cos I sin D + sin I cos D cos A_m| < sin(min_angle)``: a hole near
    horizontal and near magnetic east or west, or at a low dip), and where
    the equation has no real root (the cross-axial readings alone exceed
    the reference total field).

    Parameters
    ----------
    f_b : (n, 3) or (3,)
        Specific force (m/s^2, +g up).
    B_b : (n, 3) or (3,)
        Magnetometer readings (nT).
    reference : MagneticField
        The tool's reference field (its declination is not used here).
    method : {"total", "dip"}
    min_angle : float
        Smallest angle (rad) between the tool axis and the plane
        perpendicular to the field for which the correction is computed.
    strict : bool
        Raise ValueError for an undefined station instead of flagging it.

    Returns
    -------
    ShortCollar
    """
    if method not in ("total", "dip"):
        raise ValueError(f"method: {method!r} must be 'total' or 'dip'")
    f = np.atleast_2d(np.asarray(f_b, dtype=float))
    B = np.atleast_2d(np.asarray(B_b, dtype=float)).copy()
    Bx, By, Bz = B[:, 0], B[:, 1], B[:, 2]
    Q = Bx**2 + Bz**2
    Bt = reference.total
    with np.errstate(invalid="ignore", divide="ignore"):
        if method == "total":
            root = np.sqrt(np.maximum(Bt**2 - Q, 0.0))
            y = np.where(By < 0, -root, root)
            sens = root / Bt
            real = Bt**2 - Q > 0
        else:
            d = -f / np.linalg.norm(f, axis=1, keepdims=True)
            a = d[:, 0] * Bx + d[:, 2] * Bz
            c = d[:, 1]
            s = math.sin(reference.dip)
            A2, A1, A0 = c * c - s * s, 2 * a * c, a * a - s * s * Q
            disc = A1 * A1 - 4 * A2 * A0
            real = disc >= 0
            sq = np.sqrt(np.maximum(disc, 0.0))
            lin = np.abs(A2) < 1e-12 * np.maximum(np.abs(A1), 1e-300)
            r1 = np.where(lin, -A0 / np.where(A1 == 0, np.inf, A1), (-A1 + sq) / (2 * np.where(lin, 1.0, A2)))
            r2 = np.where(lin, r1, (-A1 - sq) / (2 * np.where(lin, 1.0, A2)))
            ok1 = (a + c * r1) * s >= 0
            ok2 = (a + c * r2) * s >= 0
            pick1 = ok1 & (~ok2 | (np.abs(r1 - By) <= np.abs(r2 - By)))
            y = np.where(pick1, r1, r2)
            real &= ok1 | ok2
            n = np.sqrt(Q + y * y)
            # d(sin D)/dy with sin D = (a + c y) / n, times |B| (a dimensionless sensitivity)
            sens = np.abs(c / n - (a + c * y) * y / n**3) * n
    defined = real & np.isfinite(y) & (sens >= math.sin(min_angle))
    if strict and not defined.all():
        i = int(np.flatnonzero(~defined)[0])
        raise ValueError(f"short_collar: undefined at station {i + 1}: the tool axis is within "
                         f"{min_angle / DEG:g} deg of perpendicular to the field (sensitivity {sens[i]:.3g})")
    B[:, 1] = np.where(defined, y, By)
    _, azi, _ = survey_from_readings(f, B)
    return ShortCollar(B, azi, defined, sens)


# --------------------------------------------------------------------------
# multi-station analysis
# --------------------------------------------------------------------------

@dataclass
class MultiStation:
    """Result of :func:`multi_station`: biases ``bias`` (3,) nT, scale factors ``scale`` (3,), their covariance
    ``cov`` (6, 6) (nT and ratio), corrected readings ``B_b`` (n, 3), magnetic azimuths ``azi_mag`` (n,) and
    the root-mean-square residuals ``residual_rms`` (total field and vertical component, nT)."""

    bias: np.ndarray
    scale: np.ndarray
    cov: np.ndarray
    B_b: np.ndarray
    azi_mag: np.ndarray
    residual_rms: float



def _gauss_newton(residuals, x, steps, iterations, tol):
    """Least squares by Gauss-Newton with central-difference Jacobians (``steps`` per parameter); stops when
    every step is below ``tol`` times its difference step. Returns the solution and the last Jacobian."""
    for _ in range(iterations):
        r = residuals(x)
        J = np.empty((r.size, x.size))
        for k in range(x.size):
            e = np.zeros(x.size)
            e[k] = steps[k]
            J[:, k] = (residuals(x + e) - residuals(x - e)) / (2 * steps[k])
        dx = np.linalg.lstsq(J, -r, rcond=None)[0]
        x = x + dx
        if np.all(np.abs(dx) < tol * steps):
            break
    return x, J

def multi_station(f_b, B_b, reference: MagneticField, bias_prior=1000.0, scale_prior=0.01, sigma=50.0,
                  scale=True, iterations=8):
    r"""Multi-station analysis: magnetometer biases and scale factors from many stations, by least squares.

    The corrected reading of station ``i`` is ``B_c = (B_i - b) / (1 + s)``
    (per axis: bias ``b``, scale factor ``s``, the axial interference
    inside ``b_y``). With ``d_i = -f_i / |f_i|`` the unit vector down, the
    residuals against the reference total field ``B`` and dip ``D`` are

    .. math::

        r_{1,i} = |B_{c,i}| - B, \qquad r_{2,i} = d_i \cdot B_{c,i} - B \sin D

    and the estimate minimizes

    .. math:: \sum_i (r_{1,i}^2 + r_{2,i}^2) / \sigma^2 + \sum_k (b_k / \sigma_b)^2 + (s_k / \sigma_s)^2

    (Gauss-Newton; the prior terms keep it defined where the stations'
    attitudes do not separate the six unknowns). Two residuals per station
    for six unknowns: the stations must differ in toolface and attitude;
    with one toolface and one attitude only two combinations are seen.

    Parameters
    ----------
    f_b, B_b : (n, 3)
        Specific force (m/s^2, +g up) and magnetometer readings (nT) of the stations.
    reference : MagneticField
        The tool's reference field.
    bias_prior, scale_prior : float
        Prior standard deviations of each bias (nT) and scale factor.
    sigma : float
        Standard deviation of a residual (nT): reading noise and reference error.
    scale : bool
        Estimate the scale factors (else biases only).
    iterations : int

    Returns
    -------
    MultiStation
    """
    f = np.atleast_2d(np.asarray(f_b, dtype=float))
    B = np.atleast_2d(np.asarray(B_b, dtype=float))
    d = -f / np.linalg.norm(f, axis=1, keepdims=True)
    Bt, Bv = reference.total, reference.total * math.sin(reference.dip)
    npar = 6 if scale else 3
    prior = np.r_[np.full(3, bias_prior), np.full(3, scale_prior)][:npar]
    p = np.zeros(npar)

    def residuals(p):
        b, s = p[:3], (p[3:6] if scale else np.zeros(3))
        Bc = (B - b) / (1.0 + s)
        return np.r_[(np.linalg.norm(Bc, axis=1) - Bt) / sigma, (np.sum(d * Bc, axis=1) - Bv) / sigma, p / prior]

    steps = np.r_[np.full(3, 1.0), np.full(3, 1e-5)][:npar]
    p, J = _gauss_newton(residuals, p, steps, iterations, 1e-6)
    JtJ = J.T @ J
    cov = np.linalg.pinv(JtJ)
    b = p[:3]
    s = p[3:6] if scale else np.zeros(3)
    Bc = (B - b) / (1.0 + s)
    _, azi, _ = survey_from_readings(f, Bc)
    res = residuals(p)[:2 * B.shape[0]] * sigma
    full = np.zeros((6, 6))
    full[:npar, :npar] = cov
    return MultiStation(b, s, full, Bc, azi, float(np.sqrt(np.mean(res**2))))


# --------------------------------------------------------------------------
# the INS's answer
# --------------------------------------------------------------------------

@dataclass
class INSEstimate:
    """Result of :func:`ins_estimate`: biases ``bias`` (3,) nT (the interference and the magnetometer biases
    together; one row per BHA with groups), the INS heading offset ``offset`` (rad) and drift ``drift``
    (rad/s), the covariance ``cov`` of ``(biases, offset, drift)``, corrected readings ``B_b`` and magnetic
    azimuths ``azi_mag`` (rad)."""

    bias: np.ndarray
    offset: float
    drift: float
    cov: np.ndarray
    B_b: np.ndarray
    azi_mag: np.ndarray


def ins_estimate(f_b, B_b, heading_ins, t, declination, walk, noise=0.1 * DEG, bias_prior=1000.0,
                 drift_prior=None, groups=None, reference: MagneticField | None = None, sigma=50.0,
                 scale_prior=None, vertical_inclination=VERTICAL_INCLINATION, iterations=6):
    r"""Magnetometer biases from the INS's gyro-carried headings at the stations (generalized least squares).

    At station ``i`` (time ``t_i``) the magnetic heading ``H_i(B_c)`` of
    the corrected readings ``B_c = (B_i - b) / (1 + s)`` (the azimuth of
    eq. 1.3 or near vertical the bearing of body z, :func:`heading`),
    turned to true with the reference declination ``delta``, is compared
    with the INS heading ``psi_i``:

    .. math::

        y_i = H_i(B_c) + \delta - \psi_i = c + r\,(t_i - t_0) + w_i + n_i

    ``c`` the INS's heading error at the first station (its magnetic
    alignment and the declination error, common to all stations), ``r`` a
    constant heading drift of the gyros, ``w_i`` the gyros' angle random
    walk (``Cov(w_i, w_j) = q min(t_i - t_0, t_j - t_0)``, ``q = walk^2``)
    and ``n_i`` the heading noise of a station, ``R`` their covariance.
    The estimate minimizes (Gauss-Newton)

    .. math::

        \begin{aligned}
        &(y - c - r\,t)^T R^{-1} (y - c - r\,t) + |b|^2 / \sigma_b^2 + |s|^2 / \sigma_s^2 + r^2 / \sigma_r^2 \\
        &\quad + \textstyle\sum_i \left[(|B_{c,i}| - B)^2 + (d_i \cdot B_{c,i} - B \sin D)^2\right] / \sigma^2
        \end{aligned}

    the last line (the residuals of :func:`multi_station`) only where the
    ``reference`` field is given: an INS estimate uses what the readings
    say about the field as well as the headings.

    ``b`` is observable from the headings where the heading's gradient
    changes between stations faster than the gyros' walk: an axial bias
    changes the heading by ``-b_y sin I sin A_m / B_h``, zero in the
    vertical and growing with the build, so the vertical section anchors
    ``c`` and the build and turns show ``b_y``; toolface changes between
    stations show ``b_x``, ``b_z``. A straight hold alone shows nothing
    (``c`` absorbs a constant). With ``groups`` (the BHA of each station)
    each BHA has its own ``b`` (and ``s``), ``c`` and ``r`` stay common:
    the gyros carry the heading across a BHA change, so the jump of the
    magnetic heading there shows the new BHA's bias even in a straight
    hold, where a magnetic-only correction of the new BHA's stations has
    no attitude to compare.

    This is an estimator on the INS's station headings, not a state of the
    navigation filter (that is ``FilterConfig.interference_state``,
    :func:`interference_state_table`): the filter's heading updates still carry the
    interference, and what the filter knows of its heading's correlations
    between stations enters only through ``walk`` and ``drift_prior``.

    Parameters
    ----------
    f_b, B_b : (n, 3)
        Station specific force (m/s^2) and magnetometer readings (nT).
    heading_ins : (n,)
        The INS's true heading at each station (rad): azimuth, or below
        ``vertical_inclination`` the bearing of body z.
    t : (n,)
        Station times (s).
    declination : float
        The reference declination (rad).
    walk : float
        Angle random walk of the INS heading (rad/sqrt(s)).
    noise : float
        Standard deviation of a station's heading, besides the bias (rad).
    bias_prior : float
        Prior standard deviation of each bias (nT).
    drift_prior : float or None
        Prior standard deviation of the drift (rad/s); None: no drift term.
    groups : (n,) integers, optional
        The BHA of each station (0, 1, ...); one bias vector per BHA.
    reference : MagneticField, optional
        The reference field: adds the total-field and dip residuals.
    sigma : float
        Standard deviation of those residuals (nT).
    scale_prior : float or None
        Estimate scale factors too, with this prior standard deviation.

    Returns
    -------
    INSEstimate
        ``bias`` is ``(3,)``, or ``(n_groups, 3)`` with ``groups``; ``cov``
        is in the order (biases and scale factors per group, offset, drift).
    """
    f = np.atleast_2d(np.asarray(f_b, dtype=float))
    B = np.atleast_2d(np.asarray(B_b, dtype=float))
    psi = np.asarray(heading_ins, dtype=float)
    tt = np.asarray(t, dtype=float) - float(t[0])
    n = B.shape[0]
    grouped = groups is not None
    g_idx = np.zeros(n, dtype=int) if groups is None else np.asarray(groups, dtype=int)
    ng = int(g_idx.max()) + 1
    R = walk**2 * np.minimum.outer(tt, tt) + noise**2 * np.eye(n)
    Linv = np.linalg.inv(np.linalg.cholesky(R))
    use_drift = drift_prior is not None
    per = 6 if scale_prior is not None else 3
    nb = per * ng
    nx = nb + (2 if use_drift else 1)
    prior = np.tile(np.r_[np.full(3, bias_prior), np.full(3, scale_prior or 1.0)][:per], ng)
    if use_drift:
        prior = np.r_[prior, np.inf, drift_prior]
    else:
        prior = np.r_[prior, np.inf]
    d = -f / np.linalg.norm(f, axis=1, keepdims=True)
    steps = np.r_[np.tile(np.r_[np.full(3, 1.0), np.full(3, 1e-5)][:per], ng), 1e-6, 1e-10][:nx]

    def corrected(x):
        p = x[:nb].reshape(ng, per)[g_idx]
        s = p[:, 3:6] if per == 6 else 0.0
        return (B - p[:, :3]) / (1.0 + s)

    def residuals(x):
        Bc = corrected(x)
        h, _ = heading(f, Bc, vertical_inclination)
        model = x[nb] + (x[-1] * tt if use_drift else 0.0)
        parts = [Linv @ (wrap_pi(h + declination - psi) - model), x / prior]
        if reference is not None:
            parts += [(np.linalg.norm(Bc, axis=1) - reference.total) / sigma,
                      (np.sum(d * Bc, axis=1) - reference.total * math.sin(reference.dip)) / sigma]
        return np.concatenate(parts)

    x, J = _gauss_newton(residuals, np.zeros(nx), steps, iterations, 1e-4)
    cov = np.linalg.pinv(J.T @ J)
    Bc = corrected(x)
    _, azi, _ = survey_from_readings(f, Bc)
    bias = x[:nb].reshape(ng, per)[:, :3]
    return INSEstimate(bias if grouped else bias[0], float(x[nb]), float(x[-1]) if use_drift else 0.0, cov, Bc,
                       azi)


# --------------------------------------------------------------------------
# a station-level Monte Carlo
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Stations:
    """The survey stations of a run: times ``t`` (s), inclination ``inc``, true azimuth ``azi`` and gravity
    toolface ``tf`` (rad), each (n,), and ``samples`` averaged per station reading."""

    t: np.ndarray
    inc: np.ndarray
    azi: np.ndarray
    tf: np.ndarray
    samples: int = 2000

    def __len__(self):
        return self.t.size


def stations_of(plan, schedule, average_s=20.0) -> Stations:
    """The stations of a well plan drilled by a schedule: times, attitudes and toolfaces (no reference run).

    The toolface of a station is the schedule's: ``initial + rate (MD - MD_0) / speed``
    (:func:`mwd.kinematics.reference_trajectory`).
    """
    from .kinematics import motion_profile

    well = plan.survey_m()
    md0, md1 = float(well.md[0]), float(well.md[-1])
    st = motion_profile(md0, md1, schedule).stations
    md = np.clip(st.md_m.to_numpy(), md0, md1)
    inc, azi, _, _ = well.at(md)
    tf = schedule.initial_toolface + schedule.toolface_rate * (md - md0) / schedule.speed
    return Stations(st.t_start_s.to_numpy() + 10.0, np.asarray(inc), np.asarray(azi), np.asarray(tf),
                    max(1, int(round(average_s * schedule.rate_hz))))


def synthetic_stations(inc_hold, azi_hold, n_vertical=3, n_build=6, n_hold=15, interval_s=610.0,
                       toolface_step=120.0 * DEG, samples=2000) -> Stations:
    """Stations of a simple well: vertical, a build at constant azimuth to ``inc_hold``, then a straight hold.

    ``toolface_step``: the toolface change from one station to the next
    (0 for sliding).
    """
    inc = np.r_[np.zeros(n_vertical), np.linspace(0, inc_hold, n_build + 1)[1:], np.full(n_hold, inc_hold)]
    n = inc.size
    return Stations(np.arange(n) * interval_s, inc, np.full(n, float(azi_hold)), np.arange(n) * toolface_step,
                    samples)


@dataclass(frozen=True)
class StationModel:
    """What a station-level draw needs to know of the tool.

    ``mag_bias`` (nT), ``mag_scale`` (ratio), ``mag_noise`` (nT per sample),
    ``accel_bias`` (m/s^2), ``accel_scale`` (ratio), the INS heading's angle
    random walk ``walk`` (rad/sqrt(s)) and drift ``drift`` (rad/s, a
    constant per run drawn with this standard deviation).
    """

    mag_bias: float = 0.0
    mag_scale: float = 0.0
    mag_noise: float = 0.0
    accel_bias: float = 0.0
    accel_scale: float = 0.0
    walk: float = 0.0
    drift: float = 0.0

    @classmethod
    def from_sensor_model(cls, model, walk=None, drift=None):
        """From a :class:`mwd.sensors.SensorModel`; the INS heading walk and drift default to the gyros'
        angle random walk and turn-on bias."""
        return cls(model.mag.bias, model.mag.scale_factor, model.mag.noise, model.accel.bias,
                   model.accel.scale_factor, model.gyro.white_noise if walk is None else walk,
                   model.gyro.bias if drift is None else drift)


@dataclass
class StationDraw:
    """One draw of a run's stations: readings ``f_b``, ``B_b`` (n, 3), the reference field ``reference``,
    the INS headings ``heading_ins`` (n,) and the true headings ``heading_true`` (n,)."""

    f_b: np.ndarray
    B_b: np.ndarray
    reference: MagneticField
    heading_ins: np.ndarray
    heading_true: np.ndarray


def simulate_stations(stations: Stations, true_field: MagneticField, model: StationModel,
                      interference: Interference | None, reference_errors: ReferenceErrors | None, rng,
                      g=9.80665) -> StationDraw:
    """One draw of the stations' readings, the reference field and the INS headings.

    Readings: the field and gravity at each station's attitude
    (:func:`mwd.magnetics.sensor_readings`), scaled by ``1 + s`` and offset
    by a bias per axis (one draw per run), plus the interference of the BHA
    in the hole and the magnetometer noise averaged over the station's
    samples. INS headings: the true heading plus the magnetic heading
    error of the first station (the INS is aligned with the magnetometer
    there), a constant drift and an angle random walk between stations.
    """
    n = len(stations)
    f, B = sensor_readings(stations.inc, stations.azi, stations.tf, true_field, g)
    s_m, b_m = rng.normal(0.0, model.mag_scale, 3), rng.normal(0.0, model.mag_bias, 3)
    s_a, b_a = rng.normal(0.0, model.accel_scale, 3), rng.normal(0.0, model.accel_bias, 3)
    Bm = B * (1 + s_m) + b_m + rng.normal(0.0, model.mag_noise / math.sqrt(stations.samples), (n, 3))
    if interference is not None:
        Bm = Bm + interference.field_b(stations.t)
    fm = f * (1 + s_a) + b_a
    ref = true_field if reference_errors is None else reference_errors.draw(true_field, rng)
    h_true = wrap_2pi(np.where(stations.inc < VERTICAL_INCLINATION, stations.azi + stations.tf, stations.azi))
    h0, _ = heading(fm[:1], Bm[:1])
    e0 = wrap_pi(h0[0] + ref.declination - h_true[0])
    dt = np.diff(stations.t, prepend=stations.t[0])
    walk = np.cumsum(rng.normal(0.0, 1.0, n) * model.walk * np.sqrt(dt))
    drift = rng.normal(0.0, model.drift) * (stations.t - stations.t[0])
    return StationDraw(fm, Bm, ref, wrap_2pi(h_true + e0 + drift + walk), h_true)


def compare(stations: Stations, draw: StationDraw, model: StationModel, methods=METHODS, min_angle=5.0 * DEG,
            msa_sigma=50.0, msa_scale=True, groups=None):
    """True-azimuth errors (rad) at the stations for each method: a dict ``method -> (n,)`` plus ``"defined"``,
    the stations where the short-collar correction is defined (elsewhere its value is the uncorrected one).

    Azimuths are errors of the true azimuth (the magnetic one plus the
    reference declination), wrapped to (-pi, pi]; stations below
    :data:`VERTICAL_INCLINATION` get NaN (no azimuth there). ``groups``:
    the BHA of each station; multi-station analysis then runs on each BHA's
    stations alone (as it is done in practice: a new BHA, a new
    correction) and the INS estimate has one bias per BHA. Besides
    :data:`METHODS`, ``methods`` may name :data:`INS_HEADINGS`: the INS
    estimate from the headings only (without the field residuals).
    """
    ref = draw.reference
    f, B = draw.f_b, draw.B_b
    out = {}
    horiz = stations.inc >= VERTICAL_INCLINATION
    g_idx = np.zeros(len(stations), dtype=int) if groups is None else np.asarray(groups, dtype=int)

    def err(azi_mag):
        return np.where(horiz, wrap_pi(azi_mag + ref.declination - stations.azi), np.nan)

    if "uncorrected" in methods:
        _, azi, _ = survey_from_readings(f, B)
        out["uncorrected"] = err(azi)
    if "short_collar" in methods:
        sc = short_collar(f, B, ref, min_angle=min_angle)
        out["short_collar"] = err(sc.azi_mag)
        out["defined"] = sc.defined
    if "multi_station" in methods:
        azi = np.empty(len(stations))
        for k in np.unique(g_idx):
            sel = g_idx == k
            ms = multi_station(f[sel], B[sel], ref, bias_prior=1000.0, scale_prior=max(10 * model.mag_scale, 1e-3),
                               sigma=msa_sigma, scale=msa_scale)
            azi[sel] = ms.azi_mag
        out["multi_station"] = err(azi)
    for name, with_field in (("ins", True), (INS_HEADINGS, False)):
        if name in methods:
            ie = ins_estimate(f, B, draw.heading_ins, stations.t, ref.declination, max(model.walk, 1e-9),
                              noise=0.05 * DEG, drift_prior=max(model.drift, 1e-12), groups=g_idx,
                              reference=ref if with_field else None, sigma=msa_sigma,
                              scale_prior=max(10 * model.mag_scale, 1e-3) if msa_scale else None)
            out[name] = err(ie.azi_mag)
    return out


def monte_carlo(stations: Stations, true_field: MagneticField, model: StationModel,
                interference: Interference | None, reference_errors: ReferenceErrors | None, draws=20, seed=0,
                methods=METHODS, **kw):
    """Azimuth RMS (deg) over stations and draws for each method: a dict ``method -> float``, plus
    ``"draws"`` and ``"undefined"`` (the share of stations where the short-collar correction is undefined).

    Each draw ``i`` uses ``SeedSequence([seed, i])``.
    """
    sq = {m: [] for m in methods}
    undefined = []
    if interference is not None and "groups" not in kw:
        kw["groups"] = interference.bha_index(stations.t)
    for i in range(draws):
        rng = np.random.default_rng(np.random.SeedSequence([seed, i]))
        d = simulate_stations(stations, true_field, model, interference, reference_errors, rng)
        e = compare(stations, d, model, methods, **kw)
        for m in methods:
            sq[m].append(e[m][~np.isnan(e[m])])
        if "defined" in e:
            undefined.append(~e["defined"][stations.inc >= VERTICAL_INCLINATION])
    out = {m: float(np.sqrt(np.mean(np.concatenate(sq[m]) ** 2)) / DEG) for m in methods}
    out["draws"] = draws
    out["undefined"] = float(np.mean(np.concatenate(undefined))) if undefined else 0.0
    return out


def summary_table(results: dict):
    """A DataFrame of azimuth RMS (deg) per scenario (rows) and method (columns) from :func:`monte_carlo` dicts."""
    import pandas as pd

    rows = {name: {m: r[m] for m in METHODS if m in r} | {"draws": int(r["draws"])} for name, r in results.items()}
    return pd.DataFrame(rows).T



# --------------------------------------------------------------------------
# the scenario file's ``magnetics`` section and a run's summary
# --------------------------------------------------------------------------

#: keys of a scenario's ``magnetics`` section and of its parts
MAGNETICS_KEYS = ("interference", "reference", "corrections", "ins_walk_deg_per_sqrt_h", "ins_drift_deg_per_h")
INTERFERENCE_KEYS = ("axial_nT", "cross_nT", "changes")
CHANGE_KEYS = ("at_s", "at_station", "axial_nT", "cross_nT")
REFERENCE_KEYS = ("model", "declination_sigma_deg", "dip_sigma_deg", "total_sigma_nT")
#: corrections that compare the readings with the reference total field and dip
NEEDS_FIELD = ("short_collar", "multi_station")


@dataclass(frozen=True)
class MagneticsConfig:
    """A scenario's drill-string interference, the tool's reference field and the corrections asked for.

    ``interference`` (None: none); ``reference_errors`` (None: the tool
    knows the field exactly); ``reference_model`` ``"igrf"`` or ``"none"``
    (no reference field: only the INS estimate can correct); ``corrections``
    (names in :data:`CORRECTIONS`); ``ins_walk`` (rad/sqrt(s)) and
    ``ins_drift`` (rad/s) of the station-level INS model (None: the
    preset's gyro angle random walk and bias).
    """

    interference: Interference | None = None
    reference_errors: ReferenceErrors | None = None
    reference_model: str = "igrf"
    corrections: tuple = ()
    ins_walk: float | None = None
    ins_drift: float | None = None


def magnetics_from_node(node, true_field: MagneticField, station_times):
    """Parse a scenario's ``magnetics`` section (a :class:`mwd.config.Node`); None when it is missing.

    ``true_field``: the field at the site (an interference as large as it is
    refused); ``station_times``: start times of the run's stations (s), for
    ``changes[].at_station`` (counted from 0, the surface station) and to
    check ``at_s`` lies inside the run.
    """
    if node.missing:
        return None
    node.mapping(MAGNETICS_KEYS)
    itf = None
    inode = node["interference"]
    if not inode.missing:
        inode.mapping(INTERFERENCE_KEYS)
        starts, axial, cross, where = [0.0], [inode["axial_nT"].number(0.0)], [], [inode]
        cross.append(inode["cross_nT"].numbers(2, (0.0, 0.0), what="[x, z] in nT"))
        t_end = float(station_times[-1])
        for ch in inode["changes"].items("a list of BHA changes"):
            ch.mapping(CHANGE_KEYS, what=f"a mapping of {', '.join(CHANGE_KEYS)}")
            if ("at_s" in ch) == ("at_station" in ch):
                ch.fail("give exactly one of at_s and at_station")
            if "at_s" in ch:
                t0 = ch["at_s"].number(positive=True)
                if t0 >= t_end:
                    ch["at_s"].fail(f"{t0:g} s is after the last station of the run ({t_end:.0f} s)")
            else:
                k = ch["at_station"].integer(minimum=1)
                if k >= len(station_times):
                    ch["at_station"].fail(f"{k} is past the run's last station ({len(station_times) - 1})")
                t0 = float(station_times[k]) - 1.0  # the new BHA is in the hole before the station's survey
            if t0 <= starts[-1]:
                ch.fail(f"the change at {t0:g} s must come after the previous one ({starts[-1]:g} s)")
            starts.append(t0)
            axial.append(ch["axial_nT"].number(axial[-1]))
            cross.append(ch["cross_nT"].numbers(2, cross[-1], what="[x, z] in nT"))
            where.append(ch)
        with inode.reported():
            itf = Interference(tuple(starts), tuple(axial), tuple(cross))
        for w, v in zip(where, itf.vectors):
            m = float(np.linalg.norm(v))
            if m >= true_field.total:
                key = w["axial_nT"] if abs(v[1]) >= true_field.total else w
                key.fail(f"an interference of {m:.0f} nT is not smaller than the Earth's total field at the "
                         f"site, {true_field.total:.0f} nT")
    rnode = node["reference"].mapping(REFERENCE_KEYS)
    model = rnode["model"].choice(("igrf", "none"), "igrf")
    errs = None
    if model == "igrf" and any(k in rnode for k in REFERENCE_KEYS[1:]):
        with rnode.reported():
            errs = ReferenceErrors(rnode["declination_sigma_deg"].number(0.0, nonnegative=True) * DEG,
                                   rnode["dip_sigma_deg"].number(0.0, nonnegative=True) * DEG,
                                   rnode["total_sigma_nT"].number(0.0, nonnegative=True))
    elif model == "none" and any(k in rnode for k in REFERENCE_KEYS[1:]):
        rnode["model"].fail("a reference field's errors are given, but model is none")
    corr = []
    for c in node["corrections"].items("a list of corrections"):
        name = c.choice(CORRECTIONS)
        if name in NEEDS_FIELD and model == "none":
            c.fail(f"{name} compares the readings with the reference field, but magnetics.reference.model "
                   f"is none")
        if name in corr:
            c.fail(f"{name} is listed twice")
        corr.append(name)
    walk = node["ins_walk_deg_per_sqrt_h"].number(None, positive=True)
    drift = node["ins_drift_deg_per_h"].number(None, nonnegative=True)
    return MagneticsConfig(itf, errs, model, tuple(corr), None if walk is None else walk * DEG / math.sqrt(HOUR),
                           None if drift is None else drift * DEG / HOUR)


#: the method of :func:`station_errors` for the filter's own interference states
INS_FILTER = "ins_filter"


def filter_interference(est, t_end, starts=()):
    """The filter's interference estimate (nT, body x, y, z) of each bottom-hole assembly: its states at the BHA's
    last epoch (before the next BHA's start, of ``starts`` (s), or ``t_end``), axes the filter does not carry 0.

    ``est``: :class:`mwd.filters.Estimates` with interference states (``FilterConfig.interference_state``).
    Returns ``(n_bha, 3)``; like :func:`ins_estimate`, the value each BHA's stations are corrected with is the
    one all of its stations informed.
    """
    from .filters import INTERFERENCE_STATES

    bounds = list(starts) + [t_end]
    out = np.zeros((len(bounds), 3))
    t0 = -np.inf
    for g, t1 in enumerate(bounds):
        i = np.searchsorted(est.t, t1, side="left") - 1  # the last epoch before the next BHA's first
        for a, name in enumerate(INTERFERENCE_STATES):
            if name in est.aug_names and i >= 0 and est.t[i] > t0:
                out[g, a] = est.augmented(name)[0][i]
        t0 = t1
    return out


def station_errors(res, average_s=20.0, delay_s=5.0, methods=None):
    """True-azimuth errors (rad) at the stations of a scenario run for each method: a dict ``method -> (n,)``.

    Station readings are the run's measured sensors averaged over each
    stop (from ``delay_s`` after the stop, ``average_s`` long, as the
    aiding reads them); the INS headings of the batch estimate
    (:func:`ins_estimate`) are the filter's at the end of that window (so
    they carry what the filter's magnetometer heading updates gave it,
    interference included: the estimate shows what is left to find).
    ``methods``: default ``uncorrected`` and the scenario's corrections;
    with the filter's interference states (``FilterConfig.interference_state``)
    also :data:`INS_FILTER`, the readings less the filter's estimate of
    their BHA (:func:`filter_interference`). Besides the methods the dict
    has ``"t"`` (n,) the stations' times (s) and ``"filter"`` the filter's
    own azimuth errors there (rad). Stations below
    :data:`VERTICAL_INCLINATION` are left out.
    """
    from .attitude import C_from_quat, inc_azi_tf_from_C_bn

    scn, ref = res.scenario, res.ref
    mcfg = scn.magnetics
    if methods is None:
        methods = ("uncorrected",) + tuple(mcfg.corrections if mcfg is not None else ())
        if any(n.startswith("interference_") for n in res.estimates.aug_names):
            methods += (INS_FILTER,)
    st = ref.stations
    f_list, b_list, t_list, k_list = [], [], [], []
    f_b, B_b = res.measured.imu.f_b, res.measured.mag
    for j in range(len(st)):
        t0 = st.t_start_s.iloc[j] + delay_s
        t1 = min(t0 + average_s, st.t_end_s.iloc[j] - 1.0)
        i0, i1 = np.searchsorted(ref.t, [t0, t1])
        if i1 <= i0 + 1:
            continue
        f_list.append(f_b[max(i0 - 1, 0):i1 - 1].mean(axis=0))
        b_list.append(B_b[i0:i1].mean(axis=0))
        t_list.append(ref.t[i1])
        k_list.append(i1)
    k = np.array(k_list)
    inc, azi, tf = inc_azi_tf_from_C_bn(ref.C_bn(k))
    stations = Stations(np.array(t_list), inc, azi, tf, int(round(average_s * ref.rate_hz)))
    e_k = np.clip(np.searchsorted(res.estimates.t, stations.t), 0, len(res.estimates.t) - 1)
    i_e, a_e, t_e = inc_azi_tf_from_C_bn(C_from_quat(res.estimates.q[e_k]))
    h_ins = wrap_2pi(np.where(inc < VERTICAL_INCLINATION, a_e + t_e, a_e))
    reference = getattr(res, "reference_field", None)
    if reference is None:
        from .magnetics import field_at

        reference = field_at(scn.plan.surface, scn.date)
    f_st, B_st = np.array(f_list), np.array(b_list)
    draw = StationDraw(f_st, B_st, reference, h_ins, None)
    sm = StationModel.from_sensor_model(scn.model, None if mcfg is None else mcfg.ins_walk,
                                        None if mcfg is None else mcfg.ins_drift)
    groups = None
    starts = ()
    if mcfg is not None and mcfg.interference is not None:
        groups = mcfg.interference.bha_index(stations.t)
        starts = tuple(mcfg.interference.starts[1:])
    out = compare(stations, draw, sm, tuple(m for m in methods if m != INS_FILTER), groups=groups)
    horiz = stations.inc >= VERTICAL_INCLINATION
    if INS_FILTER in methods:
        b = filter_interference(res.estimates, float(res.estimates.t[-1]), starts)
        g = np.zeros(len(stations), int) if groups is None else np.asarray(groups)
        _, azi_c, _ = survey_from_readings(f_st, B_st - b[g])
        out[INS_FILTER] = np.where(horiz, wrap_pi(azi_c + reference.declination - stations.azi), np.nan)
    out["filter"] = np.where(horiz, wrap_pi(a_e - stations.azi), np.nan)
    out["t"] = stations.t
    return {m: out[m] for m in tuple(methods) + ("filter", "t")}


def run_summary(res, average_s=20.0, delay_s=5.0):
    """The corrections applied to the stations of a scenario run: azimuth RMS (deg) per method.

    The errors of :func:`station_errors` (the scenario's corrections, and the
    filter's interference states when it carries them). Returns a DataFrame
    with one row per method (and ``uncorrected``): azimuth RMS (deg) over
    the stations above :data:`VERTICAL_INCLINATION`, and the number of
    stations.
    """
    import pandas as pd

    e = station_errors(res, average_s, delay_s)
    methods = [m for m in e if m not in ("filter", "t")]
    rows = {m: {"azimuth RMS (deg)": float(np.sqrt(np.nanmean(e[m] ** 2)) / DEG),
                "stations": int(np.sum(~np.isnan(e[m])))} for m in methods}
    return pd.DataFrame(rows).T


def scenario_monte_carlo(scn, draws=20, seed=None, gyro=None, methods=METHODS):
    """Station-level Monte Carlo of a scenario's corrections (no filter run): :func:`monte_carlo` on its stations.

    ``gyro``: a :class:`mwd.sensors.SensorModel` whose gyros set the INS
    heading's walk and drift (default: the scenario's own, or the
    ``magnetics.ins_*`` keys). Returns the dict of :func:`monte_carlo`.
    """
    from .magnetics import field_at

    mcfg = scn.magnetics or MagneticsConfig()
    src = scn.model if gyro is None else gyro
    walk = mcfg.ins_walk if gyro is None else None
    drift = mcfg.ins_drift if gyro is None else None
    sm = StationModel.from_sensor_model(scn.model)
    gm = StationModel.from_sensor_model(src, walk, drift)
    sm = StationModel(sm.mag_bias, sm.mag_scale, sm.mag_noise, sm.accel_bias, sm.accel_scale, gm.walk, gm.drift)
    st = stations_of(scn.plan, scn.schedule)
    return monte_carlo(st, field_at(scn.plan.surface, scn.date), sm, mcfg.interference, mcfg.reference_errors,
                       draws=draws, seed=scn.seed if seed is None else seed, methods=methods)


def correction_map(true_field: MagneticField, model: StationModel, interference: Interference,
                   reference_errors: ReferenceErrors | None, inc_deg, azi_mag_deg, draws=10, seed=0,
                   toolface_step=120.0 * DEG, methods=METHODS, **stations_kw):
    """Azimuth RMS (deg) of each method on a grid of straight holds: ``{method: (n_inc, n_azi)}``.

    Cell ``(i, j)``: a well of :func:`synthetic_stations` (vertical, a build,
    a hold) holding inclination ``inc_deg[i]`` at magnetic azimuth
    ``azi_mag_deg[j]``; ``draws`` draws of :func:`monte_carlo` each.
    """
    out = {m: np.empty((len(inc_deg), len(azi_mag_deg))) for m in methods}
    for i, inc in enumerate(inc_deg):
        for j, am in enumerate(azi_mag_deg):
            st = synthetic_stations(inc * DEG, am * DEG + true_field.declination, toolface_step=toolface_step,
                                    **stations_kw)
            r = monte_carlo(st, true_field, model, interference, reference_errors, draws=draws,
                            seed=seed + 1000 * i + j, methods=methods)
            for m in methods:
                out[m][i, j] = r[m]
    return out


# --------------------------------------------------------------------------
# the interference as a state of the navigation filter
# --------------------------------------------------------------------------

def interference_state_table(table, meas, epochs, cfg):
    r"""The heading updates' sensitivities to the magnetometers' additive errors in body axes, and the resets.

    A heading update's measurement is the heading of readings ``B = B_0 + b``
    (``B_0`` what the magnetometers would read without the drill string's
    interference and their biases, ``b`` those, in body axes, nT): to first
    order

    .. math:: z = h(x) + \frac{\partial H}{\partial B}\, b

    with the gradient of :func:`heading` at the readings the heading was
    computed from (:func:`heading_gradient`, rad/nT): the epoch's averaged
    readings for the headings of ``heading_mode="epoch"``, the station's
    window for ``"station"``. A heading while drilling (:mod:`mwd.heading`)
    averages readings turned back over whole turns: the cross-axial parts of
    ``b`` average out and only the axial one stays, with the axial component
    of the gradient at the epoch's readings (about ``-sin I sin A_m / B_h``,
    whatever the toolface).

    As a filter state (:class:`mwd.filters.Augmentation`) ``b`` is a random
    constant per bottom-hole assembly: each state starts anew (a new value,
    independent of the old) at the first epoch at or after each time of
    ``meas.bha_starts``.

    Parameters
    ----------
    table : mwd.updates.EpochTable
        :func:`mwd.updates.tabulate` of ``meas`` at ``epochs`` for ``cfg``.
    meas : mwd.aiding.Measurements
        With the readings ``epoch_f_b``, ``epoch_B_b`` (and ``station_f_b``,
        ``station_B_b``) of :func:`mwd.aiding.make_measurements`.
    epochs : (n,) int array
    cfg : mwd.aiding.AidingConfig

    Returns
    -------
    (n, K, MAX_ROWS, 3) array
        ``G``: the derivative of each kind's model by ``b_x``, ``b_y``, ``b_z``
        (rad/nT on the heading row; zero elsewhere).
    (n,) bool array
        The epochs at which a new BHA's interference starts.
    """
    from .kinematics import DRILLING
    from .updates import HEADING, MAX_ROWS, N_KINDS, _first_per_epoch

    epochs = np.asarray(epochs, dtype=np.int64)
    n = epochs.size
    G = np.zeros((n, N_KINDS, MAX_ROWS, 3))
    if meas.epoch_f_b is None:
        raise ValueError("interference_state: the measurements carry no magnetometer readings "
                         "(mwd.aiding.make_measurements keeps them)")
    on = table.avail[:, HEADING]
    drilling = (np.asarray(meas.mode) == DRILLING)[epochs]
    f = np.asarray(meas.epoch_f_b, float)[epochs].copy()
    B = np.asarray(meas.epoch_B_b, float)[epochs].copy()
    if cfg.heading_mode == "station":
        s = _first_per_epoch(np.asarray(meas.heading_epoch), meas.t.size)[epochs]
        st = on & ~drilling & (s >= 0)
        f[st] = np.asarray(meas.station_f_b, float)[s[st]]
        B[st] = np.asarray(meas.station_B_b, float)[s[st]]
    rows = on & np.all(np.isfinite(f), axis=1) & np.all(np.isfinite(B), axis=1)
    if rows.any():
        grad = heading_gradient(f[rows], B[rows], cfg.vertical_inclination)
        grad[drilling[rows], 0] = 0.0  # turned back over whole turns: the cross-axial parts average out
        grad[drilling[rows], 2] = 0.0
        G[rows, HEADING, 0, :] = grad
    t = np.asarray(meas.t, float)[epochs]
    reset = np.zeros(n, bool)
    for t0 in getattr(meas, "bha_starts", ()) or ():
        i = int(np.searchsorted(t, t0, side="left"))
        if 0 < i < n:  # (a BHA in before the first epoch is the one the states start with)
            reset[i] = True
    return G, reset


# --------------------------------------------------------------------------
# the corrections and the filter's interference states, measured on filter runs
# --------------------------------------------------------------------------

#: the filter runs of the chapter's goal table: (label, scenario)
FILTER_JOBS = (("thesis well", "case1_interference"), ("east-west hold, rotating", "ew_hold_interference"),
               ("east-west hold, sliding", "ew_hold_sliding_interference"))
#: draws per scenario of :data:`FILTER_JOBS`
FILTER_RUNS = 20
#: the filter and the interference states of the runs with them (``FilterConfig.interference_state``)
FILTER_NAME, FILTER_STATE = "ekf", "body"
#: the cache of :func:`write_filter_results`, in ``data/results``
FILTER_RESULTS_FILE = "interference_filter.csv"
#: the methods of a row of :func:`filter_draw`: the corrections on the run without the states, then the filter's
FILTER_METHODS = METHODS + (INS_FILTER, "filter_without", "filter_with")


def with_state(scn, state=FILTER_STATE):
    """The scenario with the filter's interference states ``state`` (:data:`mwd.filters.INTERFERENCE_AXES`)."""
    from dataclasses import replace

    return replace(scn, filter=replace(scn.filter, interference_state=state))


def filter_draw(scn, seed, shared=None, state=FILTER_STATE):
    """One draw of a scenario run twice with the EKF, without and with the interference states: a row (dict).

    The readings (and so the uncorrected, short-collar and multi-station
    azimuths) are the same in both runs; the INS batch estimate
    (:func:`ins_estimate`) uses the headings of the run without the states,
    as before the filter had them; :data:`INS_FILTER` the readings less the
    filter's own estimate (:func:`station_errors`). ``filter_without`` and
    ``filter_with``: the filter's own azimuth at the stations. Each method
    gives ``<method>_ms``, the mean square station azimuth error (deg^2),
    over ``stations`` stations; ``azimuth_deg_without`` and ``azimuth_deg_with``
    are the runs' azimuth RMS over every epoch (:data:`mwd.metrics.RMS_COLUMNS`).
    """
    from .scenarios import error_free, run

    shared = error_free(scn) if shared is None else shared
    off = run(scn, FILTER_NAME, seed=seed, shared=shared)
    on = run(with_state(scn, state), FILTER_NAME, seed=seed, shared=shared)
    e_off = station_errors(off, methods=METHODS)
    e_on = station_errors(on, methods=(INS_FILTER,))
    e = {m: e_off[m] for m in METHODS} | {INS_FILTER: e_on[INS_FILTER], "filter_without": e_off["filter"],
                                          "filter_with": e_on["filter"]}
    ok = ~np.isnan(e["uncorrected"])
    row = {"seed": int(seed), "stations": int(ok.sum())}
    row.update({f"{m}_ms": float(np.mean((e[m][ok] / DEG) ** 2)) for m in FILTER_METHODS})
    row.update(azimuth_deg_without=float(off.rms["azimuth_deg"]), azimuth_deg_with=float(on.rms["azimuth_deg"]))
    return row


def filter_results_table(runs=FILTER_RUNS, jobs=FILTER_JOBS, part_dir=None, progress=None):
    """The rows of :func:`filter_draw` for seeds ``1 .. runs`` of every job, and each job's scenario hash.

    With ``part_dir`` each finished job is kept there (one CSV, written atomically) and a rerun takes it from
    there when its hash and draws still match. Returns ``(table, hashes)``.
    """
    from pathlib import Path

    import pandas as pd

    from .files import part_or_run
    from .montecarlo import scenario_hash
    from .scenarios import error_free, load_scenario

    def run(label, name, scn):
        shared = error_free(scn)
        rows = []
        for seed in range(1, runs + 1):
            rows.append({"label": label, "scenario": name, **filter_draw(scn, seed, shared)})
            if progress is not None:
                progress(label, seed)
        return pd.DataFrame(rows)

    frames, hashes = [], {}
    for label, name in jobs:
        scn = load_scenario(name)
        hashes[label] = h = scenario_hash(with_state(scn))
        part = None if part_dir is None else Path(part_dir) / f"{name}.csv"
        frames.append(part_or_run(part, h, runs, lambda: run(label, name, scn)))
    return pd.concat(frames, ignore_index=True), hashes


def _filter_results_path():
    from .paths import DATA_DIR

    return DATA_DIR / "results" / FILTER_RESULTS_FILE


def write_filter_results(runs=FILTER_RUNS, path=None, part_dir=None, progress=None):
    """Run :func:`filter_results_table` and write it with its provenance header, atomically, to ``path``."""
    from . import __version__
    from .files import write_commented_csv

    table, hashes = filter_results_table(runs, part_dir=part_dir, progress=progress)
    path = _filter_results_path() if path is None else path
    head = [f"Filter runs of the interference scenarios (mwd.interference.FILTER_JOBS), seeds 1-{runs}, "
            f"{FILTER_NAME} without and with interference_state {FILTER_STATE}",
            f"package_version: {__version__}"]
    head += [f"scenario_hash {label}: {h}" for label, h in hashes.items()]
    return write_commented_csv(path, head, table)


def read_filter_results(path=None, check=True):
    """The table of :func:`write_filter_results`; ValueError naming the file when it is missing, or (``check``)
    was made by another package version or for scenarios that have changed since."""
    import pandas as pd

    from .files import check_made_by, comment_fields
    from .montecarlo import scenario_hash
    from .scenarios import load_scenario

    path = _filter_results_path() if path is None else path
    remedy = "run tools/results_interference.py"
    meta = comment_fields(path, remedy)
    if check:
        check_made_by(path, meta, remedy, {f"scenario_hash {label}": (f"{label!r} ({name})",
                                                                      scenario_hash(with_state(load_scenario(name))))
                                           for label, name in FILTER_JOBS})
    return pd.read_csv(path, comment="#")


def filter_summary(table):
    """Azimuth RMS (deg) at the stations per scenario (rows, in the order of :data:`FILTER_JOBS`) and method of
    :data:`FILTER_METHODS` (columns), pooled over stations and draws, with the draws counted (``draws``)."""
    import pandas as pd

    out = {}
    for label, _ in FILTER_JOBS:
        t = table[table.label == label]
        if not len(t):
            continue
        n = t.stations.to_numpy(float)
        out[label] = {m: float(np.sqrt(np.sum(t[f"{m}_ms"] * n) / n.sum())) for m in FILTER_METHODS}
        out[label]["draws"] = int(len(t))
    return pd.DataFrame(out).T
