"""Scenarios: one declarative file per simulation (thesis Cases 1-5 in ``data/scenarios``).

A scenario names a well plan, a drilling schedule, a sensor preset and
environment, the aiding (Table 5-3, outages of Tables 5-5 and 5-6), the
initial errors (Table 5-2) and the filter settings. :func:`run` executes it:
reference, error-free IMU and magnetometer, sensor errors, aiding
measurements, alignment and filter; a scenario plus a seed determines the
run bit for bit; the sensor errors and the aiding draw from two spawned,
independent seed sequences.

File format (YAML, units in the key names; see ``data/scenarios/case1.yaml``)::

    name, description, date (YYYY-MM-DD), seed, velocity_truth (mean|vibrating|vibrating_band)
    plan: a file in data/ (or a path)
    schedule: speed_mps, stop_s, rate_hz, toolface_rate_deg_s, initial_s
    sensors: preset, terms (list, default all), g_compensation (the gyros' g-sensitivity compensated with the
        calibrated coefficient, mwd.heading; default false), g_residual (the fraction of the coefficient left after
        calibration, in [0, 1]; default 0), g_residual_process_noise (the residual's drift as attitude process
        noise over the time between heading fixes; default true)
    environment: vibration_drilling_mps2, vibration_stationary_mps2, vibration_band_hz [low, high],
        surface_temperature_degc, gradient_degc_per_m, drilling_heating_degc_per_m,
        calibration_temperature_degc, shocks: [{start_s, peak_g, axis (x|y|z),
        duration_s, count, interval_s}]
    aiding: md_sigma_m, zupt_sigma_mps, heading_sigma_deg, update_rate_hz,
        velocity_form (vector|magnitude), heading_mode (epoch|station), heading_per_stop,
        heading_sigma_from_sensors, cupt_while_drilling, outages_s: [[start, end], ...],
        heading_while_drilling (magnetometer headings from whole turns of the string while drilling, mwd.heading;
        default false), hwd_window_s (the averaging window, at least one turn at toolface_rate_deg_s, cut to whole
        turns; default one turn), hwd_correlation (stand|none: the headings of a stand share one systematic error,
        or none; default stand), hwd_calibrate_stations (the stops' readings less the cross-axial biases the turns
        of the stand before measured; default false)
        station_coordinates (truth|survey: the true path at the measured depth, the thesis' assumption and
        the default, or the chain of the tool's own station surveys, :mod:`mwd.survey_mode`),
        heading_error (sensors|white: the headings from the measured sensors, the default, or the true heading
        plus white noise of the variance the filter gives each heading, :func:`mwd.aiding.white_headings`)
    initial: position_error_m [E, N, U], velocity_error_mps, alignment_s
    filter: from_sensors (true: noise densities and initial bias sigmas from the sensor preset,
        mwd.filters.config_from_sensors; default false, Table 5-1's filter), q_vel, q_att, q_bg, q_ba, q_pos, alpha
        (each overrides the value either way), consider_md_error (off|add|floor: the MD error's variance in the
        reported position covariance, mwd.filters.consider_md_error), md_error_state (true: the MD error a
        16th filter state, mwd.updates.md_state_table; needs consider_md_error off), rotation_noise (gyro-bias
        process noise where the string starts or stops turning, mwd.heading.rotation_inflation; default false),
        q_att_rest (the attitude noise density at rest, rad/sqrt(s), at most q_att, which then holds while
        drilling only; default none: q_att throughout),
        interference_state (off|axial|body: the magnetometers' additive error along the tool axis, or in all three
        body axes, as random-constant filter states per BHA seen by the heading updates,
        mwd.interference.interference_state_table; default off), interference_sigma_nT (their prior sigma, 500)
        heading_bias_state (true: the error a stop's magnetometer headings share a random-constant filter state,
        new at each stop, mwd.updates.heading_bias_table; the headings keep the white noise the sensor model
        gives an epoch's readings, mwd.consistency.heading_white_noise; default false), consider_vibration (true:
        the variance of the vibration velocity's slow remainder, which the vibrating velocity truth carries, added
        to the reported velocity covariance, mwd.consistency.consider_vibration_remainder; default false)
    shock_detection: enabled, gate, probability, guard_s, assumed_peak_g (mwd.shocks; all off by default)
    magnetics (optional, :func:`mwd.interference.magnetics_from_node`): interference: {axial_nT,
        cross_nT [x, z], changes: [{at_s | at_station, axial_nT, cross_nT}]}, reference: {model (igrf|none),
        declination_sigma_deg, dip_sigma_deg, total_sigma_nT}, corrections: [short_collar, multi_station, ins],
        ins_walk_deg_per_sqrt_h, ins_drift_deg_per_h
    survey (optional, :func:`mwd.survey_mode.survey_from_node`; used with station_coordinates: survey and by the
        station-only MWD survey ``mwd-stations``): error_model (a model of :data:`mwd.iscwsa.MODEL_FILES`,
        default ISCWSA MWD Rev5.11), terms (the shared groups drawn once per run, default all of
        declination, axial interference, sag, misalignment, depth)

Survey-mode scenarios (chapter 7): ``case1_survey`` and ``case3_survey`` are Cases 1 and 3 (the thesis well at
0.1 and 0.2 m/s) with ``station_coordinates: survey`` and every shared term of ISCWSA MWD Rev5.11;
``j_well_survey`` is the 3,000 m class J well of ``data/example_j_well_3000m.yaml`` (build at 2.5 deg/30 m
from 600 m TVD to a hold toward 60 deg, 100 stations) at 0.2 m/s with Case 3's sensors and aiding.

The file is read by :mod:`mwd.config` (errors ``"<file>: <key path>: ..."``,
list entries counted from 1); a key left out takes the default of the
dataclass it fills, see :func:`scenario_from_dict`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path

import numpy as np
import pandas as pd

from . import aiding, alignment, attitude, earth, filters, imu, kinematics, magnetics, metrics, plan_file, planning
from . import choices, consistency, reduced
from . import heading, interference, sensors, shocks, smoother, strapdown, survey_mode
from .config import Node, read_yaml
from .paths import DATA_DIR
from .updates import KIND_NAMES, KINDS
from .units import DEG, G0, wrap_pi

_TOP = ("name", "description", "date", "seed", "velocity_truth", "plan", "schedule", "sensors", "environment",
        "aiding", "initial", "filter", "shock_detection", "magnetics", "survey")
_SECTIONS = {
    "schedule": ("speed_mps", "stop_s", "rate_hz", "toolface_rate_deg_s", "initial_s", "stand_m", "accel_mps2"),
    "sensors": ("preset", "terms", "g_compensation", "g_residual", "g_residual_process_noise"),
    "environment": ("vibration_drilling_mps2", "vibration_stationary_mps2", "vibration_band_hz",
                    "surface_temperature_degc", "gradient_degc_per_m", "drilling_heating_degc_per_m",
                    "calibration_temperature_degc", "shocks"),
    "aiding": ("md_sigma_m", "zupt_sigma_mps", "heading_sigma_deg", "update_rate_hz", "velocity_form", "heading_mode",
               "heading_per_stop", "heading_sigma_from_sensors", "cupt_while_drilling", "outages_s",
               "lateral_velocity_sigma_mps", "position_floor_m",
               "heading_while_drilling", "hwd_window_s", "hwd_correlation", "hwd_calibrate_stations",
               "station_coordinates", "heading_error"),
    "initial": ("position_error_m", "velocity_error_mps", "alignment_s"),
    "filter": ("from_sensors", "consider_md_error", "md_error_state", "rotation_noise", "q_vel", "q_att", "q_bg",
               "q_ba", "q_pos", "alpha", "q_att_rest", "interference_state", "interference_sigma_nT",
               "heading_bias_state", "consider_vibration"),
    "shock_detection": ("enabled", "gate", "probability", "guard_s", "assumed_peak_g"),
}
#: what the velocity errors are taken against (:attr:`Scenario.velocity_truth`)
VELOCITY_TRUTHS = ("mean", "vibrating", "vibrating_band")
_SHOCK_KEYS = ("start_s", "peak_g", "axis", "duration_s", "count", "interval_s")
_AXES = {"x": 0, "y": 1, "z": 2}

#: defaults of the keys that have no dataclass of their own (the others take the dataclasses' defaults)
DEFAULTS = {"date": "2018-01-01", "seed": 1, "preset": "thesis_table_5_1", "position_error_m": (0.2, 0.2, 0.2),
            "velocity_error_mps": (0.0, 0.0, 0.0), "alignment_s": 60.0}
#: highest frequency of the default vibration band, as a fraction of the IMU rate (0.8 of the Nyquist frequency)
VIBRATION_BAND_RATE_FRACTION = 0.4


@dataclass
class Scenario:
    """A parsed scenario; see the module docstring for the file format."""

    name: str
    plan: planning.PlannedWell
    schedule: kinematics.DrillingSchedule
    model: sensors.SensorModel
    terms: tuple
    environment: sensors.Environment
    aiding: aiding.AidingConfig
    filter: filters.FilterConfig
    position_error: np.ndarray
    velocity_error: np.ndarray
    alignment_s: float
    date: str
    seed: int
    description: str = ""
    source: str = ""
    #: what the velocity errors are taken against: ``"mean"``, the reference (the mean path, as the thesis),
    #: or ``"vibrating"``, the reference plus the vibration the tool makes
    #: (:attr:`mwd.sensors.Measured.vibration_velocity`), the motion the strapdown solution follows, or
    #: ``"vibrating_band"``, the same vibration velocity kept to the vibration band (filtered forward and back by
    #: the band's filter): the slowly varying remainder its integral keeps where the level changes is left to the
    #: errors (:func:`mwd.sensors.vibration_velocity` with ``sos``)
    velocity_truth: str = "mean"
    #: what the filter does about shocks (:mod:`mwd.shocks`; off unless the file asks)
    shock_detection: shocks.ShockDetection = field(default_factory=shocks.ShockDetection)
    #: drill-string interference, the tool's reference field and the corrections (None: none of them)
    magnetics: interference.MagneticsConfig | None = None
    #: the gyros' g-sensitivity compensation (:mod:`mwd.heading`; None: none)
    g_compensation: heading.GCompensation | None = None
    #: gyro-bias process noise where the string starts or stops turning (:func:`mwd.heading.rotation_inflation`)
    rotation_noise: bool = False
    #: the shared survey errors of ``aiding.station_coordinates: survey`` (:mod:`mwd.survey_mode`; None: the
    #: defaults of :class:`mwd.survey_mode.SurveyConfig`)
    survey: survey_mode.SurveyConfig | None = None
    #: the attitude process noise density at rest (rad/sqrt(s), at most ``filter.q_att``, which then holds while
    #: drilling only: :func:`mode_attitude_noise`); None: ``filter.q_att`` throughout
    q_att_rest: float | None = None


def _given(**kw):
    """The keyword arguments whose value was given (not None): the rest keep the dataclass' defaults."""
    return {k: v for k, v in kw.items() if v is not None}


