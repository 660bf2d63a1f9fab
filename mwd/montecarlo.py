"""Monte Carlo runs of a scenario: many draws of its sensor and aiding errors, on one machine or a Dask cluster.

A scenario's error-free part - the reference trajectory, the error-free IMU
and magnetometer (:func:`mwd.scenarios.error_free`) - is the same for every
draw; it is computed once and sent to each worker once. A draw is then the
scenario's sensor errors, aiding measurements, alignment and filter run from
``np.random.SeedSequence(seed)``, with ``seed = first_seed + i`` for draw
``i``: exactly :func:`mwd.scenarios.run` with that seed, so draw ``i`` of a
Monte Carlo job and ``python -m mwd simulate --seed first_seed+i`` give the
same RMS row, bit for bit.

A draw keeps (:func:`draw`):

* one row (:data:`DRAW_COLUMNS`): its seed, the RMS errors
  (:data:`mwd.metrics.RMS_COLUMNS`), the sum and count of the NIS of each
  update kind, whether the covariance stayed positive definite (and if
  not, the filter's message naming time and update), the seconds it took
  and the peak memory of the process that ran it;
* rows at the kept epochs - the epoch of each station update and the first
  epoch of every 10 s (:data:`KEEP_EVERY_S`) - with the 15 errors of the
  filter's error state, their 15 sigmas, the azimuth error, the NEES of
  each group of :data:`mwd.consistency.GROUPS` and the NIS of each update
  kind.

In survey mode (``aiding.station_coordinates: survey``, :mod:`mwd.survey_mode`) the row also holds the TD
error and reported covariance of the INS's forward and smoothed surveys (:func:`mwd.survey_mode.td_row`); the
filter choice ``mwd-stations`` runs the station-only MWD survey on the same draws (the seed's sensor,
reference and depth errors, :func:`mwd.survey_mode.stations_draw`): its row is the TD columns of the
``stations`` survey and its ``epochs`` table one row per station (:func:`mwd.survey_mode.station_rows`).

The truth of the bias states is the sensors' systematic error at the
epoch's last IMU sample (measured minus error-free rate, in body axes): the
draw's own turn-on bias, scale factor and asymmetry, misalignment,
temperature, g-sensitivity and in-run bias terms, recomputed from the same
seed with white noise, vibration, shocks, quantization and saturation off,
plus the gyros' vibration-rectified bias ``c_V V``. It is what a bias state
of the 15-state model can at best track: on a string turning about the
tool axis the scale factor times the rate is a bias on that axis.

Engine: ``dask.distributed``. By default a ``LocalCluster`` with one
single-threaded worker process per core (``NUMBA_NUM_THREADS=1``); the
first pending draw runs in the calling process before the workers start,
which compiles (or loads) the numba cache they then read. A scheduler
address runs the job on an existing cluster instead. The results do not
depend on the number of workers or on the order draws finish: each draw
depends on its seed only, and the tables are sorted by seed.

Output folder (:func:`run_job`)::

    manifest.json      scenario hash, scenario name and source, filter, package version
    draws/draw_<seed>.parquet    the draw's row
    epochs/draw_<seed>.parquet   its kept epochs

Each part is written under a hidden temporary name and renamed when
complete, the epochs first: a draw is done when its ``draws`` part exists,
and an interrupted job keeps every completed draw. ``pandas.read_parquet``
of the ``draws`` or ``epochs`` folder reads the table (hidden files are
skipped); :func:`read_results` reads both, sorted by seed.
"""

from __future__ import annotations

import hashlib
import json
import os
import resource
import time
from dataclasses import MISSING, fields, is_dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from . import __version__, attitude, consistency, filters, metrics, scenarios, sensors, survey_mode
from .filters import N_STATES, STATE_NAMES
from .updates import KIND_NAMES, KINDS
from .units import wrap_pi

#: seconds between kept epochs (besides the station epochs)
KEEP_EVERY_S = 10.0
#: the sensor error terms that make up the truth of the bias states
SYSTEMATIC_TERMS = ("scale_factor", "misalignment", "bias", "bias_instability", "random_walk", "g_sensitivity",
                    "temperature")
