"""MEMS sensor error models for the drilling environment (thesis ch. 4, Table 5-1).

A :class:`SensorModel` (gyro and accelerometer triads plus a magnetometer)
and an :class:`Environment` (wellbore temperature, vibration, shocks) turn
error-free data (:mod:`mwd.imu`) into what a real unit would output:
:func:`corrupt`. Every error term can be switched on or off by name
(:data:`TERMS`) and draws from its own random stream, so a term can be
studied alone and switching one term never changes the draws of another.

The terms, applied to the mean rates ``omega`` (rad/s) and ``f`` (m/s^2) of
each sample interval:

====================  ==========================================================
``vibration``         real, zero-mean, band-limited specific force on the
                      accelerometers (drilling and stationary levels); on the
                      gyros the vibration-induced bias ``c_V V`` (eq. 4.9) and
                      the noise amplification ``(1 + n_V V)`` (eq. 4.10)
``shock``             pulses of given amplitude, axis and length (Case 5),
                      felt by the accelerometers, seen by the gyros through
                      the g-sensitivity, and a decaying bias transient after
                      each pulse
``scale_factor``      ``(1 + s + a sign(u)) u`` per axis: scale factor ``s`` and
                      asymmetry ``a``
``misalignment``      non-orthogonality of the triad: small off-diagonal terms
``bias``              turn-on bias, a random constant per run
``bias_instability``  first-order Gauss-Markov bias (in-run)
``random_walk``       rate random walk (gyro) / acceleration random walk (accel)
``noise``             angle and velocity random walk (white noise), per-sample
                      standard deviation ``N / sqrt(dt)``
``g_sensitivity``     gyro bias ``c_G f`` from the specific force along the axis
                      (eq. 4.8)
``temperature``       biases ``a dT + b dT^2 + c dT/dt`` with ``dT`` the
                      temperature above the calibration temperature (eqs.
                      4.6-4.7, design.md section 4) along the temperature
                      profile of eq. 4.1
``saturation``        the measurement range
``quantization``      output increments quantized to a least significant bit,
                      the remainder carried to the next sample
``mag``               magnetometer bias, scale factor, noise and the axial
                      drill-string interference
====================  ==========================================================

Units: SI inside (rad/s, m/s^2, nT, degC, s). Presets are YAML files in
``data/presets`` written in datasheet units (deg/h, deg/sqrt(h), mg,
ug/sqrt(Hz), ppm, degC) and converted by :func:`load_preset`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
import yaml
from scipy import signal

from . import _fast
from .imu import IMUData
from .kinematics import DRILLING, Reference
from .paths import DATA_DIR
from .units import DEG, G0, HOUR

#: names of the error terms, in the order they are applied; each has its own random stream
TERMS = ("vibration", "shock", "scale_factor", "misalignment", "bias", "bias_instability", "random_walk",
         "noise", "g_sensitivity", "temperature", "saturation", "quantization", "mag")

#: peak of the Allan deviation of a first-order Gauss-Markov process of unit
#: standard deviation, reached at an averaging time of 1.8927 correlation times
GM_ADEV_PEAK = 0.6173642830660973
#: the averaging time of that peak, in correlation times
GM_ADEV_PEAK_TAU = 1.8926704430299823


# --------------------------------------------------------------------------
# units at the preset edge
# --------------------------------------------------------------------------

_UNITS = {
    # angular rate
    "rad/s": 1.0, "deg/s": DEG, "deg/h": DEG / HOUR,
    # angle random walk (rad/sqrt(s)) and rate random walk (rad/s/sqrt(s))
    "deg/sqrt(h)": DEG / math.sqrt(HOUR), "rad/sqrt(s)": 1.0, "deg/s/sqrt(hz)": DEG,
    "deg/h/sqrt(hz)": DEG / HOUR, "deg/h/sqrt(h)": DEG / HOUR / math.sqrt(HOUR), "rad/s/sqrt(s)": 1.0,
    # acceleration
    "m/s^2": 1.0, "g": G0, "mg": 1e-3 * G0, "ug": 1e-6 * G0,
    # velocity random walk (m/s/sqrt(s) = m/s^2/sqrt(Hz)) and acceleration random walk
    "ug/sqrt(hz)": 1e-6 * G0, "mg/sqrt(hz)": 1e-3 * G0, "m/s/sqrt(h)": 1.0 / math.sqrt(HOUR),
    "m/s^2/sqrt(hz)": 1.0, "ug/sqrt(h)": 1e-6 * G0 / math.sqrt(HOUR), "m/s^2/sqrt(s)": 1.0,
    # dimensionless and angles
    "ppm": 1e-6, "%": 1e-2, "1": 1.0, "mrad": 1e-3, "rad": 1.0, "deg": DEG, "arcsec": DEG / 3600,
    # sensitivities
    "deg/h/g": DEG / HOUR / G0, "deg/s/g": DEG / G0, "deg/h/(m/s^2)": DEG / HOUR, "1/(m/s^2)": 1.0,
    "1/g": 1.0 / G0,
    # temperature coefficients
    "deg/h/degc": DEG / HOUR, "deg/h/degc^2": DEG / HOUR, "deg/h/(degc/s)": DEG / HOUR,
    "ug/degc": 1e-6 * G0, "ug/degc^2": 1e-6 * G0, "ug/(degc/s)": 1e-6 * G0, "mg/degc": 1e-3 * G0,
    "ppm/degc": 1e-6,
    # time, temperature, magnetic
    "s": 1.0, "min": 60.0, "h": HOUR, "degc": 1.0, "degc/m": 1.0, "nt": 1.0, "ut": 1e3, "hz": 1.0,
}

#: preset keys per section with the kind of unit they take
_TRIAD_KEYS = {
    "bias": "rate|accel", "scale_factor": "ratio", "sf_asymmetry": "ratio", "misalignment": "angle",
    "bias_instability": "rate|accel", "bias_correlation_time": "time", "random_walk": "rrw",
    "white_noise": "arw|vrw", "temp_linear": "tempco", "temp_quadratic": "tempco", "temp_rate": "tempco",
    "range": "rate|accel", "quantization": "incr", "g_sensitivity": "gsens", "vibration_bias": "gsens",
    "vibration_noise": "per_accel", "shock_bias": "gsens", "shock_time_constant": "time",
}
_MAG_KEYS = {"bias": "nt", "scale_factor": "ratio", "noise": "nt", "axial_interference": "nt"}
#: keys whose values are standard deviations (must not be negative)
_STD_KEYS = {"bias", "scale_factor", "sf_asymmetry", "misalignment", "bias_instability", "random_walk",
             "white_noise", "noise", "shock_bias"}


def parse_quantity(text, where: str) -> float:
    """SI value of a ``"<number> <unit>"`` string such as ``"4 deg/h"``; ValueError naming ``where``."""
    if isinstance(text, bool) or not isinstance(text, str):
        raise ValueError(f"{where}: {text!r} needs a unit, e.g. '4 deg/h' (numbers alone are not accepted)")
    m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*(.*?)\s*", text)
    if not m or not m.group(2):
        raise ValueError(f"{where}: {text!r} needs a number and a unit, e.g. '4 deg/h'")
    try:
        value = float(m.group(1))
    except ValueError:
        raise ValueError(f"{where}: {m.group(1)!r} is not a number") from None
    unit = m.group(2).replace(" ", "").replace("°c", "degc").replace("°C", "degc").replace("µ", "u").lower()
    unit = unit.replace("°", "deg").replace("√", "sqrt")
    if unit not in _UNITS:
        raise ValueError(f"{where}: unknown unit {m.group(2)!r} in {text!r}")
    if not math.isfinite(value):
        raise ValueError(f"{where}: {text!r} is not finite")
    return value * _UNITS[unit]


# --------------------------------------------------------------------------
# models
# --------------------------------------------------------------------------

def _check_finite_and_stds(obj):
    """Every field finite; the standard deviations (:data:`_STD_KEYS`) not negative."""
    for f in fields(obj):
        v = getattr(obj, f.name)
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise ValueError(f"{f.name}: {v!r} is not a finite number")
        if f.name in _STD_KEYS and v < 0:
            raise ValueError(f"{f.name}: a standard deviation cannot be negative, got {v!r}")


@dataclass(frozen=True)
class TriadErrors:
    """Error parameters of one triad (gyros or accelerometers), SI units.

    Standard deviations (``bias``, ``scale_factor``, ``sf_asymmetry``,
    ``misalignment``, ``random_walk``, ``white_noise``, ``shock_bias``) set
    the size of random draws; ``bias_instability`` is the peak of the Allan
    deviation of the Gauss-Markov bias (its standard deviation is
    ``bias_instability / GM_ADEV_PEAK``) with correlation time
    ``bias_correlation_time``. Rates are rad/s for gyros and m/s^2 for
    accelerometers; ``white_noise`` is the angle or velocity random walk
    (rad/sqrt(s) or m/s/sqrt(s)); ``random_walk`` in rad/s/sqrt(s) or
    m/s^2/sqrt(s); temperature coefficients per degC, degC^2 and degC/s;
    ``g_sensitivity`` and ``vibration_bias`` per m/s^2 (gyros only);
    ``vibration_noise`` is ``n_V`` of eq. 4.10 (per m/s^2); ``range`` is the
    measurement range (0: unlimited) and ``quantization`` the increment's
    least significant bit (rad or m/s; 0: none); ``shock_bias`` is the
    bias shift per m/s^2 of shock peak, decaying with
    ``shock_time_constant``.
    """

    bias: float = 0.0
    scale_factor: float = 0.0
    sf_asymmetry: float = 0.0
    misalignment: float = 0.0
    bias_instability: float = 0.0
    bias_correlation_time: float = 100.0
    random_walk: float = 0.0
    white_noise: float = 0.0
    temp_linear: float = 0.0
    temp_quadratic: float = 0.0
    temp_rate: float = 0.0
    range: float = 0.0
    quantization: float = 0.0
    g_sensitivity: float = 0.0
    vibration_bias: float = 0.0
    vibration_noise: float = 0.0
    shock_bias: float = 0.0
    shock_time_constant: float = 30.0

    def __post_init__(self):
        _check_finite_and_stds(self)
        for name in ("bias_correlation_time", "shock_time_constant"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}: must be positive, got {getattr(self, name)!r}")
        if self.range < 0 or self.quantization < 0:
            raise ValueError("range, quantization: must not be negative")


@dataclass(frozen=True)
class MagnetometerErrors:
    """Magnetometer errors (nT, ratio): bias and scale factor (std), white noise per sample (std),
    and the axial drill-string interference added along the tool axis (+y), a fixed value."""

    bias: float = 0.0
    scale_factor: float = 0.0
    noise: float = 0.0
    axial_interference: float = 0.0

    def __post_init__(self):
        _check_finite_and_stds(self)


@dataclass(frozen=True)
class SensorModel:
    """A unit's errors: gyro and accelerometer triads and a magnetometer."""

    name: str = "error-free"
    gyro: TriadErrors = field(default_factory=TriadErrors)
    accel: TriadErrors = field(default_factory=TriadErrors)
    mag: MagnetometerErrors = field(default_factory=MagnetometerErrors)
    source: str = ""


