"""Magnetometer headings while drilling, and the gyros' g-sensitivity compensation (chapter 8).

Headings while drilling
-----------------------
While the string turns, every error fixed in the tool's cross-axial plane
turns with it, and the Earth's field and gravity do not. With ``theta`` the
tool's own rotation about its axis (body y), integrated from its axial gyro,
the cross-axial components ``c = v_x + i v_z`` of a vector fixed in the
navigation frame go as ``c(t) = c_0 exp(i theta(t))`` in body axes, so

``c' = c exp(-i theta)``,  i.e.  ``x' = x cos(theta) + z sin(theta)``,
``z' = z cos(theta) - x sin(theta)``

is constant (:func:`derotate`). Averaged over whole turns, each sample
weighted by its rotation increment ``|d theta|`` (so that ``sum |d theta|
exp(i theta) = 0`` however the rate varies),

``f_bar = sum_i w_i f'_i / sum_i w_i``,  ``B_bar = sum_i w_i B'_i / sum_i w_i``,

keeps gravity and the field and loses every constant cross-axial error
(a body-fixed bias ``b`` becomes ``b exp(-i theta)``, which sums to zero).
The turn-averaged heading is eqs. 1.1-1.3 on ``f_bar`` and ``B_bar``
(:func:`mwd.magnetics.survey_from_readings`) plus the declination
(:func:`turn_headings`).

What averages out, to first order: the cross-axial biases of the
magnetometers and accelerometers and a cross-axial drill-string field; the
difference of the two cross-axial scale factors (it turns at twice the
rotation); the misalignments (an axial reading from a cross-axial input
oscillates, a cross-axial reading from the axial input is a cross-axial
bias, the cross-to-cross part is a rotation about the axis or turns at
twice the rate). What does not: the axial bias and scale factor of both
triads (the axial drill-string field, the axial accelerometer's
temperature term), the mean of the two cross-axial scale factors (a common
scaling of the cross-axial components), and a tool axis that is not the
axis of rotation. Sliding (no rotation) gives no such heading.

Noise and correlation (:func:`turn_heading_sigma`): the heading's error is
split in a white part (the magnetometer noise, the accelerometers' white
noise and the drilling vibration averaged over the window) and a
systematic part (the axial and common terms above, one draw per run): the
systematic part is the same in every window. ``correlation="stand"`` gives
each of the ``n`` headings of a stand ``sigma_w^2 + n sigma_s^2``, so the
stand informs the filter of its systematic part once (as
``heading_per_stop`` does for the station headings); ``"none"`` treats
every window as independent.

The same turns measure the cross-axial biases themselves: in body axes the
field and gravity turn and average to zero across the tool, so the
rotation-weighted body-frame mean over whole turns is what is fixed in the
tool (:func:`cross_axial_biases`); the stop after a stand can be surveyed
from readings less it.

g-sensitivity compensation
--------------------------
The gyros read ``omega + c_G f`` (eq. 4.8, per axis). On a turning string
the cross-axial part of ``c_G f`` turns with the tool, and the whole of it
is ``c_G`` times the specific force, fixed in the navigation frame: a drift
of ``c_G g`` about the vertical, which the filter's body-frame bias states
cannot follow. With the calibrated coefficient ``c_hat = (1 - rho) c_G``
(``rho`` the residual left after calibration) the compensated increments are

``d theta_c = d theta - c_hat d v``

(:func:`compensate_g_sensitivity`, with the unit's own velocity increments),
and what is left, ``rho c_G g``, is given to the filter as process noise
on the attitude over the time ``T`` between heading fixes,
``q_att' = sqrt(q_att^2 + (rho c_G g)^2 T)`` (:func:`g_residual_q_att`).
Where the string starts or stops turning, the change of the axial gyro's
scale factor times the rate is given to the gyro-bias states as process
noise (:func:`rotation_inflation`).

The Monte Carlo draws of the book's comparison are cached in
``data/results`` (:func:`write_results`, :func:`read_results`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from . import magnetics
from .files import check_made_by, comment_fields
from .imu import IMUData
from .units import DEG, G0, wrap_2pi

#: the ways successive headings' shared error is modelled (see the module docstring)
CORRELATIONS = ("stand", "none")


# --------------------------------------------------------------------------
# g-sensitivity compensation
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class GCompensation:
    """The gyros' g-sensitivity compensation: ``residual`` is the fraction of the coefficient left after
    calibration (0: the coefficient known exactly); ``process_noise`` adds the residual's drift to the
    filter's attitude noise (:func:`g_residual_q_att`)."""

    residual: float = 0.0
    process_noise: bool = True

    def __post_init__(self):
        r = self.residual
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r) or not 0.0 <= r <= 1.0:
            raise ValueError(f"residual: {r!r} must be a fraction of the coefficient in [0, 1]")


