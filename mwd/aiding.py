"""Aiding from the rig and from the tool at rest (thesis §2.3.4, §5.2.5, Table 5-3).

Two drilling modes give two sets of external measurements:

* **drilling** — the measured depth (MD) from the draw-works gives the
  speed along the tool axis (eq. 5.4), used either as a body-frame velocity
  with zero lateral components (eqs. 5.7-5.8, ``velocity_form="vector"``)
  or as a speed magnitude (eqs. 5.5-5.6, ``"magnitude"``); and a coordinate
  update (CUPT) by minimum curvature from the last survey station with the
  SINS' own inclination and azimuth (§5.2.5, method 2);
* **stationary** (at a survey station, every stand) — a zero-velocity update
  (ZUPT, eq. 5.10), the station's coordinates by minimum curvature (CUPT,
  method 1) and the magnetometer azimuth (eq. 5.9), turned from magnetic
  into true with the declination; near vertical, where azimuth does not
  exist, the bearing of the tool's z axis (the magnetic toolface) instead.

Communication outages are time windows during which every MD-based update
(velocity and CUPT) is lost (thesis Tables 5-5 and 5-6).

MD errors. Table 5-3 gives the MD a 1-sigma accuracy of 0.2 m. A draw-works
encoder measures depth *changes* far better than depth: here the MD error is
a slowly varying (first-order Gauss-Markov) error of 0.2 m standard deviation
and one-hour correlation time plus a 5 mm white reading noise, so the speed
from MD differences is good to a few mm/s while the coordinates carry the
0.2 m. The station coordinates follow the thesis: the position of the
surveyed path at the measured MD, with the standard deviation of §5.2.5
(the MD error projected by eq. 3.3); the thesis' assumption that station
coordinates accumulate no azimuth error is kept and stated in the book.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import _signal as signal  # scipy.signal's lfilter, bit for bit, without its import
from . import heading as hwd
from . import magnetics
from .kinematics import DRILLING, Reference
from .survey import direction_nev, dogleg, ratio_factor
from .units import DEG, wrap_2pi

#: what the magnetometer headings' errors are (:attr:`AidingConfig.heading_error`)
HEADING_ERRORS = ("sensors", "white")


@dataclass(frozen=True)
class AidingConfig:
    """Accuracy and timing of the external measurements (Table 5-3 defaults).

    Attributes
    ----------
    md_sigma : float
        Standard deviation of the MD error (m), Table 5-3: 0.2.
    md_corr_time : float
        Correlation time of the MD error (s).
    md_white : float
        White noise of each MD reading (m).
    zupt_sigma : float
        ZUPT standard deviation per axis (m/s), Table 5-3: 0.01.
    heading_sigma : float
        Magnetometer azimuth standard deviation (rad), Table 5-3: 1 deg.
    lateral_velocity_sigma : float
        Standard deviation given to the zero lateral body velocities while
        drilling (m/s), "fixed according to drilling dynamics" (§5.2.5).
    position_floor : float
        Smallest CUPT standard deviation per axis (m): the MCM position is
        never better than this (the thesis: "less than 0.1 m").
    update_rate : float
        Rate of the continuous updates and of the filter cycle (Hz).
    velocity_form : {"vector", "magnitude"}
        Eqs. 5.7-5.8 or eqs. 5.5-5.6.
    cupt_while_drilling : bool
        Continuous CUPT between stations from the SINS inclination and azimuth.
    heading_mode : {"epoch", "station"}
        ``"epoch"``: a magnetometer heading at every filter epoch of a stop
        (from the sensors averaged over the epoch), as ZUPTs are - the
        thesis' "while at these stations, ZUPT, MCM update and azimuth
        updates are available" (§5.3). ``"station"``: one survey per
        station, averaged over ``heading_average`` seconds.
    heading_per_stop : bool
        With ``heading_mode="epoch"``: the magnetometer heading error is one
        error per stop (the magnetometer biases and scale factors, the
        attitude and the field are the same in every second of it), so each
        of the ``n`` headings of a stop is given ``n`` times the variance
        and the stop informs the filter as one heading of ``heading_sigma``
        would. ``False`` treats every second as independent.
    heading_sigma_from_sensors : bool
        Each station's heading standard deviation from the unit's error
        model at the station's attitude (:func:`heading_sigma_from_sensors`)
        instead of ``heading_sigma``, where the sensor model is given.
    heading_delay : float
        Seconds after a stop before the magnetometer is read (the tool
        settles).
    vertical_inclination : float
        Below this inclination (rad) the heading update uses the bearing of
        body z instead of the azimuth.
    outages : tuple of (start, end)
        Communication outages (s): no MD-based update inside them.
    heading_while_drilling : bool
        Magnetometer headings while drilling from readings averaged over
        whole turns of the string (:mod:`mwd.heading`), used as heading
        updates during the stand.
    hwd_turns : int
        Whole turns per averaged heading.
    hwd_correlation : {"stand", "none"}
        How the error the headings of a stand share is modelled
        (:func:`mwd.heading.turn_headings`).
    hwd_calibrate_stations : bool
        With ``heading_while_drilling``: the cross-axial biases of both
        triads measured over the turns of each stand
        (:func:`mwd.heading.cross_axial_biases`) are taken off the readings
        of the stop that ends it before its headings are computed, and
        (with ``heading_sigma_from_sensors``) the stop's heading standard
        deviation leaves them out.
    vibration_velocity : float
        RMS velocity of the drilling vibration (m/s,
        :func:`vibration_velocity_rms`): the INS integrates it,
        depth-based aiding never sees it, so it is added to the velocity
        updates' noise while drilling.
    station_coordinates : {"truth", "survey"}
        ``"truth"`` (the thesis): the station CUPT and the between-station
        CUPT start from the true path at the measured depth. ``"survey"``:
        from the minimum-curvature chain of the tool's own station surveys
        (:mod:`mwd.survey_mode`), nothing of the true path.
    heading_error : {"sensors", "white"}
        ``"sensors"``: each heading is computed from the measured sensors, so the errors of one stop are
        nearly one error. ``"white"``: the true heading plus independent white noise of the variance the
        filter gives that heading (:func:`white_headings`), a truth made to match the filter's model (to
        measure what the shared error costs the filter's consistency).
    """

    md_sigma: float = 0.2
    md_corr_time: float = 3600.0
    md_white: float = 0.005
    zupt_sigma: float = 0.01
    heading_sigma: float = 1.0 * DEG
    lateral_velocity_sigma: float = 0.01
    position_floor: float = 0.05
    update_rate: float = 1.0
    velocity_form: str = "vector"
    cupt_while_drilling: bool = True
    heading_mode: str = "epoch"
    heading_per_stop: bool = False
    heading_sigma_from_sensors: bool = False
    heading_delay: float = 5.0
    heading_average: float = 20.0
    vertical_inclination: float = 5.0 * DEG
    outages: tuple = ()
    vibration_velocity: float = 0.0
    heading_while_drilling: bool = False
    hwd_turns: int = 1
    hwd_correlation: str = "stand"
    hwd_calibrate_stations: bool = False
    station_coordinates: str = "truth"
    heading_error: str = "sensors"

    def __post_init__(self):
        if self.station_coordinates not in ("truth", "survey"):
            raise ValueError(f"station_coordinates: {self.station_coordinates!r} must be 'truth' or 'survey'")
        if self.heading_error not in HEADING_ERRORS:
            raise ValueError(f"heading_error: {self.heading_error!r} must be one of {', '.join(HEADING_ERRORS)}")
        for name in ("md_sigma", "md_corr_time", "zupt_sigma", "heading_sigma", "lateral_velocity_sigma",
                     "position_floor", "update_rate", "heading_average"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: must be a positive number, got {v!r}")
        if self.heading_mode not in ("epoch", "station"):
            raise ValueError(f"heading_mode: {self.heading_mode!r} must be 'epoch' or 'station'")
        if self.velocity_form not in ("vector", "magnitude"):
            raise ValueError(f"velocity_form: {self.velocity_form!r} must be 'vector' or 'magnitude'")
        if isinstance(self.hwd_turns, bool) or int(self.hwd_turns) != self.hwd_turns or self.hwd_turns < 1:
            raise ValueError(f"hwd_turns: {self.hwd_turns!r} must be a whole number of turns, at least 1")
        if self.hwd_correlation not in ("stand", "none"):
            raise ValueError(f"hwd_correlation: {self.hwd_correlation!r} must be 'stand' or 'none'")
        for i, w in enumerate(self.outages):
            if len(w) != 2 or not (math.isfinite(w[0]) and math.isfinite(w[1]) and w[1] > w[0]):
                raise ValueError(f"outages[{i}]: {w!r} must be (start, end) with end > start, in seconds")

    def in_outage(self, t):
        """Boolean mask: times ``t`` (s) inside an outage."""
        t = np.asarray(t, dtype=float)
        out = np.zeros(t.shape, dtype=bool)
        for a, b in self.outages:
            out |= (t >= a) & (t < b)
        return out


@dataclass
class Measurements:
    """External measurements at the filter epochs.

    ``t`` (m,) epoch times and ``k`` (m,) their reference/IMU sample index;
    ``md`` (m,) measured depth; ``speed`` (m,) the MD-based speed along the
    tool axis over the epoch; ``mode`` (m,) drilling mode; ``outage`` (m,);
    ``station_id`` (m,) index of the last station (stationary or passed);
    ``station_pos`` (s, 3) and ``station_sigma`` (s, 3) the station
    coordinates (N, E, TVD) and their standard deviations;
    ``station_inc``, ``station_azi`` (s,) the station surveys; ``heading``
    (s,) the magnetometer heading of each station (true; azimuth or bearing
    of body z, see ``heading_is_bearing``) and ``heading_epoch`` (s,) the
    epoch at which it is used; ``epoch_heading`` (m,) the heading from the
    sensors averaged over each epoch of a stop (NaN elsewhere) and
    ``epoch_heading_is_bearing`` (m,); ``heading_sigma`` (s,) the standard
    deviation of each station's heading (rad; NaN-free, ``cfg.heading_sigma``
    unless derived from the sensor model); ``hwd_heading`` and ``hwd_sigma``
    (m,) the heading while drilling used at each epoch and its standard
    deviation (rad, NaN where none; None unless ``heading_while_drilling``)
    and ``hwd`` the :class:`mwd.heading.TurnHeadings` they come from.
    """

    t: np.ndarray
    k: np.ndarray
    md: np.ndarray
    speed: np.ndarray
    mode: np.ndarray
    outage: np.ndarray
    station_id: np.ndarray
    station_md: np.ndarray
    station_pos: np.ndarray
    station_sigma: np.ndarray
    station_inc: np.ndarray
    station_azi: np.ndarray
    heading: np.ndarray
    heading_is_bearing: np.ndarray
    heading_epoch: np.ndarray
    station_epoch: np.ndarray
    epoch_heading: np.ndarray = None
    epoch_heading_is_bearing: np.ndarray = None
    heading_sigma: np.ndarray = None
    config: AidingConfig = field(repr=False, default=None)
    hwd_heading: np.ndarray = None
    hwd_sigma: np.ndarray = None
    hwd: object = field(repr=False, default=None)
    #: the chain of the tool's own station surveys the filter loops fill in (:class:`mwd.survey_mode.SurveyChain`;
    #: None: the station coordinates above are final)
    survey: object = field(repr=False, default=None)
    #: (m, 3) specific force (m/s^2) and (m, 3) magnetometer readings (nT) averaged over each epoch: the readings
    #: of the epoch headings (at the stops less the cross-axial biases with ``hwd_calibrate_stations``)
    epoch_f_b: np.ndarray = field(repr=False, default=None)
    epoch_B_b: np.ndarray = field(repr=False, default=None)
    #: (s, 3) the readings of each station's heading window (NaN where it has none)
    station_f_b: np.ndarray = field(repr=False, default=None)
    station_B_b: np.ndarray = field(repr=False, default=None)
    #: the declination (rad) that turned the magnetic headings to true
    declination: float = None
    #: times (s) at which a new bottom-hole assembly goes in (:mod:`mwd.interference`; the interference states of
    #: the filters start anew there)
    bha_starts: tuple = ()


def md_errors(n, dt, cfg: AidingConfig, rng):
    """MD error (m) at ``n`` samples ``dt`` apart: Gauss-Markov of std ``md_sigma`` plus white reading noise."""
    a = math.exp(-dt / cfg.md_corr_time)
    w = rng.normal(0.0, cfg.md_sigma * math.sqrt(1 - a * a), n)
    w[0] = rng.normal(0.0, cfg.md_sigma)
    return signal.lfilter([1.0], [1.0, -a], w) + rng.normal(0.0, cfg.md_white, n)


def mcm_position_sigma(inc1, azi1, inc2, azi2, beta, md_sigma, floor):
    """Standard deviations (N, E, TVD) of an MCM position from the MD's, thesis §5.2.5 / eq. 3.3."""
    t = 0.5 * ratio_factor(beta)[..., None] * (direction_nev(inc1, azi1) + direction_nev(inc2, azi2))
    return np.sqrt((t * md_sigma) ** 2 + floor**2)


