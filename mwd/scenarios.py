"""Scenarios: one declarative file per simulation (thesis Cases 1-5 in ``data/scenarios``).

A scenario names a well plan, a drilling schedule, a sensor preset and
environment, the aiding (Table 5-3, outages of Tables 5-5 and 5-6), the
initial errors (Table 5-2) and the filter settings. :func:`run` executes it:
reference, error-free IMU and magnetometer, sensor errors, aiding
measurements, alignment and filter; a scenario plus a seed determines the
run bit for bit; the sensor errors and the aiding draw from two spawned,
independent seed sequences.

File format (YAML, units in the key names; see ``data/scenarios/case1.yaml``)::

    name, description, date (YYYY-MM-DD), seed
    plan: a file in data/ (or a path)
    schedule: speed_mps, stop_s, rate_hz, toolface_rate_deg_s, initial_s
    sensors: preset, terms (list, default all)
    environment: vibration_drilling_mps2, vibration_stationary_mps2,
        surface_temperature_degc, gradient_degc_per_m, drilling_heating_degc_per_m,
        calibration_temperature_degc, shocks: [{start_s, peak_g, axis (x|y|z),
        duration_s, count, interval_s}]
    aiding: md_sigma_m, zupt_sigma_mps, heading_sigma_deg, update_rate_hz,
        velocity_form (vector|magnitude), heading_mode (epoch|station), cupt_while_drilling,
        outages_s: [[start, end], ...]
    initial: position_error_m [E, N, U], velocity_error_mps, alignment_s
    filter: q_vel, q_att, q_bg, q_ba, q_pos, alpha
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml

from . import aiding, alignment, filters, imu, kinematics, magnetics, metrics, planning, sensors
from .paths import DATA_DIR
from .units import DEG, G0

_TOP = {"name", "description", "date", "seed", "plan", "schedule", "sensors", "environment", "aiding", "initial",
        "filter"}
_SECTIONS = {
    "schedule": {"speed_mps", "stop_s", "rate_hz", "toolface_rate_deg_s", "initial_s", "stand_m", "accel_mps2"},
    "sensors": {"preset", "terms"},
    "environment": {"vibration_drilling_mps2", "vibration_stationary_mps2", "surface_temperature_degc",
                    "gradient_degc_per_m", "drilling_heating_degc_per_m", "calibration_temperature_degc",
                    "shocks"},
    "aiding": {"md_sigma_m", "zupt_sigma_mps", "heading_sigma_deg", "update_rate_hz", "velocity_form", "heading_mode",
               "cupt_while_drilling", "outages_s", "lateral_velocity_sigma_mps", "position_floor_m"},
    "initial": {"position_error_m", "velocity_error_mps", "alignment_s"},
    "filter": {"q_vel", "q_att", "q_bg", "q_ba", "q_pos", "alpha"},
}
_AXES = {"x": 0, "y": 1, "z": 2}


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


def _num(d, key, where, default=None, positive=False):
    if key not in d:
        if default is None:
            raise ValueError(f"{where}.{key}: missing")
        return default
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{where}.{key}: {v!r} is not a number")
    if positive and v <= 0:
        raise ValueError(f"{where}.{key}: must be positive, got {v!r}")
    return float(v)


def _vec3(d, key, where, default):
    v = d.get(key, default)
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{where}.{key}: {v!r} is not three numbers") from None
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{where}.{key}: {v!r} must be three numbers")
    return a


def scenario_from_dict(d, source="scenario") -> Scenario:
    """Parse and check a scenario mapping; ValueError naming the key for anything wrong."""
    if not isinstance(d, dict):
        raise ValueError(f"{source}: a scenario must be a mapping")
    for k in d:
        if k not in _TOP:
            raise ValueError(f"{source}: {k}: unknown key (known: {', '.join(sorted(_TOP))})")
    sec = {}
    for name, keys in _SECTIONS.items():
        s = d.get(name) or {}
        if not isinstance(s, dict):
            raise ValueError(f"{source}: {name}: must be a mapping")
        for k in s:
            if k not in keys:
                raise ValueError(f"{source}: {name}.{k}: unknown key (known: {', '.join(sorted(keys))})")
        sec[name] = s
    where = f"{source}: "
    if "plan" not in d:
        raise ValueError(f"{source}: plan: missing")
    plan_path = Path(d["plan"])
    if not plan_path.is_absolute() and not plan_path.exists():
        plan_path = DATA_DIR / plan_path
    plan = planning.load_plan(plan_path)
    if plan.surface is None:
        raise ValueError(f"{source}: plan: {d['plan']} has no surface location")
    s = sec["schedule"]
    sched = kinematics.DrillingSchedule(
        speed=_num(s, "speed_mps", where + "schedule", 0.1, True), stop_duration=_num(s, "stop_s", where + "schedule", 300.0),
        rate_hz=_num(s, "rate_hz", where + "schedule", 100.0, True),
        toolface_rate=_num(s, "toolface_rate_deg_s", where + "schedule", 10.0) * DEG,
        initial_stationary=_num(s, "initial_s", where + "schedule", 600.0),
        stand_length=_num(s, "stand_m", where + "schedule", 30.0, True),
        accel=_num(s, "accel_mps2", where + "schedule", 0.01, True))
    s = sec["sensors"]
    model = sensors.load_preset(s.get("preset", "thesis_table_5_1"))
    terms = tuple(s.get("terms", sensors.TERMS))
    bad = [t for t in terms if t not in sensors.TERMS]
    if bad:
        raise ValueError(f"{source}: sensors.terms: unknown term {bad[0]!r}")
    s = sec["environment"]
    shocks = []
    for i, sh in enumerate(s.get("shocks", []) or []):
        w = f"{where}environment.shocks[{i}]"
        if not isinstance(sh, dict):
            raise ValueError(f"{w}: must be a mapping")
        if sh.get("axis") not in _AXES:
            raise ValueError(f"{w}.axis: {sh.get('axis')!r} must be x, y or z")
        shocks.append(sensors.Shock(start=_num(sh, "start_s", w), peak=_num(sh, "peak_g", w) * G0,
                                    axis=_AXES[sh["axis"]], duration=_num(sh, "duration_s", w, 0.1, True),
                                    count=int(_num(sh, "count", w, 1, True)),
                                    interval=_num(sh, "interval_s", w, 1.0, True)))
    env = sensors.Environment(
        surface_temperature=_num(s, "surface_temperature_degc", where + "environment", 10.0),
        gradient=_num(s, "gradient_degc_per_m", where + "environment", 0.03),
        drilling_heating=_num(s, "drilling_heating_degc_per_m", where + "environment", 0.05),
        calibration_temperature=_num(s, "calibration_temperature_degc", where + "environment", 25.0),
        vibration_drilling=_num(s, "vibration_drilling_mps2", where + "environment", 2.0),
        vibration_stationary=_num(s, "vibration_stationary_mps2", where + "environment", 0.05),
        shocks=tuple(shocks))
    s = sec["aiding"]
    outages = []
    for i, w in enumerate(s.get("outages_s", []) or []):
        try:
            a, b = (float(w[0]), float(w[1]))
        except (TypeError, ValueError, IndexError):
            raise ValueError(f"{where}aiding.outages_s[{i}]: {w!r} must be [start, end]") from None
        outages.append((a, b))
    acfg = aiding.AidingConfig(
        md_sigma=_num(s, "md_sigma_m", where + "aiding", 0.2, True),
        zupt_sigma=_num(s, "zupt_sigma_mps", where + "aiding", 0.01, True),
        heading_sigma=_num(s, "heading_sigma_deg", where + "aiding", 1.0, True) * DEG,
        update_rate=_num(s, "update_rate_hz", where + "aiding", 1.0, True),
        lateral_velocity_sigma=_num(s, "lateral_velocity_sigma_mps", where + "aiding", 0.01, True),
        position_floor=_num(s, "position_floor_m", where + "aiding", 0.05, True),
        velocity_form=str(s.get("velocity_form", "vector")), heading_mode=str(s.get("heading_mode", "epoch")),
        cupt_while_drilling=bool(s.get("cupt_while_drilling", True)), outages=tuple(outages))
    s = sec["initial"]
    f = sec["filter"]
    base = filters.FilterConfig()
    fcfg = replace(base, **{k: _num(f, k, where + "filter", positive=True) for k in f})
    date = str(d.get("date", "2018-01-01"))
    magnetics.parse_date(date)
    seed = d.get("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"{source}: seed: {seed!r} must be a non-negative integer")
    return Scenario(str(d.get("name", source)), plan, sched, model, terms, env, acfg, fcfg,
                    _vec3(s, "position_error_m", where + "initial", [0.2, 0.2, 0.2]),
                    _vec3(s, "velocity_error_mps", where + "initial", [0.0, 0.0, 0.0]),
                    _num(s, "alignment_s", where + "initial", 60.0, True), date, seed,
                    str(d.get("description", "")), source)


def load_scenario(path) -> Scenario:
    """Read a scenario YAML by path or by name (``case1`` -> ``data/scenarios/case1.yaml``)."""
    p = Path(path)
    if not p.exists() and not p.suffix:
        p = DATA_DIR / "scenarios" / f"{path}.yaml"
    try:
        d = yaml.safe_load(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{path}: no such scenario file") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"{p}: not valid YAML ({str(exc).splitlines()[0]})") from None
    return scenario_from_dict(d, source=str(p))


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


def initial_state(scn: Scenario, ref, meas_imu, mag, declination, k0):
    """The thesis' initialisation (Table 5-2): self-alignment plus magnetometer heading, position and velocity errors."""
    f = meas_imu.f_b[:k0]
    B = mag[1:k0 + 1]
    C_bn = alignment.magnetic_alignment(f, B, declination)
    from . import attitude, earth

    R_M, R_N = earth.radii_of_curvature(ref.lat[k0])
    e, n, u = scn.position_error
    pos = np.array([[ref.lat[k0] + n / (R_M + ref.h[k0]), ref.lon[k0] + e / ((R_N + ref.h[k0]) * math.cos(ref.lat[k0])),
                     ref.h[k0] + u]])
    return filters.NavStates(attitude.quat_from_C(C_bn)[None, :], (ref.v_n[k0] + scn.velocity_error)[None, :], pos,
                             np.zeros((1, 3)), np.zeros((1, 3)))