@dataclass(frozen=True)
class Shock:
    """A train of shock pulses on one body axis.

    ``start`` (s) is the first pulse; ``count`` pulses every ``interval`` s;
    each a full-cycle sine of ``peak`` m/s^2 lasting ``duration`` s (zero net
    velocity change: the tool is jolted, not launched), on ``axis`` 0, 1, 2
    (x, y, z).
    """

    start: float
    peak: float
    axis: int
    duration: float = 0.1
    count: int = 1
    interval: float = 1.0

    def __post_init__(self):
        if self.axis not in (0, 1, 2):
            raise ValueError(f"axis: {self.axis!r} must be 0, 1 or 2 (x, y, z)")
        for name in ("duration", "interval"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be positive, got {getattr(self, name)!r}")
        if self.count < 1:
            raise ValueError(f"count: must be at least 1, got {self.count!r}")
        if not (math.isfinite(self.start) and math.isfinite(self.peak) and self.peak >= 0):
            raise ValueError(f"start, peak: {self.start!r}, {self.peak!r} must be finite, peak non-negative")


@dataclass(frozen=True)
class Environment:
    """Downhole environment along a run.

    Temperature (thesis eq. 4.1, read as ``T = T_surface + C_T1 TVD + C_T2
    dTVD``): a geothermal gradient ``gradient`` (degC/m) with TVD plus a
    drilling-induced term ``drilling_heating`` (degC per metre of TVD drilled
    recently, ``dTVD`` the TVD drilled, forgotten with time constant
    ``heating_time_constant``). Sensor temperature biases are taken from
    ``calibration_temperature``.

    Vibration: RMS specific force per axis while drilling at full speed
    (scaled with the speed) and while stationary (m/s^2), band-limited to
    ``vibration_band`` (Hz).
    """

    surface_temperature: float = 10.0
    gradient: float = 0.03
    drilling_heating: float = 0.05
    heating_time_constant: float = 1800.0
    calibration_temperature: float = 25.0
    vibration_drilling: float = 2.0
    vibration_stationary: float = 0.05
    vibration_band: tuple = (2.0, 20.0)
    shocks: tuple = ()


# --------------------------------------------------------------------------
# presets
# --------------------------------------------------------------------------

PRESET_DIR = DATA_DIR / "presets"


def _triad_from_dict(d, where):
    if not isinstance(d, dict):
        raise ValueError(f"{where}: must be a mapping of error terms")
    kw = {}
    for key, text in d.items():
        if key not in _TRIAD_KEYS:
            raise ValueError(f"{where}.{key}: unknown key (known: {', '.join(sorted(_TRIAD_KEYS))})")
        kw[key] = parse_quantity(text, f"{where}.{key}")
        if key in _STD_KEYS and kw[key] < 0:
            raise ValueError(f"{where}.{key}: a standard deviation cannot be negative, got {text!r}")
    return TriadErrors(**kw)


def preset_from_dict(d, source="preset") -> SensorModel:
    """A :class:`SensorModel` from a preset mapping in datasheet units (see ``data/presets``)."""
    if not isinstance(d, dict):
        raise ValueError(f"{source}: a preset must be a mapping")
    allowed = {"name", "source", "gyro", "accel", "mag"}
    for key in d:
        if key not in allowed:
            raise ValueError(f"{source}: {key}: unknown key (known: {', '.join(sorted(allowed))})")
    gyro = _triad_from_dict(d.get("gyro", {}), f"{source}: gyro")
    accel = _triad_from_dict(d.get("accel", {}), f"{source}: accel")
    mag_kw = {}
    for key, text in (d.get("mag") or {}).items():
        if key not in _MAG_KEYS:
            raise ValueError(f"{source}: mag.{key}: unknown key (known: {', '.join(sorted(_MAG_KEYS))})")
        mag_kw[key] = parse_quantity(text, f"{source}: mag.{key}")
        if key in _STD_KEYS and mag_kw[key] < 0:
            raise ValueError(f"{source}: mag.{key}: a standard deviation cannot be negative, got {text!r}")
    return SensorModel(str(d.get("name", source)), gyro, accel, MagnetometerErrors(**mag_kw), str(d.get("source", "")))


def load_preset(name_or_path) -> SensorModel:
    """Load a preset by name (a file in ``data/presets``) or path."""
    p = Path(name_or_path)
    if not p.suffix:
        p = PRESET_DIR / f"{name_or_path}.yaml"
    try:
        d = yaml.safe_load(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        known = ", ".join(sorted(q.stem for q in PRESET_DIR.glob("*.yaml")))
        raise ValueError(f"preset: {name_or_path!r} not found (presets: {known})") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"{p}: not valid YAML ({str(exc).splitlines()[0]})") from None
    return preset_from_dict(d, source=str(p))


def preset_names():
    """Names of the presets shipped in ``data/presets``."""
    return sorted(q.stem for q in PRESET_DIR.glob("*.yaml"))


# --------------------------------------------------------------------------
# environment along a run
# --------------------------------------------------------------------------

def temperature_profile(ref: Reference, env: Environment):
    """Sensor temperature (degC) and its rate (degC/s) at every reference sample (eq. 4.1)."""
    tvd = ref.pos_w[:, 2]
    dt = ref.dt
    # drilled TVD "remembered" with a time constant: a first-order low-pass of the TVD rate
    rate = np.gradient(tvd, dt)
    a = math.exp(-dt / env.heating_time_constant)
    recent = signal.lfilter([dt], [1.0, -a], rate)
    T = env.surface_temperature + env.gradient * tvd + env.drilling_heating * recent
    return T, np.gradient(T, dt)


def vibration_level(ref: Reference, env: Environment):
    """Vibration RMS per axis (m/s^2) at every sample: the drilling level scaled by speed, else stationary."""
    speed = ref.schedule.speed if ref.schedule is not None else max(float(ref.md_rate.max()), 1e-9)
    drilling = (ref.mode == DRILLING)
    frac = np.clip(ref.md_rate / speed, 0.0, 1.0)
    return np.where(drilling, np.maximum(env.vibration_drilling * frac, env.vibration_stationary),
                    env.vibration_stationary)


def shock_force(t, shocks, n):
    """Specific force of the shock pulses, ``(n, 3)`` (m/s^2), at sample-interval mid-times ``t``."""
    out = np.zeros((n, 3))
    for s in shocks:
        for k in range(s.count):
            t0 = s.start + k * s.interval
            i0, i1 = np.searchsorted(t, [t0, t0 + s.duration])
            if i1 > i0:
                out[i0:i1, s.axis] += s.peak * np.sin(2 * np.pi * (t[i0:i1] - t0) / s.duration)
    return out


def _shock_events(shocks):
    return [(s.start + k * s.interval, s.peak) for s in shocks for k in range(s.count)]


# --------------------------------------------------------------------------
# corrupting the data
# --------------------------------------------------------------------------

@dataclass
class Measured:
    """What the unit outputs: IMU increments, magnetometer readings and the draws that made them."""

    imu: IMUData
    mag: np.ndarray | None
    temperature: np.ndarray
    vibration: np.ndarray
    constants: dict
    terms: tuple


def _streams(seed):
    # a SeedSequence is copied with its spawn key (which keeps it apart from its siblings); the copy
    # keeps repeated calls with the same object identical (spawning advances the original)
    if isinstance(seed, np.random.SeedSequence):
        ss = np.random.SeedSequence(seed.entropy, spawn_key=seed.spawn_key, pool_size=seed.pool_size)
    else:
        ss = np.random.SeedSequence(seed)
    return {name: np.random.default_rng(child) for name, child in zip(TERMS, ss.spawn(len(TERMS)))}


def _triad_errors(u, dt, p: TriadErrors, rng_of, on, n, T, Tdot, V, is_gyro, f_felt, t_mid, shocks, consts, tag):
    """One triad's errors on mean rates ``u`` (n, 3), in the order of TERMS; returns the increments.

    The random draws are made here, each term from its own stream; the
    per-sample arithmetic runs in one compiled pass (:func:`mwd._fast.triad_compose`).
    """
    zero3 = np.zeros(3)
    s = a = zero3
    if on("scale_factor") and (p.scale_factor or p.sf_asymmetry):
        r = rng_of("scale_factor")
        s = r.normal(0.0, p.scale_factor, 3)
        a = r.normal(0.0, p.sf_asymmetry, 3)
        consts[f"{tag}_scale_factor"], consts[f"{tag}_sf_asymmetry"] = s, a
    M = np.zeros((3, 3))
    if on("misalignment") and p.misalignment:
        M = rng_of("misalignment").normal(0.0, p.misalignment, (3, 3))
        np.fill_diagonal(M, 0.0)
        consts[f"{tag}_misalignment"] = M
    b0 = zero3
    if on("bias") and p.bias:
        b0 = rng_of("bias").normal(0.0, p.bias, 3)
        consts[f"{tag}_bias"] = b0
    extra = None  # time-varying biases that are not a function of the sample's own inputs

    def add(x):
        nonlocal extra
        extra = x if extra is None else extra + x

    if on("bias_instability") and p.bias_instability:
        sigma = p.bias_instability / GM_ADEV_PEAK
        c = math.exp(-dt / p.bias_correlation_time)
        w = rng_of("bias_instability").normal(0.0, sigma * math.sqrt(1 - c * c), (n, 3))
        w[0] = rng_of("bias_instability").normal(0.0, sigma, 3)  # start in steady state
        add(signal.lfilter([1.0], [1.0, -c], w, axis=0))
    if on("random_walk") and p.random_walk:
        add(np.cumsum(rng_of("random_walk").normal(0.0, p.random_walk * math.sqrt(dt), (n, 3)), axis=0))
    temp = np.zeros(3)
    t_signs = zero3
    if on("temperature") and (p.temp_linear or p.temp_quadratic or p.temp_rate):
        t_signs = rng_of("temperature").choice([-1.0, 1.0], 3)
        consts[f"{tag}_temperature_signs"] = t_signs
        temp = np.array([p.temp_linear, p.temp_quadratic, p.temp_rate])  # eqs. 4.6-4.7, from the calibration T
    g_sens = p.g_sensitivity if (is_gyro and on("g_sensitivity")) else 0.0  # eq. 4.8
    vib_bias, v_signs = 0.0, zero3
    if is_gyro and on("vibration") and p.vibration_bias:
        v_signs = rng_of("vibration").choice([-1.0, 1.0], 3)
        consts[f"{tag}_vibration_signs"] = v_signs
        vib_bias = p.vibration_bias  # eq. 4.9
    if on("shock") and p.shock_bias and shocks:
        r = rng_of("shock")
        shock = np.zeros((n, 3))
        for t0, peak in _shock_events(shocks):
            k0 = np.searchsorted(t_mid, t0)
            if k0 >= n:
                continue
            step = r.normal(0.0, p.shock_bias * peak, 3)
            k1 = min(n, k0 + int(40 * p.shock_time_constant / dt) + 1)  # e^-40: nothing left after
            tau = t_mid[k0:k1] - t_mid[k0]
            shock[k0:k1] += step * np.exp(-tau / p.shock_time_constant)[:, None]
        add(shock)
    noise, noise_scale, vib_noise = None, 0.0, 0.0
    if on("noise") and p.white_noise:
        noise_scale = p.white_noise / math.sqrt(dt)
        if is_gyro and on("vibration") and p.vibration_noise:
            vib_noise = p.vibration_noise  # eq. 4.10
        noise = rng_of("noise").normal(0.0, 1.0, (n, 3))
    rng_limit = p.range if (on("saturation") and p.range) else math.inf
    empty = np.zeros((0, 3))
    incr = _fast.triad_compose(np.ascontiguousarray(u), np.ascontiguousarray(f_felt), T, Tdot, V, s, a, M, b0,
                               temp, t_signs, g_sens, vib_bias, v_signs,
                               empty if extra is None else extra, empty if noise is None else noise,
                               noise_scale, vib_noise, rng_limit, dt)
    if on("quantization") and p.quantization:
        cum = np.cumsum(incr, axis=0)
        q = np.round(cum / p.quantization) * p.quantization
        incr = np.diff(q, axis=0, prepend=0.0)
    return incr


def corrupt(ideal: IMUData, ref: Reference, model: SensorModel, env: Environment = Environment(), seed=0,
            terms=TERMS, mag_ideal=None) -> Measured:
    """Measured IMU (and magnetometer) data: ``ideal`` plus the errors of ``model`` in ``env``.

    Parameters
    ----------
    ideal : IMUData
        Error-free increments (:func:`mwd.imu.ideal_imu`) of ``ref``.
    ref : Reference
        The run (temperature from its TVD, vibration from its drilling mode).
    model : SensorModel
    env : Environment
    seed : int or SeedSequence
        Seed of the run; each term draws from its own child stream.
    terms : iterable of str
        The terms to apply (names in :data:`TERMS`); the rest are off.
    mag_ideal : (n + 1, 3), optional
        Error-free magnetometer readings at the reference samples (nT).
    """
    terms = tuple(terms)
    unknown = [t for t in terms if t not in TERMS]
    if unknown:
        raise ValueError(f"terms: unknown error term {unknown[0]!r} (known: {', '.join(TERMS)})")
    if len(ideal) != len(ref) - 1:
        raise ValueError(f"ideal: {len(ideal)} samples do not match the reference's {len(ref)} epochs")
    rngs = _streams(seed)
    on = terms.__contains__
    n, dt = len(ideal), ideal.dt
    t_mid = ideal.t - 0.5 * dt
    T_ref, Tdot_ref = temperature_profile(ref, env)
    T = 0.5 * (T_ref[1:] + T_ref[:-1]) - env.calibration_temperature
    Tdot = 0.5 * (Tdot_ref[1:] + Tdot_ref[:-1])
    V = vibration_level(ref, env)[1:]
    omega = ideal.omega_ib_b
    f = ideal.f_b
    if on("vibration") and (env.vibration_drilling or env.vibration_stationary):
        lo, hi = env.vibration_band
        nyq = 0.5 / dt
        if not (0 < lo < hi < nyq):
            raise ValueError(f"vibration_band: {env.vibration_band!r} must lie inside (0, {nyq:g}) Hz")
        sos = signal.butter(4, [lo / nyq, hi / nyq], btype="bandpass", output="sos")
        raw = signal.sosfilt(sos, rngs["vibration"].normal(0.0, 1.0, (n, 3)), axis=0)
        imp = signal.sosfilt(sos, np.r_[1.0, np.zeros(4095)])
        raw /= math.sqrt(np.sum(imp ** 2))  # unit RMS
        f = f + raw * V[:, None]
    if on("shock") and env.shocks:
        f = f + shock_force(t_mid, env.shocks, n)
    consts = {}
    gyro = _triad_errors(omega, dt, model.gyro, rngs.__getitem__, on, n, T, Tdot, V, True, f, t_mid,
                         env.shocks if on("shock") else (), consts, "gyro")
    accel = _triad_errors(f, dt, model.accel, rngs.__getitem__, on, n, T, Tdot, V, False, f, t_mid,
                          env.shocks if on("shock") else (), consts, "accel")
    mag = None
    if mag_ideal is not None:
        mag = np.array(mag_ideal, dtype=float, copy=True)
        if mag.shape != (len(ref), 3):
            raise ValueError(f"mag_ideal: shape {mag.shape} does not match the reference ({len(ref)}, 3)")
        if on("mag"):
            p, r = model.mag, rngs["mag"]
            s = r.normal(0.0, p.scale_factor, 3)
            b = r.normal(0.0, p.bias, 3)
            consts["mag_scale_factor"], consts["mag_bias"] = s, b
            mag = mag * (1.0 + s) + b + [0.0, p.axial_interference, 0.0]
            if p.noise:
                mag += r.normal(0.0, p.noise, mag.shape)
    return Measured(IMUData(ideal.t.copy(), gyro, accel, dt), mag, T_ref, vibration_level(ref, env), consts, terms)



# --------------------------------------------------------------------------
# Allan deviation
# --------------------------------------------------------------------------

def gm_allan_deviation(tau, sigma, corr_time):
    """Allan deviation of a first-order Gauss-Markov process of std ``sigma`` and correlation time ``corr_time``.

    ``sigma_A^2 = sigma^2 / x^2 (2x - 3 + 4 e^-x - e^-2x)`` with ``x = tau / corr_time``; it peaks at
    :data:`GM_ADEV_PEAK` ``sigma`` for ``x =`` :data:`GM_ADEV_PEAK_TAU`.
    """
    x = np.asarray(tau, dtype=float) / corr_time
    xs = np.maximum(x, 1e-2)
    exact = (2 * xs - 3 + 4 * np.exp(-xs) - np.exp(-2 * xs)) / xs**2
    series = 2.0 / 3.0 * x - 0.5 * x**2 + 7.0 / 30.0 * x**3  # the exact form cancels for small x
    return sigma * np.sqrt(np.where(x < 1e-2, series, exact))


def allan_deviation(rate_data, rate_hz, tau_max=None, n_taus=40):
    """Overlapping Allan deviation (allantools) of rate samples ``(n,)`` at ``n_taus`` log-spaced taus."""
    import allantools

    rate_data = np.asarray(rate_data, dtype=float)
    tau_max = rate_data.size / rate_hz / 5 if tau_max is None else tau_max
    taus = np.logspace(math.log10(1.0 / rate_hz), math.log10(tau_max), n_taus)
    t, adev, _, _ = allantools.oadev(rate_data, rate=rate_hz, data_type="freq", taus=taus)
    return np.asarray(t), np.asarray(adev)


def fit_allan(taus, adev):
    """Fit white noise plus a Gauss-Markov bias to an Allan deviation curve.

    Returns ``(white, bias_instability, corr_time)``: the white-noise density
    (ARW or VRW, the curve's value at 1 s), the Gauss-Markov hump's peak
    (the bias instability as this module defines it) and its correlation time.
    A least-squares fit in log space of ``N^2 / tau + GM(tau)^2``.
    """
    from scipy.optimize import curve_fit

    taus, adev = np.asarray(taus, float), np.asarray(adev, float)

    def model(t, N, s, tc):
        return 0.5 * np.log(N**2 / t + gm_allan_deviation(t, s, tc) ** 2)

    p0 = [adev[0] * math.sqrt(taus[0]), adev.min(), taus[np.argmin(adev)] / 2]
    (N, s, tc), _ = curve_fit(model, taus, np.log(adev), p0=p0, bounds=([0, 0, taus[0]], [np.inf, np.inf, 1e6]))
    return N, GM_ADEV_PEAK * s, tc


def vibration_velocity_rms(level, band):
    """RMS velocity (m/s) of band-limited vibration of RMS ``level`` (m/s^2) with a flat spectrum over ``band`` (Hz).

    ``v_rms = level / (2 pi) sqrt((1/f1 - 1/f2) / (f2 - f1))``: the velocity
    the INS integrates from real vibration and that depth-based aiding never
    sees, so it belongs in the aiding's measurement noise.
    """
    f1, f2 = band
    return level / (2 * math.pi) * math.sqrt((1.0 / f1 - 1.0 / f2) / (f2 - f1))