def _scaled(value, factor):
    return None if value is None else value * factor


def _vibration_band(en: Node, sn: Node, rate_hz: float, terms, levels):
    """The vibration band (Hz): ``environment.vibration_band_hz``, or the default band cut to the IMU rate."""
    nyquist = 0.5 * rate_hz
    node = en["vibration_band_hz"]
    if not node.missing:
        lo, hi = node.numbers(2, what="[low, high] in Hz", positive=True)
        if not lo < hi < nyquist:
            node.fail(f"[{lo:g}, {hi:g}] Hz must have low < high < {nyquist:g} Hz, the Nyquist frequency of "
                      f"schedule.rate_hz {rate_hz:g} Hz")
        return (lo, hi)
    lo, hi = sensors.Environment().vibration_band
    top = VIBRATION_BAND_RATE_FRACTION * rate_hz
    if hi <= top:
        return (lo, hi)
    if lo < top:
        return (lo, top)
    if "vibration" in terms and any(levels):
        sn["rate_hz"].fail(f"{rate_hz:g} Hz samples too slowly for the default vibration band {lo:g}-{hi:g} Hz "
                           f"(an IMU records vibration up to {top:g} Hz at this rate): raise rate_hz above "
                           f"{lo / VIBRATION_BAND_RATE_FRACTION:g} Hz or give environment.vibration_band_hz")
    return (lo, hi)


