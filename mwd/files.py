"""Reading input files and writing output folders, with errors that name file, row and column.

Three pieces shared by the readers and the command line:

* :func:`check_input_file`: a path that must be an existing file (not a
  folder), else ValueError naming it;
* :func:`read_csv_columns`: numeric columns of a CSV table, matched by name
  ignoring case and surrounding spaces;
* :class:`OutputFolder`: all outputs of a run written into a hidden
  temporary folder and moved into place together at the end, or not at all.

Row numbering
-------------
Every message counts *data rows* from 1: row 1 is the first line below the
header, and blank lines are not rows. File line numbers are never used.
"""

from __future__ import annotations

import csv
import io
import os
import re
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd


def check_input_file(path, what="file") -> Path:
    """``path`` as a :class:`~pathlib.Path` if it is an existing file; ValueError naming it otherwise.

    Parameters
    ----------
    path : str or Path
        The file to read.
    what : str
        What the file is, for the message (``"file"``, ``"plan file"``, ...).
    """
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{p}: is a folder, not a {what}")
    if not p.exists():
        raise ValueError(f"{p}: no such {what}")
    return p


def _source_text(path):
    p = check_input_file(path)
    try:
        with open(p, encoding="utf-8-sig", newline="") as fh:
            return fh.read()
    except UnicodeDecodeError as exc:
        raise ValueError(f"{p}: not a readable CSV file (not UTF-8 text: {exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise ValueError(f"{p}: cannot read the file ({exc.strerror})") from None


def comment_lines(path, remedy="") -> list:
    """The ``#`` lines that open a text file (a cached table's provenance), without the ``#`` and one space.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    remedy : str, optional
        What to do when the file cannot be read, added to the error (e.g. the tool that writes it).

    Returns
    -------
    list of str
        The lines up to the first that does not start with ``#``, without their line ends.

    Raises
    ------
    ValueError
        Naming the file, when it cannot be read.
    """
    lines = []
    try:
        with open(path, encoding="utf-8") as fh:
            for line in fh:
                if not line.startswith("#"):
                    break
                lines.append(re.sub(r"^# ?", "", line.rstrip("\n")))
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({exc.strerror})" + (f"; {remedy}" if remedy else "")) from None
    return lines


def comment_fields(path, remedy="") -> dict:
    """The ``key: value`` lines of :func:`comment_lines` as a dict (the other lines left out)."""
    return dict(line.strip().split(": ", 1) for line in comment_lines(path, remedy) if ": " in line)


def check_made_by(path, meta: dict, remedy: str, scenarios: dict, version_key="package_version"):
    """Refuse a results file made by another package version or for scenarios that have changed since.

    Parameters
    ----------
    path : str or pathlib.Path
        The file, named in the message.
    meta : dict
        Its provenance lines (:func:`comment_fields`).
    remedy : str
        What remakes it, ending each message (e.g. ``"run tools/results_shocks.py"``).
    scenarios : dict
        ``{key in meta: (what, hash now)}``: the scenario hash each job was made with is ``meta[key]``;
        ``what`` names the job in the message.
    version_key : str
        The key of the package version in ``meta``.

    Raises
    ------
    ValueError
        Naming the file and the version or the job that no longer matches.
    """
    from . import __version__  # noqa: PLC0415 (the package imports this module)

    if meta.get(version_key) != __version__:
        raise ValueError(f"{path}: made by package version {meta.get(version_key)!r}, this is {__version__!r}; "
                         f"{remedy}")
    for key, (what, now) in scenarios.items():
        if meta.get(key) != now:
            raise ValueError(f"{path}: the scenario of {what} has changed since the file was made; {remedy}")


def write_commented_csv(path, comments, frame: pd.DataFrame, float_format=None) -> Path:
    """Write ``frame`` as CSV (no index) after its provenance lines, atomically: ``# `` + each line of
    ``comments`` (read back by :func:`comment_lines`), then the table; a temporary file beside ``path`` is
    renamed over it, so a half-written file is never read."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{os.getpid()}.tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write("".join(f"# {line}\n" for line in comments))
        frame.to_csv(f, index=False, float_format=float_format)
    os.replace(tmp, path)
    return path


def finished_part(part, scenario_hash, rows):
    """The rows of a finished job kept at ``part`` (:func:`keep_part`), or None when there is none or it is
    of another scenario hash or number of rows (the job is then run again)."""
    if part is None or not Path(part).exists():
        return None
    frame = pd.read_csv(part)
    if frame.scenario_hash.iloc[0] == scenario_hash and len(frame) == rows:
        return frame.drop(columns="scenario_hash")
    return None


def keep_part(part, frame: pd.DataFrame, scenario_hash):
    """Keep a finished job's rows at ``part`` (with its scenario hash), atomically; nothing when ``part`` is
    None."""
    if part is None:
        return
    part = Path(part)
    part.parent.mkdir(parents=True, exist_ok=True)
    tmp = part.parent / f".{part.name}.tmp"
    frame.assign(scenario_hash=scenario_hash).to_csv(tmp, index=False)
    os.replace(tmp, part)


def part_or_run(part, scenario_hash, rows, run):
    """A job's rows: those kept at ``part`` when they are of ``scenario_hash`` and ``rows`` long
    (:func:`finished_part`), else ``run()``'s frame, kept there for the next time (:func:`keep_part`)."""
    frame = finished_part(part, scenario_hash, rows)
    if frame is None:
        frame = run()
        keep_part(part, frame, scenario_hash)
    return frame


def read_csv_columns(path, columns):
    """Numeric columns of a CSV table with a header line.

    Column names are matched ignoring case and surrounding spaces; other
    columns are ignored. Rows are data rows counted from 1 (blank lines are
    skipped). A row may be shorter than the header (its missing cells are
    empty) but not longer.

    Parameters
    ----------
    path : str or Path
        The CSV file (UTF-8, optionally with a byte-order mark).
    columns : sequence of str
        The wanted column names, in the spelling used in messages.

    Returns
    -------
    dict of str to ndarray, shape (n,)
        One float array per wanted column, keyed as in ``columns``. Empty
        cells and cells such as ``nan`` or ``inf`` are not refused here
        (they come back as NaN or inf): the caller checks finiteness with
        its own message.

    Raises
    ------
    ValueError
        Naming the file (and row and column) for a missing or unreadable
        file, a missing column, a wanted column that two header names
        match, a row longer than the header, or a cell that is not a
        number.
    """
    p = Path(path)
    text = _source_text(p)
    try:
        rows = [[c.strip() for c in r] for r in csv.reader(io.StringIO(text))]
    except csv.Error as exc:
        raise ValueError(f"{p}: not a readable CSV file ({exc})") from None
    rows = [r for r in rows if r not in ([], [""])]
    if not rows:
        raise ValueError(f"{p}: not a readable CSV file (no header line)")
    header, data = rows[0], rows[1:]
    lower = {}
    for j, name in enumerate(header):
        lower.setdefault(name.lower(), []).append(j)
    idx = {}
    for name in columns:
        hits = lower.get(name.lower(), [])
        if not hits:
            raise ValueError(f"{p}: missing column {name} (found: {', '.join(h for h in header if h) or 'none'})")
        if len(hits) > 1:
            raise ValueError(f"{p}: columns {' and '.join(header[j] for j in hits)} both name column {name}; "
                             "keep one")
        idx[name] = hits[0]
    for k, r in enumerate(data):
        if len(r) > len(header):
            raise ValueError(f"{p}, row {k + 1}: {len(r)} fields, but the header names {len(header)} columns")
    out = {}
    for name in columns:
        j = idx[name]
        cells = pd.Series([r[j] if j < len(r) else "" for r in data], dtype=object)
        num = pd.to_numeric(cells.replace("", np.nan), errors="coerce")
        bad = num.isna() & (cells != "") & ~cells.str.lower().isin(("nan", "+nan", "-nan"))
        if bad.any():
            k = int(np.argmax(bad.to_numpy()))
            raise ValueError(f"{p}, row {k + 1}, column {name}: {cells.iloc[k]!r} is not a number")
        out[name] = num.to_numpy(dtype=float)
    return out


def first_non_finite(frame: pd.DataFrame):
    """``(row, column)`` of the first non-finite number of a frame's numeric columns (rows from 1), or None."""
    num = frame.select_dtypes(include="number")
    bad = ~np.isfinite(num.to_numpy(dtype=float))
    if not bad.any():
        return None
    k, j = np.argwhere(bad)[0]
    return int(k) + 1, str(num.columns[j])


def _plain_name(name):
    return isinstance(name, str) and not any(c in name for c in ',"\r\n') and name.strip() == name


def _fast_csv(frame):
    """Whether :func:`csv_text` formats ``frame`` itself: a plain DataFrame (not a subclass, which may write
    its own way) of float, integer and bool columns under plain, distinct names."""
    return (type(frame) is pd.DataFrame and len(frame.columns) > 0 and not isinstance(frame.columns, pd.MultiIndex)
            and not frame.columns.has_duplicates and all(_plain_name(c) for c in frame.columns)
            and all(isinstance(d, np.dtype) and d.kind in "fiub" for d in frame.dtypes))


def csv_text(frame: pd.DataFrame, float_format="%.10g") -> str:
    """``frame.to_csv(index=False, float_format=float_format, lineterminator="\\n")``, byte for byte, faster.

    pandas formats every cell through several layers of Python calls; for a
    frame of float, integer and bool columns under plain names this formats
    the whole body with one ``%``: a row of specifiers (``float_format`` for
    a float column, ``%s`` for the others) repeated for every row, applied
    to the cells row by row. A float column with NaN is formatted value by
    value first, NaN as an empty field, as pandas writes it. Any other frame (text or
    categorical columns, names that need quoting, a MultiIndex of columns,
    a subclass of DataFrame) goes to pandas.
    """
    if not _fast_csv(frame):
        return frame.to_csv(index=False, float_format=float_format, lineterminator="\n")
    header = ",".join(frame.columns) + "\n"
    n, m = frame.shape
    if not m or not n:
        return header
    # one %-format of the whole body: a row's specifiers repeated n times, the cells row by row
    cells = np.empty((n, m), dtype=object)
    specs = []
    for j, (name, kind) in enumerate(zip(frame.columns, [d.kind for d in frame.dtypes])):
        v = frame[name].to_numpy()
        if kind == "f":
            nan = np.isnan(v)
            if nan.any():  # NaN is an empty field: these cells go in formatted
                text = [float_format % x for x in v.tolist()]
                for i in np.flatnonzero(nan).tolist():
                    text[i] = ""
                cells[:, j] = text
                specs.append("%s")
            else:
                cells[:, j] = v.tolist()
                specs.append(float_format)
        else:
            cells[:, j] = v.tolist()
            specs.append("%s")
    row = ",".join(specs)
    return header + ((row + "\n") * n) % tuple(cells.ravel().tolist())


class OutputFolder:
    """Write all outputs of a run into ``path`` together, or leave it as it was.

    On entry (before any computing) the folder is checked: ``path`` must be
    a folder or not exist yet, and it (or the nearest existing parent) must
    be writable; a hidden temporary folder is created beside the outputs
    (inside ``path`` when it exists, beside it otherwise). Files are written
    there; :meth:`commit` moves them into place, first setting aside any old
    file of the same name and putting the old files back if a move fails.
    Other files in ``path`` are left alone. On leaving the ``with`` block,
    normally or by an exception (including ``KeyboardInterrupt``), the
    temporary folder and everything in it are removed.

    Parameters
    ----------
    path : str or Path
        The output folder.
    option : str
        How the folder was given, for messages (``"--out"``).

    Raises
    ------
    ValueError
        For a path that is a file, or a folder that cannot be written.
    """

    def __init__(self, path, option="out"):
        self.path = Path(path)
        self.option = option
        self.tmp = None
        self._names = []

    def _fail(self, what, exc=None):
        why = f" ({exc.strerror or exc})" if isinstance(exc, OSError) else ""
        return ValueError(f"{self.option}: {self.path}: {what}{why}")

    def __enter__(self):
        p = self.path
        if p.exists() and not p.is_dir():
            raise self._fail("is a file, not a folder")
        parent = p if p.exists() else p.parent
        probe = parent
        while not probe.exists():
            probe = probe.parent
        if not probe.is_dir():
            raise self._fail(f"{probe} is a file, not a folder")
        if not os.access(probe, os.W_OK | os.X_OK):
            raise self._fail(f"cannot write in {probe} (read-only)")
        try:
            parent.mkdir(parents=True, exist_ok=True)
            self.tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{p.name}.", suffix=".tmp"))
        except OSError as exc:
            raise self._fail("cannot create the output folder", exc) from None
        return self

    def __exit__(self, *exc):
        if self.tmp is not None and self.tmp.exists():
            shutil.rmtree(self.tmp, ignore_errors=True)
        self.tmp = None
        return False

    @property
    def staging(self) -> Path:
        """The temporary folder that files are written into before :meth:`commit`."""
        if self.tmp is None:
            raise RuntimeError("OutputFolder: use it in a with block")
        return self.tmp

    def add(self, name):
        """Note that a file ``name`` was written into :attr:`staging` by another writer."""
        if name not in self._names:
            self._names.append(name)

    def write_csv(self, name, frame, float_format="%.10g"):
        """Write ``frame`` as ``name`` (CSV, no index) into the temporary folder."""
        self.add(name)
        try:
            with open(self.staging / name, "w", newline="") as fh:
                if _fast_csv(frame):
                    fh.write(csv_text(frame, float_format))
                else:
                    frame.to_csv(fh, index=False, float_format=float_format, lineterminator="\n")
        except OSError as exc:
            raise self._fail(f"cannot write {name}", exc) from None

    def commit(self):
        """Move every written file into the output folder, all or none; returns their final paths (str)."""
        names = self._names + sorted(n.name for n in self.staging.iterdir() if n.name not in self._names)
        umask = os.umask(0)
        os.umask(umask)
        for n in names:
            os.chmod(self.staging / n, 0o666 & ~umask)
        if not self.path.exists():
            try:
                os.rename(self.staging, self.path)
            except OSError as exc:
                raise self._fail("cannot create the output folder", exc) from None
            self.tmp = None
            return [str(self.path / n) for n in names]
        old = self.staging / ".old"
        old.mkdir()
        moved, kept = [], []
        try:
            for n in names:
                final = self.path / n
                if final.exists():
                    os.replace(final, old / n)
                    kept.append(n)
                os.replace(self.staging / n, final)
                moved.append(n)
        except BaseException as exc:
            for n in moved:
                os.replace(self.path / n, self.staging / n)
            for n in kept:
                os.replace(old / n, self.path / n)
            if isinstance(exc, OSError):
                raise self._fail("cannot replace the old outputs; they are left as they were", exc) from None
            raise
        return [str(self.path / n) for n in names]
