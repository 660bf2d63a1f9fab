"""Initial alignment of a tool at rest (thesis §5.2.3, Table 5-2).

Before drilling starts the strapdown INS needs its initial attitude
``C_bn``. At rest the accelerometers see only the reaction to gravity and
the gyros only the Earth's rotation, so both vectors are known in the
navigation frame (ENU) and measured in the body frame; two non-parallel
vectors fix a rotation. This module offers

* :func:`leveling`: inclination and gravity toolface from the accelerometers
  alone (thesis eqs. 1.1-1.2, the sign convention of
  :func:`mwd.magnetics.survey_from_readings`);
* :func:`coarse_alignment`: analytic self-alignment (gyrocompassing) with the
  vector basis ``g^n``, ``g^n x omega_ie^n``, ``(g^n x omega_ie^n) x g^n``
  (thesis §5.2.3 after Zhao et al. 2011; the TRIAD construction of
  Groves 2013 §5.6.2, Titterton and Weston 2004 ch. 10, Noureldin et al.
  2013), and :func:`coarse_alignment_accuracy`, its first-order error
  budget (thesis eqs. 5.1-5.3);
* :func:`magnetic_alignment`: the thesis' own initialisation
  ("self-alignment + heading update", Table 5-2): leveling from the
  accelerometers and heading from the magnetometers and the declination;
* :func:`two_position_alignment`: two stationary positions with the
  toolface turned by 180 deg between them (thesis §5.2.3; Lee et al. 1993),
  which separates the constant biases of the transverse axes from the
  Earth's rate and gravity;
* :func:`fine_alignment`: a Kalman filter on zero-velocity updates at rest
  (the package's 15-state error-state EKF, :class:`mwd.filters.EKF`) that
  refines a coarse attitude - the tilt to the level the accelerometer biases
  allow, the heading only as far as the gyros can see the Earth's rate -
  optionally with a magnetometer heading update;
* :func:`gyrocompass_heading_error`: how far off north a gyrocompass is for
  a given horizontal gyro bias, angle random walk and averaging time.

Why the thesis does not gyrocompass: the horizontal Earth rate
at the thesis' site (51.2 deg N) is ``omega_ie cos(lat)`` = 9.43 deg/h, so a
4 deg/h gyro bias (Table 5-1) turns north by ``atan(4 / 9.43)`` = 23 deg, and
the thesis' 1.5 deg/sqrt(h) angle random walk alone leaves a 1-sigma heading
error of 9 deg after an hour of averaging. A two-position alignment removes
the bias but not the noise. Navigation-grade gyros (0.005 deg/h) find north
to a few hundredths of a degree.

Every construction here is a vector one (no Euler angles), so the vertical
tool (body ``y`` down, the pitch = -90 deg singularity) is handled like any
other attitude.

Error convention
----------------
Attitude errors are the small rotation vector ``dpsi`` (rad, resolved in
ENU) of Groves (2013, INS error propagation, chs. 5 and 14):
``C_bn_est = (I + [dpsi x]) C_bn``, i.e. the estimated body frame is the
true one turned by ``dpsi``. Its up
component is a counter-clockwise turn seen from above, so the *azimuth* (and
heading, and bearing of any horizontal body axis) error is ``-dpsi_U``;
:func:`attitude_error` computes ``dpsi`` exactly from two DCMs. Biases are
``measured - true``.

Inputs are samples ``(n, 3)`` of a unit at rest (averaged here) or one
averaged vector ``(3,)``; specific force in m/s^2 (``+g`` upward at rest),
angular rate in rad/s, flux density in nT, angles in rad.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from . import attitude, earth, filters, updates
from .units import G0, wrap_2pi

__all__ = [
    "leveling", "coarse_alignment", "coarse_alignment_accuracy", "magnetic_alignment", "two_position_alignment",
    "gyrocompass_heading_error", "attitude_error", "CoarseAlignmentErrors", "TwoPositionResult",
    "GyrocompassHeadingError", "fine_alignment", "FineAlignmentResult",
]


# --------------------------------------------------------------------------
# input checks
# --------------------------------------------------------------------------

def _mean_vector(x, name):
    """The mean of samples ``(n, 3)`` (or a single ``(3,)`` vector); ValueError naming ``name``."""
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: {x!r} is not an array of numbers") from None
    if a.ndim == 1 and a.shape == (3,):
        m = a
    elif a.ndim == 2 and a.shape[1] == 3 and a.shape[0] >= 1:
        m = a.mean(axis=0)
    else:
        raise ValueError(f"{name}: expected samples of shape (n, 3) or one vector of shape (3,), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains values that are not finite")
    return m


def _specific_force(f_b, name="f_b"):
    f = _mean_vector(f_b, name)
    norm = np.linalg.norm(f)
    if norm <= 1e-6:
        raise ValueError(f"{name}: the mean specific force is zero ({norm:.3g} m/s^2); a unit at rest reads "
                         "about 9.8 m/s^2 upward, and without it the vertical is unknown")
    return f


def _latitude(lat):
    try:
        lat = float(lat)
    except (TypeError, ValueError):
        raise ValueError(f"lat: {lat!r} is not a latitude in radians") from None
    if not (np.isfinite(lat) and abs(lat) < 0.5 * np.pi):
        raise ValueError(f"lat: {lat!r} rad must be finite and strictly between -pi/2 and pi/2 "
                         "(at the poles the horizontal Earth rate vanishes and north is undefined)")
    return lat


def _unit(v):
    return v / np.linalg.norm(v)


def _triad(r1_b, r2_b, r1_n, r2_n, name2):
    """``C_bn`` from two vector pairs, the first one exact (TRIAD; Groves 2013 §5.6.2).

    Basis ``u1 = r1``, ``u2 = r1 x r2``, ``u3 = u2 x u1`` (all unit), built in
    both frames; ``C_bn = [u1 u2 u3]_n [u1 u2 u3]_b^T``. The second vector
    fixes only the half-plane that contains it, so it needs a component
    perpendicular to the first; ValueError naming ``name2`` otherwise.
    """
    c_b = np.cross(r1_b, r2_b)
    if np.linalg.norm(c_b) <= 1e-12 * np.linalg.norm(r1_b) * np.linalg.norm(r2_b) or not np.any(r2_b):
        raise ValueError(f"{name2}: has no component perpendicular to the specific force (zero, or parallel "
                         "to the vertical), so the heading cannot be found")
    c_n = np.cross(r1_n, r2_n)
    V_b = np.column_stack([_unit(r1_b), _unit(c_b), _unit(np.cross(c_b, r1_b))])
    V_n = np.column_stack([_unit(r1_n), _unit(c_n), _unit(np.cross(c_n, r1_n))])
    return V_n @ V_b.T


# --------------------------------------------------------------------------
# leveling and coarse alignment
# --------------------------------------------------------------------------

def leveling(f_b):
    """Inclination and gravity toolface from the accelerometers of a unit at rest.

    Thesis eqs. 1.1-1.2 with the up-positive specific force of
    :func:`mwd.magnetics.survey_from_readings`::

        I = atan2(sqrt(fx^2 + fz^2), -fy)            (eq. 1.1)
        T = atan2(-fx, fz)                           (eq. 1.2)

    Parameters
    ----------
    f_b : array (n, 3) or (3,)
        Specific force samples (m/s^2), averaged before use.

    Returns
    -------
    inc : float
        Inclination (rad) in ``[0, pi]``.
    tf : float
        Gravity toolface (rad) in ``[0, 2 pi)``. In an exactly vertical hole
        (no transverse specific force, the test of
        :func:`mwd.magnetics.survey_from_readings`) the high side does not
        exist and ``tf`` is NaN; the heading must then come from the gyros
        (:func:`coarse_alignment`) or the magnetometers
        (:func:`magnetic_alignment`).

    Notes
    -----
    An accelerometer bias ``b`` perpendicular to the vertical tilts the
    found vertical by ``b / g`` (eqs. 5.1-5.2, :func:`coarse_alignment_accuracy`);
    in a vertical hole the inclination error is ``hypot(b_x, b_z) / g``.
    """
    f = _specific_force(f_b)
    fx, fy, fz = f
    trans = np.hypot(fx, fz)
    inc = float(np.arctan2(trans, -fy))
    if trans <= 1e-12 * max(abs(fy), 1e-300):
        return inc, float("nan")
    return inc, float(wrap_2pi(np.arctan2(-fx, fz)))


def coarse_alignment(f_b, omega_b, lat):
    """Analytic coarse alignment (gyrocompassing) of a unit at rest: ``C_bn``.

    The alignment-basis vectors of thesis §5.2.3 (Zhao et al. 2011; Groves
    2013 §5.6.2; Titterton and Weston 2004 ch. 10),

    ``g``, ``g x omega_ie``, ``(g x omega_ie) x g``,

    are formed in the navigation frame from the WGS-84 model
    (``g^n = (0, 0, -g)``, ``omega_ie^n = (0, w cos lat, w sin lat)``,
    :mod:`mwd.earth`) and in the body frame from the averaged measurements
    (``g^b = -f^b``, ``omega_ie^b = omega_ib^b``). After normalisation both
    triads are orthonormal and ``C_bn = V_n V_b^T`` (TRIAD). Gravity is used
    exactly; the gyros only decide where north lies in the horizontal plane.
    In ENU the basis is (down, east, north) at every latitude off the poles,
    so ``lat`` sets only the direction of ``omega_ie^n``.

    Parameters
    ----------
    f_b : array (n, 3) or (3,)
        Specific force samples (m/s^2), ``+g`` upward at rest.
    omega_b : array (n, 3) or (3,)
        Angular-rate samples ``omega_ib^b`` (rad/s).
    lat : float
        Geodetic latitude (rad), strictly inside (-pi/2, pi/2).

    Returns
    -------
    C_bn : array (3, 3)
        Body-to-ENU DCM (orthonormal to rounding).

    Raises
    ------
    ValueError
        For wrong shapes or non-finite values (naming ``f_b`` or ``omega_b``),
        a zero specific force, an angular rate with no horizontal part, or a
        latitude at or beyond a pole.

    Notes
    -----
    The errors are those of eqs. 5.1-5.3 (:func:`coarse_alignment_accuracy`):
    tilts of ``b/g`` from the horizontal accelerometer biases, and a heading
    error dominated by ``eps_E / (omega_ie cos lat)`` from the east gyro bias.
    """
    f = _specific_force(f_b)
    w = _mean_vector(omega_b, "omega_b")
    lat = _latitude(lat)
    g_n = earth.gravity_n(lat)
    w_n = earth.earth_rate_n(lat)
    return _triad(-f, w, g_n, w_n, "omega_b")


class CoarseAlignmentErrors(NamedTuple):
    """First-order coarse-alignment errors (rad), thesis eqs. 5.1-5.3.

    ``east``, ``north``, ``up`` are the components of the attitude error
    ``dpsi`` (``C_bn_est = (I + [dpsi x]) C_bn``, resolved in ENU);
    ``heading = -up`` is the azimuth error (estimated minus true, clockwise
    from north) of any horizontal body axis.
    """

    east: float
    north: float
    up: float
    heading: float


def coarse_alignment_accuracy(accel_bias_n, accel_bias_e, gyro_drift_e, lat, g=G0):
    """First-order errors of :func:`coarse_alignment`, thesis eqs. 5.1-5.3.

    With the biases resolved in the navigation frame (``b^n = C_bn b^b``,
    measured minus true) and the error convention of the module docstring
    (``C_bn_est = (I + [dpsi x]) C_bn``)::

        dpsi_E =  b_N / g                                          (5.1)
        dpsi_N = -b_E / g                                          (5.2)
        dpsi_U =  eps_E / (omega_ie cos lat) - (b_E / g) tan(lat)  (5.3)

    and the azimuth (heading) error is ``-dpsi_U = (b_E/g) tan(lat) -
    eps_E / (omega_ie cos lat)``.

    Derivation: the TRIAD puts the measured specific force exactly on the
    estimated up axis; ``(I + [dpsi x]) (b_E, b_N, g)`` horizontal gives
    (5.1)-(5.2). It puts the measured Earth rate in the estimated
    north-up plane; the east component of ``(I + [dpsi x]) (eps_E,
    w cos lat, w sin lat)`` vanishing gives ``eps_E + dpsi_N w sin lat -
    dpsi_U w cos lat = 0``, i.e. (5.3). The thesis' text extraction has lost
    the signs; in the opposite convention (``phi = -dpsi``, the rotation of
    the computed navigation frame, e.g. Titterton and Weston 2004) every
    sign flips, so ``phi_U = (b_E/g) tan(lat) - eps_E/(omega_ie cos lat)``:
    the two terms of eq. 5.3 have opposite signs in either convention. The
    up accelerometer bias and the north and up gyro biases do not enter to
    first order. Tests check these signs against the TRIAD itself.

    Parameters
    ----------
    accel_bias_n, accel_bias_e : float or array
        North and east equivalent accelerometer biases ``b_N``, ``b_E`` (m/s^2).
    gyro_drift_e : float or array
        East equivalent gyro drift ``eps_E`` (rad/s).
    lat : float or array
        Geodetic latitude (rad).
    g : float
        Gravity magnitude (m/s^2), e.g. :func:`mwd.earth.normal_gravity`.

    Returns
    -------
    CoarseAlignmentErrors
        ``east``, ``north``, ``up`` components of ``dpsi`` and the ``heading``
        (azimuth) error, all in rad; arrays broadcast.
    """
    b_n = np.asarray(accel_bias_n, dtype=float)
    b_e = np.asarray(accel_bias_e, dtype=float)
    eps_e = np.asarray(gyro_drift_e, dtype=float)
    lat = np.asarray(lat, dtype=float)
    d_e = b_n / g
    d_n = -b_e / g
    d_u = eps_e / (earth.OMEGA_IE * np.cos(lat)) + d_n * np.tan(lat)
    return CoarseAlignmentErrors(d_e, d_n, d_u, -d_u)


def attitude_error(C_bn_est, C_bn):
    """Rotation vector ``dpsi`` (rad, ENU) with ``C_bn_est = exp([dpsi x]) C_bn``.

    Exact at any angle (through the quaternion of ``C_bn_est C_bn^T``); for
    small errors it is the ``dpsi`` of ``C_bn_est = (I + [dpsi x]) C_bn``
    (Groves 2013 chs. 5 and 14). The azimuth error of a horizontal body axis is
    ``-dpsi[..., 2]``.

    Parameters
    ----------
    C_bn_est, C_bn : arrays (..., 3, 3)

    Returns
    -------
    array (..., 3)
    """
    E = np.asarray(C_bn_est, dtype=float) @ np.swapaxes(np.asarray(C_bn, dtype=float), -1, -2)
    q = attitude.quat_from_C(E)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(s > 1e-300, angle / np.where(s > 1e-300, s, 1.0), 2.0)
    return k * v


# --------------------------------------------------------------------------
# magnetic heading
# --------------------------------------------------------------------------

def magnetic_alignment(f_b, B_b, declination):
    """Leveling from the accelerometers and heading from the magnetometers: ``C_bn``.

    The thesis' initialisation (Table 5-2, "self-alignment + heading
    update"; the magnetic MWD survey of eqs. 1.1-1.3). The same TRIAD as
    :func:`coarse_alignment` with the magnetic field in place of the Earth
    rate: up is the measured specific force, magnetic east is ``B x f``
    (the field's horizontal part points to magnetic north whatever its
    dip), magnetic north is ``up x east``. The declination ``D`` (east
    positive) then turns magnetic into true north: ``C_bn = R_U(-D) C_bn,mag``
    with ``R_U`` the counter-clockwise rotation about up.

    Being a vector construction it holds for the vertical tool too, where
    azimuth is undefined: :func:`mwd.attitude.inc_azi_tf_from_C_bn` of the
    result then gives azimuth 0 and, as toolface, the true bearing of body
    ``z`` (the zero-inclination rule of :mod:`mwd.attitude`; the magnetic
    toolface of :func:`mwd.magnetics.survey_from_readings` plus the
    declination).

    Parameters
    ----------
    f_b : array (n, 3) or (3,)
        Specific force samples (m/s^2), ``+g`` upward at rest.
    B_b : array (n, 3) or (3,)
        Magnetic flux density samples in body axes (nT).
    declination : float
        Angle from true to magnetic north, east positive (rad), e.g.
        ``mwd.magnetics.field_at(site, date).declination``.

    Returns
    -------
    C_bn : array (3, 3)

    Raises
    ------
    ValueError
        For wrong shapes, a zero specific force, a field parallel to the
        vertical (at a magnetic pole) or a non-finite declination.
    """
    f = _specific_force(f_b)
    B = _mean_vector(B_b, "B_b")
    try:
        D = float(declination)
    except (TypeError, ValueError):
        raise ValueError(f"declination: {declination!r} is not an angle in radians") from None
    if not np.isfinite(D):
        raise ValueError(f"declination: {declination!r} is not finite")
    # TRIAD on (up, field); in ENU the horizontal part of the field lies along
    # true bearing D: (sin D, cos D, 0). Its dip does not matter.
    up_n = np.array([0.0, 0.0, 1.0])
    b_n = np.array([np.sin(D), np.cos(D), 0.0])
    return _triad(f, B, up_n, b_n, "B_b")


# --------------------------------------------------------------------------
# two-position alignment
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class TwoPositionResult:
    """Result of :func:`two_position_alignment`.

    Attributes
    ----------
    C_bn : (3, 3) attitude of the first position
    C_bn2 : (3, 3) attitude of the second position, ``C_bn R_y(turn)``
    gyro_bias : (3,) estimated gyro biases (rad/s); ``x`` and ``z`` only, the
        ``y`` entry is 0 (not observable)
    accel_bias : (3,) estimated accelerometer biases (m/s^2); ``x`` and ``z``
        only, the ``y`` entry is 0 (not observable)
    """

    C_bn: np.ndarray
    C_bn2: np.ndarray
    gyro_bias: np.ndarray
    accel_bias: np.ndarray


def _R_y(turn):
    """Rotation by ``turn`` about body ``y`` (toolface increased by ``turn``): columns = new axes in old ones."""
    c, s = np.cos(turn), np.sin(turn)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _separate(u1, u2, R):
    """Transverse bias ``b`` (y entry 0) from ``u1 = m + b`` and ``u2 = R^T m + b``."""
    d = u1 - R @ u2  # = (I - R) b; y row and column of I - R are zero
    A = (np.eye(3) - R)[np.ix_([0, 2], [0, 2])]
    b = np.zeros(3)
    b[[0, 2]] = np.linalg.solve(A, d[[0, 2]])
    return b


def two_position_alignment(f1, w1, f2, w2, lat, turn=np.pi):
    """Two-position alignment: the toolface turned 180 deg between two stops (thesis §5.2.3).

    The unit is held at rest in position 1, the string is turned about the
    tool axis (body ``y``) by ``turn`` (180 deg by default; toolface
    increasing, i.e. a right-handed turn about ``y``), and it is held at rest
    again. The body axes of position 2 are ``C_bn2 = C_bn1 R_y(turn)``, so a
    vector ``m`` seen as ``m`` in position 1 is seen as ``R_y^T m`` in
    position 2, while a constant sensor bias ``b`` stays the same in body
    axes. For each triad (gyros ``u = omega``, accelerometers ``u = f``)::

        u1 = m + b,   u2 = R_y^T m + b
        u1 - R_y u2 = (I - R_y) b

    and ``I - R_y`` is invertible on the transverse (``x``, ``z``) axes.
    With ``turn = pi``, ``R_y = diag(-1, 1, -1)``: the transverse biases are
    half the difference of the two readings and the corrected position-1
    reading is their mean, ``(u1 + R_y u2) / 2`` (Lee et al. 1993; Qian
    2009); for other turns the corrected reading is ``u1 - b`` on the
    transverse axes and the mean of the two stops on ``y``. For a vertical
    tool the transverse axes are the horizontal ones, whose biases flip sign
    in the navigation frame between the positions and cancel in the mean.
    The corrected readings then go through :func:`coarse_alignment`.

    What it removes: constant (turn-on) biases of the axes that rotate, ``x``
    and ``z``, gyros and accelerometers alike, hence the ``eps_E`` and
    horizontal accelerometer terms of eqs. 5.1-5.3 for a vertical tool.

    What it cannot remove: the bias of the ``y`` axis, which does not
    rotate (it is vertical in a vertical hole and enters the heading only
    through its horizontal part when the tool is inclined, ``eps_y sin I``);
    white noise (each position is an independent average, so the noise of
    the combined reading is that of the total averaging time, see
    :func:`gyrocompass_heading_error`); biases that change between the two
    stops (bias instability, random walk, temperature); scale-factor and
    misalignment errors; and an error in the turn itself (an error ``dtheta``
    in ``turn`` leaks ``dtheta |m_transverse| / 2`` into each bias: for an
    inclined tool ``g sin I dtheta / 2`` on the accelerometers).

    Parameters
    ----------
    f1, w1 : array (n1, 3) or (3,)
        Specific force (m/s^2) and angular rate (rad/s) at position 1.
    f2, w2 : array (n2, 3) or (3,)
        The same at position 2.
    lat : float
        Geodetic latitude (rad).
    turn : float
        Toolface change from position 1 to 2 (rad); it must not be a multiple
        of 2 pi. 180 deg is best conditioned.

    Returns
    -------
    TwoPositionResult
        ``C_bn`` of position 1, ``C_bn2`` of position 2, the estimated
        transverse ``gyro_bias`` and ``accel_bias`` (``y`` entries 0).
    """
    f1m, f2m = _specific_force(f1, "f1"), _specific_force(f2, "f2")
    w1m, w2m = _mean_vector(w1, "w1"), _mean_vector(w2, "w2")
    lat = _latitude(lat)
    try:
        turn = float(turn)
    except (TypeError, ValueError):
        raise ValueError(f"turn: {turn!r} is not an angle in radians") from None
    if not np.isfinite(turn) or abs(np.sin(0.5 * turn)) < 1e-3:
        raise ValueError(f"turn: {turn!r} rad must be finite and well away from a multiple of 2 pi "
                         "(the two positions must differ)")
    R = _R_y(turn)
    b_g = _separate(w1m, w2m, R)
    b_a = _separate(f1m, f2m, R)
    # corrected position-1 readings: equal to u1 - b on x and z, and the mean of
    # the two stops on y (which does not rotate)
    w = 0.5 * ((w1m - b_g) + R @ (w2m - b_g))
    f = 0.5 * ((f1m - b_a) + R @ (f2m - b_a))
    C_bn = coarse_alignment(f, w, lat)
    return TwoPositionResult(C_bn, C_bn @ R, b_g, b_a)


# --------------------------------------------------------------------------
# what gyrocompassing can do
# --------------------------------------------------------------------------

class GyrocompassHeadingError(NamedTuple):
    """Heading (azimuth) error of a gyrocompass (rad): the bias-induced part and the noise 1-sigma."""

    bias: float
    noise: float


def gyrocompass_heading_error(gyro_bias, arw, averaging_time, lat):
    """Heading error of gyrocompassing from a horizontal gyro bias and white noise.

    The gyro term of eq. 5.3 (Groves 2013 §5.6.2; Titterton and Weston 2004
    ch. 10): north is found as the direction of the horizontal Earth rate
    ``omega_ie cos(lat)``; a gyro error ``eps_E`` across it turns the found
    north by ``atan(eps_E / (omega_ie cos lat))``.

    * Bias part: ``-atan(eps_E / (omega_ie cos lat))``, the azimuth error
      (estimated minus true) of :func:`coarse_alignment` for a level-known
      tool with a bias ``eps_E`` along east (exact for that case; to first
      order it is ``-eps_E / (omega_ie cos lat)``, eq. 5.3). A bias of
      magnitude ``eps`` in an unknown horizontal direction gives at worst
      ``asin(eps / (omega_ie cos lat))`` (when ``eps`` is smaller).
    * Noise part (1 sigma): the mean of white rate noise of angle random
      walk ``N`` over ``T`` seconds has standard deviation ``N / sqrt(T)``,
      so ``sigma_psi = N / (sqrt(T) omega_ie cos lat)`` (first order). ``T``
      is the total stationary time used, e.g. both positions of
      :func:`two_position_alignment`.

    Parameters
    ----------
    gyro_bias : float or array
        East component ``eps_E`` of the gyro bias (rad/s), signed.
    arw : float or array
        Angle random walk (rad/sqrt(s)); ``1 deg/sqrt(h) = DEG / 60``.
    averaging_time : float or array
        Averaging time (s), positive.
    lat : float or array
        Geodetic latitude (rad).

    Returns
    -------
    GyrocompassHeadingError
        ``bias`` (signed) and ``noise`` (1 sigma) heading errors in rad.

    Examples
    --------
    At 51.2 deg N, ``omega_ie cos(lat)`` = 9.43 deg/h: a 4 deg/h bias gives
    23.0 deg (24.3 deg to first order), 0.005 deg/h gives 0.03 deg; an ARW
    of 1.5 deg/sqrt(h) averaged for an hour gives 9.1 deg (1 sigma).
    """
    T = np.asarray(averaging_time, dtype=float)
    if np.any(~np.isfinite(T)) or np.any(T <= 0):
        raise ValueError(f"averaging_time: must be positive seconds, got {averaging_time!r}")
    arw = np.asarray(arw, dtype=float)
    if np.any(~np.isfinite(arw)) or np.any(arw < 0):
        raise ValueError(f"arw: must be a non-negative angle random walk (rad/sqrt(s)), got {arw!r}")
    eps = np.asarray(gyro_bias, dtype=float)
    if np.any(~np.isfinite(eps)):
        raise ValueError(f"gyro_bias: must be finite, got {gyro_bias!r}")
    lat = np.asarray(lat, dtype=float)
    if np.any(~np.isfinite(lat)) or np.any(np.abs(lat) >= 0.5 * np.pi):
        raise ValueError(f"lat: {lat!r} rad must be strictly between -pi/2 and pi/2")
    w_h = earth.OMEGA_IE * np.cos(lat)
    return GyrocompassHeadingError(-np.arctan2(eps, w_h), arw / (np.sqrt(T) * w_h))


# --------------------------------------------------------------------------
# fine alignment: a Kalman filter on ZUPT
# --------------------------------------------------------------------------

@dataclass
class FineAlignmentResult:
    """Output of :func:`fine_alignment`, one row per filter epoch.

    ``t`` (m,) seconds from the start; ``C_bn`` (m, 3, 3) the estimated
    attitude; ``sigma_att`` (m, 3) the filter's standard deviation of the
    attitude error (rad, ENU; the heading's is the up component);
    ``gyro_bias``, ``accel_bias`` (m, 3) the estimated biases (rad/s, m/s^2).
    """

    t: np.ndarray
    C_bn: np.ndarray
    sigma_att: np.ndarray
    gyro_bias: np.ndarray
    accel_bias: np.ndarray


def fine_alignment(dtheta, dv, dt, C_bn0, lat, lon, h, *, update_rate=1.0, zupt_sigma=0.01,
                   sigma_attitude=(1.0 * np.pi / 180, 1.0 * np.pi / 180, 10.0 * np.pi / 180), heading=None,
                   heading_sigma=np.pi / 180, heading_is_bearing=False, filter_config=None):
    """Fine alignment at rest: the 15-state EKF on a zero-velocity update every epoch.

    At rest the velocity should stay zero; any velocity the mechanization
    builds up comes from attitude and bias errors, and the ZUPT observes it
    (Groves 2013 §14.2; Noureldin et al. 2013 ch. 9). A tilt error ``d``
    turns gravity into a horizontal specific force ``g d`` and is seen within
    seconds, but only together with the horizontal accelerometer bias: the
    filter can null ``g d + b``, not split it. The heading shows only
    through the Earth's rate (a heading error tilts the horizontal Earth rate
    into the level axes), with a time constant of minutes at best - and
    through a gyro bias of the size of the Earth rate not at all.

    Parameters
    ----------
    dtheta, dv : (n, 3)
        IMU increments of a unit at rest (rad, m/s), body axes.
    dt : float
        Sample interval (s).
    C_bn0 : (3, 3)
        Coarse attitude to start from (e.g. :func:`leveling` plus a heading,
        :func:`coarse_alignment` or :func:`magnetic_alignment`).
    lat, lon, h : float
        Position (rad, rad, m).
    update_rate : float
        ZUPTs per second (Hz); must divide the IMU rate.
    zupt_sigma : float
        ZUPT standard deviation per axis (m/s).
    sigma_attitude : three floats
        Initial standard deviation of the attitude error, East, North, Up (rad).
    heading, heading_sigma, heading_is_bearing : optional
        A magnetometer heading (true, rad) applied with every ZUPT - the
        thesis' "self-alignment plus heading update" - as the azimuth of the
        tool axis, or (``heading_is_bearing``) the bearing of body z in a
        vertical hole.
    filter_config : :class:`mwd.filters.FilterConfig`, optional
        Process noise and the other initial standard deviations.
    """
    dtheta = np.asarray(dtheta, dtype=float)
    dv = np.asarray(dv, dtype=float)
    if dtheta.ndim != 2 or dtheta.shape[1] != 3 or dv.shape != dtheta.shape:
        raise ValueError(f"dtheta, dv: need two (n, 3) arrays of the same shape, got {dtheta.shape} and {dv.shape}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt: must be a positive number of seconds, got {dt!r}")
    step = int(round(1.0 / (update_rate * dt)))
    if step < 1 or abs(step * update_rate * dt - 1.0) > 1e-9:
        raise ValueError(f"update_rate: {update_rate!r} Hz must divide the IMU rate {1.0 / dt:g} Hz")
    n_ep = dtheta.shape[0] // step
    if n_ep < 1:
        raise ValueError(f"dtheta: {dtheta.shape[0]} samples are less than one {1.0 / update_rate:g} s epoch")
    if not (np.isfinite(zupt_sigma) and zupt_sigma > 0):
        raise ValueError(f"zupt_sigma: must be a positive number, got {zupt_sigma!r}")
    sa = np.asarray(sigma_attitude, dtype=float)
    if sa.shape != (3,) or not np.all(np.isfinite(sa) & (sa > 0)):
        raise ValueError(f"sigma_attitude: need three positive standard deviations, got {sigma_attitude!r}")
    cfg = filters.FilterConfig() if filter_config is None else filter_config
    p0 = np.asarray(cfg.p0, dtype=float).copy()
    p0[filters.ATT] = sa
    from dataclasses import replace

    cfg = replace(cfg, p0=tuple(p0))
    x0 = filters.NavStates(attitude.quat_from_C(np.asarray(C_bn0, dtype=float))[None, :], np.zeros((1, 3)),
                           np.array([[lat, lon, h]], dtype=float), np.zeros((1, 3)), np.zeros((1, 3)))
    ekf = filters.EKF(x0, cfg)
    R_z = np.eye(3) * zupt_sigma**2
    ups = [updates.make_update("zupt", np.zeros(3), R_z)]
    if heading is not None:
        if not np.isfinite(heading):
            raise ValueError(f"heading: {heading!r} is not a number")
        ups.append(updates.make_update("heading", [float(heading)], [[heading_sigma**2]],
                                       bearing=bool(heading_is_bearing)))
    t = np.empty(n_ep)
    C = np.empty((n_ep, 3, 3))
    sig = np.empty((n_ep, 3))
    bg = np.empty((n_ep, 3))
    ba = np.empty((n_ep, 3))
    zero = np.zeros(3)
    for j in range(n_ep):
        k0, k1 = j * step, (j + 1) * step
        prev = (dtheta[k0 - 1], dv[k0 - 1]) if k0 > 0 else (zero, zero)
        ekf.predict(dtheta[k0:k1], dv[k0:k1], dt, prev[0], prev[1], k1 * dt)
        ekf.update(ups, k1 * dt)
        t[j] = k1 * dt
        C[j] = attitude.C_from_quat(ekf.x.q[0])
        sig[j] = np.sqrt(np.diag(ekf.P)[filters.ATT])
        bg[j], ba[j] = ekf.x.bg[0], ekf.x.ba[0]
    return FineAlignmentResult(t, C, sig, bg, ba)
