"""Regenerate data/results/interference_filter.csv: the filter runs of chapter 8's interference section.

    .venv/bin/python tools/results_interference.py [--runs 20] [--parts DIR]

Each scenario of mwd.interference.FILTER_JOBS runs seeds 1 .. runs with the EKF twice, without and with the
filter's interference states (mwd.interference.filter_draw), one draw after the other in this process; the table
keeps one row per draw. The header records the package version and each scenario's hash;
mwd.interference.read_filter_results refuses a file whose hashes or version no longer match the package.
"""

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mwd import interference  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=interference.FILTER_RUNS)
    ap.add_argument("--parts", default="_build/results_interference", help="folder keeping each finished job")
    args = ap.parse_args(argv)
    path = interference.write_filter_results(args.runs, part_dir=args.parts,
                                             progress=lambda label, seed: print(label, seed, flush=True))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
