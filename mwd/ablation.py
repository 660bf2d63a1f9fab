"""Which term breaks the filters' consistency: Monte Carlo ablations of a consistent scenario.

The consistent scenarios (``case1_consistent_md``, ``case3_consistent_md``)
still fail the consistency goal (the average NEES of each state group inside
its 95 % bounds at 90 % of the kept epochs, :mod:`mwd.consistency`). An
ablation (:data:`ABLATIONS`) changes one thing of the scenario and the same
draws (the same seeds: every sensor error term and the aiding draw from their
own streams, so switching one off leaves the others as they were) are run
again:

* a *truth* ablation removes one term of the simulated truth, or makes it
  what the filter's model says it is (a sensor error term switched off via
  ``sensors.terms``; the velocity truth's slowly varying vibration remainder
  left to the errors, ``velocity_truth: vibrating_band``; the magnetometer
  headings given white errors of the variance the filter assumes,
  ``aiding.heading_error: white``). The NEES share it gains is what that
  term costs the filter;
* a *filter* ablation changes only the filter's noise or configuration: a
  fix, where one works. Three are the remedies the consistent scenarios with
  them (``case1_consistent_hb``, ``case3_consistent_hb``) carry: the
  heading-bias state per stop (``heading_bias_state``, one state more), the
  vibration velocity in the filter (``vibration_consider``: its slow
  remainder considered in the velocity covariance reported at rest, the ZUPT
  sigma of the stationary vibration) and the attitude noise at rest
  (``attitude_rest_noise``); ``remedies`` is the three together.

:func:`run` makes the draws (:func:`mwd.montecarlo.run_job`, resumable: one
output folder per case and ablation), :func:`summarize` reduces each job to
the share of kept epochs inside, above and below the bounds per group, over
all kept epochs and while drilling and at rest, :func:`write_results` writes
the cache (:data:`TABLE_FILE`, :data:`DRAWS_FILE`, :data:`EPOCHS_FILE` in
``data/results``, each opening with ``#`` provenance lines: package version,
seeds and each job's scenario hash) and :func:`read_results` reads it back,
refusing a stale one. ``python tools/results_consistency.py`` remakes it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from . import __version__, consistency, filters, metrics, montecarlo, scenarios
from .files import check_made_by, comment_fields, write_commented_csv
from .kinematics import DRILLING
from .paths import DATA_DIR

#: the state groups of the consistency goal
GROUPS = ("position", "velocity", "attitude", "heading")
#: the cached table of the jobs (in ``data/results``)
TABLE_FILE = "consistency_ablations.csv"
#: the cached rows of every draw (in ``data/results``)
DRAWS_FILE = "consistency_ablations_draws.csv"
#: the cached NEES at the kept epochs (in ``data/results``)
EPOCHS_FILE = "consistency_ablations_epochs.csv"
#: the scenarios ablated
CASES = ("case1_consistent_md", "case3_consistent_md")
REMEDY = "run tools/results_consistency.py"


def _without(term):
    def apply(scn):
        if term not in scn.terms:
            raise ValueError(f"ablation: the scenario {scn.name!r} has no sensor term {term!r} to switch off")
        return replace(scn, terms=tuple(t for t in scn.terms if t != term))
    return apply


def _aiding(**kw):
    return lambda scn: replace(scn, aiding=replace(scn.aiding, **kw))


@dataclass(frozen=True)
class Ablation:
    """One change of a scenario: ``kind`` ``"truth"`` or ``"filter"``, a reader's ``label``, ``apply(scn)``."""

    name: str
    kind: str
    label: str
    apply: object

    def __call__(self, scn):
        return self.apply(scn)


