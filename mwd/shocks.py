"""Shock detection and recovery: saturated samples, coasting, covariance inflation and the innovation gate.

A shock shows in the data in two ways, and the detector uses both:

* **Saturation.** A reading that reaches the sensor's range is clipped: the
  increment no longer measures the motion. Sample ``k`` is *saturated* when
  on any axis

  .. math::

     |\\Delta\\theta_{k,i}| \\ge (r_g - \\epsilon_g)\\,\\Delta t
     \\quad\\text{or}\\quad |\\Delta v_{k,i}| \\ge (r_a - \\epsilon_a)\\,\\Delta t ,

  with the ranges ``r`` of the sensor model and ``epsilon`` one least
  significant bit per sample (the quantization spreads a clipped value over
  neighbouring samples) plus a relative ``1e-9`` for rounding. Saturated
  samples closer than ``guard_s`` are one *shock interval*, which ends
  ``guard_s`` after its last saturated sample (the ringing after a pulse).
* **The innovation test.** Every update whose normalized innovation squared
  exceeds the ``probability`` quantile of chi-square with the update's rows
  as degrees of freedom (99.9 % by default) is rejected and logged with its
  time and kind (:func:`gate_thresholds`; the filters apply it). A rejection
  flags a shock the data did not show as saturation: the covariance is
  inflated after it as after a shock of ``gate_shock_s``. A kind rejected
  at ``max_consecutive`` epochs in a row is let in at the next: a filter
  whose own state has gone wrong must not lock out the measurements that
  would correct it.

Recovery, over a shock interval:

* **Coasting** (:func:`coast`): the increments inside the interval are
  replaced by the mean increment of the ``window_s`` before it - the filter
  keeps the last good specific force and rate, averaged so that one sample's
  vibration is not held for the whole interval. At rest that holds the tool
  still; while drilling it keeps the string turning at the rate it had.
* **Inflation** (:func:`inflation`): at the first filter epoch after the
  interval the attitude and bias variances grow by what the shock can have
  done and coasting cannot know. Of chapter 4's shock effects: the bias
  shifts (``shock_bias`` per m/s^2 of peak for each triad, a step that
  decays with ``shock_time_constant``) and the g-sensitivity of the gyros
  during the saturated samples; the peak force is not measured (the
  accelerometer is clipped), so an assumed peak ``assumed_peak`` stands for
  it. With ``N`` saturated samples of ``dt``, the variances added are

  .. math::

     \\sigma^2_{\\theta} = (c_g\\,a\\,N\\,\\Delta t)^2 + (\\omega_{\\max} N \\Delta t)^2 ,\\qquad
     \\sigma^2_{b_g} = (s_g\\,a)^2,\\qquad \\sigma^2_{b_a} = (s_a\\,a)^2 ,

  with ``c_g`` the gyro g-sensitivity, ``a`` the assumed peak, ``s`` the
  shock bias shifts and ``omega_max`` the change of the string rate that a
  coasted interval can hide (:data:`COAST_RATE_UNCERTAINTY`).

Nothing here is on unless a scenario asks for it
(:class:`ShockDetection`, ``shock_detection:`` in a scenario file); the
thesis' cases run as the thesis ran them.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from .files import check_made_by, comment_fields, part_or_run, write_commented_csv
from .imu import IMUData
from .metrics import RMS_COLUMNS
from .paths import DATA_DIR
from .updates import KIND_NAMES
from .units import DEG, G0

#: change of the rate about any axis (rad/s) that a coasted interval can hide: a tenth of the string's
#: 10 deg/s rotation (an assumption of this book: a jolt that stalls the string for good shows in the
#: updates that follow, which the inflated covariance lets in)
COAST_RATE_UNCERTAINTY = 1.0 * DEG


@dataclass(frozen=True)
class ShockDetection:
    """What the filter does about shocks (all off by default).

    ``enabled``: detect saturation, coast and inflate; ``gate``: reject
    updates whose NIS exceeds the ``probability`` quantile of chi-square;
    ``guard_s`` (s): saturated samples closer than this are one interval,
    which ends this long after its last saturated sample; ``window_s`` (s):
    the stretch before an interval whose mean increment the filter coasts
    on; ``max_consecutive``: rejections of one kind in a row before the gate
    lets it in; ``assumed_peak``
    (m/s^2): the shock peak the inflation assumes, since a clipped
    accelerometer cannot measure it; ``gate_shock_s`` (s): the length of
    the shock a rejected update stands for, for the inflation that follows
    it (:func:`inflation` with that many saturated seconds).
    """

    enabled: bool = False
    gate: bool = False
    probability: float = 0.999
    guard_s: float = 0.1
    assumed_peak: float = 1000.0 * G0
    gate_shock_s: float = 0.1
    window_s: float = 1.0
    max_consecutive: int = 3

    def __post_init__(self):
        if not 0.5 < self.probability < 1.0:
            raise ValueError(f"probability: {self.probability!r} must be between 0.5 and 1")
        if not self.guard_s > 0:
            raise ValueError(f"guard_s: {self.guard_s!r} must be positive")
        if not self.assumed_peak >= 0:
            raise ValueError(f"assumed_peak: {self.assumed_peak!r} must not be negative")
        if not self.window_s > 0:
            raise ValueError(f"window_s: {self.window_s!r} must be positive")
        if isinstance(self.max_consecutive, bool) or not isinstance(self.max_consecutive, int) \
                or self.max_consecutive < 1:
            raise ValueError(f"max_consecutive: {self.max_consecutive!r} must be a whole number, at least 1")

    @property
    def active(self):
        return self.enabled or self.gate


def saturated(data: IMUData, model) -> np.ndarray:
    """Samples where a gyro or accelerometer reading reached its range, ``(n,)`` bool.

    ``model``: the :class:`mwd.sensors.SensorModel` whose ``gyro.range`` and
    ``accel.range`` (rad/s, m/s^2; 0: unlimited) and ``quantization`` (rad,
    m/s per sample) set the thresholds of the module docstring.
    """
    flags = np.zeros(len(data), bool)
    for incr, triad in ((data.dtheta, model.gyro), (data.dv, model.accel)):
        if triad.range > 0:
            limit = triad.range * data.dt * (1.0 - 1e-9) - triad.quantization
            flags |= (np.abs(incr) >= limit).any(axis=1)
    return flags


def intervals(flags, dt, guard_s) -> np.ndarray:
    """Shock intervals from saturated-sample ``flags`` (n,) of samples ``dt`` (s) apart.

    Returns ``(m, 2)`` int sample indices ``[first, end)``: the first
    saturated sample of each interval and one past the last sample within
    ``guard_s`` (rounded to whole samples, at least one) of its last
    saturated sample. Saturated samples at most ``guard_s`` apart share an
    interval.
    """
    flags = np.asarray(flags, bool)
    g = max(1, int(round(guard_s / dt)))
    k = np.flatnonzero(flags)
    if k.size == 0:
        return np.zeros((0, 2), np.int64)
    breaks = np.flatnonzero(np.diff(k) > g)
    firsts = np.r_[k[0], k[breaks + 1]]
    lasts = np.r_[k[breaks], k[-1]]
    return np.column_stack([firsts, np.minimum(lasts + 1 + g, flags.size)]).astype(np.int64)


def coast(data: IMUData, spans, window_s=1.0) -> IMUData:
    """``data`` with the increments inside each span ``[first, end)`` replaced by the mean increment of the
    ``window_s`` seconds before it (at least one sample; samples of an earlier span left out).

    A span that starts at the first sample takes zero increments. Returns
    new arrays; ``data`` is not changed.
    """
    dth = data.dtheta.copy()
    dv = data.dv.copy()
    w = max(1, int(round(window_s / data.dt)))
    good = np.ones(len(data), bool)
    spans = np.asarray(spans, np.int64).reshape(-1, 2)
    for a, b in spans:
        good[a:b] = False
    for a, b in spans:
        before = np.flatnonzero(good[max(0, a - w):a]) + max(0, a - w)
        if before.size:
            dth[a:b] = data.dtheta[before].mean(axis=0)
            dv[a:b] = data.dv[before].mean(axis=0)
        else:
            dth[a:b] = 0.0
            dv[a:b] = 0.0
    return IMUData(data.t, dth, dv, data.dt)


def inflation(model, n_saturated, dt, assumed_peak, coasted=True) -> np.ndarray:
    """Variances (15,) to add to the filter's covariance after a shock interval (module docstring).

    ``n_saturated``: saturated samples in the interval; ``dt`` (s) the sample
    interval; ``assumed_peak`` (m/s^2); ``coasted``: the filter coasted over
    them (adds the rate change coasting can hide). State order of
    :mod:`mwd.filters`: position, velocity, attitude, gyro bias,
    accelerometer bias.
    """
    T = n_saturated * dt
    add = np.zeros(15)
    att = (model.gyro.g_sensitivity * assumed_peak * T) ** 2 + coasted * (COAST_RATE_UNCERTAINTY * T) ** 2
    add[6:9] = att
    add[9:12] = (model.gyro.shock_bias * assumed_peak) ** 2
    add[12:15] = (model.accel.shock_bias * assumed_peak) ** 2
    return add


def epoch_inflation(spans, flags, epoch_k, dt, model, assumed_peak) -> np.ndarray:
    """The inflation of each filter epoch, ``(len(epoch_k), 15)``: nonzero at the first epoch after a span.

    ``epoch_k`` (n_ep,): the IMU sample of each filter epoch (the filter has
    propagated through the increments before it).
    """
    epoch_k = np.asarray(epoch_k, np.int64)
    out = np.zeros((epoch_k.size, 15))
    for a, b in np.asarray(spans, np.int64).reshape(-1, 2):
        j = int(np.searchsorted(epoch_k, b, side="left"))
        if j < epoch_k.size:
            out[j] += inflation(model, int(flags[a:b].sum()), dt, assumed_peak)
    return out


def gate_thresholds(rows, probability) -> np.ndarray:
    """Chi-square ``probability`` quantiles for updates of ``rows`` (K,) degrees of freedom, ``(K,)``."""
    from scipy.stats import chi2  # noqa: PLC0415 - scipy.stats costs 0.6 s of CPU to import; most runs need none of it

    rows = np.asarray(rows, np.int64)
    return np.where(rows > 0, chi2.ppf(probability, np.maximum(rows, 1)), np.inf)


@dataclass
class ShockLog:
    """What the detector did in a run: shock intervals (s) and rejected updates."""

    intervals_s: np.ndarray
    saturated_samples: int
    rejected: list  # (time s, kind, NIS)

    def text(self) -> str:
        """A few lines for the terminal."""
        lines = [f"shock intervals: {len(self.intervals_s)} ({self.saturated_samples} saturated samples)"]
        for a, b in self.intervals_s:
            lines.append(f"  {a:.2f} s to {b:.2f} s")
        by_kind = {}
        for _, kind, _ in self.rejected:
            by_kind[kind] = by_kind.get(kind, 0) + 1
        lines.append("rejected updates: " + (", ".join(f"{k} {n}" for k, n in by_kind.items()) or "none"))
        return "\n".join(lines)


# --------------------------------------------------------------------------
# the Monte Carlo results of the book's shock section
# --------------------------------------------------------------------------

#: draws per configuration in ``data/results/shocks.csv`` (the shock cases; the quiet ones take
#: :data:`QUIET_RUNS`)
RESULT_RUNS = 20
#: draws of each case without shocks, run with detection on to count false alarms
QUIET_RUNS = 20
#: the configurations: (label, scenario, filter, detection on top of the file's own: None keeps the file's,
#: draws)
RESULT_JOBS = (
    ("Case 1", "case1", "ekf", None, RESULT_RUNS),
    ("Case 5", "case5", "ekf", None, RESULT_RUNS),
    ("Case 5, detection", "case5_detect", "ekf", None, RESULT_RUNS),
    ("Case 5b", "case5b", "ekf", None, RESULT_RUNS),
    ("Case 5b, detection", "case5b_detect", "ekf", None, RESULT_RUNS),
    ("Case 5, detection, UKF", "case5_detect", "ukf", None, RESULT_RUNS),
    ("Case 1, detection", "case1", "ekf", True, QUIET_RUNS),
    ("Case 2, detection", "case2", "ekf", True, QUIET_RUNS),
    ("Case 3, detection", "case3", "ekf", True, QUIET_RUNS),
    ("Case 4, detection", "case4", "ekf", True, QUIET_RUNS),
)
RESULTS_FILE = "shocks.csv"


def job_scenario(name, detection):
    """The scenario of a :data:`RESULT_JOBS` entry (``detection`` True: detection and gate turned on)."""
    from .scenarios import load_scenario  # noqa: PLC0415 (scenarios imports this module)

    scn = load_scenario(name)
    if detection:
        scn = replace(scn, shock_detection=ShockDetection(enabled=True, gate=True))
    return scn


def results_table(workers=2, jobs=RESULT_JOBS, part_dir=None):
    """One row per draw of every job (label, scenario, filter, seed, RMS, detector counts) and the header.

    Each job runs seeds ``1 .. draws``. With ``part_dir`` each finished job is
    kept there (one CSV per job, written atomically) and a rerun takes the
    finished jobs from it. Returns ``(table, header)``; ``header`` maps each
    label to its scenario hash.
    """
    from . import montecarlo  # noqa: PLC0415 (montecarlo imports scenarios, which imports this module)

    frames, hashes = [], {}
    for label, name, filt, det, runs in jobs:
        scn = job_scenario(name, det)
        hashes[label] = h = montecarlo.scenario_hash(scn)
        part = None if part_dir is None else Path(part_dir) / f"{label.replace(' ', '_').replace(',', '')}.csv"
        frames.append(part_or_run(part, h, runs, lambda: pd.DataFrame([
            {"label": label, "scenario": name, "filter": filt,
             **{k: v for k, v in row.items() if k not in montecarlo.MACHINE_COLUMNS}}
            for row, _ in montecarlo.run_draws(scn, filt, list(range(1, runs + 1)), workers=workers)])))
    return pd.concat(frames, ignore_index=True), hashes


def _results_path():
    return DATA_DIR / "results" / RESULTS_FILE


def write_results(workers=2, path=None, part_dir=None):
    """Run :func:`results_table` and write it, with its provenance header, atomically to ``path``."""
    table, hashes = results_table(workers, part_dir=part_dir)
    return _write_table(table, hashes, _results_path() if path is None else path)


def _write_table(table, hashes, path):
    from . import __version__  # noqa: PLC0415 (the package imports this module)

    head = ["Monte Carlo draws of the shock configurations (mwd.shocks.RESULT_JOBS), seeds from 1",
            f"package_version: {__version__}"]
    head += [f"scenario_hash {label}: {h}" for label, h in hashes.items()]
    return write_commented_csv(path, head, table)


def rehash_results(path=None):
    """Re-stamp the results file for the current package after checking it still holds: seed 1 of every job
    is rerun and must equal its stored row bit for bit (ValueError naming the job and column otherwise)."""
    from . import montecarlo  # noqa: PLC0415 (see results_table)

    path = _results_path() if path is None else path
    table = read_results(path, check=False)
    hashes = {}
    for label, name, filt, det, _ in RESULT_JOBS:
        scn = job_scenario(name, det)
        hashes[label] = montecarlo.scenario_hash(scn)
        stored = table[(table.label == label) & (table.seed == 1)].iloc[0]
        row, _ = montecarlo.draw(scn, filt, 1)
        for k, v in row.items():
            if k in montecarlo.MACHINE_COLUMNS or k == "divergence":
                continue
            if not stored[k] == v:
                raise ValueError(f"{path}: {label}, seed 1, {k}: stored {stored[k]!r}, computed {v!r}; "
                                 "run tools/results_shocks.py")
    return _write_table(table, hashes, path)


def read_results(path=None, check=True):
    """The table of :func:`write_results`; ValueError (naming the file) when it was made by another package
    version or for scenarios that have changed since (``check``), or when it is missing."""
    from . import montecarlo  # noqa: PLC0415 (see results_table)

    path = _results_path() if path is None else path
    remedy = "run tools/results_shocks.py"
    meta = comment_fields(path, remedy)
    if check:
        check_made_by(path, meta, remedy, {f"scenario_hash {label}": (f"{label!r} ({name})",
                                                                      montecarlo.scenario_hash(job_scenario(name, det)))
                                           for label, name, _, det, _ in RESULT_JOBS})
    return pd.read_csv(path, comment="#")


def summary(table):
    """The book's two tables from :func:`read_results`.

    Returns ``(rms, alarms)``: ``rms`` the mean over draws of each RMS column
    per configuration (index the labels of :data:`RESULT_JOBS`, in order)
    with the draws counted (``draws``) and the positive-definite ones
    (``positive_definite``); ``alarms`` for the configurations with detection
    on, the mean number of shock intervals a draw flagged and, per update
    kind, the share of offered updates the gate rejected (%).
    """
    labels = [j[0] for j in RESULT_JOBS if j[0] in set(table.label)]
    g = table.groupby("label", sort=False)
    rms = g[list(RMS_COLUMNS)].mean().loc[labels]
    rms["draws"] = g.size().loc[labels]
    rms["positive_definite"] = g.positive_definite.sum().loc[labels].astype(int)
    det = table[table.columns.intersection(["shock_intervals"])].columns
    alarms = pd.DataFrame(index=pd.Index([], name="label"))
    if len(det):
        on = table[table.shock_intervals.notna()]
        ga = on.groupby("label", sort=False)
        order = [lab for lab in labels if lab in set(on.label)]
        alarms = pd.DataFrame({"shock intervals per draw": ga.shock_intervals.mean().loc[order]})
        for k in KIND_NAMES:
            offered = ga[f"offered_{k}"].sum().loc[order]
            alarms[f"{k} rejected (%)"] = 100 * ga[f"rejected_{k}"].sum().loc[order] / offered.where(offered > 0)
    return rms, alarms
