"""The book's notebooks: how they are stored, and how they ran in the book build.

The storage checks always run. The execution checks read the executed copies
that the strict book build writes to ``_build/jupyter_execute`` (the notebooks are
executed by ``tools/execute_notebooks.py``, the build takes their outputs from its
cache); ``make test`` builds the book and then runs
this file with ``MWD_EXECUTED_NOTEBOOKS`` pointing there, so every notebook is
executed once and both the build and these checks see that one execution.
Without the variable the execution checks are skipped.
"""

import ast
import json
import os
import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
BOOK = ROOT / "book"
NOTEBOOKS = sorted(p for p in BOOK.rglob("*.ipynb") if ".ipynb_checkpoints" not in p.parts and "_build" not in p.parts)
EXECUTED = os.environ.get("MWD_EXECUTED_NOTEBOOKS")


def _cells(nb, kind="code"):
    return [c for c in json.loads(nb.read_text(encoding="utf-8"))["cells"] if c["cell_type"] == kind]


def _source(cell):
    return "".join(cell["source"])


def _toc_files(node):
    """Every ``file`` entry of a ``_toc.yml`` mapping, depth first."""
    if isinstance(node, dict):
        for key, value in node.items():
            if key in ("file", "root") and isinstance(value, str):
                yield value
            else:
                yield from _toc_files(value)
    elif isinstance(node, list):
        for item in node:
            yield from _toc_files(item)


def test_there_are_notebooks():
    assert NOTEBOOKS, "no notebooks under book/"


def test_toc_and_book_folder_agree():
    toc = list(_toc_files(yaml.safe_load((ROOT / "_toc.yml").read_text(encoding="utf-8"))))
    assert len(toc) == len(set(toc)), f"_toc.yml lists a file twice: {toc}"
    resolved = {}
    for entry in toc:
        found = [ROOT / f"{entry}{ext}" for ext in (".ipynb", ".md", ".rst") if (ROOT / f"{entry}{ext}").is_file()]
        assert len(found) == 1, f"_toc.yml: {entry}: expected one of .ipynb/.md/.rst, found {found}"
        resolved[entry] = found[0]
    documents = {p for p in BOOK.rglob("*") if p.suffix in (".ipynb", ".md", ".rst")
                 and ".ipynb_checkpoints" not in p.parts and "_build" not in p.parts}
    missing = sorted(str(p.relative_to(ROOT)) for p in documents - set(resolved.values()))
    assert not missing, f"book/ files that _toc.yml does not list (only_build_toc_files leaves them out): {missing}"


