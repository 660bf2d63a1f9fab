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
                      4.6-4.7) along the temperature profile of eq. 4.1
``saturation``        the measurement range
``quantization``      output increments quantized to a least significant bit,
                      the remainder carried to the next sample
``mag``               magnetometer bias, scale factor, noise and the axial
                      drill-string interference
====================  ==========================================================

Units: SI inside (rad/s, m/s^2, nT, degC, s). Presets are YAML files in
``data/presets`` written in datasheet units (deg/h, deg/sqrt(h), mg,
ug/sqrt(Hz), ppm, degC), read by :func:`load_preset` with
:mod:`mwd.config` and converted by :func:`mwd.quantities.parse_quantity`.
The Allan-deviation characterization is :mod:`mwd.allan`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from . import _signal as signal  # scipy.signal's lfilter, sosfilt and butter, bit for bit, without its import
from ._kernels.sensors import triad_compose
from .allan import GM_ADEV_PEAK
from .config import Node, read_yaml
from .imu import IMUData
from .kinematics import DRILLING, Reference
from .paths import DATA_DIR
from .quantities import parse_quantity

#: names of the error terms, in the order they are applied; each has its own random stream
TERMS = ("vibration", "shock", "scale_factor", "misalignment", "bias", "bias_instability", "random_walk",
         "noise", "g_sensitivity", "temperature", "saturation", "quantization", "mag")

# --------------------------------------------------------------------------
# preset keys and the kind of unit each takes (see mwd.quantities)
# --------------------------------------------------------------------------