#: the ablations, by name; ``baseline`` is the scenario as it is
ABLATIONS = {a.name: a for a in (
    Ablation("baseline", "-", "the scenario as it is", lambda scn: scn),
    Ablation("vibration_remainder", "truth", "the vibration velocity's slow remainder left to the errors "
             "(velocity truth kept to the vibration band)", lambda scn: replace(scn, velocity_truth="vibrating_band")),
    Ablation("no_vibration", "truth", "no drilling vibration (sensor term vibration off)", _without("vibration")),
    Ablation("heading_white", "truth", "magnetometer headings with white errors of the filter's variance "
             "(no error shared within a stop)", _aiding(heading_error="white")),
    Ablation("no_g_sensitivity", "truth", "no gyro g-sensitivity (sensor term off)", _without("g_sensitivity")),
    Ablation("no_scale_factor", "truth", "no scale factors (sensor term off)", _without("scale_factor")),
    Ablation("no_temperature", "truth", "no temperature errors (sensor term off)", _without("temperature")),
    Ablation("heading_station", "filter", "one magnetometer survey per stop instead of one heading a second "
             "(aiding.heading_mode station)", _aiding(heading_mode="station")),
    Ablation("from_sensors", "filter", "the filter's noise densities and bias sigmas from the sensor model "
             "(filter.from_sensors)", lambda scn: replace(scn, filter=filters.config_from_sensors(
                 scn.model, scn.environment, scn.filter))),
    Ablation("attitude_rest_noise", "filter", "the attitude process noise at rest from the gyros' quiet angle "
             "random walk, Table 5-1's while drilling (filter.q_att_rest)", lambda scn: replace(
                 scn, q_att_rest=quiet_attitude_noise(scn))),
    Ablation("rotation_noise", "filter", "gyro-bias process noise where the string starts or stops turning "
             "(filter.rotation_noise)", lambda scn: replace(scn, rotation_noise=True)),
    Ablation("heading_bias_state", "filter", "the error a stop's magnetometer headings share a filter state, new "
             "at each stop; the headings keep their white noise (filter.heading_bias_state)",
             lambda scn: with_heading_bias(scn)),
    Ablation("vibration_consider", "filter", "the vibration velocity's slow remainder considered in the velocity "
             "covariance reported at rest (filter.consider_vibration), the ZUPT sigma of the stationary vibration",
             lambda scn: with_vibration_velocity(scn)),
    Ablation("remedies", "filter", "the filter remedies together: the heading-bias state, the remainder "
             "considered, the attitude noise at rest, the ZUPT sigma of the stationary vibration",
             lambda scn: remedied(scn)),
)}


def quiet_zupt_sigma(scn):
    """The ZUPT's standard deviation (m/s) the vibration model implies: the RMS velocity of the stationary
    vibration (:func:`mwd.aiding.vibration_velocity_rms`), at most the scenario's ``aiding.zupt_sigma``."""
    from .aiding import vibration_velocity_rms  # noqa: PLC0415

    env = scn.environment
    if "vibration" not in scn.terms or not env.vibration_stationary:
        return scn.aiding.zupt_sigma
    return min(vibration_velocity_rms(env.vibration_stationary, env.vibration_band), scn.aiding.zupt_sigma)


def with_vibration_velocity(scn):
    """``scn`` with the vibration velocity in the filter: its slow remainder considered at rest
    (``filter.consider_vibration``) and the ZUPT sigma of the stationary vibration (:func:`quiet_zupt_sigma`)."""
    return replace(scn, filter=replace(scn.filter, consider_vibration=True),
                   aiding=replace(scn.aiding, zupt_sigma=quiet_zupt_sigma(scn)))


def remedied(scn):
    """``scn`` with the heading-bias state (:func:`with_heading_bias`), the vibration remainder considered
    (``filter.consider_vibration``), the attitude noise at rest (:func:`quiet_attitude_noise`) and the ZUPT
    sigma of the stationary vibration (:func:`quiet_zupt_sigma`)."""
    return replace(with_vibration_velocity(with_heading_bias(scn)), q_att_rest=quiet_attitude_noise(scn))


def with_heading_bias(scn):
    """``scn`` with the heading-bias state (``filter.heading_bias_state``), the headings' white noise from its
    sensor model (:func:`mwd.consistency.heading_white_noise`), as the scenario file's switch gives it."""
    white = consistency.heading_white_noise(scn.model, scn.environment, scn.terms, scn.schedule.rate_hz,
                                            scn.aiding.update_rate)
    return replace(scn, filter=replace(scn.filter, heading_bias_state=True, heading_white=white))


