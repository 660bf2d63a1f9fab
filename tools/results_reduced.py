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
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def _seeds(text):
    a, _, b = text.partition("-")
    try:
        lo, hi = int(a), int(b or a)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give seeds as FIRST-LAST, e.g. 1-20") from None
    if hi < lo:
        raise argparse.ArgumentTypeError(f"{text!r}: the last seed is before the first")
    return list(range(lo, hi + 1))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", default="case1,case2,case3,case4,case5")
    p.add_argument("--seeds", type=_seeds, default=list(range(1, 21)))
    p.add_argument("--filters", default="ukf,ukf-reduced")
    p.add_argument("--work", default="_build/results_reduced", help="folder of the Monte Carlo jobs (kept)")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--case-seeds", action="append", default=[], metavar="CASE=FIRST-LAST",
                   help="other seeds for one case (repeatable), e.g. case5=1-3")
    p.add_argument("--time-cases", default=None, help="the cases to time (default all of --cases; others NaN)")
    p.add_argument("--no-times", action="store_true", help="leave the filter times out (NaN)")
    p.add_argument("--out", default=None, help="folder for the two CSV files (default data/results)")
    args = p.parse_args(argv)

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
    for item in args.case_seeds:
        case, _, text = item.partition("=")
        if case not in seeds:
            p.error(f"--case-seeds: {case!r} is not one of --cases")
        seeds[case] = _seeds(text)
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


if __name__ == "__main__":
    sys.exit(main())
