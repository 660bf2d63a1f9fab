"""Drilling dynamics: a drilling schedule turns a well path into motion (thesis §3.4, §3.5.1, §5.2.1).

A :class:`DrillingSchedule` says how the bit moves along the well: an initial
stationary period (for alignment), then stands of pipe drilled one after the
other with constant-acceleration starts and stops (thesis §3.5.1: rest,
speeding up, constant speed, slowing down), a stop at every stand connection
(every 30 m by default; at least 5 minutes, §2.3.4.2), and string rotation
(toolface rate) while drilling only. :func:`reference_trajectory` samples the
resulting motion at the IMU rate and returns the :class:`Reference`: time,
MD, geodetic position, ENU velocity, attitude quaternion and the survey-station
times. Everything is vectorised over time.

Geometry. The well path is the minimum-curvature path of the plan in the
plane tangent to the ellipsoid at the surface location (North, East, TVD).
Positions are mapped exactly to latitude, longitude and height through ECEF;
velocity and attitude are rotated from the tangent frame at the surface into
the local ENU frame at each point, so the reference is a rigid-body motion
seen consistently from the rotating Earth. Inclination and azimuth reported
here are the plan's (relative to the surface vertical); relative to the local
vertical they differ by the angle between the two verticals, under 2e-4 rad
(0.01 deg) per kilometre of departure.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import attitude, earth
from ._kernels.kinematics import reference_kernel
from .earth import SurfaceLocation
from .survey import Survey
from .units import DEG, wrap_2pi

#: the thesis' speed options 1, 2, 3 (m/s). The thesis names the options but
#: gives no values; these are this book's choice, bracketing the 0.1 and
#: 0.2 m/s that its Chapter 5 uses.
SPEED_OPTIONS = {1: 0.05, 2: 0.1, 3: 0.2}
#: drilling modes in :attr:`Reference.mode`
STATIONARY, DRILLING = 0, 1
#: most samples a reference trajectory may have (about 140 h at 100 Hz; a sample of a
#: simulated run takes some 210 bytes at its peak (measured with the EKF, benchmarks/bench_memory.py),
#: so this is about 10 GB)
MAX_SAMPLES = 50_000_000
#: most stands a schedule may drill
MAX_STANDS = 1_000_000
#: rule and unit of every :class:`DrillingSchedule` field
SCHEDULE_FIELDS = {
    "speed": ("positive", "m/s"), "stand_length": ("positive", "m"), "stop_duration": ("non-negative", "s"),
    "accel": ("positive", "m/s^2"), "toolface_rate": ("non-negative", "rad/s"),
    "initial_stationary": ("non-negative", "s"), "final_stationary": ("non-negative", "s"),
    "rate_hz": ("positive", "Hz"), "initial_toolface": ("finite", "rad"),
}

_RULES = {"positive": lambda x: x > 0, "non-negative": lambda x: x >= 0, "finite": lambda x: True}


class ScheduleError(ValueError):
    """A drilling schedule that cannot be used.

    Attributes
    ----------
    fields : tuple of str
        The :class:`DrillingSchedule` fields at fault, so that a caller can
        name them as its user gave them (a command-line option, a key).
    rule : str
        What was wrong, in words without the field names (e.g. ``"must be a
        positive number"``).
    """

    def __init__(self, message, fields, rule):
        super().__init__(message)
        self.fields = tuple(fields)
        self.rule = rule


#: columns written by :meth:`Reference.to_frame`, with units in the names
REFERENCE_COLUMNS = (
    "t_s", "md_m", "md_rate_mps", "lat_deg", "lon_deg", "h_m", "north_m", "east_m", "tvd_m",
    "ve_mps", "vn_mps", "vu_mps", "qw", "qx", "qy", "qz", "inc_deg", "azi_deg", "toolface_deg", "mode",
)


@dataclass(frozen=True)
class DrillingSchedule:
    """How the bit moves along the well. SI units and radians.

    Attributes
    ----------
    speed : float
        Drilling speed (rate of penetration) while drilling, m/s. Chapter 5
        of the thesis uses 0.1 and 0.2 m/s; see :data:`SPEED_OPTIONS`.
    stand_length : float
        Drilled length between stops for a stand connection (m), 30 by default.
    stop_duration : float
        Length of each connection stop (s); at least 5 minutes (300 s) in the
        thesis (§2.3.4.2, 5-10 minutes on large rigs).
    accel : float
        Constant acceleration of the starts and stops (m/s^2).
    toolface_rate : float
        String rotation while drilling at full speed (rad/s); it scales with
        the speed during starts and stops and is zero while stationary.
    initial_stationary : float
        Stationary period before drilling starts, for alignment (s).
    final_stationary : float
        Stationary period at total depth (s).
    rate_hz : float
        IMU sampling rate (Hz).
    initial_toolface : float
        Gravity toolface at the start (rad).
    """

    speed: float = 0.1
    stand_length: float = 30.0
    stop_duration: float = 300.0
    accel: float = 0.01
    toolface_rate: float = 10.0 * DEG
    initial_stationary: float = 600.0
    final_stationary: float = 300.0
    rate_hz: float = 100.0
    initial_toolface: float = 0.0

    def __post_init__(self):
        for name, (rule, unit) in SCHEDULE_FIELDS.items():
            v = getattr(self, name)
            if not (isinstance(v, (int, float, np.number)) and np.isfinite(v) and _RULES[rule](v)):
                text = f"must be a {rule} number ({unit})"
                raise ScheduleError(f"{name}: {text}, got {v!r}", (name,), text)

    @classmethod
    def from_speed_option(cls, option: int, **kwargs) -> "DrillingSchedule":
        """Schedule at the thesis' speed option 1, 2 or 3 (see :data:`SPEED_OPTIONS`)."""
        if option not in SPEED_OPTIONS:
            raise ValueError(f"speed option: {option!r} is not one of {sorted(SPEED_OPTIONS)}")
        return cls(speed=SPEED_OPTIONS[option], **kwargs)


@dataclass
class MotionProfile:
    """Piecewise constant-acceleration motion along the hole.

    Phase ``p`` starts at time ``t0[p]`` at depth ``md0[p]`` with speed
    ``v0[p]`` and constant acceleration ``a[p]``; ``mode[p]`` is
    :data:`STATIONARY` or :data:`DRILLING`. ``stations`` lists the survey
    stations (stationary periods): their MD and start and end times.
    """

    t0: np.ndarray
    md0: np.ndarray
    v0: np.ndarray
    a: np.ndarray
    mode: np.ndarray
    t_end: float
    stations: pd.DataFrame

    def evaluate(self, t):
        """MD (m), MD rate (m/s), MD acceleration (m/s^2) and mode at times ``t`` (s)."""
        t = np.asarray(t, dtype=float)
        p = np.clip(np.searchsorted(self.t0, t, side="right") - 1, 0, self.t0.size - 1)
        tau = t - self.t0[p]
        v = self.v0[p] + self.a[p] * tau
        md = self.md0[p] + self.v0[p] * tau + 0.5 * self.a[p] * tau * tau
        stationary = self.mode[p] == STATIONARY
        v = np.where(stationary, 0.0, np.maximum(v, 0.0))
        return md, v, np.where(stationary, 0.0, self.a[p]), self.mode[p]


def motion_profile(md_start: float, md_end: float, schedule: DrillingSchedule) -> MotionProfile:
    """The schedule's motion from ``md_start`` to ``md_end`` (m): stands, stops, starts and stops.

    Each stand is drilled with a trapezoidal speed profile (accelerate at
    ``accel`` to ``speed``, cruise, decelerate to rest), or a triangular one
    when the stand is too short to reach full speed. A stationary period
    (a survey station) precedes the first stand and follows every stand.
    """
    if not (np.isfinite(md_start) and np.isfinite(md_end) and md_end > md_start):
        raise ValueError(f"md: the drilled interval [{md_start!r}, {md_end!r}] is empty")
    s = schedule
    stands = np.ceil((md_end - md_start) / s.stand_length)
    if not stands <= MAX_STANDS:
        text = (f"drilling {md_end - md_start:g} m in stands of {s.stand_length:g} m needs {stands:,.0f} stands, "
                f"more than the limit of {MAX_STANDS:,}")
        raise ScheduleError(f"stand_length: {text}", ("stand_length",), text)
    t0, md0, v0, a, mode = [0.0], [md_start], [0.0], [0.0], [STATIONARY]
    st_md, st_t0, st_t1 = [md_start], [0.0], [s.initial_stationary]
    t, md = s.initial_stationary, md_start
    while md < md_end - 1e-9:
        d = min(s.stand_length, md_end - md)
        d_acc = s.speed**2 / (2 * s.accel)
        if d >= 2 * d_acc:
            t_acc, v_top = s.speed / s.accel, s.speed
            t_cruise = (d - 2 * d_acc) / s.speed
        else:
            v_top = np.sqrt(s.accel * d)
            t_acc, t_cruise = v_top / s.accel, 0.0
        d_a = 0.5 * s.accel * t_acc**2
        for dt, a_p, v_p, md_p in ((t_acc, s.accel, 0.0, md), (t_cruise, 0.0, v_top, md + d_a),
                                   (t_acc, -s.accel, v_top, md + d - d_a)):
            if dt > 0:
                t0.append(t), md0.append(md_p), v0.append(v_p), a.append(a_p), mode.append(DRILLING)
                t += dt
        md = md + d
        last = md >= md_end - 1e-9
        md = md_end if last else md
        stop = s.final_stationary if last else s.stop_duration
        t0.append(t), md0.append(md), v0.append(0.0), a.append(0.0), mode.append(STATIONARY)
        st_md.append(md), st_t0.append(t), st_t1.append(t + stop)
        t += stop
    stations = pd.DataFrame({"md_m": st_md, "t_start_s": st_t0, "t_end_s": st_t1})
    stations.index.name = "station"
    return MotionProfile(np.array(t0), np.array(md0), np.array(v0), np.array(a), np.array(mode, dtype=np.int8),
                         float(t), stations)


def sample_count(profile: MotionProfile, schedule: DrillingSchedule) -> int:
    """Samples of the reference trajectory of ``profile`` at the schedule's rate, checked against the limit.

    ``floor(t_end * rate_hz) + 1`` samples, from ``t = 0`` to the end of the
    final stop.

    Raises
    ------
    ScheduleError
        With ``fields = ("speed", "rate_hz")`` when the count exceeds
        :data:`MAX_SAMPLES`; the message gives the count, the duration and
        the limit.
    """
    n = np.floor(profile.t_end * schedule.rate_hz + 1e-9) + 1
    if not n <= MAX_SAMPLES:
        text = (f"the run would last {profile.t_end / 3600:,.1f} h and need {n:,.0f} samples, more than the limit of "
                f"{MAX_SAMPLES:,}; raise the speed or lower the rate")
        raise ScheduleError(f"speed {schedule.speed:g} m/s, rate_hz {schedule.rate_hz:g} Hz: {text}",
                            ("speed", "rate_hz"), text)
    return int(n)


@dataclass
class Reference:
    """The true motion of the tool, sampled at the IMU rate. SI units, radians.

    Attributes
    ----------
    t : (n,) time from the start of the run (s)
    md, md_rate : (n,) measured depth (m) and its rate (m/s)
    mode : (n,) int8, :data:`STATIONARY` or :data:`DRILLING`
    lat, lon, h : (n,) geodetic latitude, longitude (rad) and height (m)
    pos_w : (n, 3) North, East, TVD about the surface location (m)
    v_n : (n, 3) velocity in the local ENU frame (m/s)
    q_bn : (n, 4) attitude quaternion, body to local ENU
    inc, azi, tf : (n,) inclination, azimuth, gravity toolface of the plan (rad)
    stations : DataFrame of survey stations (md_m, t_start_s, t_end_s)
    origin : the surface location
    rate_hz : sampling rate (Hz)
    """

    t: np.ndarray
    md: np.ndarray
    md_rate: np.ndarray
    mode: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    h: np.ndarray
    pos_w: np.ndarray
    v_n: np.ndarray
    q_bn: np.ndarray
    inc: np.ndarray
    azi: np.ndarray
    tf: np.ndarray
    stations: pd.DataFrame
    origin: SurfaceLocation
    rate_hz: float
    schedule: DrillingSchedule | None = field(default=None, repr=False)

    def __len__(self):
        return self.t.size

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz

    def C_bn(self, idx=slice(None)):
        """Body-to-ENU DCMs of the samples ``idx``, shape ``(m, 3, 3)``."""
        return attitude.C_from_quat(self.q_bn[idx])

    def slice(self, start: int, stop: int) -> "Reference":
        """The samples ``start:stop`` as a new Reference (stations kept as they are)."""
        sl = slice(start, stop)
        kw = {k: getattr(self, k)[sl] for k in ("t", "md", "md_rate", "mode", "lat", "lon", "h", "pos_w", "v_n",
                                               "q_bn", "inc", "azi", "tf")}
        return Reference(**kw, stations=self.stations, origin=self.origin, rate_hz=self.rate_hz,
                         schedule=self.schedule)

    def at(self, idx) -> "Reference":
        """The samples ``idx`` (integer indices) as a new Reference holding copies (stations kept as they are)."""
        idx = np.asarray(idx, dtype=np.int64)
        kw = {k: getattr(self, k)[idx] for k in _PER_SAMPLE}
        return Reference(**kw, stations=self.stations, origin=self.origin, rate_hz=self.rate_hz,
                         schedule=self.schedule)

    def to_frame(self) -> pd.DataFrame:
        """The reference as a DataFrame with :data:`REFERENCE_COLUMNS` (degrees at this edge)."""
        return pd.DataFrame(
            {"t_s": self.t, "md_m": self.md, "md_rate_mps": self.md_rate, "lat_deg": self.lat / DEG,
             "lon_deg": self.lon / DEG, "h_m": self.h, "north_m": self.pos_w[:, 0], "east_m": self.pos_w[:, 1],
             "tvd_m": self.pos_w[:, 2], "ve_mps": self.v_n[:, 0], "vn_mps": self.v_n[:, 1], "vu_mps": self.v_n[:, 2],
             "qw": self.q_bn[:, 0], "qx": self.q_bn[:, 1], "qy": self.q_bn[:, 2], "qz": self.q_bn[:, 3],
             "inc_deg": self.inc / DEG, "azi_deg": self.azi / DEG, "toolface_deg": wrap_2pi(self.tf) / DEG,
             "mode": self.mode},
            columns=list(REFERENCE_COLUMNS),
        )


#: the per-sample arrays of a :class:`Reference`
_PER_SAMPLE = ("t", "md", "md_rate", "mode", "lat", "lon", "h", "pos_w", "v_n", "q_bn", "inc", "azi", "tf")
#: the per-sample arrays a :class:`LeanReference` may leave out (recomputed when first read)
RECOMPUTED = ("lat", "lon", "h", "v_n", "q_bn", "inc", "azi", "tf")


class LeanReference(Reference):
    """A :class:`Reference` that keeps only some of its per-sample arrays and recomputes the others when read.

    The arrays of :data:`RECOMPUTED` may be ``None`` (left out, or released
    with ``ref.name = None`` once a run no longer needs them); the first
    read of a left-out array calls ``recipe`` (the
    :func:`reference_trajectory` call that made the reference, e.g. a
    ``functools.partial``) and fills in every left-out array from it,
    bit for bit what the full reference holds. :meth:`at` computes the
    samples it is asked for alone (``recipe(samples=idx)``), without filling
    anything in. A Case 1 run keeps 49 of the 153 bytes a sample of the
    full reference this way (:func:`mwd.scenarios.run`).
    """

    def __init__(self, *args, recipe=None, **kwargs):
        self.__dict__["_recipe"] = recipe
        super().__init__(*args, **kwargs)

    @classmethod
    def of(cls, ref: Reference, recipe, drop=()) -> "LeanReference":
        """``ref``'s arrays (the same objects, not copies) less those named in ``drop``."""
        bad = [name for name in drop if name not in RECOMPUTED]
        if bad:
            raise ValueError(f"drop: {bad[0]!r} is not one of {', '.join(RECOMPUTED)}")
        kw = {k: (None if k in drop else getattr(ref, k)) for k in _PER_SAMPLE}
        return cls(**kw, stations=ref.stations, origin=ref.origin, rate_hz=ref.rate_hz, schedule=ref.schedule,
                   recipe=recipe)

    def missing(self) -> tuple:
        """The names of the per-sample arrays left out now."""
        return tuple(k for k in RECOMPUTED if self.__dict__.get("_" + k) is None)

    def _fill(self):
        full = self._recipe()
        if len(full) != len(self):
            raise ValueError(f"recipe: {len(full)} samples, the reference has {len(self)}")
        for k in self.missing():
            self.__dict__["_" + k] = getattr(full, k)

    def at(self, idx) -> Reference:
        """The samples ``idx`` as a new :class:`Reference`: recomputed by ``recipe(samples=idx)`` while arrays are
        left out, else copied."""
        if not self.missing():
            return super().at(idx)
        return self._recipe(samples=np.asarray(idx, dtype=np.int64))


def _recomputed(name):
    def get(self):
        value = self.__dict__.get("_" + name)
        if value is None:
            self._fill()
            value = self.__dict__["_" + name]
        return value

    def put(self, value):
        self.__dict__["_" + name] = value

    return property(get, put, doc=f"``{name}`` of :class:`Reference`, recomputed when it was left out")


for _name in RECOMPUTED:
    setattr(LeanReference, _name, _recomputed(_name))


def reference_trajectory(survey_m: Survey, schedule: DrillingSchedule, origin: SurfaceLocation,
                         md_start: float | None = None, md_end: float | None = None, samples=None) -> Reference:
    """Sample the schedule's motion along ``survey_m`` at the IMU rate.

    Parameters
    ----------
    survey_m : Survey
        The well path in metres (a plan's ``survey_m()``), positions about the
        surface location.
    schedule : DrillingSchedule
    origin : SurfaceLocation
        Surface location; the well's North/East/TVD are about it.
    md_start, md_end : float, optional
        Drilled interval (m); the whole well by default.
    samples : (m,) int array, optional
        Only these samples ``k`` (indices into the whole reference), each
        computed as the whole reference computes it: bit for bit its
        ``Reference.at(samples)``.

    Returns
    -------
    Reference
        Samples at ``t = k / rate_hz`` from 0 to the end of the final stop.
    """
    if survey_m.units != "m":
        raise ValueError(f"survey_m: the well path must be in metres, got units {survey_m.units!r}")
    md_start = float(survey_m.md[0] if md_start is None else md_start)
    md_end = float(survey_m.md[-1] if md_end is None else md_end)
    prof = motion_profile(md_start, md_end, schedule)
    n = sample_count(prof, schedule)
    k = np.arange(n)
    if samples is not None:
        k = np.asarray(samples)
        if k.ndim != 1 or k.dtype.kind not in "iu" or (k.size and (k.min() < 0 or k.max() >= n)):
            raise ValueError(f"samples: must be a 1-D array of sample indices in [0, {n - 1}]")
        k = k.astype(np.int64)
    t = k / schedule.rate_hz
    md, md_rate, md_acc, mode = prof.evaluate(t)
    md = np.clip(md, md_start, md_end)
    s_md = survey_m._check_depths(md)
    t_dir, _, pos_w, inc, azi, _ = survey_m._arcs(s_md)
    tf = schedule.initial_toolface + schedule.toolface_rate * (md - md_start) / schedule.speed
    r0 = earth.ecef_from_geodetic(origin.lat, origin.lon, origin.h)
    lat, lon, h, v_n, q_bn = reference_kernel(t_dir, pos_w, inc, azi, tf, md_rate, origin.lat, origin.lon, origin.h,
                                              r0, earth.C_en(origin.lat, origin.lon))
    return Reference(t, md, md_rate, mode, lat, lon, h, pos_w, v_n, q_bn, inc, azi, tf, prof.stations, origin,
                     schedule.rate_hz, schedule)


def stationary_reference(origin: SurfaceLocation, duration: float, rate_hz: float = 100.0,
                         azimuth: float = 0.0, toolface: float = 0.0) -> Reference:
    """The tool at rest in a vertical hole at the surface location for ``duration`` seconds.

    A static run for alignment studies, Allan deviations and free-inertial
    drift: ``round(duration * rate_hz) + 1`` samples, all stationary. The
    body ``z`` axis points to bearing ``azimuth + toolface`` (rad).
    """
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration: must be a positive number of seconds, got {duration!r}")
    survey = Survey(np.array([0.0, 1.0]), np.zeros(2), np.full(2, azimuth), "m", (0.0, 0.0, 0.0))
    sched = DrillingSchedule(initial_stationary=duration, final_stationary=0.0, rate_hz=rate_hz,
                             initial_toolface=toolface)
    ref = reference_trajectory(survey, sched, origin, 0.0, 1.0)
    out = ref.slice(0, int(round(duration * rate_hz)) + 1)
    out.mode[:] = STATIONARY
    out.stations = out.stations.iloc[:1]
    return out
