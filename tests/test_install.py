"""The package installs anywhere: its wheel works outside the checkout.

``test_wheel_outside_checkout`` (marked ``slow``, ``-m "not slow"`` skips it) builds the wheel,
installs it into a fresh virtual environment and runs commands from a folder with no project files.
The environment borrows the third-party packages of the running interpreter (a ``.pth`` file), so
nothing is downloaded; that the wheel declares them is checked by ``test_every_import_is_declared``.
It borrows the checkout's compiled numba kernels too (:func:`_borrow_compiled_kernels`), so that it
loads them instead of spending most of a minute compiling them all again.
"""

import ast
import json
import os
import re
import shutil
import site
import subprocess
import sys
import sysconfig
import tomllib
from importlib.metadata import packages_distributions
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))

SHORT_PLAN = """\
name: short build-hold
type: build-hold
units: m
surface_lat: 51.2123
surface_lon: -114.0248
surface_elevation: 1119.0
kop_tvd: 30.0
build_rate: 15.0
target_tvd: 150.0
target_north: 60.0
target_east: 40.0
"""

SHORT_SCENARIO = """\
name: short
date: "2018-01-01"
seed: 3
plan: short_plan.yaml
schedule: {speed_mps: 0.5, stop_s: 60, rate_hz: 50, initial_s: 120}
sensors: {preset: stim300}
initial: {alignment_s: 60}
"""

PROBE = """\
import json, mwd
from mwd import scenarios, sensors
m = sensors.load_preset("stim300")
s = scenarios.load_scenario("case1")
print(json.dumps({"mwd": mwd.__file__, "data": str(mwd.paths.DATA_DIR), "preset": m.name,
                  "case1_plan": s.plan.name, "case1_model": s.model.name}))
"""


def _name(req):
    return re.split(r"[\s<>=!~;\[]", req, maxsplit=1)[0].lower().replace("_", "-")


def _third_party_imports():
    """Top-level names of every module imported by mwd/ that is neither stdlib nor mwd."""
    names = set()
    for f in (ROOT / "mwd").rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != "mwd"}


def test_every_import_is_declared():
    declared = {_name(r) for r in PYPROJECT["project"]["dependencies"]}
    dists = packages_distributions()
    imports = _third_party_imports()
    assert {"numpy", "numba", "allantools", "tqdm", "yaml"} <= imports  # the scan sees the package
    missing = {m: dists.get(m) for m in imports if not {_name(d) for d in dists.get(m, [m])} & declared}
    assert not missing, f"pyproject.toml [project] dependencies lack the distributions of {missing}"


def test_requirements_cover_the_package_and_its_extras():
    """requirements.txt, the book's environment, holds everything pyproject.toml asks for."""
    lines = (ROOT / "requirements.txt").read_text(encoding="utf-8").splitlines()
    pinned = {_name(x) for x in lines if x.strip() and not x.lstrip().startswith("#")}
    wanted = PYPROJECT["project"]["dependencies"] + sum(PYPROJECT["project"]["optional-dependencies"].values(), [])
    assert {_name(r) for r in wanted} - pinned == set()


def test_every_data_folder_ships():
    """Each folder under data/ is a package of the wheel (setuptools ships no data of an unlisted folder)."""
    folders = {"mwd.data"} | {"mwd.data." + ".".join(p.relative_to(ROOT / "data").parts)
                              for p in (ROOT / "data").rglob("*") if p.is_dir() and p.name != "__pycache__"}
    listed = {p for p in PYPROJECT["tool"]["setuptools"]["packages"] if p.startswith("mwd.data")}
    assert folders == listed, f"pyproject.toml [tool.setuptools] packages: list {sorted(folders - listed)}"
    kinds = {p.suffix for p in (ROOT / "data").rglob("*.*")}
    globs = {g.removeprefix("*") for g in PYPROJECT["tool"]["setuptools"]["package-data"]["*"]}
    assert kinds <= globs, f"pyproject.toml package-data: files of kinds {sorted(kinds - globs)} would not ship"


def test_every_code_package_ships():
    """Each folder of mwd/ with an __init__.py (mwd._kernels, ...) is a package of the wheel."""
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "mwd").rglob("__init__.py")}
    listed = {p for p in PYPROJECT["tool"]["setuptools"]["packages"] if not p.startswith("mwd.data")}
    assert found == listed, f"pyproject.toml [tool.setuptools] packages: {sorted(found ^ listed)}"


def _run(cmd, cwd, env=None, timeout=300):
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{' '.join(map(str, cmd))}: status {r.returncode}\n{r.stdout}\n{r.stderr}"
    return r.stdout