def _outages(an: Node, t_end: float):
    """``aiding.outages_s`` as (start, end) pairs: each inside the run, none reversed or overlapping another."""
    nodes = an["outages_s"].items("a list of [start, end] pairs in seconds")
    out = []
    for o in nodes:
        a, b = o.numbers(2, what="[start, end] in seconds", nonnegative=True)
        if b <= a:
            o.fail(f"[{a:g}, {b:g}]: the end must come after the start")
        if b > t_end:
            o.fail(f"[{a:g}, {b:g}] s ends after the run, which ends at {t_end:.1f} s (plan and schedule)")
        out.append((a, b))
    order = sorted(range(len(out)), key=lambda i: out[i])
    for i, j in zip(order, order[1:]):
        if out[j][0] < out[i][1]:
            first, later = min(i, j), max(i, j)
            nodes[later].fail(f"[{out[later][0]:g}, {out[later][1]:g}] overlaps outages_s[{first + 1}] "
                              f"[{out[first][0]:g}, {out[first][1]:g}]")
    return tuple(out)


def scenario_from_dict(d, source="scenario") -> Scenario:
    """Parse and check a scenario mapping (the parsed YAML of a scenario file).

    Every key is read with :class:`mwd.config.Node`; a key left out takes the
    default of the dataclass it fills (:class:`mwd.kinematics.DrillingSchedule`,
    :class:`mwd.sensors.Environment`, :class:`mwd.aiding.AidingConfig`,
    :class:`mwd.filters.FilterConfig`) or :data:`DEFAULTS`.

    The vibration band: ``environment.vibration_band_hz`` when given (below
    the Nyquist frequency of ``schedule.rate_hz``); otherwise the
    :class:`~mwd.sensors.Environment` default band (2-20 Hz) cut at
    :data:`VIBRATION_BAND_RATE_FRACTION` times the IMU rate, as an IMU's
    anti-aliasing filter cuts what it records: a 10 Hz IMU sees 2-4 Hz. An
    IMU too slow for any of the band (20 Hz times the fraction is below 2 Hz
    at under 5 Hz) is an error when the vibration term is on.

    Raises
    ------
    ValueError
        ``"<source>: <key path>: ..."`` for anything wrong, including the
        errors of the plan and preset files it names, the date, outages that
        are reversed, overlap or leave the run, and an alignment longer than
        the stationary start (``initial.alignment_s`` <= ``schedule.initial_s``).
    """
    root = Node(d, source).mapping(_TOP, what="a mapping (a scenario)")
    sec = {name: root[name].mapping(keys) for name, keys in _SECTIONS.items()}

    pn = root["plan"]
    plan_name = pn.text(what="a plan file name")
    plan_path = Path(plan_name)
    if not plan_path.is_absolute() and not plan_path.exists():
        plan_path = DATA_DIR / plan_path
    with pn.reported():
        plan = plan_file.load_plan(plan_path)
    if plan.surface is None:
        pn.fail(f"{plan_name} has no surface location (surface_lat, surface_lon, surface_elevation)")

    s = sec["schedule"]
    with s.reported():
        sched = kinematics.DrillingSchedule(**_given(
            speed=s["speed_mps"].number(None, positive=True), stop_duration=s["stop_s"].number(None, nonnegative=True),
            rate_hz=s["rate_hz"].number(None, positive=True),
            toolface_rate=_scaled(s["toolface_rate_deg_s"].number(None, nonnegative=True), DEG),
            initial_stationary=s["initial_s"].number(None, nonnegative=True),
            stand_length=s["stand_m"].number(None, positive=True), accel=s["accel_mps2"].number(None, positive=True)))
        profile = kinematics.motion_profile(float(plan.survey_m().md[0]), float(plan.survey_m().md[-1]), sched)
        kinematics.sample_count(profile, sched)
        t_end = profile.t_end

    sn = sec["sensors"]
    preset = sn["preset"].text(DEFAULTS["preset"], what="a preset name or file")
    with sn["preset"].reported():
        model = sensors.load_preset(preset)
    if sn["terms"].missing:
        terms = sensors.TERMS
    else:
        terms = tuple(t.choice(sensors.TERMS) for t in sn["terms"].items("a list of error terms"))
    gcomp = None
    residual = sn["g_residual"].number(None, nonnegative=True)
    if residual is not None and residual > 1:
        sn["g_residual"].fail(f"{residual:g} must be a fraction of the coefficient in [0, 1]")
    if sn["g_compensation"].boolean(False):
        with sn["g_compensation"].reported():
            gcomp = heading.GCompensation(**_given(residual=residual,
                                                   process_noise=sn["g_residual_process_noise"].boolean(None)))
            heading.compensation_coefficient(model, gcomp)

    en = sec["environment"]
    shock_list = []
    for sh in en["shocks"].items("a list of shocks"):
        sh.mapping(_SHOCK_KEYS, what=f"a mapping of {', '.join(_SHOCK_KEYS)}")
        kw = _given(duration=sh["duration_s"].number(None, positive=True), count=sh["count"].integer(None, minimum=1),
                    interval=sh["interval_s"].number(None, positive=True))
        with sh.reported():
            shock_list.append(sensors.Shock(start=sh["start_s"].number(nonnegative=True),
                                        peak=sh["peak_g"].number(nonnegative=True) * G0,
                                        axis=_AXES[sh["axis"].choice(tuple(_AXES))], **kw))
        last = shock_list[-1]
        end = last.start + (last.count - 1) * last.interval + last.duration
        if end > t_end:
            sh["start_s"].fail(f"the shocks from {last.start:g} s end at {end:g} s, after the run ends at "
                               f"{t_end:g} s")
    levels = _given(vibration_drilling=en["vibration_drilling_mps2"].number(None, nonnegative=True),
                    vibration_stationary=en["vibration_stationary_mps2"].number(None, nonnegative=True))
    default_env = sensors.Environment()
    band = _vibration_band(en, s, sched.rate_hz, terms, [levels.get(k, getattr(default_env, k))
                                                         for k in ("vibration_drilling", "vibration_stationary")])
    with en.reported():
        env = sensors.Environment(**levels, **_given(
            surface_temperature=en["surface_temperature_degc"].number(None),
            gradient=en["gradient_degc_per_m"].number(None),
            drilling_heating=en["drilling_heating_degc_per_m"].number(None),
            calibration_temperature=en["calibration_temperature_degc"].number(None),
            vibration_band=None if band == default_env.vibration_band else band), shocks=tuple(shock_list))

    an = sec["aiding"]
    with an.reported():
        acfg = aiding.AidingConfig(**_given(
            md_sigma=an["md_sigma_m"].number(None, positive=True),
            zupt_sigma=an["zupt_sigma_mps"].number(None, positive=True),
            heading_sigma=_scaled(an["heading_sigma_deg"].number(None, positive=True), DEG),
            update_rate=an["update_rate_hz"].number(None, positive=True),
            lateral_velocity_sigma=an["lateral_velocity_sigma_mps"].number(None, positive=True),
            position_floor=an["position_floor_m"].number(None, positive=True),
            velocity_form=an["velocity_form"].choice(("vector", "magnitude"), None),
            heading_mode=an["heading_mode"].choice(("epoch", "station"), None),
            heading_per_stop=an["heading_per_stop"].boolean(None),
            heading_sigma_from_sensors=an["heading_sigma_from_sensors"].boolean(None),
            cupt_while_drilling=an["cupt_while_drilling"].boolean(None),
            heading_while_drilling=an["heading_while_drilling"].boolean(None),
            hwd_correlation=an["hwd_correlation"].choice(heading.CORRELATIONS, None),
            hwd_calibrate_stations=an["hwd_calibrate_stations"].boolean(None),
            station_coordinates=an["station_coordinates"].choice(survey_mode.STATION_COORDINATES, None),
            heading_error=an["heading_error"].choice(aiding.HEADING_ERRORS, None)),
        outages=_outages(an, t_end))
    hw = an["hwd_window_s"]
    if not hw.missing or acfg.heading_while_drilling:
        window = hw.number(2 * math.pi / sched.toolface_rate if sched.toolface_rate > 0 else 1.0, positive=True)
        turns = heading.turns_in_window(window, sched.toolface_rate, hw.where)
        acfg = replace(acfg, hwd_turns=turns)

    ini = sec["initial"]
    pos_err = np.array(ini["position_error_m"].numbers(3, DEFAULTS["position_error_m"], what="[E, N, U] in m"))
    vel_err = np.array(ini["velocity_error_mps"].numbers(3, DEFAULTS["velocity_error_mps"], what="[E, N, U] in m/s"))
    align = ini["alignment_s"]
    alignment_s = align.number(DEFAULTS["alignment_s"], positive=True)
    if alignment_s > sched.initial_stationary:
        align.fail(f"{alignment_s:g} s is longer than the stationary start, schedule.initial_s "
                   f"{sched.initial_stationary:g} s: the alignment must end before drilling starts")
    if round(alignment_s * sched.rate_hz) < 1:
        align.fail(f"{alignment_s:g} s is shorter than one IMU sample at {sched.rate_hz:g} Hz")

    fn = sec["filter"]
    fcfg = filters.FilterConfig()
    if fn["from_sensors"].boolean(False):  # the unit's own noise and biases instead of Table 5-1's filter
        fcfg = filters.config_from_sensors(model, env, fcfg)
    flags = ("from_sensors", "consider_md_error", "md_error_state", "rotation_noise", "q_att_rest",
             "interference_state", "interference_sigma_nT", "heading_bias_state", "consider_vibration")
    with fn.reported():
        fcfg = replace(fcfg, **_given(**{k: fn[k].number(None, positive=True) for k in fn.keys() if k not in flags}),
                       **_given(consider_md_error=fn["consider_md_error"].choice(("off", "add", "floor"), None),
                                md_error_state=fn["md_error_state"].boolean(None),
                                interference_state=fn["interference_state"].choice(
                                    tuple(filters.INTERFERENCE_AXES), None),
                                interference_sigma=fn["interference_sigma_nT"].number(None, positive=True),
                                consider_vibration=fn["consider_vibration"].boolean(None)))
        if fn["heading_bias_state"].boolean(False):  # the headings' own noise from the sensor model
            fcfg = replace(fcfg, heading_bias_state=True, heading_white=consistency.heading_white_noise(
                model, env, terms, sched.rate_hz, acfg.update_rate))
    if gcomp is not None and gcomp.process_noise and gcomp.residual > 0:
        # the residual drift over the drilling between two heading fixes: a turn window, or a whole stand
        gap = (acfg.hwd_turns * 2 * math.pi / sched.toolface_rate if acfg.heading_while_drilling
               else sched.stand_length / sched.speed)
        fcfg = replace(fcfg, q_att=heading.g_residual_q_att(fcfg.q_att, heading.residual_drift(model, gcomp), gap))

    dn = root["date"]
    date = dn.text(DEFAULTS["date"], what="a date YYYY-MM-DD")
    with dn.reported():
        magnetics.parse_date(date)
    seed = root["seed"].integer(DEFAULTS["seed"], minimum=0)
    truth = root["velocity_truth"].choice(VELOCITY_TRUTHS, "mean")
    sd = sec["shock_detection"]
    with sd.reported():
        detection = shocks.ShockDetection(**_given(
            enabled=sd["enabled"].boolean(None), gate=sd["gate"].boolean(None),
            probability=sd["probability"].number(None, positive=True),
            guard_s=sd["guard_s"].number(None, positive=True),
            assumed_peak=_scaled(sd["assumed_peak_g"].number(None, nonnegative=True), G0)))
    mcfg = None
    if not root["magnetics"].missing:
        mcfg = interference.magnetics_from_node(root["magnetics"], magnetics.field_at(plan.surface, date),
                                                profile.stations.t_start_s.to_numpy())
    scfg = None if root["survey"].missing else survey_mode.survey_from_node(root["survey"])
    q_rest = fn["q_att_rest"].number(None, positive=True)
    if q_rest is not None and q_rest > fcfg.q_att:
        fn["q_att_rest"].fail(f"{q_rest:g} rad/sqrt(s) is more than q_att {fcfg.q_att:g}: the drilling noise is "
                              "q_att, the rest noise at most that")
    return Scenario(root["name"].text(str(source)), plan, sched, model, terms, env, acfg, fcfg, pos_err, vel_err,
                    alignment_s, date, seed, root["description"].text(""), str(source), truth, detection, mcfg, gcomp,
                    fn["rotation_noise"].boolean(False), scfg, q_rest)


