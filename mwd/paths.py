"""Where the project's data files are, in a checkout and in an installed wheel.

The project keeps them in ``data/`` beside the package; a wheel ships the same
files inside the package as ``mwd/data`` (``pyproject.toml`` maps the package
``mwd.data`` to the folder ``data``). Notebooks run in ``book/`` and scripts
anywhere, so files are found from the package's own location, never from the
working directory.
"""

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def _data_dir() -> Path:
    installed = _PACKAGE / "data"
    return installed if installed.is_dir() else _PACKAGE.parent / "data"


#: the data folder, ``mwd/data`` in an installed wheel and the project's ``data/`` in a checkout
DATA_DIR = _data_dir()


def data_path(name: str) -> Path:
    """Path of a file in the data folder.

    Parameters
    ----------
    name : str
        File name relative to :data:`DATA_DIR`, e.g. ``"presets/stim300.yaml"``.

    Returns
    -------
    pathlib.Path
        The existing file.

    Raises
    ------
    ValueError
        Naming the file and the folder when it is missing.
    """
    p = DATA_DIR / name
    if not p.exists():
        raise ValueError(f"data file: {name!r} not found in {DATA_DIR}")
    return p


def resolve(name_or_path, folder: str = "", suffix: str = ".yaml") -> Path:
    """A file given by path, or by name in the data folder.

    An existing path is returned as it is. Otherwise a relative path is looked
    up in ``DATA_DIR / folder``, first as given and then, when it has no
    suffix, with `suffix` appended: ``resolve("case1", "scenarios")`` is
    ``DATA_DIR / "scenarios" / "case1.yaml"`` in a checkout and in a wheel
    alike. When nothing is found the path is returned unchanged so that the
    caller's reader reports it missing under the name the user gave.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A path, or a file name of the data folder with or without its suffix.
    folder : str
        Sub-folder of :data:`DATA_DIR` to look in (``""``, ``"presets"``, ``"scenarios"``).
    suffix : str
        Suffix tried for a bare name.

    Returns
    -------
    pathlib.Path
    """
    p = Path(name_or_path)
    if p.exists() or p.is_absolute():
        return p
    base = DATA_DIR / folder
    candidates = [base / p] + ([base / (p.name + suffix)] if not p.suffix and p.parent == Path(".") else [])
    for q in candidates:
        if q.is_file():
            return q
    return p
