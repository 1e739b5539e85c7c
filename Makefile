# The README's two commands: `make run` and `make test`.
# Everything is installed into the project-local virtual environment .venv/.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup fmus run test test-all lint clean distclean

# A .venv whose interpreter no longer runs or that does not import this checkout's cosim
# (a removed Python, a copied or moved checkout) is made again.
# The packages are byte-compiled here (only files changed since are compiled again): an
# editable install leaves that to the first import, which in an environment with
# PYTHONDONTWRITEBYTECODE set (common in containers) compiles them anew in every process,
# about 0.1 s of each co-simulated run's set-up.
setup:
	@if ! (cd / && "$(CURDIR)/$(BIN)/python" -c 'import cosim, pathlib, sys; sys.exit(pathlib.Path(cosim.__file__).resolve().parents[1] != pathlib.Path("$(CURDIR)").resolve())') >/dev/null 2>&1; then rm -f $(STAMP); fi
	@$(MAKE) --no-print-directory $(STAMP)
	@$(BIN)/python -m compileall -q cosim bridge_fmu vehicle_fmu benchmarks >/dev/null

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "cosim needs Python >= 3.11, $(PYTHON) is " + sys.version.split()[0] + ": make PYTHON=python3.11 ...")'
	@if ! $(BIN)/python -c 'import sys' >/dev/null 2>&1; then echo "creating $(VENV)"; $(PYTHON) -m venv --clear $(VENV); fi
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

fmus: setup
	$(BIN)/cosim build-fmus

# The main job on its embedded default: the paper's study (cases i-iii and the
# earthquake-timing study) on the embedded synthetic record; figures and report.html in
# results/paper/.
run: fmus
	$(BIN)/cosim study examples/paper.toml --workers 2 --out results/paper

# The default test run (slow suites excluded; `make test-all` runs them too).
test: fmus
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -m "not slow"

test-all: fmus
	$(BIN)/python -m pytest

lint: setup
	$(BIN)/ruff check .

# The environment and the built FMUs; results/ (the runs' output) is left alone.
clean:
	rm -rf $(VENV) fmus/build

distclean: clean
	rm -rf results