def make_measurements(ref: Reference, f_b, B_b, survey_m, cfg: AidingConfig, declination: float, rng,
                      model=None, temperature=None, calibration_temperature=None, dtheta=None,
                      vibration=(0.0, (2.0, 20.0))) -> Measurements:
    """External measurements of a run.

    Parameters
    ----------
    ref : Reference
        The true run.
    f_b, B_b : (n, 3), (n + 1, 3)
        Measured specific force (per IMU sample) and magnetometer readings
        (per reference sample), from :func:`mwd.sensors.corrupt`; used for
        the magnetometer survey at each station.
    survey_m : Survey
        The planned path (metres); the station coordinates are its MCM
        positions at the measured MD.
    cfg : AidingConfig
    declination : float
        Declination (rad) used to turn magnetic into true azimuth.
    rng : numpy.random.Generator
    model : mwd.sensors.SensorModel, optional
        The unit's error model. With ``cfg.heading_sigma_from_sensors`` each
        station's heading gets the standard deviation its constant sensor
        errors give (:func:`heading_sigma_from_sensors`) instead of
        ``cfg.heading_sigma``.
    temperature : (n + 1,) array, optional
        Sensor temperature at the reference samples (degC), with
        ``calibration_temperature`` (degC): the accelerometers' temperature
        term of that standard deviation.
    dtheta : (n, 3) array, optional
        Measured gyro increments (rad): with ``cfg.heading_while_drilling``
        the axial one turns the readings back and counts the turns
        (:func:`mwd.heading.turn_headings`).
    vibration : (float, (float, float))
        RMS drilling vibration (m/s^2) and its band (Hz), for the white
        part of the headings while drilling.
    """
    step = int(round(ref.rate_hz / cfg.update_rate))
    if step < 1 or abs(step - ref.rate_hz / cfg.update_rate) > 1e-9:
        raise ValueError(f"update_rate: {cfg.update_rate!r} Hz must divide the IMU rate {ref.rate_hz!r} Hz")
    k = np.arange(step, len(ref), step)
    t = ref.t[k]
    md_err = md_errors(len(ref), ref.dt, cfg, rng)
    md_meas = ref.md + md_err
    md = md_meas[k]
    speed = (md_meas[k] - md_meas[k - step]) / (step * ref.dt)
    mode = ref.mode[k]
    st = ref.stations
    # which station the bit last stood at: stations are the stationary periods
    station_id = np.searchsorted(st.t_start_s.to_numpy(), t, side="right") - 1
    # station surveys: MD with its error, inclination/azimuth of the path there
    s_md_true = st.md_m.to_numpy()
    s_k = np.searchsorted(ref.t, st.t_start_s.to_numpy())
    s_md = s_md_true + md_err[np.minimum(s_k, len(ref) - 1)]
    s_md = np.clip(s_md, survey_m.md[0], survey_m.md[-1])
    s_inc, s_azi, s_pos, _ = survey_m.at(s_md)
    prev_inc = np.r_[s_inc[:1], s_inc[:-1]]
    prev_azi = np.r_[s_azi[:1], s_azi[:-1]]
    beta = dogleg(prev_inc, prev_azi, s_inc, s_azi)
    s_sigma = mcm_position_sigma(prev_inc, prev_azi, s_inc, s_azi, beta, cfg.md_sigma, cfg.position_floor)
    # magnetometer heading at each station, from the measured sensors averaged over a window
    def _heading(fb, bb):
        inc, azi_m, tf = magnetics.survey_from_readings(fb, bb)
        bearing = inc < cfg.vertical_inclination
        # near vertical: the bearing of body z from magnetic north (azimuth + gravity toolface; at
        # exactly zero inclination the survey returns azimuth 0 and the magnetic toolface)
        return wrap_2pi(np.where(bearing, azi_m + tf, azi_m) + declination), bearing

    heading = np.empty(len(st))
    st_f = np.full((len(st), 3), np.nan)
    st_B = np.full((len(st), 3), np.nan)
    h_sigma = np.full(len(st), cfg.heading_sigma)
    is_bearing = np.zeros(len(st), dtype=bool)
    h_epoch = np.full(len(st), -1)
    st_epoch = np.full(len(st), -1)
    for j in range(len(st)):
        t0 = st.t_start_s.iloc[j] + cfg.heading_delay
        t1 = min(t0 + cfg.heading_average, st.t_end_s.iloc[j] - 1.0)
        i0, i1 = np.searchsorted(ref.t, [t0, t1])
        e = np.searchsorted(t, st.t_start_s.iloc[j] + 1.0)
        st_epoch[j] = e if e < t.size and mode[e] != DRILLING else -1
        if i1 <= i0 + 1:
            heading[j] = np.nan
            continue
        fb = f_b[max(i0 - 1, 0):i1 - 1].mean(axis=0)
        bb = B_b[i0:i1].mean(axis=0)
        h, b = _heading(fb, bb)
        heading[j], is_bearing[j] = float(h), bool(b)
        st_f[j], st_B[j] = fb, bb
        if model is not None and cfg.heading_sigma_from_sensors:
            dT = 0.0 if temperature is None else float(temperature[i0:i1].mean() - calibration_temperature)
            h_sigma[j] = heading_sigma_from_sensors(fb, bb, model, dT, 0.0, cfg.vertical_inclination)[0]
        e = np.searchsorted(t, t1)
        h_epoch[j] = e if e < t.size else -1
    # a heading at every epoch of a stop, from the sensors averaged over the epoch (IMU sample i
    # takes the state from reference sample i to i + 1; magnetometer readings are per reference sample)
    n_e = t.size
    fb_e = f_b[:n_e * step].reshape(n_e, step, 3).mean(axis=1)
    bb_e = B_b[1:n_e * step + 1].reshape(n_e, step, 3).mean(axis=1)
    e_head, e_bear = _heading(fb_e, bb_e)
    t_stop = st.t_start_s.to_numpy()[np.clip(station_id, 0, None)]
    settled = (mode != DRILLING) & (station_id >= 0) & (t - 1.0 / cfg.update_rate >= t_stop + cfg.heading_delay)
    e_head = np.where(settled, e_head, np.nan)
    out = Measurements(t, k, md, speed, mode, cfg.in_outage(t), station_id, s_md, s_pos, s_sigma, s_inc, s_azi,
                       heading, is_bearing, h_epoch, st_epoch, e_head, settled & e_bear, h_sigma, cfg,
                       epoch_f_b=fb_e.copy(), epoch_B_b=bb_e.copy(), station_f_b=st_f, station_B_b=st_B,
                       declination=declination)
    if cfg.heading_while_drilling:
        if dtheta is None:
            raise ValueError("heading_while_drilling: the measured gyro increments (dtheta) are needed")
        dT = None if temperature is None else 0.5 * (temperature[1:] + temperature[:-1]) - calibration_temperature
        th = hwd.turn_headings(ref.t[1:], f_b, B_b[1:], np.asarray(dtheta)[:, 1], ref.mode[1:] == DRILLING,
                               cfg.hwd_turns, declination, k, station_id, model=model, temperature=dT,
                               vertical_inclination=cfg.vertical_inclination, correlation=cfg.hwd_correlation,
                               vibration_rms=vibration[0], vibration_band=vibration[1],
                               heading_sigma=cfg.heading_sigma)
        out.hwd_heading, out.hwd_sigma = hwd.epoch_table(th, t.size)
        out.hwd = th
        if cfg.hwd_calibrate_stations:
            _calibrate_stations(out, th, ref, f_b, B_b, np.asarray(dtheta)[:, 1], fb_e, bb_e, settled, _heading, cfg,
                                model, dT)
    return out