#: columns of a draw's row besides the RMS columns and the NIS sums and counts
DRAW_COLUMNS = ("seed", "positive_definite", "divergence", "time_s", "peak_memory_mb")
#: columns of a kept epoch's row besides the errors, sigmas, NEES and NIS
EPOCH_COLUMNS = ("seed", "t_s", "station", "azimuth_error_rad")
#: columns that hold timing and memory, which differ from run to run (everything else is bit-identical)
MACHINE_COLUMNS = ("time_s", "peak_memory_mb")
MANIFEST = "manifest.json"


#: scenario fields that do not change its draws (left out of :func:`scenario_hash`)
UNHASHED_FIELDS = ("name", "description", "source", "seed")


def _field_default(f):
    if f.default is not MISSING:
        return f.default
    if f.default_factory is not MISSING:
        return f.default_factory()
    return MISSING


def _same(a, b) -> bool:
    try:
        if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
            return np.shape(a) == np.shape(b) and bool(np.array_equal(a, b))
        return type(a) is type(b) and bool(a == b)
    except (TypeError, ValueError):
        return False


def canonical(obj):
    """A plain, JSON-ready form of a scenario (or any value in it) that leaves out fields at their defaults.

    Dataclasses become ``{"type": class name, field: value}`` with only the
    init fields whose value differs from the field's default, so that a
    field added to a dataclass later, with a default that keeps the old
    behaviour, leaves the form of every existing scenario unchanged. Floats
    are written with ``repr`` (exact), arrays as dtype, shape and the
    SHA-256 of their bytes, mappings with sorted keys.
    """
    if is_dataclass(obj) and not isinstance(obj, type):
        out = {"type": type(obj).__name__}
        for f in fields(obj):
            if not f.init:
                continue
            v = getattr(obj, f.name)
            d = _field_default(f)
            if d is not MISSING and _same(v, d):
                continue
            out[f.name] = canonical(v)
        return out
    if isinstance(obj, (bool, type(None), str)):
        return obj
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return repr(float(obj))
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        return {"array": str(a.dtype), "shape": list(a.shape), "sha256": hashlib.sha256(a.tobytes()).hexdigest()}
    if isinstance(obj, dict):
        return {str(k): canonical(v) for k, v in sorted(obj.items(), key=lambda kv: str(kv[0]))}
    if isinstance(obj, (list, tuple)):
        return [canonical(v) for v in obj]
    if isinstance(obj, (pd.DataFrame, pd.Series)):
        return {"pandas": hashlib.sha256(pd.util.hash_pandas_object(obj, index=True).to_numpy().tobytes()).hexdigest(),
                "columns": [str(c) for c in getattr(obj, "columns", [])]}
    return {"type": type(obj).__name__, "repr": repr(obj)}