#: per triad, preset key -> kind of unit (:data:`mwd.quantities.UNITS`)
PRESET_KEYS = {
    "gyro": {
        "bias": "angular rate", "scale_factor": "ratio", "sf_asymmetry": "ratio", "misalignment": "angle",
        "bias_instability": "angular rate", "bias_correlation_time": "time", "random_walk": "rate random walk",
        "white_noise": "angle random walk", "temp_linear": "angular rate per degC",
        "temp_quadratic": "angular rate per degC^2", "temp_rate": "angular rate per degC/s", "range": "angular rate",
        "quantization": "angle", "g_sensitivity": "angular rate per acceleration",
        "vibration_bias": "angular rate per acceleration", "vibration_noise": "per acceleration",
        "shock_bias": "angular rate per acceleration", "shock_time_constant": "time",
    },
    "accel": {
        "bias": "acceleration", "scale_factor": "ratio", "sf_asymmetry": "ratio", "misalignment": "angle",
        "bias_instability": "acceleration", "bias_correlation_time": "time", "random_walk": "acceleration random walk",
        "white_noise": "velocity random walk", "temp_linear": "acceleration per degC",
        "temp_quadratic": "acceleration per degC^2", "temp_rate": "acceleration per degC/s", "range": "acceleration",
        "quantization": "velocity", "shock_bias": "ratio", "shock_time_constant": "time",
    },
    "mag": {"bias": "magnetic flux density", "scale_factor": "ratio", "noise": "magnetic flux density",
            "axial_interference": "magnetic flux density"},
}
#: keys whose values are standard deviations (must not be negative)
_STD_KEYS = {"bias", "scale_factor", "sf_asymmetry", "misalignment", "bias_instability", "random_walk",
             "white_noise", "noise", "shock_bias"}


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
        if isinstance(self.count, bool) or not isinstance(self.count, (int, np.integer)) or self.count < 1:
            raise ValueError(f"count: must be a whole number, at least 1, got {self.count!r}")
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

    def __post_init__(self):
        for name in ("surface_temperature", "gradient", "drilling_heating", "calibration_temperature"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name}: must be a finite number, got {getattr(self, name)!r}")
        if not (math.isfinite(self.heating_time_constant) and self.heating_time_constant > 0):
            raise ValueError(f"heating_time_constant: must be positive, got {self.heating_time_constant!r}")
        for name in ("vibration_drilling", "vibration_stationary"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: an RMS level must be a finite number, not negative, got {v!r}")
        lo, hi = self.vibration_band
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise ValueError(f"vibration_band: {self.vibration_band!r} must be (low, high) Hz with 0 < low < high")


# --------------------------------------------------------------------------
# presets
# --------------------------------------------------------------------------

def _section_errors(node, cls):
    """The error dataclass ``cls`` of one preset section (``gyro``, ``accel``, ``mag``) in SI units."""
    kinds = PRESET_KEYS[node.path]
    node.mapping(kinds, what="a mapping of error terms")
    kw = {}
    for key in node.keys():
        n = node[key]
        kw[key] = parse_quantity(n.value, n.where, kinds[key])
        if key in _STD_KEYS and kw[key] < 0:
            n.fail(f"a standard deviation cannot be negative, got {n.value!r}")
    with node.reported():
        return cls(**kw)


def preset_from_dict(d, source="preset") -> SensorModel:
    """A :class:`SensorModel` from a preset mapping in datasheet units (see ``data/presets``).

    Keys: ``name``, ``source`` (text) and the sections ``gyro``, ``accel``
    and ``mag``, each a mapping of error terms (:data:`PRESET_KEYS`) to
    ``"<number> <unit>"`` text whose unit must be of the key's kind
    (:mod:`mwd.quantities`). ValueError ``"<source>: <section>.<key>: ..."``.
    """
    root = Node(d, source).mapping(("name", "source", "gyro", "accel", "mag"), what="a mapping (a sensor preset)")
    return SensorModel(root["name"].text(str(source)), _section_errors(root["gyro"], TriadErrors),
                       _section_errors(root["accel"], TriadErrors), _section_errors(root["mag"], MagnetometerErrors),
                       root["source"].text(""))


def load_preset(name_or_path) -> SensorModel:
    """Load a preset by name (a file ``presets/<name>.yaml`` of :data:`mwd.paths.DATA_DIR`) or by path.

    ValueError naming the file for a file that cannot be read or parsed,
    and listing the presets for an unknown name.
    """
    p = Path(name_or_path)
    if not p.suffix:
        folder = DATA_DIR / "presets"
        p = folder / f"{name_or_path}.yaml"
        if not p.is_file():
            known = ", ".join(sorted(q.stem for q in folder.glob("*.yaml")))
            raise ValueError(f"preset: {str(name_or_path)!r} not found (presets: {known})")
    return preset_from_dict(read_yaml(p, "preset"), source=str(p))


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
    #: ENU velocity (m/s) of the tool's vibration at each reference sample (n + 1 rows), zero at the first: the
    #: integral of the real vibration specific force, which the reference path (the mean motion) leaves out;
    #: None without vibration, or where :func:`corrupt` was told not to compute it (a scenario whose errors are
    #: taken against the mean path, :func:`mwd.scenarios.run`)
    vibration_velocity: np.ndarray | None = None


def _streams(seed):
    # a SeedSequence is copied with its spawn key (which keeps it apart from its siblings); the copy
    # keeps repeated calls with the same object identical (spawning advances the original)
    if isinstance(seed, np.random.SeedSequence):
        ss = np.random.SeedSequence(seed.entropy, spawn_key=seed.spawn_key, pool_size=seed.pool_size)
    else:
        ss = np.random.SeedSequence(seed)
    return {name: np.random.default_rng(child) for name, child in zip(TERMS, ss.spawn(len(TERMS)))}


def _triad_errors(u, dt, p: TriadErrors, rng_of, on, n, T, Tdot, V, is_gyro, f_felt, t_mid, shocks, consts, tag):
    """One triad's errors on mean rates ``u`` (n, 3), in the order of TERMS; returns the increments (in ``u``'s
    array when it is contiguous: the caller's own).

    The random draws are made here, each term from its own stream; the
    per-sample arithmetic runs in one compiled pass (:func:`mwd._kernels.sensors.triad_compose`).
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
        if extra is None:
            extra = x
        else:
            extra += x  # in place: the same sum without another (n, 3) array

    if on("bias_instability") and p.bias_instability:
        sigma = p.bias_instability / GM_ADEV_PEAK
        c = math.exp(-dt / p.bias_correlation_time)
        w = rng_of("bias_instability").normal(0.0, sigma * math.sqrt(1 - c * c), (n, 3))
        w[0] = rng_of("bias_instability").normal(0.0, sigma, 3)  # start in steady state
        add(signal.lfilter([1.0], [1.0, -c], w, axis=0))
        del w
    if on("random_walk") and p.random_walk:
        w = rng_of("random_walk").normal(0.0, p.random_walk * math.sqrt(dt), (n, 3))
        add(np.cumsum(w, axis=0, out=w))
        del w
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
    u = np.ascontiguousarray(u)
    f_felt = u if f_felt is u else np.ascontiguousarray(f_felt)
    incr = triad_compose(u, f_felt, T, Tdot, V, s, a, M, b0, temp, t_signs, g_sens, vib_bias, v_signs,
                         empty if extra is None else extra, empty if noise is None else noise,
                         noise_scale, vib_noise, rng_limit, dt, u)  # over u: the caller's own array
    del extra, noise
    if on("quantization") and p.quantization:
        # np.diff(round(cumsum(incr) / quantum) * quantum, prepend=0), in place but for the difference
        q = np.cumsum(incr, axis=0, out=incr)
        np.divide(q, p.quantization, out=q)
        np.round(q, out=q)
        np.multiply(q, p.quantization, out=q)
        incr = np.empty_like(q)
        incr[0] = q[0]
        np.subtract(q[1:], q[:-1], out=incr[1:])
    return incr


def corrupt(ideal: IMUData, ref: Reference, model: SensorModel, env: Environment = Environment(), seed=0,
            terms=TERMS, mag_ideal=None, interference=None, overwrite=False, with_vibration_velocity=True) -> Measured:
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
    interference : mwd.interference.Interference, optional
        Drill-string interference added to the magnetometer readings (body
        axes, the BHA in the hole at each sample); it draws nothing.
    overwrite : bool
        Let the measured data take the place of ``ideal``'s increments and of
        ``mag_ideal`` (their arrays are overwritten; the caller drops them):
        the same results with some 70 bytes a sample less memory.
    with_vibration_velocity : bool
        Compute :attr:`Measured.vibration_velocity` (24 bytes a sample); False
        leaves it None (nothing else changes: it draws nothing).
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
    shocks = env.shocks if on("shock") else ()
    t_mid = ideal.t - 0.5 * dt if shocks else None
    T_ref, Tdot_ref = temperature_profile(ref, env)
    T = 0.5 * (T_ref[1:] + T_ref[:-1]) - env.calibration_temperature
    Tdot = 0.5 * (Tdot_ref[1:] + Tdot_ref[:-1])
    del Tdot_ref
    V_ref = vibration_level(ref, env)
    V = V_ref[1:]
    # the mean rates are new arrays (or, with overwrite, ideal's own); the triads' increments are written
    # over them
    omega = np.divide(ideal.dtheta, dt, out=ideal.dtheta) if overwrite else ideal.omega_ib_b
    f = np.divide(ideal.dv, dt, out=ideal.dv) if overwrite else ideal.f_b
    vib_velocity = None
    if on("vibration") and (env.vibration_drilling or env.vibration_stationary):
        lo, hi = env.vibration_band
        nyq = 0.5 / dt
        if not (0 < lo < hi < nyq):
            raise ValueError(f"vibration_band: {env.vibration_band!r} must lie inside (0, {nyq:g}) Hz")
        sos = signal.butter(4, [lo / nyq, hi / nyq], btype="bandpass", output="sos")
        raw = signal.sosfilt(sos, rngs["vibration"].normal(0.0, 1.0, (n, 3)), axis=0)
        imp = signal.sosfilt(sos, np.r_[1.0, np.zeros(4095)])
        raw /= math.sqrt(np.sum(imp ** 2))  # unit RMS
        f_vib = np.multiply(raw, V[:, None], out=raw)
        f += f_vib  # f is a new array (IMUData.f_b), not the ideal's
        vib_velocity = vibration_velocity(ref, f_vib, dt) if with_vibration_velocity else None
        del raw, f_vib
    if on("shock") and env.shocks:
        f += shock_force(t_mid, env.shocks, n)
    consts = {}
    gyro = _triad_errors(omega, dt, model.gyro, rngs.__getitem__, on, n, T, Tdot, V, True, f, t_mid,
                         shocks, consts, "gyro")
    del omega
    accel = _triad_errors(f, dt, model.accel, rngs.__getitem__, on, n, T, Tdot, V, False, f, t_mid,
                          shocks, consts, "accel")
    del f, T, Tdot, V, t_mid  # what follows keeps the (n, 3) arrays it returns only
    mag = None
    if mag_ideal is not None:
        mag = mag_ideal if overwrite and isinstance(mag_ideal, np.ndarray) and mag_ideal.dtype == float else \
            np.array(mag_ideal, dtype=float, copy=True)
        if mag.shape != (len(ref), 3):
            raise ValueError(f"mag_ideal: shape {mag.shape} does not match the reference ({len(ref)}, 3)")
        if on("mag"):
            p, r = model.mag, rngs["mag"]
            s = r.normal(0.0, p.scale_factor, 3)
            b = r.normal(0.0, p.bias, 3)
            consts["mag_scale_factor"], consts["mag_bias"] = s, b
            mag *= 1.0 + s  # in place, in the order of mag * (1 + s) + b + interference
            mag += b
            mag += [0.0, p.axial_interference, 0.0]
            if p.noise:
                mag += r.normal(0.0, p.noise, mag.shape)
        if interference is not None:
            mag += interference.field_b(ref.t)
    return Measured(IMUData(ideal.t, gyro, accel, dt), mag, T_ref, V_ref, consts, terms,
                    vib_velocity)


def vibration_velocity(ref: Reference, f_vib, dt, sos=None, chunk=200_000):
    """ENU velocity of the tool's vibration: the real vibration specific force integrated over time.

    The vibration is a motion of the tool about the mean path that the
    reference describes, inside the vibration band. The strapdown solution
    integrates it as it integrates any specific force; the depth-based
    measurements do not see it. Where the vibration level changes (drilling
    starts or stops) the integral of the band-limited force keeps a slowly
    varying remainder that is no vibration; with ``sos`` (the band's filter)
    the integral is filtered forward and backward by it, which keeps the
    motion in the band and leaves the remainder to the errors.

    Parameters
    ----------
    ref : Reference
        The mean motion, ``n + 1`` samples.
    f_vib : (n, 3) array
        Vibration specific force in body axes over each sample interval (m/s^2).
    dt : float
        Sample interval (s).
    sos : array, optional
        Second-order sections of the vibration band's filter (``scipy.signal.butter``).

    Returns
    -------
    (n + 1, 3) array
        ``v_k = sum_{j<k} C_bn(j + 1) f_vib_j dt`` (m/s), zero at the first sample
        (then band-filtered where ``sos`` is given).
    """
    f_vib = np.asarray(f_vib, dtype=float)
    out = np.zeros((f_vib.shape[0] + 1, 3))
    total = np.zeros(3)
    for a in range(0, f_vib.shape[0], chunk):
        b = min(a + chunk, f_vib.shape[0])
        dv = np.einsum("nij,nj->ni", ref.C_bn(slice(a + 1, b + 1)), f_vib[a:b]) * dt
        out[a + 1:b + 1] = total + np.cumsum(dv, axis=0)
        total = out[b]
    if sos is not None:
        out = signal.sosfiltfilt(sos, out, axis=0)
    return out