def load_scenario(path) -> Scenario:
    """Read a scenario YAML by path or by name (``case1`` -> ``scenarios/case1.yaml`` of :data:`mwd.paths.DATA_DIR`).

    ValueError naming the file for a file that cannot be read or parsed and
    for every problem :func:`scenario_from_dict` finds.
    """
    p = Path(path)
    if not p.exists() and not p.suffix:
        p = DATA_DIR / "scenarios" / f"{path}.yaml"
    return scenario_from_dict(read_yaml(p, "scenario"), source=str(p))


@dataclass
class Result:
    """Everything a run produced."""

    scenario: Scenario
    filter_name: str
    seed: int
    ref: kinematics.Reference
    measured: sensors.Measured
    measurements: aiding.Measurements
    estimates: filters.Estimates
    errors: object
    rms: object
    timings: dict = field(default_factory=dict)
    #: what the shock detector did (:class:`mwd.shocks.ShockLog`), when the scenario turns it on
    shock_log: object = None
    #: the smoothed estimates (:func:`mwd.smoother.smooth`), their errors and RMS, when :func:`run` was asked
    smoothed: filters.Estimates | None = None
    smoothed_errors: object = None
    smoothed_rms: object = None
    #: the tool's reference field (the true field plus the drawn reference errors of ``scenario.magnetics``)
    reference_field: object = None