def scenario_hash(scn) -> str:
    """SHA-256 of what defines a scenario's draws: :func:`canonical` of it, without :data:`UNHASHED_FIELDS`.

    A field at its default value does not enter the hash, so options added
    to the scenario format later (with defaults that keep the old runs)
    leave the hash of every existing scenario, and its cached results,
    valid; any value that changes the draws changes the hash.
    """
    form = canonical(scn)
    for name in UNHASHED_FIELDS:
        form.pop(name, None)
    return hashlib.sha256(json.dumps(form, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def kept_epochs(t, meas, epochs):
    """Boolean mask over filter epochs ``t`` (s): the station-update epochs and the first of every 10 s."""
    t = np.asarray(t, float)
    b = np.floor(t / KEEP_EVERY_S + 1e-9)
    keep = np.r_[True, b[1:] != b[:-1]]
    st = meas.station_epoch[meas.station_epoch >= 0]
    keep |= np.isin(epochs, st)
    return keep


def true_biases(scn, shared, seed, measured, k):
    """The systematic gyro (rad/s) and accelerometer (m/s^2) errors at IMU samples ``k`` (the bias truth).

    Recomputed from the draw's sensor seed with :data:`SYSTEMATIC_TERMS` only
    (the terms draw from their own streams, so the draws are the run's),
    plus the gyros' vibration bias ``c_V V`` of the run; ``k`` indexes the
    IMU increments. With the scenario's g-sensitivity compensation
    (:func:`mwd.heading.compensate_g_sensitivity`) the gyro truth is that of
    the compensated increments, ``d theta - c_hat d v`` of these terms: what
    the compensation leaves of the g-sensitivity, less what it makes of the
    accelerometers' errors. Returns two arrays (len(k), 3).
    """
    s_sensors = np.random.SeedSequence(int(seed)).spawn(2)[0]
    terms = tuple(t for t in scn.terms if t in SYSTEMATIC_TERMS)
    ideal = shared.ideal
    sysm = sensors.corrupt(ideal, shared.ref, scn.model, scn.environment, seed=s_sensors, terms=terms)
    dt = ideal.dt
    bg = (sysm.imu.dtheta[k] - ideal.dtheta[k]) / dt
    if scn.g_compensation is not None:
        from .heading import compensation_coefficient

        bg = bg - compensation_coefficient(scn.model, scn.g_compensation) * sysm.imu.dv[k] / dt
    ba = (sysm.imu.dv[k] - ideal.dv[k]) / dt
    signs = measured.constants.get("gyro_vibration_signs")
    if signs is not None:
        bg = bg + scn.model.gyro.vibration_bias * measured.vibration[k + 1][:, None] * signs
    return bg, ba


def _peak_memory_mb():
    """Peak resident memory of this process (MB): Linux's VmHWM, which starts anew in a spawned worker
    (``ru_maxrss`` keeps the peak of the parent it was forked from), else ``ru_maxrss``."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _kind_rows(scn):
    return {k.name: int(k.rows(scn.aiding)) for k in KINDS}


def draw(scn, filter_name, seed, shared=None):
    """One draw: :func:`mwd.scenarios.run` with ``seed``, reduced to its row and its kept epochs.

    Returns ``(row, epochs)``: a dict (:data:`DRAW_COLUMNS`, the RMS columns,
    ``nis_sum_<kind>`` and ``nis_count_<kind>``; with the scenario's shock
    detection on also ``shock_intervals`` and, per kind, ``rejected_<kind>``
    and ``offered_<kind>``, the updates the gate rejected and was offered)
    and a DataFrame of the kept
    epochs (empty when the covariance stopped being positive definite).
    """
    t0 = time.perf_counter()
    shared = scenarios.error_free(scn) if shared is None else shared
    if filter_name == scenarios.STATIONS_ONLY:  # the station-only MWD survey of the same draws
        row, stations = survey_mode.stations_draw(scn, seed, shared)
        row.update(time_s=time.perf_counter() - t0, peak_memory_mb=_peak_memory_mb())
        return row, stations
    survey = scn.aiding.station_coordinates == "survey"
    row = {"seed": int(seed)}
    try:
        res = scenarios.run(scn, filter_name, seed=seed, shared=shared, full_cov=True,
                            smooth=survey and filter_name in ("ukf", "ekf"))
    except filters.FilterDivergence as exc:
        row.update({c: np.nan for c in metrics.RMS_COLUMNS})
        for kname in KIND_NAMES:
            row[f"nis_sum_{kname}"], row[f"nis_count_{kname}"] = np.nan, 0
        row.update(positive_definite=False, divergence=str(exc), time_s=time.perf_counter() - t0,
                   peak_memory_mb=_peak_memory_mb())
        return row, _empty_epochs()
    est, meas, ref = res.estimates, res.measurements, res.ref
    row.update({c: float(res.rms[c]) for c in metrics.RMS_COLUMNS})
    for i, kname in enumerate(KIND_NAMES):
        v = est.nis[:, i]
        ok = np.isfinite(v)
        row[f"nis_sum_{kname}"], row[f"nis_count_{kname}"] = float(v[ok].sum()), int(ok.sum())
    if res.shock_log is not None:  # shock detection on: what the detector did (mwd.shocks)
        row["shock_intervals"] = int(len(res.shock_log.intervals_s))
        for i, kname in enumerate(KIND_NAMES):
            rej = int(est.rejected[:, i].sum()) if est.rejected is not None else 0
            row[f"rejected_{kname}"] = rej
            row[f"offered_{kname}"] = int(est.updates[0].get(kname, 0)) + rej
    k0 = int(round(scn.alignment_s * ref.rate_hz))
    epochs = np.nonzero(meas.k > k0)[0]
    keep = kept_epochs(est.t, meas, epochs)
    j = np.nonzero(keep)[0]
    k = np.searchsorted(ref.t, est.t[j] - 1e-9)
    bg, ba = true_biases(scn, shared, seed, res.measured, k - 1)
    err = np.empty((j.size, N_STATES))
    # the true velocity is the vibrating tool's (as in metrics.navigation_errors)
    vib = scenarios.vibration_truth(scn, res.measured)
    v_true = ref.v_n[k] if vib is None else ref.v_n[k] + vib[k]
    for n, (jj, kk) in enumerate(zip(j, k)):
        x_est = filters.NavStates(est.q[jj:jj + 1], est.v[jj:jj + 1], est.pos[jj:jj + 1], est.bg[jj:jj + 1],
                                  est.ba[jj:jj + 1])
        x_true = filters.NavStates(ref.q_bn[kk:kk + 1], v_true[n:n + 1],
                                   np.array([[ref.lat[kk], ref.lon[kk], ref.h[kk]]]), bg[n:n + 1], ba[n:n + 1])
        err[n] = filters.boxminus(x_est, x_true)[0]
    _, a_e, _ = attitude.inc_azi_tf_from_C_bn(attitude.C_from_quat(est.q[j]))
    i_t, a_t, _ = attitude.inc_azi_tf_from_C_bn(ref.C_bn(k))
    # azimuth compared where metrics.navigation_errors compares it (NaN where the hole is near vertical)
    azi_err = np.where(np.isfinite(res.errors.azimuth_deg.to_numpy()[j]), wrap_pi(a_e - a_t), np.nan)
    cov = est.cov[j]
    out = {"seed": np.full(j.size, int(seed), np.int64), "t_s": est.t[j],
           "station": np.isin(epochs[j], meas.station_epoch), "azimuth_error_rad": azi_err}
    for i, name in enumerate(STATE_NAMES):
        out[f"err_{name}"] = err[:, i]
    for i, name in enumerate(STATE_NAMES):
        out[f"sigma_{name}"] = est.sigma[j, i]
    for g, idx in consistency.GROUPS.items():
        if g == "heading":
            out[f"nees_{g}"] = azi_err ** 2 / cov[:, idx[0], idx[0]]
        else:
            out[f"nees_{g}"] = consistency.nees(err, cov, idx)
    for i, kname in enumerate(KIND_NAMES):
        out[f"nis_{kname}"] = est.nis[j, i]
    if survey:  # the surveys at TD: the INS's forward and smoothed ones (mwd.survey_mode)
        row.update(survey_mode.td_row(survey_mode.survey_result(res, ("forward", "smoothed"))))
    row.update(positive_definite=True, divergence="", time_s=time.perf_counter() - t0,
               peak_memory_mb=_peak_memory_mb())
    return row, pd.DataFrame(out)


def _empty_epochs():
    cols = list(EPOCH_COLUMNS) + [f"err_{n}" for n in STATE_NAMES] + [f"sigma_{n}" for n in STATE_NAMES] \
        + [f"nees_{g}" for g in consistency.GROUPS] + [f"nis_{k}" for k in KIND_NAMES]
    return pd.DataFrame({c: pd.Series(dtype=np.int64 if c == "seed" else bool if c == "station" else float)
                         for c in cols})


def _draw_task(scn, filter_name, seed, shared):
    """The task a worker runs (``shared`` arrives once per worker, scattered)."""
    row, epochs = draw(scn, filter_name, seed, shared)
    return row, epochs


# --------------------------------------------------------------------------
# the output folder
# --------------------------------------------------------------------------

def _part_name(seed):
    return f"draw_{int(seed):010d}.parquet"


def _write_atomic(frame, path: Path):
    tmp = path.parent / f".{path.name}.{os.getpid()}.tmp"
    frame.to_parquet(tmp, index=False)
    os.replace(tmp, path)


def save_draw(out, row, epochs):
    """Write a draw's epochs, then its row, each under a temporary name renamed when complete."""
    out = Path(out)
    _write_atomic(epochs, out / "epochs" / _part_name(row["seed"]))
    _write_atomic(pd.DataFrame([row]), out / "draws" / _part_name(row["seed"]))


def done_seeds(out) -> set:
    """Seeds whose draw is complete in output folder ``out`` (its ``draws`` part exists)."""
    d = Path(out) / "draws"
    if not d.is_dir():
        return set()
    return {int(p.stem.split("_")[1]) for p in d.glob("draw_*.parquet")}


def manifest(scn, filter_name) -> dict:
    """What an output folder's results were made with."""
    return {"scenario_hash": scenario_hash(scn), "scenario": scn.name, "source": scn.source,
            "filter": filter_name, "package_version": __version__, "keep_every_s": KEEP_EVERY_S}


def prepare_folder(out, scn, filter_name, resume=False, option="--out"):
    """Check (or create) an output folder for a job; returns the seeds already done there.

    ValueError (naming ``option``) for a path that is a file, a folder holding another scenario's, filter's or
    package version's results, or one holding results without ``resume``.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{option}: {out}: is a file, not a folder")
    want = manifest(scn, filter_name)
    mpath = out / MANIFEST
    if mpath.exists():
        try:
            have = json.loads(mpath.read_text())
        except (OSError, ValueError) as exc:
            raise ValueError(f"{option}: {out}: cannot read {MANIFEST} ({exc})") from None
        for key, what in (("scenario_hash", "another scenario"), ("filter", "another filter"),
                          ("package_version", "another package version")):
            if have.get(key) != want[key]:
                raise ValueError(f"{option}: {out}: holds the results of {what} ({key} {have.get(key)!r}, this job "
                                 f"{want[key]!r}); give another folder")
        done = done_seeds(out)
        if done and not resume:
            raise ValueError(f"{option}: {out}: already holds {len(done)} draws of this scenario; "
                             "give --resume to continue it, or another folder")
        for sub in ("draws", "epochs"):  # parts an interrupted write left half-written
            for f in (out / sub).glob(".draw_*.tmp"):
                f.unlink(missing_ok=True)
        return done
    if out.exists() and any(p for p in out.iterdir() if not p.name.startswith(".")):
        raise ValueError(f"{option}: {out}: is not empty and holds no {MANIFEST}; give an empty or new folder")
    try:
        (out / "draws").mkdir(parents=True, exist_ok=True)
        (out / "epochs").mkdir(exist_ok=True)
        tmp = out / f".{MANIFEST}.tmp"
        tmp.write_text(json.dumps(want, indent=2) + "\n")
        os.replace(tmp, mpath)
    except OSError as exc:
        raise ValueError(f"{option}: {out}: cannot write the folder ({exc.strerror or exc})") from None
    return set()


def read_results(out):
    """The ``draws`` and ``epochs`` tables of an output folder, sorted by seed (and time)."""
    out = Path(out)
    parts = sorted((out / "draws").glob("draw_*.parquet"))
    if not parts:
        return pd.DataFrame(columns=["seed"]), _empty_epochs()
    seeds = [p.name for p in parts]
    draws = pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True)
    ep = [pd.read_parquet(out / "epochs" / s) for s in seeds]
    epochs = pd.concat(ep, ignore_index=True) if ep else _empty_epochs()
    draws = draws.sort_values("seed", kind="stable").reset_index(drop=True)
    # an INS job's kept epochs by time; a station-only survey's rows (mwd.survey_mode.station_rows) by station
    epochs = epochs.sort_values(["seed", "t_s" if "t_s" in epochs else "station"], kind="stable").reset_index(drop=True)
    return draws, epochs


# --------------------------------------------------------------------------
# the engine
# --------------------------------------------------------------------------

def check_seeds(runs, first_seed):
    """The seeds ``first_seed .. first_seed + runs - 1``; ValueError for fewer than one run or a bad seed."""
    for name, v, low in (("runs", runs, 1), ("first_seed", first_seed, 0)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise ValueError(f"{name}: {v!r} must be a whole number")
        if v < low:
            raise ValueError(f"{name}: {v} must be at least {low}")
    return list(range(int(first_seed), int(first_seed) + int(runs)))


def _connect(scheduler, timeout_s):
    from dask.distributed import Client

    try:
        return Client(scheduler, timeout=f"{timeout_s}s")
    except (OSError, TimeoutError) as exc:
        raise ValueError(f"scheduler: cannot reach {scheduler} within {timeout_s:g} s ({exc})") from None


def _local_client(workers):
    from dask.distributed import Client, LocalCluster

    env = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)  # inherited by the spawned worker processes before they import numba
    try:
        cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True, env=env,
                               dashboard_address=None, memory_limit=0, silence_logs=40)
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return Client(cluster), cluster


def run_draws(scn, filter_name, seeds, workers=None, scheduler=None, on_result=None, timeout_s=10.0,
              local_first=True):
    """Run the draws of ``seeds`` on a Dask cluster; ``on_result(row, epochs)`` is called as each completes.

    Parameters
    ----------
    scn : mwd.scenarios.Scenario
    filter_name : {"ukf", "ekf", "ukf-reduced"}
    seeds : list of int
        The draws to run.
    workers : int, optional
        Worker processes of the local cluster (default: the number of cores).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``); ValueError if it cannot be
        reached within ``timeout_s`` seconds.
    local_first : bool
        Run the first draw in this process before starting the workers (it warms the numba cache the
        local workers read).

    Returns
    -------
    list of (row, epochs)
        In the order of ``seeds``.
    """
    if filter_name != scenarios.STATIONS_ONLY:
        scenarios.check_filter(filter_name)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, (int, np.integer))
                                or workers < 1):
        raise ValueError(f"workers: {workers!r} must be a whole number, at least 1")
    seeds = [int(s) for s in seeds]
    results = {}
    if not seeds:
        return []
    client = cluster = None
    if scheduler is not None:
        client = _connect(scheduler, timeout_s)
    shared = scenarios.error_free(scn)
    todo = list(seeds)
    try:
        if local_first and scheduler is None:
            s = todo.pop(0)
            results[s] = draw(scn, filter_name, s, shared)
            if on_result is not None:
                on_result(*results[s])
        if todo:
            if client is None:
                client, cluster = _local_client(workers or os.cpu_count() or 1)
            from dask.distributed import as_completed

            sh = client.scatter(shared, broadcast=True)
            sc = client.scatter(scn, broadcast=True)
            futs = [client.submit(_draw_task, sc, filter_name, s, sh, key=f"mwd-draw-{filter_name}-{s}", pure=False)
                    for s in todo]
            for fut in as_completed(futs):
                row, epochs = fut.result()
                results[row["seed"]] = (row, epochs)
                if on_result is not None:
                    on_result(row, epochs)
                fut.release()
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    return [results[s] for s in seeds]


def rms_table(scn, filter_name="ukf", seeds=range(1, 6), workers=None, scheduler=None, local_first=True):
    """RMS table (one row per seed, :data:`mwd.metrics.RMS_COLUMNS`) of the same scenario run with several seeds.

    One seed's RMS is one draw of the sensor and aiding errors; this shows
    how far it moves from draw to draw. The draws run on Dask as in
    :func:`run_draws` (with ``local_first`` the first in this process, which
    warms the numba cache the workers read); each row equals
    :func:`mwd.scenarios.run` with its seed, bit for bit.
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds: give at least one seed")
    rows = run_draws(scn, filter_name, seeds, workers=workers, scheduler=scheduler, local_first=local_first)
    out = pd.DataFrame([{c: row[c] for c in metrics.RMS_COLUMNS} for row, _ in rows], index=seeds)
    out.index.name = "seed"
    return out


def run_job(scn, filter_name, runs, out, first_seed=1, workers=None, scheduler=None, resume=False, progress=None,
            timeout_s=10.0, on_start=None):
    """A Monte Carlo job into output folder ``out``: the draws not done there yet, each saved as it completes.

    ``progress(done, total)`` is called after each draw; ``on_start()``, when
    given, once every argument and the folder have been checked and before the
    first draw starts (the command line's note that the kernels compile). Returns
    :func:`read_results` of the folder. ValueError for bad arguments and the
    folder's problems (:func:`prepare_folder`, :func:`check_seeds`).
    """
    seeds = check_seeds(runs, first_seed)
    client_check = None
    if scheduler is not None:  # an unreachable scheduler is refused before anything is written
        client_check = _connect(scheduler, timeout_s)
        client_check.close()
    done = prepare_folder(out, scn, filter_name, resume=resume)
    todo = [s for s in seeds if s not in done]
    count = [len(seeds) - len(todo)]
    if progress is not None:
        progress(count[0], len(seeds))

    def saved(row, epochs):
        save_draw(out, row, epochs)
        count[0] += 1
        if progress is not None:
            progress(count[0], len(seeds))

    if on_start is not None and todo:
        on_start()
    run_draws(scn, filter_name, todo, workers=workers, scheduler=scheduler, on_result=saved, timeout_s=timeout_s)
    draws, epochs = read_results(out)
    return draws[draws.seed.isin(seeds)].reset_index(drop=True), epochs[epochs.seed.isin(seeds)].reset_index(drop=True)


# --------------------------------------------------------------------------
# the summary
# --------------------------------------------------------------------------

NEES_DOF = {g: len(idx) for g, idx in consistency.GROUPS.items()}


def rms_summary(draws) -> pd.DataFrame:
    """Mean, 5 % and 95 % of each RMS column over the draws whose covariance stayed positive definite."""
    ok = draws[draws.positive_definite.astype(bool)]
    cols = list(metrics.RMS_COLUMNS)
    return pd.DataFrame({"mean": ok[cols].mean(), "5%": ok[cols].quantile(0.05), "95%": ok[cols].quantile(0.95)}).T


def nees_summary(epochs, runs=None):
    """:func:`mwd.consistency.verdict` of the per-epoch average NEES of each group over the draws."""
    if epochs.empty:
        return pd.DataFrame()
    vals = epochs.rename(columns={f"nees_{g}": g for g in NEES_DOF})
    runs = epochs.seed.nunique() if runs is None else runs
    avg = consistency.average_nees(vals[["seed", "t_s", *NEES_DOF]], runs, NEES_DOF)
    return consistency.verdict(avg, list(NEES_DOF))


def nis_summary(draws, scn) -> pd.DataFrame:
    """:func:`mwd.consistency.nis_verdict` of each update kind over all updates of all draws."""
    ok = draws[draws.positive_definite.astype(bool)]
    sums = {k: float(ok[f"nis_sum_{k}"].sum()) for k in KIND_NAMES}
    counts = {k: int(ok[f"nis_count_{k}"].sum()) for k in KIND_NAMES}
    return consistency.nis_verdict(sums, counts, _kind_rows(scn))


def nis_word(mean, lo, hi) -> str:
    """``"inside"`` the bounds, ``"overconfident"`` above them (innovations larger than the filter expects) or
    ``"overcautious"`` below."""
    return "inside" if lo <= mean <= hi else "overconfident" if mean > hi else "overcautious"


def summary_text(draws, epochs, scn, filter_name) -> str:
    """The printed summary of a job: RMS mean and 5-95 %, NEES verdicts, NIS per kind, divergences."""
    n = len(draws)
    bad = draws[~draws.positive_definite.astype(bool)]
    lines = [f"{scn.name} ({filter_name.upper()}): {n} draws, seeds {int(draws.seed.min())}-{int(draws.seed.max())}"]
    if filter_name == scenarios.STATIONS_ONLY or "forward_err_n" in draws:
        lines += ["", survey_mode.summary_table(draws).to_string(float_format=lambda v: f"{v:.3f}")]
    if filter_name == scenarios.STATIONS_ONLY:
        return "\n".join(lines) + "\n"
    if len(bad) < n:
        lines += ["", "RMS errors over the draws (m, m/s, deg):",
                  rms_summary(draws).to_string(float_format=lambda v: f"{v:.3f}")]
        v = nees_summary(epochs)
        if not v.empty:
            v = v.copy()
            lo_hi = [consistency.chi2_bounds(max(epochs.seed.nunique(), 1), NEES_DOF[g]) for g in v.index]
            v.insert(1, "bounds", [f"{a:.2f}-{b:.2f}" for a, b in lo_hi])
            for c in ("inside", "above", "below"):
                v[c] = [f"{100 * x:.0f} %" for x in v[c]]
            v["median"] = [f"{x:.2f}" for x in v["median"]]
            lines += ["", f"Average NEES at the kept epochs against the 95 % bounds for {epochs.seed.nunique()} draws:",
                      v.to_string()]
        s = nis_summary(draws, scn)
        if not s.empty:
            s = s.copy()
            s["bounds"] = [f"{a:.3f}-{b:.3f}" for a, b in zip(s.lo, s.hi)]
            s["verdict"] = [nis_word(m, a, b) for m, a, b in zip(s["mean"], s.lo, s.hi)]
            s = s[["mean", "bounds", "verdict", "updates"]]
            s["mean"] = [f"{x:.3f}" for x in s["mean"]]
            lines += ["", "NIS of each update kind, averaged over all its updates:", s.to_string()]
    lines += ["", f"covariance not positive definite in {len(bad)} of {n} draws (positive definite in {n - len(bad)})"]
    lines += [f"  seed {int(r.seed)}: {r.divergence}" for r in bad.itertuples()]
    return "\n".join(lines) + "\n"