def compensation_coefficient(model, comp: GCompensation, where="sensors.g_compensation") -> float:
    """The calibrated coefficient ``c_hat = (1 - residual) c_G`` (rad/s per m/s^2) of a sensor model.

    ValueError naming ``where`` and the model when its gyros have no g-sensitivity term.
    """
    c = float(model.gyro.g_sensitivity)
    if c == 0.0:
        raise ValueError(f"{where}: true asks for a compensation, but the preset {model.name!r} has no "
                         "gyro g_sensitivity term")
    return (1.0 - comp.residual) * c


def compensate_g_sensitivity(data: IMUData, coefficient: float) -> IMUData:
    """The gyro increments less ``coefficient`` times the velocity increments: ``d theta - c_hat d v``.

    Parameters
    ----------
    data : IMUData
        The unit's output (``dtheta``, ``dv`` (n, 3), rad and m/s).
    coefficient : float
        ``c_hat`` (rad/s per m/s^2, i.e. rad per m/s).

    Returns
    -------
    IMUData
        The same samples with the compensated ``dtheta``.
    """
    if not math.isfinite(coefficient):
        raise ValueError(f"coefficient: {coefficient!r} must be a finite number")
    return replace(data, dtheta=data.dtheta - coefficient * data.dv)


def residual_drift(model, comp: GCompensation) -> float:
    """The drift (rad/s) the residual leaves about the vertical: ``residual c_G g``."""
    return comp.residual * abs(model.gyro.g_sensitivity) * G0


def g_residual_q_att(q_att, drift, interval):
    """Attitude noise density (rad/sqrt(s)) covering a constant drift ``drift`` (rad/s) over ``interval`` (s):
    ``sqrt(q_att^2 + drift^2 interval)``, the random walk that reaches the drift's angle at the interval's end."""
    if not (math.isfinite(interval) and interval > 0):
        raise ValueError(f"interval: {interval!r} s must be a positive number")
    return math.sqrt(q_att**2 + drift**2 * interval)


# --------------------------------------------------------------------------
# headings while drilling
# --------------------------------------------------------------------------

def turns_in_window(window_s, toolface_rate, where="aiding.hwd_window_s") -> int:
    """The whole turns of the string in an averaging window of ``window_s`` s at ``toolface_rate`` (rad/s).

    ValueError naming ``where`` when the window is shorter than one turn (or the string does not turn).
    """
    if not (isinstance(window_s, (int, float)) and math.isfinite(window_s) and window_s > 0):
        raise ValueError(f"{where}: {window_s!r} must be a positive number of seconds")
    if not toolface_rate > 0:
        raise ValueError(f"{where}: the string does not turn (schedule.toolface_rate_deg_s 0): no heading "
                         "while drilling without rotation")
    turn_s = 2 * math.pi / toolface_rate
    n = int(math.floor(window_s / turn_s + 1e-9))
    if n < 1:
        raise ValueError(f"{where}: {window_s:g} s is shorter than one turn of the string "
                         f"({turn_s:g} s at {toolface_rate / DEG:g} deg/s)")
    return n


def derotate(v_b, theta):
    """Cross-axial components of ``v_b`` (n, 3) turned back by the tool's rotation ``theta`` (n,) (rad) about
    body y: ``x' = x cos(theta) + z sin(theta)``, ``z' = z cos(theta) - x sin(theta)``, ``y' = y``."""
    v_b = np.asarray(v_b, dtype=float)
    c, s = np.cos(theta), np.sin(theta)
    out = np.empty_like(v_b)
    out[:, 0] = v_b[:, 0] * c + v_b[:, 2] * s
    out[:, 1] = v_b[:, 1]
    out[:, 2] = v_b[:, 2] * c - v_b[:, 0] * s
    return out


