# The README's two commands: `make run` and `make test`.
# Everything is installed into the project-local virtual environment .venv/.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup fmus run test test-all lint clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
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

clean:
	rm -rf $(VENV) fmus/build results