def quiet_attitude_noise(scn):
    """The gyros' angle random walk at the scenario's stationary vibration level, ``white_noise (1 + n_V V)``
    (eq. 4.10; rad/sqrt(s)), at most the filter's ``q_att``: the attitude noise density at rest."""
    g = scn.model.gyro
    level = scn.environment.vibration_stationary if "vibration" in scn.terms else 0.0
    return min(g.white_noise * (1.0 + g.vibration_noise * level), scn.filter.q_att)


def ablated(scn, name):
    """The scenario ``scn`` with ablation ``name`` (a key of :data:`ABLATIONS`) applied."""
    if name not in ABLATIONS:
        raise ValueError(f"ablation: {name!r} is not one of {', '.join(ABLATIONS)}")
    return ABLATIONS[name](scn)


def job_name(case, name):
    """The output folder's and the tables' key of one case and ablation: ``<case>/<ablation>``."""
    return f"{case}/{name}"


def run(case, names, seeds, work, filter_name="ekf", workers=1, progress=None):
    """The draws of ``seeds`` of scenario ``case`` under each ablation of ``names``.

    Each job runs into ``work/<case>/<ablation>`` (:func:`mwd.montecarlo.run_job` with ``resume``: an
    interrupted job continues). Returns ``{name: (draws, epochs)}``.
    """
    base = scenarios.load_scenario(case)
    out = {}
    for name in names:
        scn = ablated(base, name)
        folder = Path(work) / case / name
        out[name] = montecarlo.run_job(scn, filter_name, len(seeds), folder, first_seed=int(seeds[0]),
                                       workers=workers, resume=True, progress=progress)
    return out


def drilling_at(scn, t_s):
    """Whether the tool is drilling at each of the times ``t_s`` (s): the mode of the filter epoch ending there."""
    ref = scenarios.reference(scn)
    k = np.clip(np.searchsorted(ref.t, np.asarray(t_s, float) - 1e-9), 0, len(ref.t) - 1)
    return np.asarray(ref.mode)[k] == DRILLING


def draw_rows(draws, epochs):
    """Per draw: seed, positive definiteness, the RMS columns and the mean over its kept epochs of each group's
    NEES (``mean_nees_<group>``): what the test reruns bit for bit."""
    mean = epochs.groupby("seed")[[f"nees_{g}" for g in GROUPS]].mean()
    rows = draws[["seed", "positive_definite", *metrics.RMS_COLUMNS]].set_index("seed")
    rows = rows.join(mean.rename(columns=lambda c: "mean_" + c))
    return rows.reset_index()


def average(epochs, drilling):
    """Per kept epoch the average NEES of each group over the draws (:func:`mwd.consistency.average_nees`), with
    ``drilling`` (bool, one per kept epoch of the index) as a column."""
    vals = epochs.rename(columns={f"nees_{g}": g for g in GROUPS})
    avg = consistency.average_nees(vals[["seed", "t_s", *GROUPS]], epochs.seed.nunique(),
                                   {g: montecarlo.NEES_DOF[g] for g in GROUPS})
    avg["drilling"] = np.asarray(drilling, bool)
    return avg


def summarize(avg):
    """Share of kept epochs inside, above and below the 95 % bounds (%), the median and the epochs, per group and
    mode (``all``, ``drilling``, ``at rest``): a long table, one row per group and mode."""
    rows = []
    for mode, m in (("all", np.ones(len(avg), bool)), ("drilling", avg.drilling.to_numpy()),
                    ("at rest", ~avg.drilling.to_numpy())):
        v = consistency.verdict(avg[m], GROUPS)
        for g in GROUPS:
            rows.append({"group": g, "mode": mode, "inside_pct": 100 * float(v.loc[g, "inside"]),
                         "above_pct": 100 * float(v.loc[g, "above"]), "below_pct": 100 * float(v.loc[g, "below"]),
                         "median": float(v.loc[g, "median"]), "epochs": int(v.loc[g, "epochs"])})
    return pd.DataFrame(rows)


def _write(path, frame, head, float_format=None):
    write_commented_csv(path, [f"{k}: {v}" for k, v in head.items()], frame, float_format)


#: the ablations whose per-epoch averages the cache keeps (the chapter's figure of the NEES over time)
EPOCH_JOBS = ("baseline", "vibration_remainder", "heading_white", "heading_bias_state", "vibration_consider",
              "remedies")