def run(scn: Scenario, filter_name="ukf", seed=None, progress=None, filter_options=None) -> Result:
    """Run a scenario with the UKF or the EKF; ``seed`` overrides the scenario's.

    ``filter_options``: keyword arguments for the filter's constructor (e.g.
    ``{"coupling": "start"}`` for :class:`mwd.filters.EKF`).
    """
    import time

    if filter_name not in ("ukf", "ekf"):
        raise ValueError(f"filter: {filter_name!r} must be 'ukf' or 'ekf'")
    seed = scn.seed if seed is None else int(seed)
    ss = np.random.SeedSequence(seed)
    s_sensors, s_aiding = ss.spawn(2)
    timings = {}
    t0 = time.perf_counter()
    well_m = scn.plan.survey_m()
    ref = kinematics.reference_trajectory(well_m, scn.schedule, scn.plan.surface)
    ideal = imu.ideal_imu(ref)
    mag_ideal = imu.ideal_magnetometer(ref, scn.date)
    timings["generation"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    measured = sensors.corrupt(ideal, ref, scn.model, scn.environment, seed=s_sensors, terms=scn.terms,
                               mag_ideal=mag_ideal)
    timings["sensor errors"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    field_ = magnetics.field_at(scn.plan.surface, scn.date)
    acfg = scn.aiding
    if "vibration" in scn.terms and acfg.vibration_velocity == 0.0:
        # the filter is told the vibration level of the drilling mode (not the draws)
        acfg = replace(acfg, vibration_velocity=sensors.vibration_velocity_rms(scn.environment.vibration_drilling,
                                                                              scn.environment.vibration_band))
    meas = aiding.make_measurements(ref, measured.imu.f_b, measured.mag, well_m, acfg, field_.declination,
                                    np.random.default_rng(s_aiding))
    k0 = int(round(scn.alignment_s * ref.rate_hz))
    x0 = initial_state(scn, ref, measured.imu, measured.mag, field_.declination, k0)
    timings["aiding and alignment"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    filt = (filters.UKF if filter_name == "ukf" else filters.EKF)(x0, scn.filter, **(filter_options or {}))
    filt.t = ref.t[k0]
    est = filters.run_filter(filt, measured.imu, meas, scn.plan.surface, k0, progress=progress)
    timings["filter"] = time.perf_counter() - t0
    err = metrics.navigation_errors(ref, est)
    return Result(scn, filter_name, seed, ref, measured, meas, est, err, metrics.rms(err), timings)


def monte_carlo(scn: Scenario, filter_name="ukf", seeds=range(1, 6)):
    """RMS table (one row per seed, :data:`mwd.metrics.RMS_COLUMNS`) of the same scenario run with several seeds.

    One seed's RMS is one draw of the sensor and aiding errors; this shows
    how far it moves from draw to draw.
    """
    import pandas as pd

    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds: give at least one seed")
    rows = {s: run(scn, filter_name, seed=s).rms for s in seeds}
    out = pd.DataFrame(rows).T
    out.index.name = "seed"
    return out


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
    import pandas as pd

    from . import attitude, strapdown, units

    terms = tuple(scn.terms if terms is None else terms)
    bad = [t for t in terms if t not in sensors.TERMS]
    if bad:
        raise ValueError(f"terms: unknown error term {bad[0]!r}")
    well_m = scn.plan.survey_m()
    ref = kinematics.reference_trajectory(well_m, scn.schedule, scn.plan.surface)
    ideal = imu.ideal_imu(ref)
    st = ref.stations
    stands = [int(j) for j in stands]
    if not stands or min(stands) < 0 or max(stands) >= len(st) - 1:
        raise ValueError(f"stands: {stands!r} must be station indices in [0, {len(st) - 2}]")
    windows = [(int(np.searchsorted(ref.t, st.t_end_s.iloc[j])), int(np.searchsorted(ref.t, st.t_start_s.iloc[j + 1])))
               for j in stands]
    ends = np.array([b for _, b in windows])
    i_t, a_t, t_t = attitude.inc_azi_tf_from_C_bn(ref.C_bn(ends))
    wrap = lambda x: units.wrap_pi(x) / DEG  # noqa: E731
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