def _calibrate_stations(out, th, ref, f_b, B_b, dtheta_y, fb_e, bb_e, settled, heading_of, cfg, model, dT):
    """The stops' headings (in place in ``out``) from readings less the cross-axial biases of the stand before."""
    st = ref.stations
    t_start = st.t_start_s.to_numpy()
    stand = np.searchsorted(t_start, th.t_end, side="right") - 1
    for j in range(1, len(st)):
        win = th.window[stand == j - 1]
        if not len(win):
            continue
        b_f, b_B = hwd.cross_axial_biases(f_b, B_b[1:], dtheta_y, win)
        sel = settled & (out.station_id == j)
        if sel.any():
            h, bear = heading_of(fb_e[sel] - b_f, bb_e[sel] - b_B)
            out.epoch_heading[sel] = h
            out.epoch_heading_is_bearing[sel] = bear
            out.epoch_f_b[sel] = fb_e[sel] - b_f
            out.epoch_B_b[sel] = bb_e[sel] - b_B
        t0 = t_start[j] + cfg.heading_delay
        t1 = min(t0 + cfg.heading_average, st.t_end_s.iloc[j] - 1.0)
        i0, i1 = np.searchsorted(ref.t, [t0, t1])
        if i1 <= i0 + 1:
            continue
        fb = f_b[max(i0 - 1, 0):i1 - 1].mean(axis=0) - b_f
        bb = B_b[i0:i1].mean(axis=0) - b_B
        h, bear = heading_of(fb, bb)
        out.heading[j], out.heading_is_bearing[j] = float(h), bool(bear)
        out.station_f_b[j], out.station_B_b[j] = fb, bb
        if model is not None and cfg.heading_sigma_from_sensors:
            dt_j = 0.0 if dT is None else float(dT[max(i0 - 1, 0):i1 - 1].mean())
            sig_s, _ = hwd.turn_heading_sigma(fb[None], bb[None], model, dt_j, cross="each")
            out.heading_sigma[j] = float(sig_s[0])


