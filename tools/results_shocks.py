"""Regenerate data/results/shocks.csv: the Monte Carlo draws of chapter 8's shock section.

    .venv/bin/python tools/results_shocks.py [--runs 20] [--workers 2]

Each configuration of mwd.shocks.RESULT_JOBS runs ``--runs`` draws (seeds 1..runs) with its filter on
Dask (mwd.montecarlo.run_draws); the table keeps one row per draw. The file's header comment records the
package version, the seeds and each scenario's hash; mwd.shocks.read_results refuses a file whose hashes or
version no longer match the package.
"""

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mwd import shocks  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=shocks.RESULT_RUNS)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    path = shocks.write_results(runs=args.runs, workers=args.workers)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
