# The two commands of the README: `make book` and `make test`.
# Both create .venv when it is missing and install requirements.txt and the
# package into it; nothing outside the project folder is touched.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(abspath $(VENV))/bin
STAMP  := $(VENV)/.installed
JOBS   ?= 2
# warnings are errors (-W), every cross-reference must resolve (-n); each notebook is executed once,
# $(JOBS) at a time, by tools/execute_notebooks.py into a fresh notebook cache, which the build reads
# (execute_notebooks: cache); the executed copies land in _build/executed for tests/test_notebooks.py
JB     := $(BIN)/jupyter-book build . --all -W -n --keep-going
EXEC   := $(BIN)/python tools/execute_notebooks.py --jobs $(JOBS)

# notebooks and jupyter find the venv's python and kernel first
export PATH := $(BIN):$(PATH)
export PYDEVD_DISABLE_FILE_VALIDATION := 1

.PHONY: setup warm book test unit notebooks benchmarks layout results clean

# requirements.txt is installed by uv (itself from PyPI, through pip): it fetches and unpacks in
# parallel, 17 s against pip's 49 s for the same package versions on this 2-core machine. Then pip
# installs the package with its dependencies checked (no --no-deps): a dependency that pyproject.toml
# declares and requirements.txt lacks is installed, not hidden. Everything is byte-compiled, the
# package's own modules too: with PYTHONDONTWRITEBYTECODE set (as on this machine) nothing else would,
# and every process would compile each module it imports again
$(STAMP): requirements.txt pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip uv
	$(BIN)/python -m uv pip install --quiet --python $(BIN)/python --compile-bytecode -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-build-isolation -e '.[test,book]'
	$(BIN)/python -m compileall -q -j 0 mwd
	@touch $@

setup: $(STAMP)

# on a cold numba cache, the main kernels compiled once, two processes at once (tests/warm_kernels.py), so
# that the test workers and the notebooks' kernels load them instead of each compiling them again
warm: setup
	$(BIN)/python tests/warm_kernels.py --if-cold

book: warm
	$(EXEC)
	$(JB)

# unit tests on $(JOBS) workers, a whole test file at a time (--dist loadfile: each file's module fixtures made
# once), the longest files first (tests/file_seconds.json; `pytest --record-seconds` rewrites it), so that no
# worker is left with a long file at the end; tests/test_install.py's wheel test (marked slow) is among them
unit: warm
	$(BIN)/python -m pytest -n $(JOBS) --dist loadfile --durations=5 tests

# the book build's executed notebooks: every cell ran, in order, without errors, within its memory
NBCHECK := MWD_EXECUTED_NOTEBOOKS=_build/executed $(BIN)/python -m pytest -p no:cacheprovider tests/test_notebooks.py

notebooks: book
	$(NBCHECK)

# the unit tests and the book side by side, $(JOBS) processes each, so that neither's single-process
# stretches (the build, the last long tests) leave a core idle; each one's output is printed when it
# ends (--output-sync); then the checks of the executed notebooks
test: warm
	$(MAKE) --no-print-directory -j 2 --output-sync=target unit book
	$(NBCHECK)

# the built book in headless Chromium at 1,280 px with the network refused: every equation typeset,
# no table or equation wider than the text column (needs Chromium: Debian's package chromium)
layout: book
	$(BIN)/python -m pip install --quiet 'playwright>=1.40'
	$(BIN)/python tools/check_layout.py --html _build/html

# the Monte Carlo jobs the book reads (mwd.results.JOBS), cached in data/results; a current job is skipped
# (an hour or two on 2 cores for all of them; tools/make_results.py JOB ... runs some)
results: setup
	$(BIN)/python tools/make_results.py

benchmarks: setup
	@for f in benchmarks/*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

clean:
	rm -rf _build .pytest_cache .hypothesis
