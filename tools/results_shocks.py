"""Regenerate data/results/shocks.csv: the Monte Carlo draws of chapter 8's shock section.

    .venv/bin/python tools/results_shocks.py [--workers 2] [--parts DIR]

Each configuration of mwd.shocks.RESULT_JOBS runs its draws (seeds from 1) with its filter on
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
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--parts", default="_build/results_shocks", help="folder keeping each finished job")
    ap.add_argument("--rehash", action="store_true",
                    help="only re-stamp the file for this package, after rerunning seed 1 of every job")
    args = ap.parse_args(argv)
    if args.rehash:
        path = shocks.rehash_results()
    else:
        path = shocks.write_results(workers=args.workers, part_dir=args.parts)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
