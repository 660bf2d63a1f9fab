"""Regenerate the cached consistency ablations of chapter 5 part 4 (:mod:`mwd.ablation`).

Runs the Monte Carlo draws of every case of ``--cases`` under every ablation of ``--ablations``
(:func:`mwd.ablation.run`, resumable: each job keeps its draws in ``--work/<case>/<ablation>``),
and writes ``data/results/consistency_ablations.csv`` (the NEES shares per job, group and mode),
``consistency_ablations_draws.csv`` (every draw's RMS and mean NEES; the test reruns a few) and
``consistency_ablations_epochs.csv`` (the average NEES per kept epoch), each opening with ``#``
lines naming the package version, the seeds and each job's scenario hash.

With the compiled EKF a draw takes some 6 s (Case 1) and 4 s (Case 3) on one idle core, several
times that on a loaded one. The cache holds 30 draws of each case under the ablations the chapter
discusses (``--seeds 1-30 --ablations baseline,heading_white,vibration_remainder,from_sensors,
no_g_sensitivity,heading_station,attitude_rest_noise,no_vibration``: about 2.5 h with one worker on
the shared machine it was made on; then the remedies, ``--add --ablations remedies,heading_bias_state,
vibration_consider``: some 30 min).

With ``--add`` the jobs already in the cache that this run does not make are kept (the same seeds, package
version and scenario hashes: :func:`mwd.ablation.write_results`), so new ablations join it without the old ones
being rerun.

Usage: ``python tools/results_consistency.py [--cases case1_consistent_md,case3_consistent_md]
[--ablations baseline,heading_white,...] [--seeds 1-50] [--work FOLDER] [--workers 1] [--no-write] [--add]``
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from seeds import seed_range  # noqa: E402 (tools/seeds.py, beside this script)


def main(argv=None):
    from mwd import ablation, scenarios

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", default=",".join(ablation.CASES))
    p.add_argument("--ablations", default=",".join(ablation.ABLATIONS))
    p.add_argument("--seeds", type=seed_range, default=list(range(1, 51)))
    p.add_argument("--work", default=str(ROOT / "_build" / "consistency"), help="folder of the jobs' draws (kept)")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--out", default=None, help="folder of the three CSV files (default data/results)")
    p.add_argument("--no-write", action="store_true", help="run the draws, print the shares, write nothing")
    p.add_argument("--add", action="store_true", help="keep the cached jobs these ablations do not rerun "
                   "(the same seeds, package version and scenarios)")
    args = p.parse_args(argv)
    names = args.ablations.split(",")
    bad = [n for n in names if n not in ablation.ABLATIONS]
    if bad:
        print(f"results_consistency: unknown ablation {bad[0]!r} (known: {', '.join(ablation.ABLATIONS)})",
              file=sys.stderr)
        return 2
    jobs = {}
    for name in names:  # ablation by ablation, each on every case: an early stop leaves pairs
        for case in args.cases.split(","):
            t0 = time.time()
            draws, epochs = ablation.run(case, [name], args.seeds, args.work, workers=args.workers)[name]
            jobs[(case, name)] = draws, epochs
            avg = ablation.average(epochs, ablation.drilling_at(
                ablation.ablated(scenarios.load_scenario(case), name),
                sorted(set(epochs.t_s))))
            s = ablation.summarize(avg)
            shares = s[s["mode"] == "all"].set_index("group").inside_pct
            print(f"{case} {name}: {len(draws)} draws in {time.time() - t0:.0f} s; inside % "
                  + ", ".join(f"{g} {v:.1f}" for g, v in shares.items()), flush=True)
    if not args.no_write:
        path = ablation.write_results(jobs, args.seeds, args.out, add=args.add)
        print(f"written {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
