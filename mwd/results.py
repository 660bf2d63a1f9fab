"""Cached Monte Carlo results: the book's hundreds of draws, computed once by ``make results``.

A Monte Carlo job (:func:`mwd.montecarlo.run_job`) of a thesis case takes
minutes to an hour; the book reads its results from ``data/results``
instead. Each job of :data:`JOBS` is kept there as four files, small enough
for version control:

``<job>.json``
    the manifest: scenario name, filter, seeds, the scenario's hash
    (:func:`mwd.montecarlo.scenario_hash`) and the package version the
    draws were made with;
``<job>.draws.parquet``
    one row per draw (:func:`mwd.montecarlo.draw`: the RMS errors, the NIS
    sums and counts of each update kind, positive definiteness);
``<job>.nees.parquet``
    the average over the draws, at each kept epoch, of the NEES of each
    state group (:func:`mwd.consistency.average_nees`: the average, its
    95 % bounds and whether it is inside) and of the NIS of each update
    kind (``nis_<kind>`` and ``nis_<kind>_count``);
``<job>.epochs.parquet``
    every kept epoch of the few seeds ``bit_seeds`` a test reruns bit for
    bit (none for most jobs).

:func:`load` refuses a cache whose scenario no longer hashes the same or
that another package version made, with a message saying to run
``make results``. ``python tools/make_results.py`` (``make results``) runs
the jobs and writes the files (:func:`write`).
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from . import __version__, consistency, diagnostics, montecarlo, scenarios

try:  # the lock of shared_summary (POSIX); without it two chapters may each make the same run
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None
from .paths import DATA_DIR
from .updates import KIND_NAMES

#: the cache folder (``data/results`` in a checkout, ``mwd/data/results`` in a wheel)
RESULTS_DIR = DATA_DIR / "results"


@dataclass(frozen=True)
class Job:
    """A cached Monte Carlo job: ``runs`` draws of a scenario of ``data/scenarios`` from seed ``first_seed``."""

    scenario: str
    filter: str
    runs: int
    first_seed: int = 1
    #: seeds whose kept epochs are cached in full, for the test that reruns them
    bit_seeds: tuple = ()

    @property
    def name(self) -> str:
        """``<scenario>_<filter>`` (the scenario file's stem), the files' stem."""
        return f"{Path(self.scenario).stem}_{self.filter}"


#: the jobs of ``make results``: the thesis' five cases with each filter, and the consistent variants of Cases 1
#: and 3, the last with the remedies of chapter 5 part 4 (the numbers of draws are what the cache holds; raise one
#: and ``make results`` runs that job again)
JOBS = {j.name: j for j in (
    Job("case1", "ekf", 100, bit_seeds=(1, 2)), Job("case2", "ekf", 20), Job("case3", "ekf", 100),
    Job("case4", "ekf", 20), Job("case5", "ekf", 20),
    Job("case1", "ukf", 100, bit_seeds=(1,)), Job("case3", "ukf", 100),
    Job("case1_consistent", "ekf", 100, bit_seeds=(1,)), Job("case3_consistent", "ekf", 100),
    Job("case1_consistent", "ukf", 10), Job("case3_consistent", "ukf", 10),
    Job("case1_consistent_md", "ekf", 100, bit_seeds=(1,)), Job("case3_consistent_md", "ekf", 100),
    Job("case1_consistent_hb", "ekf", 100, bit_seeds=(1,)), Job("case3_consistent_hb", "ekf", 100),
)}


@dataclass
class Cached:
    """A job read from the cache (:func:`load`)."""

    job: Job
    manifest: dict
    #: one row per draw, sorted by seed
    draws: pd.DataFrame
    #: per-epoch average NEES of each group (with bounds) and NIS of each kind, index ``t_s``
    nees: pd.DataFrame
    #: the kept epochs of ``job.bit_seeds``
    epochs: pd.DataFrame

    @property
    def runs(self) -> int:
        """The number of draws."""
        return len(self.draws)

    @property
    def scenario(self):
        """The parsed scenario (:func:`mwd.scenarios.load_scenario`)."""
        return scenarios.load_scenario(self.job.scenario)

    def nees_verdict(self) -> pd.DataFrame:
        """:func:`mwd.consistency.verdict` of the average NEES of each group."""
        return consistency.verdict(self.nees, list(montecarlo.NEES_DOF))

    def nis_verdict(self) -> pd.DataFrame:
        """:func:`mwd.montecarlo.nis_summary`: each update kind's NIS over all its updates of all draws."""
        return montecarlo.nis_summary(self.draws, self.scenario)

    def rms_summary(self) -> pd.DataFrame:
        """:func:`mwd.montecarlo.rms_summary`: mean, 5 % and 95 % of each RMS column."""
        return montecarlo.rms_summary(self.draws)

    @property
    def positive_definite(self) -> int:
        """The number of draws whose covariance stayed positive definite."""
        return int(self.draws.positive_definite.astype(bool).sum())


def average(epochs: pd.DataFrame, runs: int | None = None) -> pd.DataFrame:
    """The per-epoch averages over the draws that the cache keeps (``<job>.nees.parquet``).

    ``epochs``: the kept epochs of all draws (:func:`mwd.montecarlo.read_results`).
    Returns :func:`mwd.consistency.average_nees` of the groups' NEES plus,
    for each update kind, the average NIS ``nis_<kind>`` of the draws that
    had that update at the epoch and their number ``nis_<kind>_count``.
    """
    vals = epochs.rename(columns={f"nees_{g}": g for g in montecarlo.NEES_DOF})
    runs = epochs.seed.nunique() if runs is None else runs
    avg = consistency.average_nees(vals[["seed", "t_s", *montecarlo.NEES_DOF]], runs, montecarlo.NEES_DOF)
    grouped = epochs.groupby("t_s")
    for k in KIND_NAMES:
        avg[f"nis_{k}"] = grouped[f"nis_{k}"].mean()
        avg[f"nis_{k}_count"] = grouped[f"nis_{k}"].count().astype(np.int64)
    return avg


def _files(name, folder):
    folder = Path(folder)
    return {"manifest": folder / f"{name}.json", "draws": folder / f"{name}.draws.parquet",
            "nees": folder / f"{name}.nees.parquet", "epochs": folder / f"{name}.epochs.parquet"}


def _write_atomic(path: Path, write):
    tmp = path.parent / f".{path.name}.{os.getpid()}.tmp"
    write(tmp)
    os.replace(tmp, path)


def write(job: Job, draws: pd.DataFrame, epochs: pd.DataFrame, folder=RESULTS_DIR) -> dict:
    """Write a job's cache files from its draws and kept epochs (:func:`mwd.montecarlo.read_results`).

    The draws must be exactly the job's seeds (ValueError otherwise); the
    manifest is written last, so a cache without one is not read. Returns
    the manifest.
    """
    seeds = list(range(job.first_seed, job.first_seed + job.runs))
    have = sorted(int(s) for s in draws.seed)
    if have != seeds:
        raise ValueError(f"{job.name}: the draws hold seeds {have[:3]}... ({len(have)}), the job wants "
                         f"{job.first_seed}-{seeds[-1]} ({job.runs})")
    scn = scenarios.load_scenario(job.scenario)
    f = _files(job.name, folder)
    Path(folder).mkdir(parents=True, exist_ok=True)
    draws = draws.drop(columns=list(montecarlo.MACHINE_COLUMNS)).sort_values("seed").reset_index(drop=True)
    keep = epochs[epochs.seed.isin(job.bit_seeds)].reset_index(drop=True)
    avg = average(epochs, job.runs)
    _write_atomic(f["draws"], lambda p: draws.to_parquet(p, index=False))
    _write_atomic(f["nees"], lambda p: avg.to_parquet(p))
    _write_atomic(f["epochs"], lambda p: keep.to_parquet(p, index=False))
    man = {"job": job.name, "scenario": job.scenario, "filter": job.filter, "runs": job.runs,
           "first_seed": job.first_seed, "bit_seeds": list(job.bit_seeds),
           "scenario_hash": montecarlo.scenario_hash(scn), "package_version": __version__,
           "keep_every_s": montecarlo.KEEP_EVERY_S,
           "positive_definite": int(draws.positive_definite.astype(bool).sum())}
    _write_atomic(f["manifest"], lambda p: p.write_text(json.dumps(man, indent=2) + "\n"))
    return man


def check(name: str, folder=RESULTS_DIR, jobs=None) -> dict:
    """The manifest of cached job ``name``; ValueError when it is missing or stale.

    Stale: the job's scenario file now hashes differently
    (:func:`mwd.montecarlo.scenario_hash`), the package version differs,
    or the job's table entry (``jobs``, :data:`JOBS` by default) asks for other draws.
    """
    jobs = JOBS if jobs is None else jobs
    if name not in jobs:
        raise ValueError(f"results: {name!r} is not a cached job (jobs: {', '.join(jobs)})")
    job = jobs[name]
    f = _files(name, folder)
    redo = f"; run `make results` (or python tools/make_results.py {name})"
    if not f["manifest"].is_file():
        raise ValueError(f"{f['manifest']}: no cached results of {name}{redo}")
    man = json.loads(f["manifest"].read_text())
    now = montecarlo.scenario_hash(scenarios.load_scenario(job.scenario))
    if man.get("scenario_hash") != now:
        raise ValueError(f"{f['manifest']}: stale cache: scenario {job.scenario} now hashes {now[:12]}, the cached "
                         f"draws were made with {str(man.get('scenario_hash'))[:12]}{redo}")
    if man.get("package_version") != __version__:
        raise ValueError(f"{f['manifest']}: stale cache: made by mwd {man.get('package_version')}, this is "
                         f"mwd {__version__}{redo}")
    for key in ("filter", "runs", "first_seed"):
        if man.get(key) != getattr(job, key):
            raise ValueError(f"{f['manifest']}: stale cache: {key} {man.get(key)!r}, the job table says "
                             f"{getattr(job, key)!r}{redo}")
    return man


def load(name: str, folder=RESULTS_DIR, jobs=None) -> Cached:
    """Cached job ``name`` (a key of ``jobs``, :data:`JOBS` by default, e.g. ``"case1_ekf"``), checked by
    :func:`check`."""
    jobs = JOBS if jobs is None else jobs
    man = check(name, folder, jobs)
    f = _files(name, folder)
    nees = pd.read_parquet(f["nees"])
    return Cached(jobs[name], man, pd.read_parquet(f["draws"]), nees, pd.read_parquet(f["epochs"]))


def available(folder=RESULTS_DIR) -> list:
    """The jobs of :data:`JOBS` whose cache is present and current."""
    out = []
    for name in JOBS:
        try:
            check(name, folder)
        except ValueError:
            continue
        out.append(name)
    return out


def range_table(summaries: dict, thesis: pd.DataFrame, group: str, thesis_label="thesis") -> pd.DataFrame:
    """Monte Carlo RMS errors for readers: per case the mean and the 5-95 % range of the draws over the thesis.

    Parameters
    ----------
    summaries : dict
        Case label (``"Case 1"`` ...) -> :func:`mwd.montecarlo.rms_summary` of its draws (rows ``mean``,
        ``5%``, ``95%``), or a pair ``(summary, draws)`` to name the number of draws in the row label.
    thesis : pandas.DataFrame
        The thesis' RMS table (:func:`mwd.metrics.thesis_table`), index the cases.
    group : {"position", "velocity", "attitude"}
        The three columns (:data:`mwd.metrics.RMS_GROUPS`).

    Returns
    -------
    pandas.DataFrame
        Text, three rows per case: the mean (three significant digits), the 5-95 % range and the
        thesis' value, columns ``case``, ``run`` and the group's :data:`mwd.metrics.RMS_HEADERS`.
    """
    from .metrics import RMS_GROUPS, RMS_HEADERS

    if group not in RMS_GROUPS:
        raise ValueError(f"range_table: group: {group!r} is not one of {', '.join(RMS_GROUPS)}")
    cols = list(RMS_GROUPS[group])
    rows = []
    for case, s in summaries.items():
        n = None
        if isinstance(s, tuple):
            s, n = s[0], len(s[1])
        if case not in thesis.index:
            raise ValueError(f"range_table: thesis: no row {case!r}")
        mean_label = "mean" if n is None else f"mean of {n} draws"
        t = thesis.loc[case, cols]
        cells = [(mean_label, [f"{v:#.3g}" for v in s.loc["mean", cols]]),
                 ("5–95 %", [f"{a:#.3g}–{b:#.3g}" for a, b in zip(s.loc["5%", cols], s.loc["95%", cols])]),
                 (thesis_label, ["–" if not np.isfinite(v) else f"{v:g}" for v in t.to_numpy(float)])]
        for i, (run, vals) in enumerate(cells):
            rows.append({"case": case if i == 0 else "", "run": run, **dict(zip([RMS_HEADERS[c] for c in cols], vals))})
    return pd.DataFrame(rows)


def consistency_table(cached: dict) -> pd.DataFrame:
    """Share of kept epochs whose average NEES is inside its 95 % bounds, per group, for several cached jobs.

    ``cached``: label -> :class:`Cached`. Returns one row per label: the draws, and for position,
    velocity, attitude and heading the share inside (%), as numbers.
    """
    rows = {}
    for label, c in cached.items():
        v = c.nees_verdict()
        rows[label] = {"draws": c.runs, **{g: 100 * float(v.loc[g, "inside"])
                                          for g in ("position", "velocity", "attitude", "heading")}}
    return pd.DataFrame(rows).T.astype({"draws": int})


def nis_table(cached: dict) -> pd.DataFrame:
    """Each update kind's NIS over all its updates of all draws, with its verdict, for several cached jobs.

    ``cached``: label -> :class:`Cached`. Returns text, one row per label and kind with updates:
    columns ``job``, ``update``, ``mean NIS``, ``95 % bounds``, ``verdict``
    (:func:`mwd.montecarlo.nis_word`) and ``updates``.
    """
    rows = []
    for label, c in cached.items():
        v = c.nis_verdict()
        for i, (kind, r) in enumerate(v.iterrows()):
            rows.append({"job": label if i == 0 else "", "update": kind, "rows": int(montecarlo._kind_rows(
                c.scenario)[kind]), "mean NIS": f"{r['mean']:.3f}", "95 % bounds": f"{r.lo:.3f}–{r.hi:.3f}",
                "verdict": montecarlo.nis_word(r["mean"], r.lo, r.hi), "updates": f"{int(r.updates):,}"})
    return pd.DataFrame(rows)


def rms_change(base: Cached, other: Cached) -> pd.Series:
    """Relative change of each RMS column's mean, ``other`` against ``base`` (0.1 = 10 % worse), over the seeds
    both jobs ran (the same sensor and aiding draws when the scenarios share them)."""
    seeds = sorted(set(base.draws.seed) & set(other.draws.seed))
    if not seeds:
        raise ValueError(f"rms_change: {base.job.name} and {other.job.name} have no seed in common")
    pick = lambda c: montecarlo.rms_summary(c.draws[c.draws.seed.isin(seeds)]).loc["mean"]  # noqa: E731
    return pick(other) / pick(base) - 1.0


def verdict_by_mode(c: Cached, t_s, drilling, groups=("position", "velocity", "attitude", "heading")):
    """Share of kept epochs inside the 95 % bounds (%), per group, while drilling and at rest.

    ``t_s`` (s) and ``drilling`` (bool) give the mode at the filter epochs (e.g.
    ``Measurements.t`` and ``mode == DRILLING`` of :class:`mwd.aiding.Measurements`); each kept epoch takes the mode of
    the filter epoch it is. Returns a DataFrame, index ``drilling`` and ``at rest``, one column per group
    plus ``epochs``.
    """
    t_s = np.asarray(t_s, float)
    j = np.clip(np.searchsorted(t_s, c.nees.index.to_numpy() - 1e-6), 0, t_s.size - 1)
    dr = np.asarray(drilling, bool)[j]
    out = {}
    for name, m in (("drilling", dr), ("at rest", ~dr)):
        sub = c.nees[m]
        row = {}
        for g in groups:
            ok = sub[g].notna()
            row[g] = 100 * float(sub.loc[ok, f"{g}_inside"].mean()) if ok.any() else np.nan
        row["epochs"] = int(m.sum())
        out[name] = row
    return pd.DataFrame(out).T.astype({"epochs": int})


# ---------------------------------------------------------------------------------------------------------------
# Runs shared by the chapters of one build

#: the environment variable naming the folder where one build's chapters share their single runs
RUN_STORE_ENV = "MWD_RUN_STORE"


def shared_summary(scn, filter_name: str, seed: int, filter_options: dict | None = None, store=None,
                   result=None):
    """The :class:`mwd.diagnostics.RunSummary` of a run, computed once per book build.

    Several chapters show the same single run (for example the UKF on
    Case 1 with the scenario's seed). With a store folder (``store``, or the
    folder named by the environment variable :data:`RUN_STORE_ENV`, which
    ``tools/execute_notebooks.py`` sets to a folder it empties at the start of
    every build) the first chapter to ask runs it and keeps the summary there;
    a chapter asking later, or while it runs, waits for it and reads it. A
    file lock per run makes the wait; the summary is written to a temporary
    file and renamed, so a half-written one is never read. Without a store
    the run is simply made. The key is the scenario's hash
    (:func:`mwd.montecarlo.scenario_hash`), the filter, the seed and the
    options, so a run differing in any of them is its own.

    Parameters
    ----------
    scn : mwd.scenarios.Scenario
        The scenario.
    filter_name : str
        A filter of :func:`mwd.scenarios.check_filter`.
    seed : int
        The run's seed.
    filter_options : dict, optional
        Passed to :func:`mwd.scenarios.run`.
    store : str or pathlib.Path, optional
        The store folder (default: the environment variable, else none).
    result : mwd.scenarios.Result, optional
        This very run, already made by the caller (who needed more of it
        than the summary keeps): its summary is stored, or the stored one,
        the same bit for bit, returned, and nothing is run. Its scenario,
        filter and seed must be the ones given (``ValueError`` otherwise);
        that it was run with ``filter_options`` is the caller's word.
    """
    scenarios.check_filter(filter_name)
    store = store if store is not None else os.environ.get(RUN_STORE_ENV) or None
    if result is not None:
        made = (montecarlo.scenario_hash(result.scenario), result.filter_name, result.seed)
        if made != (montecarlo.scenario_hash(scn), filter_name, seed):
            raise ValueError(f"result: a run of scenario {result.scenario.name!r} with {result.filter_name!r}, "
                             f"seed {result.seed}, not of {scn.name!r} with {filter_name!r}, seed {seed}")

    def make():
        if result is not None:
            return diagnostics.summarize(result)
        return diagnostics.summarize(scenarios.run(scn, filter_name, seed=seed, filter_options=filter_options))

    if store is None:
        return make()
    folder = Path(store)
    folder.mkdir(parents=True, exist_ok=True)
    form = json.dumps([montecarlo.scenario_hash(scn), filter_name, int(seed), filter_options or {}],
                      sort_keys=True, default=repr)
    key = hashlib.sha256(form.encode()).hexdigest()[:24]
    path = folder / f"{key}.pickle"
    with open(folder / f"{key}.lock", "w") as lock:
        if fcntl is not None:
            fcntl.flock(lock, fcntl.LOCK_EX)
        if path.exists():
            with open(path, "rb") as f:
                return pickle.load(f)
        summary = make()
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        with open(tmp, "wb") as f:
            pickle.dump(summary, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
        return summary
