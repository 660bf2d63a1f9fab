"""The thesis' tables as transcribed, read from ``data/reference/``.

Each table the package, its tests and the book compare against (Tables 3-1
and 5-1 to 5-8) is one CSV file, ``data/reference/thesis_table_<n>_<m>.csv``,
whose header comment says where it is in the thesis, what was transcribed
and in which units. This module is the one reader of those files; nothing
else writes the thesis' numbers down.
"""

from __future__ import annotations

import pandas as pd

from . import paths
from .files import comment_lines

#: the thesis tables held in ``data/reference/``
TABLES = ("3-1", "5-1", "5-2", "5-3", "5-4", "5-5", "5-6", "5-7", "5-8")


def table_path(name: str):
    """Path of the CSV file of thesis table ``name`` (e.g. ``"5-7"``).

    Parameters
    ----------
    name : str
        The table number as the thesis prints it, one of :data:`TABLES`.

    Returns
    -------
    pathlib.Path
        ``data/reference/thesis_table_<n>_<m>.csv``.
    """
    if not isinstance(name, str) or name not in TABLES:
        raise ValueError(f"thesis table: {name!r} is not one of {', '.join(TABLES)}")
    return paths.data_path(f"reference/thesis_table_{name.replace('-', '_')}.csv")


def provenance(name: str) -> str:
    """The header comment of thesis table ``name``'s file, without the ``#`` marks.

    Parameters
    ----------
    name : str
        The table number, one of :data:`TABLES`.

    Returns
    -------
    str
        Where the table is in the thesis, what was transcribed, its units.
    """
    return "\n".join(comment_lines(table_path(name)))


def thesis_table(name: str) -> pd.DataFrame:
    """Thesis table ``name`` as printed, indexed by its first column (Table 5-1: its first two).

    Parameters
    ----------
    name : str
        The table number, one of :data:`TABLES`: ``"3-1"`` (survey methods,
        ft), ``"5-1"`` (IMU error budget, one row per sensor and term),
        ``"5-2"`` (initial errors), ``"5-3"`` (aiding accuracies, 1 sigma),
        ``"5-4"`` (the Type 2 well), ``"5-5"``/``"5-6"`` (outages of Cases 2
        and 4, s), ``"5-7"``/``"5-8"`` (RMS errors of the UKF and the EKF,
        Cases 1-5, columns as :data:`mwd.metrics.RMS_COLUMNS`).

    Returns
    -------
    pandas.DataFrame
        The table, units as its file's header comment states
        (:func:`provenance`).
    """
    path = table_path(name)
    df = pd.read_csv(path, comment="#", skipinitialspace=True)
    keys = [df.columns[0]] if df[df.columns[0]].is_unique else list(df.columns[:2])
    return df.set_index(keys)