def vibration_velocity_rms(level, band):
    """RMS velocity (m/s) of band-limited vibration of RMS ``level`` (m/s^2) with a flat spectrum over ``band`` (Hz).

    ``v_rms = level / (2 pi) sqrt((1/f1 - 1/f2) / (f2 - f1))``: the velocity
    the INS integrates from real vibration and that depth-based aiding never
    sees, so it belongs in the aiding's measurement noise.
    """
    f1, f2 = band
    return level / (2 * math.pi) * math.sqrt((1.0 / f1 - 1.0 / f2) / (f2 - f1))


def heading_sigma_from_sensors(f_b, B_b, model, temperature_offset=0.0, temperature_rate=0.0,
                               vertical_inclination=5.0 * DEG):
    """Standard deviation (rad) of a magnetometer heading from the sensors' error model, to first order.

    The heading of a stop (the azimuth, or near vertical the bearing of body
    z, from :func:`mwd.magnetics.survey_from_readings`) is wrong by what the
    unit's constant errors do to the readings it is computed from: the
    magnetometers' bias and scale factor, and the accelerometers' bias,
    bias instability, scale factor and temperature term (which tilt the
    computed frame). With ``J_B`` and ``J_f`` the heading's gradients with
    respect to the readings (central differences),

    ``sigma^2 = J_B diag(b_m^2 + (s_m B_i)^2) J_B^T + J_f diag(b_a^2 + b_GM^2 + T_a^2 + (s_a f_i)^2) J_f^T``,

    ``T_a = k_1 dT + k_2 dT^2 + k_3 dT/dt`` the accelerometers' temperature term
    (its sign is drawn per axis, eqs. 4.6-4.7).

    Parameters
    ----------
    f_b : (s, 3) array
        Mean specific force of each stop in body axes (m/s^2, +g up).
    B_b : (s, 3) array
        Mean magnetic flux density of each stop in body axes (nT).
    model : mwd.sensors.SensorModel
        The unit's error model (``mag`` and ``accel``).
    temperature_offset : float or (s,) array
        Temperature of each stop less the calibration temperature (degC).
    temperature_rate : float or (s,) array
        Rate of the temperature (degC/s).
    vertical_inclination : float
        Below this inclination (rad) the heading is the bearing of body z.

    Returns
    -------
    (s,) array
        The heading's standard deviation (rad).
    """
    from .allan import GM_ADEV_PEAK

    f_b = np.atleast_2d(np.asarray(f_b, dtype=float))
    B_b = np.atleast_2d(np.asarray(B_b, dtype=float))
    dT = np.broadcast_to(np.asarray(temperature_offset, dtype=float), f_b.shape[:1])
    dTdt = np.broadcast_to(np.asarray(temperature_rate, dtype=float), f_b.shape[:1])

    def heading(fb, bb):
        inc, azi_m, tf = magnetics.survey_from_readings(fb, bb)
        return np.where(inc < vertical_inclination, azi_m + tf, azi_m)

    h0 = heading(f_b, B_b)
    var = np.zeros(f_b.shape[0])
    mag, acc = model.mag, model.accel
    var_B = mag.bias**2 + (mag.scale_factor * B_b) ** 2
    temp = acc.temp_linear * dT + acc.temp_quadratic * dT**2 + acc.temp_rate * dTdt  # a random sign per axis
    var_f = (acc.bias**2 + (acc.bias_instability / GM_ADEV_PEAK) ** 2 + temp[:, None] ** 2
             + (acc.scale_factor * f_b) ** 2)
    for i in range(3):
        for x, v, step in ((B_b, var_B, 1.0), (f_b, var_f, 1e-4)):
            d = np.zeros_like(x)
            d[:, i] = step
            plus = heading(f_b + d, B_b) if x is f_b else heading(f_b, B_b + d)
            minus = heading(f_b - d, B_b) if x is f_b else heading(f_b, B_b - d)
            grad = 0.5 * (wrap_2pi(plus - h0 + math.pi) - wrap_2pi(minus - h0 + math.pi)) / step
            var += grad**2 * v[:, i]
    return np.sqrt(var)