def initial_state(scn: Scenario, ref, meas_imu, mag, declination, k0):
    """The thesis' initialisation (Table 5-2): self-alignment plus magnetometer heading, position and velocity
    errors."""
    f = meas_imu.f_b[:k0]
    B = mag[1:k0 + 1]
    C_bn = alignment.magnetic_alignment(f, B, declination)
    r = ref.at([k0])  # the reference sample k0 (a lean reference computes it alone)
    lat, lon, h = r.lat[0], r.lon[0], r.h[0]
    R_M, R_N = earth.radii_of_curvature(lat)
    e, n, u = scn.position_error
    pos = np.array([[lat + n / (R_M + h), lon + e / ((R_N + h) * math.cos(lat)), h + u]])
    return filters.NavStates(attitude.quat_from_C(C_bn)[None, :], (r.v_n[0] + scn.velocity_error)[None, :], pos,
                             np.zeros((1, 3)), np.zeros((1, 3)))


@dataclass
class ErrorFree:
    """The part of a run that no seed changes: the reference and the error-free IMU and magnetometer."""

    well_m: object
    ref: kinematics.Reference
    ideal: imu.IMUData
    mag_ideal: np.ndarray


def reference(scn: Scenario, well_m=None) -> kinematics.Reference:
    """The reference trajectory of a scenario: its plan's survey drilled by its schedule (no seed changes it)."""
    well_m = scn.plan.survey_m() if well_m is None else well_m
    return kinematics.reference_trajectory(well_m, scn.schedule, scn.plan.surface)


def error_free(scn: Scenario) -> ErrorFree:
    """The reference trajectory, error-free IMU and magnetometer of a scenario (shared by all its seeds)."""
    well_m = scn.plan.survey_m()
    ref = reference(scn, well_m)
    return ErrorFree(well_m, ref, imu.ideal_imu(ref), imu.ideal_magnetometer(ref, scn.date))


def lean_error_free(scn: Scenario, keep=()) -> ErrorFree:
    """:func:`error_free` with a :class:`mwd.kinematics.LeanReference`: the same arrays, less memory.

    Each per-sample array of the reference is released as soon as the
    error-free IMU and magnetometer no longer need it, except those the rest
    of a run reads per sample (the time, MD, its rate, the mode and the
    North/East/TVD position, which :func:`mwd.sensors.corrupt` and
    :func:`mwd.aiding.make_measurements` take) and those named in ``keep``
    (names of :data:`mwd.kinematics.RECOMPUTED`). A released array is
    recomputed, bit for bit, when something reads it.
    """
    well_m = scn.plan.survey_m()
    full = reference(scn, well_m)
    recipe = partial(kinematics.reference_trajectory, well_m, scn.schedule, scn.plan.surface)
    ref = kinematics.LeanReference.of(full, recipe, drop=[k for k in ("inc", "azi", "tf") if k not in keep])
    del full
    ideal = imu.ideal_imu(ref)
    for name in ("lat", "lon", "h", "v_n"):  # the magnetometer takes the position at its knots only
        if name not in keep:
            setattr(ref, name, None)
    mag_ideal = imu.ideal_magnetometer(ref, scn.date)
    if "q_bn" not in keep:
        ref.q_bn = None
    return ErrorFree(well_m, ref, ideal, mag_ideal)