def _numba_cache_files(package):
    """The numba cache files under ``package`` (index ``.nbi``, data ``.nbc`` and the sources' digest):
    name -> (modification time in ns, size in bytes)."""
    return {f.relative_to(package).as_posix(): (f.stat().st_mtime_ns, f.stat().st_size)
            for d in package.rglob("__pycache__") for f in d.iterdir()
            if f.suffix in (".nbi", ".nbc") or f.name == "sources.sha256"}


def _borrow_compiled_kernels(installed):
    """Copy the checkout's numba cache files (``__pycache__`` beside each source) beside the installed sources.

    numba loads a cached kernel only when the index beside its source holds the SHA-256 of that source
    file's bytes and the hash of the function's bytecode, for the same numba, Python and CPU: the
    copies are used only where the installed module is byte for byte the checkout's (checked here first),
    that is, where compiling it again would compile the same source. The digest of the kernels' sources
    (``mwd._kernels._drop_stale_caches``) goes with them. Returns the copied files, as
    :func:`_numba_cache_files`.
    """
    src = ROOT / "mwd"
    for f in src.rglob("*.py"):
        if "__pycache__" not in f.parts:
            assert (installed / f.relative_to(src)).read_bytes() == f.read_bytes(), f.relative_to(ROOT)
    for rel in _numba_cache_files(src):
        (installed / rel).parent.mkdir(exist_ok=True)
        shutil.copy2(src / rel, installed / rel)
    return _numba_cache_files(installed)


@pytest.mark.slow
def test_wheel_outside_checkout(tmp_path):
    """The wheel, installed outside the checkout, runs ``plan`` and ``simulate`` from another folder with the
    checkout's output, byte for byte.

    The installed package starts with the checkout's compiled numba kernels beside its sources
    (:func:`_borrow_compiled_kernels`): numba uses a cached kernel only when the source file and the function's
    bytecode are those it was compiled from, which holds because the installed modules are the checkout's,
    byte for byte (checked). What the wheel decides is all still tested from the wheel: which modules and data
    files it ships, that they import and find their data from where pip put them, and every line of Python
    that runs; the machine code is what compiling those same sources gives (the checkout's kernels are
    themselves tested against their NumPy references in tests/test_kernels.py). That nothing was compiled
    anew is checked: no cache file of the installed package changed.
    """
    # build from a copy so that the checkout gets no build/ or egg-info folders
    src = tmp_path / "src"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(ROOT / "mwd", src / "mwd", ignore=ignore)
    shutil.copytree(ROOT / "data", src / "data", ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    _run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation", "-w",
          str(tmp_path / "dist"), str(src)], cwd=tmp_path)
    (wheel,) = (tmp_path / "dist").glob("mwd-*.whl")

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], cwd=tmp_path)
    py = venv / "bin" / "python"
    purelib = Path(_run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=tmp_path).strip())
    borrowed = dict.fromkeys([*site.getsitepackages(), sysconfig.get_paths()["purelib"]])
    (purelib / "borrowed_dependencies.pth").write_text("\n".join(borrowed) + "\n", encoding="utf-8")
    _run([py, "-m", "pip", "install", "--quiet", "--no-index", "--no-deps", str(wheel)], cwd=tmp_path)

    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "NUMBA_CACHE_DIR")}
    env["MPLBACKEND"] = "Agg"

    # the checkout's answers first: they compile into the checkout's numba cache whatever it lacks
    here = {**env, "PYTHONPATH": str(ROOT)}
    (work / "short_plan.yaml").write_text(SHORT_PLAN, encoding="utf-8")
    (work / "short.yaml").write_text(SHORT_SCENARIO, encoding="utf-8")
    listing_here = _run([sys.executable, "-m", "mwd", "plan", str(ROOT / "data" / "thesis_table_5_4.yaml")],
                        cwd=work, env=here)
    table_here = _run([sys.executable, "-m", "mwd", "simulate", "short.yaml"], cwd=work, env=here)
    borrowed_kernels = _borrow_compiled_kernels(purelib / "mwd")

    found = json.loads(_run([py, "-c", PROBE], cwd=work, env=env))
    assert Path(found["mwd"]).is_relative_to(purelib), found
    assert Path(found["data"]) == purelib / "mwd" / "data"
    assert found["preset"] and found["case1_plan"] and found["case1_model"], found
    for rel in ("presets/stim300.yaml", "scenarios/case1.yaml", "thesis_table_5_4.yaml"):
        assert (purelib / "mwd" / "data" / rel).read_bytes() == (ROOT / "data" / rel).read_bytes(), rel

    # the same answers as the checkout, byte for byte
    assert _run([py, "-m", "mwd", "plan", "thesis_table_5_4"], cwd=work, env=env) == listing_here
    table = _run([py, "-m", "mwd", "simulate", "short.yaml"], cwd=work, env=env)
    assert "short (UKF)" in table
    assert table == table_here
    # the installed package loaded the borrowed kernels: a compile would have written its index or data file
    assert _numba_cache_files(purelib / "mwd") == borrowed_kernels
