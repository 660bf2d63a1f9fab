"""Regenerate the cached comparison of the reduced-cost UKF with the full UKF (and the EKF, optional).

Runs the Monte Carlo draws of every case and filter (:func:`mwd.reduced.comparison_draws`,
resumable: the draws are kept in ``--work``), times the filters side by side on one draw
of each case (:func:`mwd.reduced.filter_times`, kept in ``--work`` too), and writes

- ``data/results/reduced_ukf.csv``: per case and filter the mean RMS columns, the NEES shares
  inside the 95 % bounds and the filter time (:func:`mwd.reduced.comparison_table`);
- ``data/results/reduced_ukf_draws.csv``: the RMS columns of every draw (the test reruns one).

Both start with ``#`` lines naming the scenario hashes, the package version and the seeds.
The full comparison (5 cases x 20 draws, full UKF about 12 s a draw on a quiet 2-core machine)
takes about 40 min with one worker.

Usage: ``python tools/results_reduced.py [--cases case1,case2,...] [--seeds 1-20]
[--filters ukf,ukf-reduced] [--work FOLDER] [--workers 1] [--case-seeds case5=1-3] [--time-cases case1,case3]
[--no-times]``

``--times-only``: time the filters side by side on every case of ``--cases`` (first seed) and write those
times into the ``filter_s`` column of the cached ``reduced_ukf.csv`` (no draws are run; every other
column stays as it is), with the date and the load average in both files' ``filter_s`` line.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from seeds import seed_range  # tools/seeds.py, beside this script


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", default="case1,case2,case3,case4,case5")
    p.add_argument("--seeds", type=seed_range, default=list(range(1, 21)))
    p.add_argument("--filters", default="ukf,ukf-reduced")
    p.add_argument("--work", default="_build/results_reduced", help="folder of the Monte Carlo jobs (kept)")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--case-seeds", action="append", default=[], metavar="CASE=FIRST-LAST",
                   help="other seeds for one case (repeatable), e.g. case5=1-3")
    p.add_argument("--time-cases", default=None, help="the cases to time (default all of --cases; others NaN)")
    p.add_argument("--no-times", action="store_true", help="leave the filter times out (NaN)")
    p.add_argument("--out", default=None, help="folder for the two CSV files (default data/results)")
    p.add_argument("--times-only", action="store_true",
                   help="only time the filters and write the times into the cached table's filter_s column")
    p.add_argument("--repeats", type=int, default=1, help="timed rounds per case (the best is kept; default 1)")
    args = p.parse_args(argv)
    if args.times_only:
        return times_only(args)

    from mwd import __version__, metrics, montecarlo, reduced, scenarios
    from mwd.paths import DATA_DIR

    cases = args.cases.split(",")
    filters = args.filters.split(",")
    t0 = time.time()
    times = {}
    if not args.no_times:
        # the times first (they need no draws), kept in the work folder: a rerun reuses them
        store = Path(args.work) / f"filter_times_seed{args.seeds[0]}.json"
        done = json.loads(store.read_text()) if store.is_file() else {}
        for case in (args.time_cases.split(",") if args.time_cases else cases):
            if not all(f"{case}|{f}" in done for f in filters):
                for f, s in reduced.filter_times(case, filters, seed=args.seeds[0]).items():
                    done[f"{case}|{f}"] = s
                store.parent.mkdir(parents=True, exist_ok=True)
                store.write_text(json.dumps(done, indent=1))
            times.update({(case, f): done[f"{case}|{f}"] for f in filters})
        print("filter times (s):", times, flush=True)
    seeds = {case: args.seeds for case in cases}
    for item in args.caseseed_range:
        case, _, text = item.partition("=")
        if case not in seeds:
            p.error(f"--case-seeds: {case!r} is not one of --cases")
        seeds[case] = seed_range(text)
    draws, epochs = reduced.comparison_draws(cases, filters, seeds, args.work, workers=args.workers)
    table = reduced.comparison_table(draws, epochs, times)
    prov = {"made by": "tools/results_reduced.py", "package version": __version__,
            "seeds": ", ".join(f"{c} {s[0]}-{s[-1]}" for c, s in seeds.items()), "filters": ",".join(filters),
            "filter_s": f"Result.timings['filter'] of seed {args.seeds[0]}, filters side by side in one process"}
    for case in cases:
        prov[f"scenario hash {case}"] = montecarlo.scenario_hash(scenarios.load_scenario(case))
    out = Path(args.out) if args.out else DATA_DIR / "results"
    reduced.write_csv(table, out / Path(reduced.TABLE_FILE).name, prov)
    cols = ["case", "filter", "seed", "positive_definite", *metrics.RMS_COLUMNS]
    reduced.write_csv(draws[cols], out / Path(reduced.DRAWS_FILE).name, prov)
    print(table.to_string())
    print(f"written to {out} in {time.time() - t0:.0f} s")
    return 0


def times_only(args):
    """``--times-only``: the filters timed side by side on each case, written into the cached table's filter_s."""
    import os

    import numpy as np

    from mwd import reduced
    from mwd.paths import DATA_DIR

    cases = args.cases.split(",")
    filters = args.filters.split(",")
    src = DATA_DIR / "results"
    out = Path(args.out) if args.out else src
    table, prov = reduced.read_csv(src / Path(reduced.TABLE_FILE).name)
    loads = [os.getloadavg()[0]]
    table["filter_s"] = table["filter_s"].astype(float)
    for case in cases:
        times = reduced.filter_times(case, filters, seed=args.seeds[0], repeats=args.repeats)
        loads.append(os.getloadavg()[0])
        for f, sec in times.items():
            table.loc[(table.case == case) & (table["filter"] == f), "filter_s"] = sec
        print(f"{case}: " + ", ".join(f"{f} {sec:.2f} s" for f, sec in times.items())
              + f" (load average {loads[-1]:.1f})", flush=True)
    measured = (f"{time.strftime('%Y-%m-%d', time.gmtime())}, load average {min(loads):.1f}-{max(loads):.1f} "
                f"on {os.cpu_count()} cores, tools/results_reduced.py --times-only")
    prov.pop("filter_s measured", None)
    items = []
    for k, v in prov.items():  # the new line right after the filter_s line
        items += [(k, v)] + ([("filter_s measured", measured)] if k == "filter_s" else [])
    prov = dict(items)
    reduced.write_csv(table, out / Path(reduced.TABLE_FILE).name, prov)
    draws_in = src / Path(reduced.DRAWS_FILE).name  # the draws unchanged: only the provenance line added
    lines = [ln for ln in draws_in.read_text().splitlines(keepends=True) if not ln.startswith("# filter_s measured:")]
    at = next(i for i, ln in enumerate(lines) if ln.startswith("# filter_s:")) + 1
    lines.insert(at, f"# filter_s measured: {measured}\n")
    (out / draws_in.name).write_text("".join(lines))
    wide = table.pivot(index="case", columns="filter", values="filter_s")
    if {"ukf", "ukf-reduced"} <= set(wide.columns):
        print((wide["ukf-reduced"] / wide["ukf"]).rename("reduced / full").to_string(float_format=lambda v: f"{v:.3f}"))
    print(f"written to {out}; load averages {np.round(loads, 1).tolist()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
