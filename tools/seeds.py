"""The seed-range argument of the results scripts in this folder (``--seeds FIRST-LAST``)."""

import argparse


def seed_range(text):
    """``"FIRST-LAST"`` (or one seed) as the list of seeds; argparse's error naming the text otherwise."""
    a, _, b = text.partition("-")
    try:
        lo, hi = int(a), int(b or a)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give seeds as FIRST-LAST, e.g. 1-20") from None
    if hi < lo:
        raise argparse.ArgumentTypeError(f"{text!r}: the last seed is before the first")
    return list(range(lo, hi + 1))
