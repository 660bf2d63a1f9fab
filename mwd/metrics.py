"""Navigation errors against the reference, their RMS, and the thesis' RMS tables (Tables 5-7, 5-8).

Errors are estimate minus truth at the filter epochs: position North, East
(the thesis' "Lat" and "Lon" columns, in metres) and height; velocity North,
East, Down; inclination, gravity toolface and azimuth (degrees). Azimuth and
gravity toolface do not exist in a vertical hole, so their errors are taken
only where the true inclination is at least ``min_inclination`` (5 deg by
default); the rest of the table covers the whole run.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from . import attitude, earth, reference
from .kinematics import DRILLING
from .units import DEG, wrap_pi

#: RMS table columns, as ``rms.csv`` names them (Table 5-7 layout)
RMS_COLUMNS = ("lat_m", "lon_m", "height_m", "vn_mps", "ve_mps", "vd_mps", "inclination_deg", "toolface_deg",
               "azimuth_deg")

def navigation_errors(ref, est, min_inclination=5.0 * DEG, vibration_velocity=None) -> pd.DataFrame:
    """Errors of the estimates at their epochs, columns as :data:`RMS_COLUMNS` plus ``t_s``.

    Parameters
    ----------
    ref : mwd.kinematics.Reference
        The true motion.
    est : mwd.filters.Estimates
        The filter's estimates; each epoch is compared with the reference
        sample at its time.
    min_inclination : float
        Inclination (rad) below which azimuth and gravity toolface are not
        compared.
    vibration_velocity : (n, 3) array, optional
        ENU velocity of the tool's vibration at the reference samples
        (:attr:`mwd.sensors.Measured.vibration_velocity`): the velocity is
        then compared with the motion the tool makes, the mean path plus
        its vibration.

    Returns
    -------
    pandas.DataFrame
        One row per epoch: ``t_s`` (s), position errors (m), velocity errors
        (m/s), attitude errors (deg, wrapped to (-180, 180]). Rows where the
        true inclination is below ``min_inclination`` carry NaN in the
        toolface and azimuth columns. A run that never reaches
        ``min_inclination`` (a vertical well) is compared by the package's
        zero-inclination rule (:mod:`mwd.attitude`) instead: azimuth is 0 in
        both, so its error is 0, and the toolface is the bearing of body
        ``z`` from north, so the toolface column holds the error of that
        bearing (the heading error).
    """
    k = np.searchsorted(ref.t, est.t - 1e-9)
    pos = earth.local_from_geodetic(est.pos[:, 0], est.pos[:, 1], est.pos[:, 2], ref.origin)
    d_pos = pos - ref.pos_w[k]
    d_v = est.v - ref.v_n[k]
    if vibration_velocity is not None:
        d_v = d_v - vibration_velocity[k]
    C_est = attitude.C_from_quat(est.q)
    C_true = ref.C_bn(k)
    i_e, a_e, t_e = attitude.inc_azi_tf_from_C_bn(C_est)
    i_t, a_t, t_t = attitude.inc_azi_tf_from_C_bn(C_true)
    ok = i_t >= min_inclination
    if ok.any():
        d_tf = np.where(ok, wrap_pi(t_e - t_t) / DEG, np.nan)
        d_azi = np.where(ok, wrap_pi(a_e - a_t) / DEG, np.nan)
    else:
        # bearing of body z: the third column of C_bn holds its East, North, Up components
        bz_e, bz_t = (np.arctan2(C[:, 0, 2], C[:, 1, 2]) for C in (C_est, C_true))
        d_tf = wrap_pi(bz_e - bz_t) / DEG
        d_azi = np.zeros(k.size)
    return pd.DataFrame({
        "t_s": est.t, "lat_m": d_pos[:, 0], "lon_m": d_pos[:, 1], "height_m": -d_pos[:, 2],
        "vn_mps": d_v[:, 1], "ve_mps": d_v[:, 0], "vd_mps": -d_v[:, 2],
        "inclination_deg": (i_e - i_t) / DEG,
        "toolface_deg": d_tf,
        "azimuth_deg": d_azi,
    })


def rms(errors: pd.DataFrame, t0=None, t1=None) -> pd.Series:
    """RMS of each error column over ``[t0, t1)`` (all by default), ignoring NaN."""
    e = errors
    if t0 is not None:
        e = e[e.t_s >= t0]
    if t1 is not None:
        e = e[e.t_s < t1]
    return np.sqrt((e[list(RMS_COLUMNS)] ** 2).mean(skipna=True))


def thesis_table(name="ukf") -> pd.DataFrame:
    """The thesis' Table 5-7 (``"ukf"``) or 5-8 (``"ekf"``): RMS errors of Cases 1-5.

    Parameters
    ----------
    name : {"ukf", "ekf"}
        The filter.

    Returns
    -------
    pandas.DataFrame
        Index ``"Case 1"`` ... ``"Case 5"``, columns :data:`RMS_COLUMNS`
        (m, m/s, deg), read by :func:`mwd.reference.thesis_table`.
    """
    tables = {"ukf": "5-7", "ekf": "5-8"}
    if name not in tables:
        raise ValueError(f"thesis_table: name: {name!r} is not 'ukf' or 'ekf'")
    table = reference.thesis_table(tables[name])
    table.index.name = None
    return table[list(RMS_COLUMNS)]


def outage_growth(errors: pd.DataFrame, outages, recover_s=120.0, measurements=None) -> pd.DataFrame:
    """Horizontal position error around each outage: at its start, its largest inside, and ``recover_s`` after it.

    One row per outage (start, end in s); errors in metres. With the run's
    ``measurements`` a column gives the share of the outage spent drilling
    (an outage during a connection loses nothing: the ZUPT comes from the
    tool itself).
    """
    e = errors
    horiz = np.hypot(e.lat_m.to_numpy(), e.lon_m.to_numpy())
    t = e.t_s.to_numpy()
    rows = []
    for a, b in outages:
        inside = (t >= a) & (t < b)
        if not inside.any():
            continue
        i0 = np.searchsorted(t, a)
        i1 = min(np.searchsorted(t, b + recover_s), t.size - 1)
        row = {"start_s": a, "end_s": b}
        if measurements is not None:
            mt = measurements.t
            w = (mt >= a) & (mt < b)
            row["drilling (%)"] = 100.0 * float(np.mean(measurements.mode[w] == DRILLING)) if w.any() else 0.0
        row.update({"at start (m)": horiz[max(i0 - 1, 0)], "largest inside (m)": horiz[inside].max(),
                    f"{recover_s:.0f} s after (m)": horiz[i1]})
        rows.append(row)
    return pd.DataFrame(rows)


def span(values, fmt):
    """The range of ``values`` as text, ``"lo–hi"`` formatted with ``fmt`` (``"lo"`` when both print alike).

    For prose that quotes a range of results, e.g. ``span([0.071, 0.079], ".2f")``
    gives ``"0.07–0.08"`` and ``span([0.5, 0.5004], ".2f")`` gives ``"0.50"``.
    """
    values = np.asarray(values, dtype=float)
    if values.size == 0 or not np.isfinite(values).all():
        raise ValueError(f"span: values must be finite and not empty, got {values!r}")
    lo, hi = f"{values.min():{fmt}}", f"{values.max():{fmt}}"
    return lo if lo == hi else f"{lo}–{hi}"


#: the reader's header of each RMS column: the quantity and its unit
RMS_HEADERS = {"lat_m": "N (m)", "lon_m": "E (m)", "height_m": "height (m)", "vn_mps": "vN (m/s)",
               "ve_mps": "vE (m/s)", "vd_mps": "vD (m/s)", "inclination_deg": "inc. (°)",
               "toolface_deg": "toolface (°)", "azimuth_deg": "azimuth (°)"}

#: the RMS columns in the three tables a reader meets: position, velocity, attitude
RMS_GROUPS = {"position": RMS_COLUMNS[:3], "velocity": RMS_COLUMNS[3:6], "attitude": RMS_COLUMNS[6:]}


def reader_table(book: pd.DataFrame, thesis: pd.DataFrame, group: str, book_label="this book",
                 thesis_label="thesis", ratio=True) -> pd.DataFrame:
    """One group of an RMS table for readers: per case the book's row over the thesis' (and their ratio).

    Parameters
    ----------
    book, thesis : pandas.DataFrame
        RMS errors, index the cases (``"Case 1"`` ...), columns
        :data:`RMS_COLUMNS` (m, m/s, deg); ``thesis`` must hold every case of
        ``book`` (e.g. :func:`thesis_table`).
    group : {"position", "velocity", "attitude"}
        Which three columns (:data:`RMS_GROUPS`).
    book_label, thesis_label : str
        The text of the ``run`` column in the book's and the thesis' rows.
    ratio : bool
        Add a row ``"ratio"``, book over thesis, under each case.

    Returns
    -------
    pandas.DataFrame
        Text, one row per case and source: columns ``case`` (given on a
        case's first row only), ``run``, and the group's
        :data:`RMS_HEADERS`. The book's values to three significant digits,
        the thesis' as printed (``:g``), ratios to two decimals, missing
        values as ``"–"``.
    """
    if group not in RMS_GROUPS:
        raise ValueError(f"reader_table: group: {group!r} is not one of {', '.join(RMS_GROUPS)}")
    cols = list(RMS_GROUPS[group])
    for name, frame in (("book", book), ("thesis", thesis)):
        missing = [c for c in cols if c not in frame.columns]
        if missing:
            raise ValueError(f"reader_table: {name}: no column {missing[0]!r}")
    absent = [c for c in book.index if c not in thesis.index]
    if absent:
        raise ValueError(f"reader_table: thesis: no row {absent[0]!r}")

    def text(values, fmt):
        return [("–" if not np.isfinite(v) else f"{v:{fmt}}") for v in np.asarray(values, dtype=float)]

    rows = []
    for case in book.index:
        b, t = book.loc[case, cols], thesis.loc[case, cols]
        entries = [(book_label, text(b, "#.3g")), (thesis_label, text(t, "g"))]
        if ratio:
            entries.append(("ratio", text(b.to_numpy(float) / t.to_numpy(float), ".2f")))
        for i, (run, values) in enumerate(entries):
            rows.append([case if i == 0 else "", run, *values])
    return pd.DataFrame(rows, columns=["case", "run", *(RMS_HEADERS[c] for c in cols)])


def markdown_table(table: pd.DataFrame) -> str:
    """A text table (e.g. :func:`reader_table`) as a Markdown pipe table, its numbers right-aligned.

    Parameters
    ----------
    table : pandas.DataFrame
        Cells of any type, written with ``str``; the index is left out.

    Returns
    -------
    str
        The header line, the alignment line (``---:`` for the columns after
        the first two) and one line per row, ``|`` escaped in cells.
    """
    def cell(v):
        return str(v).replace("|", "\\|")

    align = ["---" if i < 2 else "---:" for i in range(table.shape[1])]
    lines = ["| " + " | ".join(cell(c) for c in table.columns) + " |", "| " + " | ".join(align) + " |"]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in table.itertuples(index=False)]
    return "\n".join(lines)


def estimate_and_reference(estimates, errors: pd.DataFrame, origin) -> pd.DataFrame:
    """The filter's estimates and the reference at its epochs, the reference recovered as estimate minus error.

    What a run keeps without its 100 Hz reference (:class:`mwd.diagnostics.RunSummary`)
    is enough to draw the estimate against the truth: the errors of
    :func:`navigation_errors` are estimate minus truth.

    Parameters
    ----------
    estimates : mwd.filters.Estimates
        The filter's states at its epochs (``q`` (n, 4), ``v`` (n, 3) ENU in
        m/s, ``pos`` (n, 3) latitude, longitude (rad) and height (m)).
    errors : pandas.DataFrame
        :func:`navigation_errors` of the same epochs (n rows).
    origin : mwd.earth.SurfaceLocation
        The surface location the positions are taken about.

    Returns
    -------
    pandas.DataFrame
        ``t_s`` and, for each column ``c`` of :data:`RMS_COLUMNS`, ``c +
        "_est"`` and ``c + "_ref"``: North, East (m) and TVD (m, positive
        down, in the ``height_m`` columns); velocity North, East, Down
        (m/s); inclination, toolface and azimuth (deg, the last two in
        [0, 360), NaN in the reference where the error is NaN).
    """
    est = estimates
    if len(errors) != len(est.t):
        raise ValueError(f"estimate_and_reference: errors: {len(errors)} rows for {len(est.t)} epochs")
    pos = earth.local_from_geodetic(est.pos[:, 0], est.pos[:, 1], est.pos[:, 2], origin)
    inc, azi, tf = attitude.inc_azi_tf_from_C_bn(attitude.C_from_quat(est.q))
    values = {"lat_m": pos[:, 0], "lon_m": pos[:, 1], "height_m": pos[:, 2],
              "vn_mps": est.v[:, 1], "ve_mps": est.v[:, 0], "vd_mps": -est.v[:, 2],
              "inclination_deg": inc / DEG, "toolface_deg": tf / DEG, "azimuth_deg": azi / DEG}
    out = {"t_s": np.asarray(est.t, dtype=float)}
    for c in RMS_COLUMNS:
        e = errors[c].to_numpy(float)
        ref = values[c] + e if c == "height_m" else values[c] - e  # a height error is minus a TVD error
        if c in ("toolface_deg", "azimuth_deg"):
            ref = np.mod(ref, 360.0)
        out[c + "_est"] = values[c]
        out[c + "_ref"] = ref
    return pd.DataFrame(out)


def goal_table(figures, source="benchmark record") -> pd.DataFrame:
    """The figures that carry a goal, each against it: what a benchmark record (``benchmarks/record.py``) holds.

    Parameters
    ----------
    figures : list of dict
        Each with ``key``, ``label``, ``value`` and ``unit``, and ``goal``
        (a number, or ``None`` for a figure without one) and ``goal_is``
        (``"max"``: the value should be at most the goal; ``"min"``: at
        least).
    source : str
        Named in the error message (e.g. the record's file).

    Returns
    -------
    pandas.DataFrame
        Indexed by ``key``, one row per figure with a goal: ``figure`` (the
        label), ``goal`` (e.g. ``"<= 6 s"``), ``measured``, ``met`` (bool)
        and ``verdict`` (``"met"``, or ``"missed by"`` the difference and its
        share of the goal). Times and ratios are given to three significant
        figures.

    Raises
    ------
    ValueError
        Naming the source, the figure and the field when a field is missing
        or a value is not a finite number.
    """
    def number(v, what, key):
        try:
            x = float(v)
        except (TypeError, ValueError):
            x = math.nan
        if not math.isfinite(x):
            raise ValueError(f"{source}: figure {key!r}: {what} {v!r} is not a finite number")
        return x

    def fmt(x, unit):
        text = f"{x:.3g}" if abs(x) < 1000 else f"{x:,.0f}"
        return text + ("x" if unit == "x" else f" {unit}" if unit else "")

    rows = {}
    for f in figures:
        key = f.get("key", "?")
        for field in ("label", "value", "unit", "goal", "goal_is"):
            if field not in f:
                raise ValueError(f"{source}: figure {key!r}: no {field!r}")
        if f["goal"] is None:
            continue
        if f["goal_is"] not in ("max", "min"):
            raise ValueError(f"{source}: figure {key!r}: goal_is {f['goal_is']!r}: expected 'max' or 'min'")
        value, goal = number(f["value"], "value", key), number(f["goal"], "goal", key)
        met = value <= goal if f["goal_is"] == "max" else value >= goal
        short = abs(value - goal)
        verdict = "met" if met else f"missed by {fmt(short, f['unit'])} ({100 * short / abs(goal):.0f} %)"
        rows[key] = {"figure": f["label"], "goal": ("<= " if f["goal_is"] == "max" else ">= ") + fmt(goal, f["unit"]),
                     "measured": fmt(value, f["unit"]), "met": met, "verdict": verdict}
    return pd.DataFrame.from_dict(rows, orient="index", columns=["figure", "goal", "measured", "met", "verdict"])