def vibration_truth(scn: Scenario, measured):
    """The vibration velocity the errors are taken against (None: the mean path), by ``scn.velocity_truth``."""
    if scn.velocity_truth == "vibrating_band" and measured.vibration_velocity is not None:
        from scipy import signal  # noqa: PLC0415

        lo, hi = scn.environment.vibration_band
        nyq = 0.5 / measured.imu.dt
        sos = signal.butter(4, [lo / nyq, hi / nyq], btype="bandpass", output="sos")
        return signal.sosfiltfilt(sos, measured.vibration_velocity, axis=0)
    return measured.vibration_velocity if scn.velocity_truth == "vibrating" else None


#: the navigation filters :func:`run` knows: the full UKF, the EKF, the reduced-cost UKF of :mod:`mwd.reduced`
FILTERS = choices.FILTERS
_FILTER_CLASSES = {"ukf": filters.UKF, "ekf": filters.EKF, "ukf-reduced": reduced.ReducedUKF}


#: the station-only MWD survey as a :func:`run` choice: the draws of a run without any filter
STATIONS_ONLY = choices.STATIONS_ONLY


def check_filter(filter_name):
    """ValueError naming ``filter_name`` unless it is one of :data:`FILTERS`."""
    if filter_name not in FILTERS:
        raise ValueError(f"filter: {filter_name!r} must be one of {', '.join(map(repr, FILTERS))}")


def measure(scn: Scenario, seed=None, shared=None, timings=None, own=False, stations_only=False):
    """What the tool and the rig measure in a run, before any filter: the first part of :func:`run`.

    Returns ``(shared, measured, measurements, field)``: the error-free part
    (:func:`error_free`, computed unless given), the unit's output
    (:class:`mwd.sensors.Measured`, g-compensated when the scenario says so),
    the aiding measurements (:class:`mwd.aiding.Measurements`) and the tool's
    reference field; :func:`run` with the same seed continues from exactly
    these. ``timings`` (a dict), when given, gets the seconds of each step.
    ``own`` (only with ``shared`` None): the error-free data are this call's
    alone, so the measured data are written over them (``sensors.corrupt``'s
    ``overwrite``, the same bits in less memory) and the returned ``shared``
    keeps only the well and the reference. ``stations_only``: the draws of the
    station-only MWD survey (:data:`STATIONS_ONLY`), whose shared survey terms
    are drawn whatever ``aiding.station_coordinates`` says.
    """
    timings = {} if timings is None else timings
    seed = scn.seed if seed is None else int(seed)
    ss = np.random.SeedSequence(seed)
    s_sensors, s_aiding = ss.spawn(2)
    own = bool(own) and shared is None
    survey = scn.aiding.station_coordinates == "survey" or stations_only
    vib_velocity = scn.velocity_truth == "vibrating"
    t0 = time.perf_counter()
    if own:  # the reference keeps per sample only what the measurements below read
        shared = lean_error_free(scn, keep=("h", "q_bn") if survey else ("q_bn",) if vib_velocity else ())
    elif shared is None:
        shared = error_free(scn)
    well_m, ref, ideal, mag_ideal = shared.well_m, shared.ref, shared.ideal, shared.mag_ideal
    timings["generation"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    mcfg = scn.magnetics
    itf = None if mcfg is None else mcfg.interference
    if survey:  # the errors every magnetic survey shares, one draw per run (mwd.survey_mode)
        sdraw = survey_mode.draw_shared(scn.survey or survey_mode.SurveyConfig(), len(ref.stations),
                                        magnetics.field_at(scn.plan.surface, scn.date), seed)
        itf = sdraw.interference(itf)
    measured = sensors.corrupt(ideal, ref, scn.model, scn.environment, seed=s_sensors, terms=scn.terms,
                               mag_ideal=mag_ideal, interference=itf, overwrite=own,
                               with_vibration_velocity=vib_velocity or not own)
    if own:  # the error-free arrays now hold the measured data: not to be handed on
        shared = replace(shared, ideal=None, mag_ideal=None)
        del ideal, mag_ideal
    if scn.g_compensation is not None:  # the unit's gyros compensated with the calibrated coefficient
        measured = replace(measured, imu=heading.compensate_g_sensitivity(
            measured.imu, heading.compensation_coefficient(scn.model, scn.g_compensation)))
    timings["sensor errors"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    field_ = magnetics.field_at(scn.plan.surface, scn.date)
    if mcfg is not None and mcfg.reference_errors is not None:
        # the tool's reference field, one draw per run from a third stream (the first two are unchanged)
        field_ = mcfg.reference_errors.draw(field_, np.random.default_rng(ss.spawn(1)[0]))
    if survey:
        field_ = sdraw.reference(field_)
    acfg = scn.aiding
    if "vibration" in scn.terms and acfg.vibration_velocity == 0.0:
        # the filter is told the vibration level of the drilling mode (not the draws)
        acfg = replace(acfg, vibration_velocity=aiding.vibration_velocity_rms(scn.environment.vibration_drilling,
                                                                             scn.environment.vibration_band))
    meas = aiding.make_measurements(ref, measured.imu.f_b, measured.mag, well_m, acfg, field_.declination,
                                    np.random.default_rng(s_aiding), model=scn.model, temperature=measured.temperature,
                                    calibration_temperature=scn.environment.calibration_temperature,
                                    **({"dtheta": measured.imu.dtheta, "vibration": (
                                        scn.environment.vibration_drilling if "vibration" in scn.terms else 0.0,
                                        scn.environment.vibration_band)} if acfg.heading_while_drilling else {}))
    if survey:  # the station coordinates from the tool's own surveys, filled in by the filter loop
        meas = survey_mode.apply(meas, ref, sdraw, well_m, acfg)
    if acfg.heading_error == "white":  # the headings as the filter models them, from a stream of their own
        meas = aiding.white_headings(meas, ref, np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(3,))))
    if mcfg is not None and mcfg.interference is not None:  # the rig knows when a new BHA goes in
        meas.bha_starts = tuple(float(t) for t in mcfg.interference.starts[1:])
    timings["aiding and alignment"] = time.perf_counter() - t0
    return shared, measured, meas, field_