def write_results(jobs, seeds, folder=None, filter_name="ekf", add=False):
    """Write the cache from ``jobs`` (``{(case, name): (draws, epochs)}``, :func:`run`), all of ``seeds``.

    :data:`TABLE_FILE`: :func:`summarize` of each job; :data:`DRAWS_FILE`: :func:`draw_rows` of every draw
    (floats as pandas writes them: they read back bit for bit); :data:`EPOCHS_FILE`: for the ablations of
    :data:`EPOCH_JOBS`, the average NEES of each group at each kept epoch (5 digits, for the figures), whether
    the tool drills then and whether the epoch is a station update's. With ``add`` the jobs of the cache
    already in ``folder`` that ``jobs`` does not hold are kept as they are (:func:`read_results` checks them:
    the same package version and scenario hashes; the same seeds and filter are required), so new ablations
    join the cache without rerunning the old ones. Returns the table file's path.
    """
    folder = DATA_DIR / "results" if folder is None else Path(folder)
    seeds = [int(s) for s in seeds]
    head = {"made by": "tools/results_consistency.py", "package version": __version__,
            "filter": filter_name, "seeds": f"{seeds[0]}-{seeds[-1]}", "draws": len(seeds)}
    tables, rows, eps = [], [], []
    if add and (folder / TABLE_FILE).exists():
        old = read_results(folder)
        for key in ("filter", "seeds"):
            if str(old.meta.get(key)) != str(head[key]):
                raise ValueError(f"{folder / TABLE_FILE}: {key} {old.meta.get(key)!r}, the new jobs' "
                                 f"{head[key]!r}: add only jobs of the same {key}")
        for key, h in old.meta.items():
            if not key.startswith("scenario hash "):
                continue
            case, name = key[len("scenario hash "):].split("/")
            if (case, name) in jobs:
                continue
            head[key] = h
            sel = lambda f: f[(f.case == case) & (f.ablation == name)].drop(columns=["case", "ablation"])  # noqa
            tables.append(sel(old.table).assign(case=case, ablation=name))
            rows.append(sel(old.draws).assign(case=case, ablation=name))
            e = sel(old.epochs)
            if len(e):
                eps.append(e.assign(case=case, ablation=name))
    for (case, name), (draws, epochs) in jobs.items():
        have = sorted(int(s) for s in draws.seed)
        if have != seeds:
            raise ValueError(f"{job_name(case, name)}: the draws hold {len(have)} seeds, the cache wants {seeds[0]}-"
                             f"{seeds[-1]}")
        scn = ablated(scenarios.load_scenario(case), name)
        head[f"scenario hash {job_name(case, name)}"] = montecarlo.scenario_hash(scn)
        avg = average(epochs, drilling_at(scn, np.unique(epochs.t_s)))
        avg["station"] = epochs.groupby("t_s").station.any().reindex(avg.index).to_numpy()
        key = {"case": case, "ablation": name}
        tables.append(summarize(avg).assign(**key))
        rows.append(draw_rows(draws, epochs).assign(**key))
        if name in EPOCH_JOBS:
            eps.append(avg[[*GROUPS, "drilling", "station"]].reset_index().assign(**key))
    first = ["case", "ablation"]
    order = lambda f: f[first + [c for c in f.columns if c not in first]]  # noqa: E731
    _write(folder / DRAWS_FILE, order(pd.concat(rows, ignore_index=True)), head)
    _write(folder / EPOCHS_FILE, order(pd.concat(eps, ignore_index=True)), head, "%.5g")
    _write(folder / TABLE_FILE, order(pd.concat(tables, ignore_index=True)), head)
    return folder / TABLE_FILE