def whole_turn_windows(dtheta_y, rotating, turns):
    """Consecutive windows of ``turns`` whole turns inside each run of rotating samples.

    Parameters
    ----------
    dtheta_y : (n,) array
        Axial gyro increments (rad).
    rotating : (n,) bool
        Samples the heading may use (the string turning: drilling).
    turns : int
        Turns per window (at least 1).

    Returns
    -------
    (w, 2) int array
        ``[first, stop)`` sample indices of each window; a window ends at the
        first sample where the rotation since its start reaches ``2 pi turns``.
    """
    if isinstance(turns, bool) or int(turns) != turns or turns < 1:
        raise ValueError(f"turns: {turns!r} must be a whole number, at least 1")
    dtheta_y = np.abs(np.asarray(dtheta_y, dtype=float))
    rotating = np.asarray(rotating, dtype=bool)
    edges = np.flatnonzero(np.diff(np.r_[0, rotating.astype(np.int8), 0]))
    out = []
    full = 2 * math.pi * turns
    for a, b in zip(edges[::2], edges[1::2]):
        phi = np.cumsum(dtheta_y[a:b])
        tol = 1e-9 * full  # a turn summed from its increments may fall short of 2 pi by rounding
        ends = np.searchsorted(phi, full * np.arange(1, int((phi[-1] + tol) // full) + 1) - tol)
        start = a
        for e in ends:
            out.append((start, a + e + 1))
            start = a + e + 1
    return np.array(out, dtype=np.int64).reshape(-1, 2)


def turn_average(f_b, B_b, dtheta_y, windows):
    """Rotation-weighted means of the de-rotated readings over each window.

    ``f_b`` (n, 3) mean specific force of each IMU interval, ``B_b`` (n, 3) the
    magnetometer at each interval's end, ``dtheta_y`` (n,) the axial gyro
    increments; the angle is ``theta`` at each interval's middle (for ``f``)
    and end (for ``B``). Returns ``f_bar``, ``B_bar`` (w, 3) and the effective
    number of samples ``(sum w)^2 / sum w^2`` (w,).
    """
    theta_end = np.cumsum(dtheta_y)
    theta_mid = theta_end - 0.5 * dtheta_y
    w = np.abs(dtheta_y)
    f_bar = np.empty((len(windows), 3))
    B_bar = np.empty((len(windows), 3))
    n_eff = np.empty(len(windows))
    for j, (a, b) in enumerate(windows):
        ww = w[a:b]
        sw = ww.sum()
        f_bar[j] = ww @ derotate(f_b[a:b], theta_mid[a:b]) / sw
        B_bar[j] = ww @ derotate(B_b[a:b], theta_end[a:b]) / sw
        n_eff[j] = sw**2 / np.sum(ww**2)
    return f_bar, B_bar, n_eff


def turn_heading_sigma(f_bar, B_bar, model, temperature_offset=0.0, window_s=36.0, n_eff=3600.0,
                       vibration_rms=0.0, vibration_band=(2.0, 20.0), cross="mean"):
    """Systematic and white standard deviations (rad) of turn-averaged headings, to first order.

    With ``J`` the gradients of the magnetic azimuth of eqs. 1.1-1.3 with
    respect to the averaged readings (central differences):

    ``sigma_s^2 = J_By^2 (b_m^2 + (s_m B_y)^2) + J_Bc^2 s_m^2 / 2
    + J_fy^2 (b_a^2 + b_GM^2 + T_a^2 + (s_a f_y)^2) + J_fc^2 s_a^2 / 2``

    (``J_Bc``, ``J_fc`` the gradients with respect to a common scaling of the
    two cross-axial components, whose scale factor is the mean of the two
    axes', of variance ``s^2 / 2``; ``T_a = k_1 dT + k_2 dT^2`` the axial
    accelerometer's temperature term), and

    ``sigma_w^2 = sum_i J_Bi^2 n_m^2 / n_eff + J_fi^2 (N_a^2 / T + sigma_V^2)``,

    ``n_m`` the magnetometer noise per sample, ``N_a`` the accelerometers'
    velocity random walk, ``T`` the window and ``sigma_V^2 = V^2 (1/f_1 -
    1/f_2) / (2 pi^2 T^2 (f_2 - f_1))`` the variance of the mean over ``T`` of
    vibration of RMS ``V`` with a flat spectrum over ``[f_1, f_2]`` Hz.

    Parameters
    ----------
    f_bar, B_bar : (w, 3) arrays
        Turn-averaged specific force (m/s^2) and field (nT).
    model : mwd.sensors.SensorModel
    temperature_offset : float or (w,) array
        Temperature less the calibration temperature (degC).
    window_s : float or (w,) array
        Length of each window (s).
    n_eff : float or (w,) array
        Effective number of magnetometer samples averaged.
    vibration_rms : float
        RMS drilling vibration per axis (m/s^2).
    vibration_band : (float, float)
        Its band (Hz).
    cross : {"mean", "each"}
        ``"mean"``: the turn average's common cross-axial scale factor (above);
        ``"each"``: readings at rest whose cross-axial biases were taken off
        (:func:`cross_axial_biases`), each cross axis with its own scale factor,
        ``J_Bx^2 (s_m B_x)^2 + J_Bz^2 (s_m B_z)^2`` (and the same for the
        accelerometers) instead of the common terms.

    Returns
    -------
    sigma_s, sigma_w : (w,) arrays (rad)
    """
    from .allan import GM_ADEV_PEAK

    f_bar = np.atleast_2d(np.asarray(f_bar, dtype=float))
    B_bar = np.atleast_2d(np.asarray(B_bar, dtype=float))
    m = f_bar.shape[0]
    dT = np.broadcast_to(np.asarray(temperature_offset, dtype=float), (m,))
    T = np.broadcast_to(np.asarray(window_s, dtype=float), (m,))
    n_eff = np.broadcast_to(np.asarray(n_eff, dtype=float), (m,))

    def azi(fb, bb):
        return magnetics.survey_from_readings(fb, bb)[1]

    h0 = azi(f_bar, B_bar)

    def grad(df, dB, step):
        plus = azi(f_bar + df * step, B_bar + dB * step)
        minus = azi(f_bar - df * step, B_bar - dB * step)
        return 0.5 * (wrap_2pi(plus - h0 + math.pi) - wrap_2pi(minus - h0 + math.pi)) / step

    zero = np.zeros_like(f_bar)
    unit = [np.eye(3)[i][None, :] * np.ones((m, 1)) for i in range(3)]
    xz = np.array([1.0, 0.0, 1.0])
    J_B = [grad(zero, unit[i], 1.0) for i in range(3)]
    J_f = [grad(unit[i], zero, 1e-4) for i in range(3)]
    J_Bc = grad(zero, B_bar * xz, 1e-4)  # per unit of common cross-axial scale factor
    J_fc = grad(f_bar * xz, zero, 1e-4)
    mag, acc = model.mag, model.accel
    var_By = mag.bias**2 + (mag.scale_factor * B_bar[:, 1]) ** 2
    temp = acc.temp_linear * dT + acc.temp_quadratic * dT**2
    var_fy = acc.bias**2 + (acc.bias_instability / GM_ADEV_PEAK) ** 2 + temp**2 + (acc.scale_factor * f_bar[:, 1]) ** 2
    var_s = J_B[1] ** 2 * var_By + J_f[1] ** 2 * var_fy
    if cross == "mean":
        var_s = var_s + J_Bc**2 * mag.scale_factor**2 / 2 + J_fc**2 * acc.scale_factor**2 / 2
    elif cross == "each":
        for i in (0, 2):
            var_s = (var_s + (J_B[i] * mag.scale_factor * B_bar[:, i]) ** 2
                     + (J_f[i] * acc.scale_factor * f_bar[:, i]) ** 2)
    else:
        raise ValueError(f"cross: {cross!r} must be 'mean' or 'each'")
    lo, hi = vibration_band
    var_vib = vibration_rms**2 * (1.0 / lo - 1.0 / hi) / (2 * math.pi**2 * T**2 * (hi - lo))
    var_w = np.zeros(m)
    for i in range(3):
        var_w += J_B[i] ** 2 * mag.noise**2 / n_eff + J_f[i] ** 2 * (acc.white_noise**2 / T + var_vib)
    return np.sqrt(var_s), np.sqrt(var_w)


def cross_axial_biases(f_b, B_b, dtheta_y, windows):
    """The cross-axial biases of both triads from whole turns: the rotation-weighted mean of the readings in
    body axes, ``b_c = sum_i w_i v_i / sum_i w_i`` over ``windows`` (w, 2).

    Over whole turns the Earth's field and gravity turn in body axes and
    average to zero across the tool; what is left is whatever is fixed in
    the tool: the biases (with the temperature terms of the moment) and a
    cross-axial drill-string field. The axial component is not observable
    this way and is returned as zero. Returns ``(b_f, b_B)``, (3,) each
    (m/s^2, nT).
    """
    w = np.abs(np.asarray(dtheta_y, dtype=float))
    sw = 0.0
    bf = np.zeros(3)
    bB = np.zeros(3)
    for a, b in np.asarray(windows, np.int64).reshape(-1, 2):
        bf += w[a:b] @ f_b[a:b]
        bB += w[a:b] @ B_b[a:b]
        sw += w[a:b].sum()
    if sw == 0:
        return np.zeros(3), np.zeros(3)
    bf /= sw
    bB /= sw
    bf[1] = bB[1] = 0.0
    return bf, bB


@dataclass
class TurnHeadings:
    """The headings while drilling of a run, one row per whole-turn window.

    ``window`` (w, 2) first and stop IMU sample; ``t_end`` (w,) end time (s);
    ``epoch`` (w,) the filter epoch that uses it (-1: none); ``heading`` (w,)
    true azimuth (rad), NaN near vertical; ``inclination`` (w,) (rad);
    ``sigma_s``, ``sigma_w`` (w,) its systematic and white standard
    deviations (rad); ``sigma`` (w,) the standard deviation given to the
    filter (with the correlation model).
    """

    window: np.ndarray
    t_end: np.ndarray
    epoch: np.ndarray
    heading: np.ndarray
    inclination: np.ndarray
    sigma_s: np.ndarray
    sigma_w: np.ndarray
    sigma: np.ndarray


def turn_headings(imu_t, f_b, B_b, dtheta_y, rotating, turns, declination, epoch_k, station_id, model=None,
                  temperature=None, vertical_inclination=5.0 * DEG, correlation="stand", vibration_rms=0.0,
                  vibration_band=(2.0, 20.0), heading_sigma=1.0 * DEG) -> TurnHeadings:
    """Turn-averaged magnetometer headings of a run and the standard deviations the filter is given.

    Parameters
    ----------
    imu_t : (n,) array
        End time of each IMU interval (s).
    f_b : (n, 3) array
        Measured specific force over each interval (m/s^2).
    B_b : (n, 3) array
        Magnetometer at each interval's end (nT).
    dtheta_y : (n,) array
        Measured axial gyro increments (rad).
    rotating : (n,) bool
        Intervals the headings may use (drilling, the string turning).
    turns : int
        Whole turns per window.
    declination : float
        Declination (rad), magnetic to true.
    epoch_k : (m,) int array
        Reference sample of each filter epoch; a window ending at interval
        ``i`` is used at the first epoch with ``k >= i + 1``.
    station_id : (m,) int array
        The stand of each epoch (its last station), for ``correlation="stand"``.
    model : mwd.sensors.SensorModel, optional
        For the standard deviations (:func:`turn_heading_sigma`); without it
        every heading gets ``heading_sigma``.
    temperature : (n,) array, optional
        Sensor temperature less the calibration temperature (degC) per interval.
    vertical_inclination : float
        Below it (rad) no heading (the azimuth does not exist).
    correlation : {"stand", "none"}
        The shared error's model (module docstring).
    vibration_rms, vibration_band
        The drilling vibration (m/s^2, Hz) for the white part.
    heading_sigma : float
        The standard deviation without a model (rad).
    """
    if correlation not in CORRELATIONS:
        raise ValueError(f"hwd_correlation: {correlation!r} must be one of {', '.join(CORRELATIONS)}")
    windows = whole_turn_windows(dtheta_y, rotating, turns)
    w = len(windows)
    f_bar, B_bar, n_eff = turn_average(f_b, B_b, dtheta_y, windows)
    inc, azi_m, _ = magnetics.survey_from_readings(f_bar, B_bar)
    heading = np.where(inc >= vertical_inclination, wrap_2pi(azi_m + declination), np.nan)
    last = windows[:, 1] - 1 if w else np.zeros(0, np.int64)
    t_end = np.asarray(imu_t)[last]
    epoch = np.searchsorted(np.asarray(epoch_k), last + 1)
    epoch = np.where(epoch < len(epoch_k), epoch, -1)
    win_s = (windows[:, 1] - windows[:, 0]) * (float(imu_t[1] - imu_t[0]) if len(imu_t) > 1 else 1.0)
    if model is not None and w:
        dT = 0.0 if temperature is None else np.array([temperature[a:b].mean() for a, b in windows])
        sig_s, sig_w = turn_heading_sigma(f_bar, B_bar, model, dT, win_s, n_eff, vibration_rms, vibration_band)
    else:
        sig_s, sig_w = np.full(w, heading_sigma), np.zeros(w)
    n_in = np.ones(w)
    if correlation == "stand" and w:
        ok = np.isfinite(heading) & (epoch >= 0)
        stand = np.where(epoch >= 0, np.asarray(station_id)[np.maximum(epoch, 0)], -1)
        counts = np.bincount(stand[ok] + 1, minlength=int(stand.max(initial=0)) + 2)
        n_in = np.maximum(counts[stand + 1], 1).astype(float)
    sigma = np.sqrt(sig_w**2 + n_in * sig_s**2)
    return TurnHeadings(windows, t_end, epoch, heading, inc, sig_s, sig_w, sigma)


def epoch_table(th: TurnHeadings, m):
    """Per filter epoch (m,): the heading while drilling used there (rad, NaN where none) and its sigma (rad)."""
    head = np.full(m, np.nan)
    sig = np.full(m, np.nan)
    ok = (th.epoch >= 0) & np.isfinite(th.heading)
    head[th.epoch[ok]] = th.heading[ok]
    sig[th.epoch[ok]] = th.sigma[ok]
    return head, sig


# --------------------------------------------------------------------------
# process noise where the string starts or stops turning
# --------------------------------------------------------------------------

def rotation_inflation(mode, toolface_rate, model, vibration_levels=(0.0, 0.0)):
    """Variances (rad^2/s^2) added to the gyro-bias states where the string starts or stops turning.

    A bias state of the 15-state filter tracks what the gyros' systematic
    error is, and on a turning string that includes the axial gyro's scale
    factor and asymmetry times the rate, ``(s + a sign(omega)) omega``, some
    11 deg/h at 10 deg/s for Table 5-1's 300 ppm. When the string stops at a
    connection (or starts) that part changes by ``(s + a) Omega``, and the
    gyros' vibration-rectified bias ``c_V V`` (eq. 4.9) by ``c_V dV``; a
    filter that is not told keeps the old bias, and its axial part turns the
    tool about an inclined axis, which the ZUPT's tilt partly corrects and
    leaves as an azimuth error. At the first epoch of each new drilling mode
    this adds

    ``(s^2 + a^2) Omega^2 + (c_V dV)^2`` to the axial (body y) gyro bias and
    ``(c_V dV)^2`` to the cross-axial ones,

    with ``Omega`` the string's rotation while drilling (the schedule's
    toolface rate, which the driller sets) and ``dV`` the change of the
    vibration level between the modes: the change a scale-factor or
    vibration-bias state would have carried (there is none).

    Parameters
    ----------
    mode : (m,) array
        Drilling mode of each filter epoch run (``mwd.kinematics.DRILLING`` or not).
    toolface_rate : float
        ``Omega`` (rad/s).
    model : mwd.sensors.SensorModel
    vibration_levels : (float, float)
        RMS vibration while drilling and at rest (m/s^2).

    Returns
    -------
    (m, 15) array
        Zero but for the gyro-bias columns 9-11 at the epochs where the mode changes.
    """
    from .kinematics import DRILLING  # noqa: PLC0415 (kinematics imports much; only this needs it)

    drilling = np.asarray(mode) == DRILLING
    change = np.r_[False, drilling[1:] != drilling[:-1]]
    g = model.gyro
    dV2 = (g.vibration_bias * (vibration_levels[0] - vibration_levels[1])) ** 2
    out = np.zeros((drilling.size, 15))
    out[change, 9:12] = dV2
    out[change, 10] += (g.scale_factor**2 + g.sf_asymmetry**2) * toolface_rate**2
    return out


# --------------------------------------------------------------------------
# the cached Monte Carlo draws of chapter 8's heading section
# --------------------------------------------------------------------------

#: draws per configuration of :data:`RESULT_JOBS`
RESULT_RUNS = 20
#: the configurations the book compares: (label, scenario of data/scenarios, filter, draws)
RESULT_JOBS = (
    ("Baseline", "case1_consistent", "ekf", RESULT_RUNS),
    ("Headings while drilling", "case1_hwd", "ekf", RESULT_RUNS),
    ("g-compensation", "case1_gcomp", "ekf", RESULT_RUNS),
    ("Both", "case1_hwd_gcomp", "ekf", RESULT_RUNS),
    ("Both, turn headings independent", "case1_hwd_gcomp_independent", "ekf", RESULT_RUNS),
)
#: the file in ``data/results`` with one row per draw
RESULTS_FILE = "heading_while_drilling.csv"
#: the file in ``data/results`` with, per configuration, the azimuth RMS over the draws and the average heading
#: NEES every :data:`EPOCH_EVERY_S` seconds
EPOCHS_FILE = "heading_while_drilling_epochs.csv"
#: seconds between the epochs kept in :data:`EPOCHS_FILE`
EPOCH_EVERY_S = 30.0


def _results_dir():
    from .paths import DATA_DIR  # noqa: PLC0415

    return DATA_DIR / "results"


def job_table(label, name, filt, runs, workers=2):
    """One configuration's draws: ``(rows, epochs, verdict)``.

    ``rows`` one row per draw (label, scenario, filter and the draw's row of
    :func:`mwd.montecarlo.draw` without the machine columns); ``epochs`` per
    kept epoch the azimuth RMS over the draws (deg) and the average heading
    NEES with its 95 % bounds; ``verdict`` the heading row of
    :func:`mwd.montecarlo.nees_summary` over every kept epoch (median,
    inside, above, below, epochs).
    """
    import pandas as pd  # noqa: PLC0415

    from . import consistency, montecarlo, scenarios  # noqa: PLC0415 (they import this module)

    scn = scenarios.load_scenario(name)
    out = montecarlo.run_draws(scn, filt, list(range(1, runs + 1)), workers=workers)
    rows = pd.DataFrame([{"label": label, "scenario": name, "filter": filt,
                          **{k: v for k, v in row.items() if k not in montecarlo.MACHINE_COLUMNS}}
                         for row, _ in out])
    ep = pd.concat([e for _, e in out], ignore_index=True)
    verdict = montecarlo.nees_summary(ep).loc["heading"]
    avg = consistency.average_nees(ep.rename(columns={"nees_heading": "heading"})[["seed", "t_s", "heading"]],
                                   runs, {"heading": 1})
    rms = np.degrees(np.sqrt(ep.groupby("t_s").azimuth_error_rad.apply(lambda x: np.nanmean(x.to_numpy() ** 2)
                                                                      if np.isfinite(x).any() else np.nan)))
    keep = np.isclose(np.mod(avg.index.to_numpy() + 1e-6, EPOCH_EVERY_S), 0.0, atol=1e-3)
    t_keep = avg.index[keep]
    epochs = pd.DataFrame({"label": label, "t_s": t_keep, "azimuth_rms_deg": rms.loc[t_keep].to_numpy(),
                           "nees_heading": avg.heading.to_numpy()[keep],
                           "nees_heading_lo": avg.heading_lo.to_numpy()[keep],
                           "nees_heading_hi": avg.heading_hi.to_numpy()[keep]})
    return rows, epochs, verdict


def write_results(workers=2, jobs=RESULT_JOBS, folder=None, reuse=True):
    """Run every job of :data:`RESULT_JOBS` and write :data:`RESULTS_FILE` and :data:`EPOCHS_FILE` (atomically)
    with a header of the package version, each scenario's hash and its heading-NEES verdict.

    With ``reuse`` a job already in the files with the same scenario hash, package version and number of
    draws is taken from them instead of being run again.
    """
    import os  # noqa: PLC0415

    import pandas as pd  # noqa: PLC0415

    from . import __version__, montecarlo, scenarios  # noqa: PLC0415

    folder = _results_dir() if folder is None else folder
    old = None
    if reuse and (folder / RESULTS_FILE).exists() and (folder / EPOCHS_FILE).exists():
        meta = comment_fields(folder / RESULTS_FILE, "run tools/results_hwd.py")
        if meta.get("package_version") == __version__:
            old = meta, *read_results(folder, check=False)
    frames, epoch_frames, head = [], [], [
        "# Monte Carlo draws of chapter 8's heading configurations (mwd.heading.RESULT_JOBS), seeds from 1",
        f"# package_version: {__version__}"]
    for label, name, filt, runs in jobs:
        h = montecarlo.scenario_hash(scenarios.load_scenario(name))
        if (old is not None and old[0].get(f"scenario_hash {label}") == h and label in old[3].index
                and int((old[1].label == label).sum()) == runs):
            rows = old[1][old[1].label == label]
            epochs = old[2][old[2].label == label]
            v = old[3].loc[label]
        else:
            rows, epochs, v = job_table(label, name, filt, runs, workers)
        frames.append(rows)
        epoch_frames.append(epochs)
        head.append(f"# scenario_hash {label}: {h}")
        head.append(f"# nees_heading {label}: " + ", ".join(f"{k}={float(v[k])!r}"
                                                           for k in ("median", "inside", "above", "below", "epochs")))
    folder.mkdir(parents=True, exist_ok=True)
    for fname, table, lines, fmt in ((RESULTS_FILE, pd.concat(frames, ignore_index=True), head, None),
                                     (EPOCHS_FILE, pd.concat(epoch_frames, ignore_index=True), head[:2], "%.5g")):
        path = folder / fname
        tmp = folder / f".{fname}.{os.getpid()}.tmp"
        with open(tmp, "w", encoding="utf-8") as f:
            f.write("\n".join(lines) + "\n")
            table.to_csv(f, index=False, float_format=fmt)  # the per-epoch figure's values to 5 digits
        os.replace(tmp, path)
    return folder / RESULTS_FILE


def read_results(folder=None, check=True):
    """The cached tables: ``(draws, epochs, verdicts)``, ``verdicts`` the heading-NEES verdict per label.

    ValueError naming the file when it is missing, was made by another
    package version or for a scenario that has changed since (``check``).
    """
    import pandas as pd  # noqa: PLC0415

    from . import montecarlo, scenarios  # noqa: PLC0415

    folder = _results_dir() if folder is None else folder
    path = folder / RESULTS_FILE
    remedy = "run tools/results_hwd.py"
    meta = comment_fields(path, remedy)
    comment_fields(folder / EPOCHS_FILE, remedy)
    if check:
        check_made_by(path, meta, remedy, {
            f"scenario_hash {label}": (f"{label!r} ({name})", montecarlo.scenario_hash(scenarios.load_scenario(name)))
            for label, name, _, _ in RESULT_JOBS})
    verdicts = {}
    for key, text in meta.items():
        if key.startswith("nees_heading "):
            verdicts[key.split(" ", 1)[1]] = {k: float(v) for k, v in (kv.split("=") for kv in text.split(", "))}
    return (pd.read_csv(path, comment="#"),
            pd.read_csv(folder / EPOCHS_FILE, comment="#"),
            pd.DataFrame(verdicts).T)


def summary(draws, verdicts):
    """Per configuration (in the order of :data:`RESULT_JOBS`): the mean over the draws of the azimuth,
    inclination and toolface RMS (deg) and of the horizontal position RMS (m), the draws, and the heading
    NEES verdict (the share of epochs inside its 95 % bounds, above and below, and its median)."""
    import pandas as pd  # noqa: PLC0415

    labels = [j[0] for j in RESULT_JOBS if j[0] in set(draws.label)]
    g = draws.groupby("label", sort=False)
    out = pd.DataFrame({"azimuth_deg": g.azimuth_deg.mean(), "azimuth_sd_deg": g.azimuth_deg.std(),
                        "inclination_deg": g.inclination_deg.mean(), "toolface_deg": g.toolface_deg.mean(),
                        "horizontal_m": g.apply(lambda d: float(np.mean(np.hypot(d.lat_m, d.lon_m)))),
                        "draws": g.size()}).loc[labels]
    v = verdicts.reindex(labels)
    for k in ("inside", "above", "below", "median"):
        out[f"nees_{k}"] = v[k].to_numpy() if k in v else np.nan
    return out


def nees_by_mode(epochs, stations):
    """The heading NEES of :data:`EPOCHS_FILE` split by drilling mode: per configuration and mode.

    ``epochs``: the second table of :func:`read_results` (the NEES averaged
    over the draws every :data:`EPOCH_EVERY_S` seconds, with its bounds);
    ``stations``: the run's stops, a DataFrame with ``t_start_s`` and
    ``t_end_s`` (:attr:`mwd.kinematics.Reference.stations`). Returns a
    DataFrame indexed by (label, mode), mode ``"drilling"`` or ``"stop"``,
    with the share of epochs inside the bounds, above and below them, the
    median NEES and the number of epochs.
    """
    import pandas as pd  # noqa: PLC0415

    ep = epochs.dropna(subset=["nees_heading"]).copy()
    t = ep.t_s.to_numpy()
    stop = np.zeros(t.size, bool)
    for a, b in zip(stations.t_start_s.to_numpy(), stations.t_end_s.to_numpy()):
        stop |= (t >= a) & (t <= b)
    ep["mode"] = np.where(stop, "stop", "drilling")
    ep["below"] = ep.nees_heading < ep.nees_heading_lo
    ep["above"] = ep.nees_heading > ep.nees_heading_hi
    ep["inside"] = ~(ep.below | ep.above)
    labels = [j[0] for j in RESULT_JOBS if j[0] in set(ep.label)]
    g = ep.groupby(["label", "mode"], sort=False)
    out = pd.DataFrame({"inside": g.inside.mean(), "above": g.above.mean(), "below": g.below.mean(),
                        "median": g.nees_heading.median(), "epochs": g.size()})
    return out.reindex(pd.MultiIndex.from_product([labels, ["drilling", "stop"]], names=["label", "mode"]))