def white_headings(meas: Measurements, ref: Reference, rng) -> Measurements:
    """The measurements with every magnetometer heading replaced by the true one plus white noise.

    The noise of each heading has the variance the filter's heading update
    gives it (:mod:`mwd.updates`): the station's heading variance,
    times the number of headings of its stop with ``heading_per_stop``. A
    filter whose other models are right is then consistent in heading: the
    truth is what the filter assumes. The true heading is the azimuth of the
    reference attitude at the epoch's last sample (the bearing of body z,
    azimuth plus gravity toolface, where the measured heading is a bearing);
    at rest the attitude does not change within an epoch.

    Parameters
    ----------
    meas : Measurements
        From :func:`make_measurements` (epoch and station headings).
    ref : Reference
        The true run.
    rng : numpy.random.Generator
        The noise's own stream: the other draws stay as they are.

    Returns
    -------
    Measurements
        A copy with ``epoch_heading`` and ``heading`` replaced where they are finite.
    """
    from dataclasses import replace  # noqa: PLC0415

    from .attitude import inc_azi_tf_from_C_bn  # noqa: PLC0415

    cfg = meas.config
    sigma = np.full(len(meas.heading), cfg.heading_sigma) if meas.heading_sigma is None else \
        np.asarray(meas.heading_sigma, float)

    def truth(k, bearing):
        _, azi, tf = inc_azi_tf_from_C_bn(ref.C_bn(np.asarray(k, np.int64)))
        return wrap_2pi(np.where(bearing, azi + tf, azi))

    out = {}
    eh = np.asarray(meas.epoch_heading, float) if meas.epoch_heading is not None else None
    if eh is not None:
        ok = np.isfinite(eh)
        var = sigma[np.asarray(meas.station_id)[ok]] ** 2
        if cfg.heading_mode == "epoch" and cfg.heading_per_stop:
            every = (np.asarray(meas.mode) != DRILLING) & ok
            per_stop = np.bincount(np.asarray(meas.station_id)[every],
                                   minlength=int(np.max(meas.station_id, initial=0)) + 1)
            var = var * per_stop[np.asarray(meas.station_id)[ok]]
        new = eh.copy()
        new[ok] = wrap_2pi(truth(meas.k[ok], np.asarray(meas.epoch_heading_is_bearing, bool)[ok])
                           + rng.normal(0.0, 1.0, int(ok.sum())) * np.sqrt(var))
        out["epoch_heading"] = new
    h = np.asarray(meas.heading, float)
    ok = np.isfinite(h) & (np.asarray(meas.heading_epoch) >= 0)
    new = h.copy()
    new[ok] = wrap_2pi(truth(meas.k[np.asarray(meas.heading_epoch)[ok]], np.asarray(meas.heading_is_bearing)[ok])
                       + rng.normal(0.0, 1.0, int(ok.sum())) * sigma[ok])
    out["heading"] = new
    return replace(meas, **out)

