"""The book's notebooks: how they are stored, and how they ran in the book build.

The storage checks always run. The execution checks read the executed copies
that ``tools/execute_notebooks.py`` writes to ``_build/executed`` when it executes
the notebooks for the strict book build (which takes their outputs from its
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


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_kernel_stayed_within_the_memory_budget(nb):
    """The peak resident memory of each notebook's kernel, as tools/execute_notebooks.py measured it."""
    import importlib.util

    _executed(nb)
    spec = importlib.util.spec_from_file_location("execute_notebooks", ROOT / "tools" / "execute_notebooks.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    peaks = json.loads((Path(EXECUTED) / "kernel_peaks.json").read_text(encoding="utf-8"))
    peak = peaks[nb.relative_to(ROOT).as_posix()]
    assert 0 < peak <= tool.KERNEL_BUDGET_MB, f"{nb.name}: its kernel peaked at {peak:,.0f} MiB, " \
        f"over the book's {tool.KERNEL_BUDGET_MB:,} MiB"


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


# --------------------------------------------------------------------------
# the book as a textbook: thesis figures named in captions, code that fits, plumbing out of the flow
# --------------------------------------------------------------------------

# the thesis' data-bearing figures (thesis list of figures: 4-4 to 4-7, 5-2, 5-3, 5-6 to 5-43 without the
# interface screenshot 5-4 and the block diagram 5-5, which the book draws as a diagram of its own)
THESIS_FIGURES = ({f"4-{i}" for i in range(4, 8)} | {"5-2", "5-3"}
                  | {f"5-{i}" for i in range(6, 44)})
_FIG_REF = re.compile(r"\(thesis (Figs?)\. ([^)]*)\)")
_FIG_NUM = re.compile(r"(\d+)-(\d+)")


def _thesis_figures_named(caption):
    """The thesis figures a caption says it regenerates: "(thesis Fig. 5-12)", "(thesis Figs. 5-23 to 5-28)",
    "(thesis Figs. 5-9 and 5-11)", "(thesis Figs. 5-9, 5-11, 5-13)"."""
    named = set()
    for _, body in _FIG_REF.findall(caption):
        for part in re.split(r",| and ", body):
            nums = _FIG_NUM.findall(part)
            if " to " in part and len(nums) == 2 and nums[0][0] == nums[1][0]:
                named |= {f"{nums[0][0]}-{i}" for i in range(int(nums[0][1]), int(nums[1][1]) + 1)}
            else:
                named |= {f"{a}-{b}" for a, b in nums}
    return named


def _captions(nb):
    """Figure captions of a notebook: the cells' ``mystnb.figure.caption`` and the bodies of the markdown
    ``{figure}`` / ``{glue:figure}`` directives."""
    cells = json.loads(nb.read_text(encoding="utf-8"))["cells"]
    out = [c.get("metadata", {}).get("mystnb", {}).get("figure", {}).get("caption", "") for c in cells
           if c["cell_type"] == "code"]
    fence = re.compile(r"^(`{3,}|:{3,})\{(?:glue:)?figure\}[^\n]*\n(.*?)^\1", re.M | re.S)
    for c in cells:
        if c["cell_type"] == "markdown":
            out += [body for _, body in fence.findall(_source(c))]
    return [c for c in out if c]


def test_caption_parser_reads_the_book_forms():
    assert _thesis_figures_named("errors (thesis Fig. 5-12)") == {"5-12"}
    assert _thesis_figures_named("x (thesis Figs. 5-23 to 5-28)") == {f"5-{i}" for i in range(23, 29)}
    assert _thesis_figures_named("x (thesis Figs. 5-9 and 5-11)") == {"5-9", "5-11"}
    assert _thesis_figures_named("x (thesis Figs. 5-9, 5-11, 5-13)") == {"5-9", "5-11", "5-13"}
    assert _thesis_figures_named("Fig. 5-12 of the thesis") == set()


def test_every_thesis_figure_is_regenerated_and_named_in_a_caption():
    named = set()
    for nb in NOTEBOOKS:
        for caption in _captions(nb):
            named |= _thesis_figures_named(caption)
    assert len(THESIS_FIGURES) == 44
    missing = sorted(THESIS_FIGURES - named, key=lambda f: tuple(map(int, f.split("-"))))
    assert not missing, f"thesis figures no caption names: {missing}"


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_code_fits_the_page(nb):
    long = [(i, line) for i, c in enumerate(_cells(nb)) for line in _source(c).splitlines() if len(line) > 88]
    assert not long, f"{nb.name}: {len(long)} code lines longer than 88 characters, first in cell {long[0][0]}"


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_check_cells_are_out_of_the_reading_flow(nb):
    """A code cell of nothing but asserts (and the names they need) is tagged remove-input or remove-cell."""
    bare = []
    for i, c in enumerate(_cells(nb)):
        body = ast.parse(_source(c)).body
        tags = set(c.get("metadata", {}).get("tags", []))
        if body and all(isinstance(n, ast.Assert) for n in body) and not tags & {"remove-input", "remove-cell"}:
            bare.append(i)
    assert not bare, f"{nb.name}: code cells {bare} only assert; tag them remove-input or remove-cell"