def test_the_parallel_executor_runs_every_notebook_of_the_toc():
    """tools/execute_notebooks.py executes what the build shows: every notebook of _toc.yml, once."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("execute_notebooks", ROOT / "tools" / "execute_notebooks.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    toc = list(_toc_files(yaml.safe_load((ROOT / "_toc.yml").read_text(encoding="utf-8"))))
    expected = [ROOT / f"{e}.ipynb" for e in toc if (ROOT / f"{e}.ipynb").is_file()]
    assert tool.toc_notebooks(ROOT) == expected


def test_api_page_documents_every_public_module():
    """book/api.rst has an automodule for each public module of mwd (private ones start with _)."""
    public = {f"mwd.{p.stem}" for p in (ROOT / "mwd").glob("*.py") if not p.stem.startswith("_")}
    text = (BOOK / "api.rst").read_text(encoding="utf-8")
    documented = set(re.findall(r"^\.\. automodule:: (mwd\.\w+)$", text, flags=re.M))
    assert public == documented, f"book/api.rst: missing {sorted(public - documented)}, stale {sorted(documented - public)}"


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_has_no_outputs(nb):
    stored = [i for i, c in enumerate(_cells(nb)) if c.get("outputs") or c.get("execution_count")]
    assert not stored, f"{nb.name}: code cells {stored} store outputs or execution counts; strip them before committing"


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_has_overview_and_summary(nb):
    text = "\n".join(_source(c) for c in _cells(nb, "markdown"))
    assert "## Overview" in text and "## Summary" in text, \
        f"{nb.name}: every chapter opens with an overview and ends with a summary"


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_first_code_cell_imports_mwd_and_sets_the_seed(nb):
    """The chapter pattern: the first code cell imports from the package and fixes ``SEED`` to an integer."""
    code = _cells(nb)
    assert code, f"{nb.name}: no code cells"
    tree = ast.parse(_source(code[0]))
    imports_mwd = any(isinstance(n, ast.ImportFrom) and n.level == 0 and (n.module or "").split(".")[0] == "mwd"
                      or isinstance(n, ast.Import) and any(a.name.split(".")[0] == "mwd" for a in n.names)
                      for n in tree.body)
    seeds = [n.value.value for n in tree.body if isinstance(n, ast.Assign) and isinstance(n.value, ast.Constant)
             and any(isinstance(t, ast.Name) and t.id == "SEED" for t in n.targets)]
    assert imports_mwd, f"{nb.name}: the first code cell does not import from mwd"
    assert len(seeds) == 1 and type(seeds[0]) is int and seeds[0] >= 0, \
        f"{nb.name}: the first code cell must set SEED to one non-negative integer literal, found {seeds}"


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_checks_its_results(nb):
    asserts = [i for i, c in enumerate(_cells(nb)) if any(isinstance(n, ast.Assert) for n in ast.walk(ast.parse(
        _source(c))))]
    assert asserts, f"{nb.name}: no code cell asserts anything; each chapter checks its numbers"


# --------------------------------------------------------------------------
# the executed copies of the strict book build
# --------------------------------------------------------------------------

def _executed(nb):
    if not EXECUTED:
        pytest.skip("execution checks need MWD_EXECUTED_NOTEBOOKS (make test sets it after the book build)")
    p = Path(EXECUTED) / nb.relative_to(ROOT)
    assert p.is_file(), f"{nb.name}: no executed copy {p}; did the book build run?"
    return p


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_executed_copy_is_of_this_notebook(nb):
    ran = [_source(c) for c in _cells(_executed(nb))]
    assert ran == [_source(c) for c in _cells(nb)], f"{nb.name}: the executed copy has other code; rebuild the book"


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_every_code_cell_ran_in_order(nb):
    counts = [c.get("execution_count") for c in _cells(_executed(nb)) if _source(c).strip()]
    assert all(isinstance(n, int) for n in counts), f"{nb.name}: cells that did not run: " \
        f"{[i for i, n in enumerate(counts) if not isinstance(n, int)]}"
    assert counts == sorted(counts) and len(set(counts)) == len(counts), f"{nb.name}: cells ran out of order: {counts}"


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_no_errors_or_tracebacks(nb):
    bad = []
    for i, c in enumerate(_cells(_executed(nb))):
        for out in c.get("outputs", []):
            if out["output_type"] == "error":
                bad.append((i, f"{out.get('ename')}: {out.get('evalue')}"))
            elif out["output_type"] == "stream" and out.get("name") == "stderr" and "Traceback" in "".join(out["text"]):
                bad.append((i, "".join(out["text"])[-300:]))
    assert not bad, f"{nb.name}: code cells with errors: {bad}"


def test_the_built_book_loads_mathjax_from_itself():
    """Every page that typesets math loads MathJax from the build (it reads offline), none from the network."""
    if not EXECUTED:
        pytest.skip("needs the book build (make test sets MWD_EXECUTED_NOTEBOOKS after it)")
    html = Path(EXECUTED).parent / "html"
    pages = sorted(html.rglob("*.html"))
    assert pages, f"no pages under {html}"
    loaded = {}
    for page in pages:
        for src in re.findall(r'<script[^>]*\bsrc="([^"]*mathjax[^"]*)"', page.read_text(encoding="utf-8"), re.I):
            assert not re.match(r"(https?:)?//", src), f"{page.relative_to(html)}: MathJax from the network: {src}"
            target = (page.parent / src.split("?")[0]).resolve()
            assert target.is_file(), f"{page.relative_to(html)}: {src} is not in the build"
            loaded[page.name] = src
    assert "ch02_1_frames_and_attitude.html" in loaded, "chapter 2 (equations) loads no MathJax"