def run(scn: Scenario, filter_name="ukf", seed=None, progress=None, filter_options=None, shared=None,
        full_cov=False, smooth=False) -> Result:
    """Run a scenario with the UKF, the EKF or the reduced-cost UKF (:data:`FILTERS`); ``seed`` overrides the
    scenario's.

    ``filter_options``: keyword arguments for the filter's constructor (e.g.
    ``{"coupling": "start"}`` for :class:`mwd.filters.EKF`). ``shared``: the
    scenario's :func:`error_free` part, computed once for many seeds (the
    run is the same, bit for bit). ``full_cov``: keep the filter's whole
    covariance at every epoch (:attr:`mwd.filters.Estimates.cov`). ``smooth``: also
    the definitive estimates of the Rauch-Tung-Striebel smoother (:mod:`mwd.smoother`)
    in :attr:`Result.smoothed`, with their errors and RMS; the forward run is the same (``"later"``: the
    forward moments kept, smoothed by :func:`smooth_result` when asked).
    """
    stations_only = filter_name == STATIONS_ONLY
    if not stations_only:
        check_filter(filter_name)
    seed = scn.seed if seed is None else int(seed)
    timings = {}
    # a run that computes its own error-free data lets the measured data take their place
    shared, measured, meas, field_ = measure(scn, seed, shared, timings, own=shared is None,
                                             stations_only=stations_only)
    ref = shared.ref
    del shared
    t0 = time.perf_counter()
    k0 = int(round(scn.alignment_s * ref.rate_hz))
    x0 = initial_state(scn, ref, measured.imu, measured.mag, field_.declination, k0)
    timings["aiding and alignment"] += time.perf_counter() - t0
    if stations_only:  # the station-only MWD survey of these draws (mwd.survey_mode.mwd_from_run): no filter
        return Result(scn, filter_name, seed, ref, measured, meas, None, None, None, timings, reference_field=field_)
    t0 = time.perf_counter()
    fcfg = scn.filter if scn.q_att_rest is None else replace(scn.filter, q_att=scn.q_att_rest)
    filt = _FILTER_CLASSES[filter_name](x0, fcfg, **(filter_options or {}))
    filt.t = ref.t[k0]
    filter_imu, recovery, spans = measured.imu, {}, None
    det = scn.shock_detection
    if det.active:
        filter_imu, recovery, spans = shock_recovery(scn, measured, meas, k0)
    if scn.rotation_noise:
        env = scn.environment
        extra = heading.rotation_inflation(meas.mode[meas.k > k0], scn.schedule.toolface_rate, scn.model,
                                           (env.vibration_drilling, env.vibration_stationary)
                                           if "vibration" in scn.terms else (0.0, 0.0))
        recovery["inflate"] = extra + recovery["inflate"] if recovery.get("inflate") is not None else extra
    if scn.q_att_rest is not None:
        extra = mode_attitude_noise(meas.mode[meas.k > k0], scn.filter.q_att, scn.q_att_rest,
                                    1.0 / scn.aiding.update_rate)
        recovery["inflate"] = extra + recovery["inflate"] if recovery.get("inflate") is not None else extra
    consider = scn.filter.consider_md_error
    est = filters.run_filter(filt, filter_imu, meas, scn.plan.surface, k0, progress=progress,
                             full_cov=full_cov or consider == "floor", smooth=bool(smooth), **recovery)
    if consider != "off":
        est = filters.consider_md_error(est, scn.aiding.md_sigma, floor=consider == "floor")
        if not (full_cov or smooth):
            est = replace(est, cov=None)
    if scn.filter.consider_vibration:  # the remainder at each rest epoch's last reference sample
        var = consistency.vibration_remainder_variance(ref, scn.environment, scn.terms)
        k = np.searchsorted(ref.t, est.t - 1e-9)
        est = consistency.consider_vibration_remainder(est, np.where(ref.mode[k] == kinematics.DRILLING, 0.0, var[k]))
    timings["filter"] = time.perf_counter() - t0
    err = epoch_errors(ref, est, vibration_truth(scn, measured))
    log = shock_log(spans, measured, est) if det.active else None
    res = Result(scn, filter_name, seed, ref, measured, meas, est, err, metrics.rms(err), timings, shock_log=log,
                 reference_field=field_)
    if smooth and smooth != "later":
        smooth_result(res)
    return res


def smooth_result(res):
    """The smoother's part of :func:`run` with ``smooth=True``: ``res.smoothed``, its errors and RMS.

    For a run made with ``smooth="later"`` (the forward moments kept, the
    smoother not run yet: ``python -m mwd simulate`` writes the figures of the
    forward run meanwhile); the same numbers as ``smooth=True``.
    """
    t0 = time.perf_counter()
    res.smoothed = smoother.smooth(res.estimates)
    res.timings["smoother"] = time.perf_counter() - t0
    res.smoothed_errors = epoch_errors(res.ref, res.smoothed, vibration_truth(res.scenario, res.measured))
    res.smoothed_rms = metrics.rms(res.smoothed_errors)
    return res