@dataclass
class Cache:
    """The cached ablations (:func:`read_results`)."""

    #: provenance (the ``#`` lines of the table file)
    meta: dict
    #: :func:`summarize` of every job, with ``case`` and ``ablation`` columns
    table: pd.DataFrame
    #: :func:`draw_rows` of every draw
    draws: pd.DataFrame
    #: the average NEES per kept epoch (``case``, ``ablation``, ``t_s``, the groups, ``drilling``, ``station``: the
    #: epoch of a station update)
    epochs: pd.DataFrame

    @property
    def runs(self) -> int:
        """The number of draws of each job."""
        return int(self.meta["draws"])

    def share(self, case, name, group, mode="all", column="inside_pct") -> float:
        """One job's share of kept epochs (%) for one group and mode (``all``, ``drilling``, ``at rest``):
        ``column`` ``inside_pct``, ``above_pct`` or ``below_pct`` of :func:`summarize`."""
        t = self.table
        row = t[(t.case == case) & (t.ablation == name) & (t.group == group) & (t["mode"] == mode)]
        if row.empty:
            raise ValueError(f"{TABLE_FILE}: no row of {job_name(case, name)}, group {group!r}, mode {mode!r}")
        return float(row[column].iloc[0])

    def inside(self, mode="all") -> pd.DataFrame:
        """Share inside the bounds (%) per job: index (case, ablation), one column per group."""
        t = self.table[self.table["mode"] == mode]
        return t.pivot_table(index=["case", "ablation"], columns="group", values="inside_pct", sort=False)[
            list(GROUPS)]

    def average(self, case, name) -> pd.DataFrame:
        """One job's average NEES per kept epoch with its 95 % bounds (the form :func:`mwd.plots.nees_figure`
        takes)."""
        e = self.epochs[(self.epochs.case == case) & (self.epochs.ablation == name)].set_index("t_s")
        if e.empty:
            raise ValueError(f"{EPOCHS_FILE}: no epochs of {job_name(case, name)}")
        out = e[[*GROUPS, "drilling", "station"]].copy()
        for g in GROUPS:
            out[f"{g}_lo"], out[f"{g}_hi"] = consistency.chi2_bounds(self.runs, montecarlo.NEES_DOF[g])
        return out


def read_results(folder=None, check=True) -> Cache:
    """The cached ablations; ValueError naming the file when it is missing, was made by another package version,
    or (``check``) a job's scenario no longer hashes as it did."""
    folder = DATA_DIR / "results" if folder is None else Path(folder)
    path = folder / TABLE_FILE
    meta = comment_fields(path, REMEDY)
    if check:
        jobs = [key[len("scenario hash "):].split("/") for key in meta if key.startswith("scenario hash ")]
        now = {f"scenario hash {case}/{name}": (f"{case}/{name}",
                                                montecarlo.scenario_hash(ablated(scenarios.load_scenario(case), name)))
               for case, name in jobs}
        check_made_by(path, meta, REMEDY, now, version_key="package version")
    for f in (DRAWS_FILE, EPOCHS_FILE):
        comment_fields(folder / f, REMEDY)
    return Cache(meta, pd.read_csv(path, comment="#"), pd.read_csv(folder / DRAWS_FILE, comment="#"),
                 pd.read_csv(folder / EPOCHS_FILE, comment="#"))


def term_table(cache: Cache, case, names=None, mode="all") -> pd.DataFrame:
    """The reader's table of one case: per ablation (rows, in :data:`ABLATIONS` order) and group, the share of
    kept epochs inside the bounds (%) with the term (the baseline) and without it (the ablation), and the gain.

    Returns a DataFrame, index the ablations' names, columns ``(group, "with")``, ``(group, "without")``,
    ``(group, "gain")``.
    """
    ins = cache.inside(mode).loc[case]
    names = [n for n in ABLATIONS if n != "baseline" and n in ins.index] if names is None else list(names)
    base = ins.loc["baseline"]
    cols = {}
    for g in GROUPS:
        cols[(g, "with")] = pd.Series(base[g], index=names)
        cols[(g, "without")] = ins.loc[names, g]
        cols[(g, "gain")] = ins.loc[names, g] - base[g]
    return pd.DataFrame(cols)


def term_rows(terms: pd.DataFrame, labels: dict) -> pd.DataFrame:
    """A :func:`term_table` as the reader's table: one row per ablation, its label (``labels``: name -> text),
    its kind (truth or filter) and per group ``with -> without`` (% inside, as text)."""
    rows = []
    for name in terms.index:
        row = {"change": labels[name], "kind": ABLATIONS[name].kind}
        for g in GROUPS:
            row[f"{g} (%)"] = f"{terms.loc[name, (g, 'with')]:.0f} → {terms.loc[name, (g, 'without')]:.0f}"
        rows.append(row)
    return pd.DataFrame(rows)