def epoch_errors(ref, est, vibration_velocity=None):
    """:func:`mwd.metrics.navigation_errors` of ``est`` from the reference at its epochs only.

    The samples the metrics compare (the first at or after each epoch's time)
    are taken with :meth:`mwd.kinematics.Reference.at`, which a
    :class:`mwd.kinematics.LeanReference` computes alone: the same errors,
    bit for bit, without the whole reference.
    """
    k = np.unique(np.searchsorted(ref.t, est.t - 1e-9))
    k = k[k < len(ref)]
    vib = None if vibration_velocity is None else vibration_velocity[k]
    return metrics.navigation_errors(ref.at(k), est, vibration_velocity=vib)


def mode_attitude_noise(mode, q_att, q_att_rest, dt):
    """Attitude variances (rad^2) added at each drilling epoch to a filter run with the rest noise ``q_att_rest``.

    The filter's own attitude noise density is ``q_att_rest`` (rad/sqrt(s)); at each drilling epoch
    (``mode`` (m,), ``mwd.kinematics.DRILLING``) ``(q_att^2 - q_att_rest^2) dt`` is added to each attitude
    variance, so the density while drilling is ``q_att``. Returns an (m, 15) array, zero but for columns 6-8.
    """
    if q_att_rest > q_att:
        raise ValueError(f"q_att_rest: {q_att_rest!r} must not be more than q_att {q_att!r}")
    out = np.zeros((len(mode), filters.N_STATES))
    out[np.asarray(mode) == kinematics.DRILLING, filters.ATT] = (q_att ** 2 - q_att_rest ** 2) * dt
    return out


def shock_recovery(scn: Scenario, measured, meas, k0):
    """The coasted IMU data, the filter's ``inflate``/``gate`` arguments and the shock spans of a run.

    Saturated samples (:func:`mwd.shocks.saturated`) from the tool's own
    increments make the spans; inside them the filter coasts
    (:func:`mwd.shocks.coast`) and after each its covariance is inflated
    (:func:`mwd.shocks.epoch_inflation`); with ``gate`` every update is
    tested against :func:`mwd.shocks.gate_thresholds`.
    """
    det = scn.shock_detection
    data = measured.imu
    recovery = {}
    spans = np.zeros((0, 2), np.int64)
    flags = np.zeros(len(data), bool)
    if det.enabled:
        flags = shocks.saturated(data, scn.model)
        spans = shocks.intervals(flags, data.dt, det.guard_s)
        data = shocks.coast(data, spans, det.window_s)
        epoch_k = meas.k[meas.k > k0]
        recovery["inflate"] = shocks.epoch_inflation(spans, flags, epoch_k, data.dt, scn.model, det.assumed_peak)
    if det.gate:
        recovery["gate"] = shocks.gate_thresholds([k.rows(scn.aiding) for k in KINDS], det.probability)
        recovery["gate_inflate"] = shocks.inflation(scn.model, round(det.gate_shock_s / data.dt), data.dt,
                                                    det.assumed_peak, coasted=False)
        recovery["max_consecutive"] = det.max_consecutive
    return data, recovery, (spans, int(flags.sum()))


def shock_log(spans, measured, est) -> shocks.ShockLog:
    """The :class:`mwd.shocks.ShockLog` of a run: its shock intervals (s) and the updates the gate rejected."""
    idx, n_sat = spans
    t = measured.imu.t
    t_int = np.column_stack([t[idx[:, 0]] - measured.imu.dt, t[np.maximum(idx[:, 1] - 1, 0)]]) if len(idx) else \
        np.zeros((0, 2))
    rejected = []
    if est.rejected is not None:
        for i, c in zip(*np.nonzero(est.rejected)):
            rejected.append((float(est.t[i]), KIND_NAMES[c], float(est.nis[i, c])))
    return shocks.ShockLog(t_int, n_sat, rejected)


def stand_drift(scn: Scenario, terms=None, stands=range(8, 16), seeds=range(3)):
    """Free-inertial attitude drift over one stand of drilling, one sensor error term at a time.

    For each term the IMU of the scenario is corrupted by that term alone
    and the mechanization runs free (height held) from the true state at the
    end of each of ``stands``' connections to the start of the next stop.
    Returns a DataFrame indexed by term with the RMS over stands and seeds of
    the inclination, azimuth and toolface errors at the end of the stand
    (degrees): the error budget the filter has to remove between two
    stations.
    """
    terms = tuple(scn.terms if terms is None else terms)
    bad = [t for t in terms if t not in sensors.TERMS]
    if bad:
        raise ValueError(f"terms: unknown error term {bad[0]!r}")
    ref = reference(scn)
    ideal = imu.ideal_imu(ref)
    st = ref.stations
    stands = [int(j) for j in stands]
    if not stands or min(stands) < 0 or max(stands) >= len(st) - 1:
        raise ValueError(f"stands: {stands!r} must be station indices in [0, {len(st) - 2}]")
    windows = [(int(np.searchsorted(ref.t, st.t_end_s.iloc[j])), int(np.searchsorted(ref.t, st.t_start_s.iloc[j + 1])))
               for j in stands]
    ends = np.array([b for _, b in windows])
    i_t, a_t, t_t = attitude.inc_azi_tf_from_C_bn(ref.C_bn(ends))
    wrap = lambda x: wrap_pi(x) / DEG  # noqa: E731
    rows = {}
    for term in terms:
        e = []
        for seed in seeds:
            m = sensors.corrupt(ideal, ref, scn.model, scn.environment, seed=int(seed), terms=(term,))
            for (a, b), it, at, tt in zip(windows, i_t, a_t, t_t):
                sol = strapdown.free_inertial_from_reference(ref, m.imu, a, b, hold_height=True, out_every=b - a)
                i, az, tf = attitude.inc_azi_tf_from_C_bn(attitude.C_from_quat(sol.q_bn[-1:]))
                e.append((wrap(i[0] - it), wrap(az[0] - at), wrap(tf[0] - tt)))
        e = np.array(e)
        rows[term] = dict(zip(("inclination_deg", "azimuth_deg", "toolface_deg"), np.sqrt(np.mean(e**2, axis=0))))
    out = pd.DataFrame(rows).T
    out.index.name = "term"
    return out
